"""The layering and size rules of docs/architecture.md, checked on the source itself."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "surveyor"
# A package may import from packages of lower or equal rank only (DESIGN.md's data flow).
RANK = {
    "core": 0,
    "io": 1,
    "sim": 1,
    "sensors": 2,
    "odometry": 3,
    "mapping": 4,
    "localization": 5,
    "navigation": 6,
    "mapping3d": 4,
    "eval": 7,
    "viz": 7,
    "pipelines": 8,
    "cli": 9,
}
PURE = (
    "sensors",
    "odometry",
    "mapping",
    "localization",
    "navigation",
    "mapping3d",
)  # algorithms: they never open a log or a file
MODULES = sorted(p for p in SRC.rglob("*.py") if len(p.relative_to(SRC).parts) > 1)


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), str(path))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_imports_only_from_layers_to_the_left(path: Path) -> None:
    me = path.relative_to(SRC).parts[0]
    wrong = []
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("surveyor."):
            other = node.module.split(".")[1]  # type: ignore[union-attr]
            if other in RANK and RANK[other] > RANK[me]:
                wrong.append(node.module)
    assert wrong == []


@pytest.mark.parametrize(
    "path",
    [p for p in MODULES if p.relative_to(SRC).parts[0] in PURE],
    ids=lambda p: str(p.relative_to(SRC)),
)
def test_algorithms_open_no_logs_or_files(path: Path) -> None:
    text = path.read_text()
    for call in ("open_log(", "open(", ".read_text(", ".write_text(", "write_tum(", "write_map("):
        assert call not in text, f"{path.name} calls {call}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_modules_and_functions_stay_small(path: Path) -> None:
    assert len(path.read_text().splitlines()) <= 500
    long = [
        f"{n.name} ({n.end_lineno - n.lineno + 1} lines)"
        for n in ast.walk(_tree(path))
        if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)
        and n.end_lineno is not None
        and n.end_lineno - n.lineno + 1 > 80
        and not any("jit" in ast.unparse(d) for d in n.decorator_list)  # numba kernels
    ]
    assert long == []
