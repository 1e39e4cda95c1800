"""Shared by the benchmarks: replace one ``## `` section of ``benchmarks/RESULTS.md``."""

from __future__ import annotations

import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "RESULTS.md"


def replace_section(text: str, section: str, body: str) -> str:
    """``text`` with ``section`` (heading to the next ``## `` heading) replaced or appended."""
    block = f"{section}\n\n{body.rstrip()}\n"
    pattern = re.compile(rf"^{re.escape(section)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        return pattern.sub(lambda _m: block + "\n", text, count=1).rstrip() + "\n"
    if not text.strip():
        text = "# Benchmark results\n\nMeasured on this machine by the scripts in `benchmarks/`.\n"
    return text.rstrip() + "\n\n" + block


def write_section(section: str, body: str) -> None:
    text = RESULTS.read_text() if RESULTS.exists() else ""
    RESULTS.write_text(replace_section(text, section, body))
