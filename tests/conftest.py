"""Shared fixtures: where the real data lives (``../shared/data`` beside the repository)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = (REPO / ".." / "shared" / "data").resolve()


@pytest.fixture(scope="session")
def data_dir() -> Path:
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} is absent (CI has it)")
    return DATA


def need(path: Path) -> Path:
    """Skip the calling test with a clear message when a data file is missing."""
    if not path.exists():
        pytest.skip(f"data file {path} is absent (CI has it)")
    return path
