"""g2o pose graphs: ``VERTEX_SE2``/``EDGE_SE2``, ``VERTEX_SE3:QUAT``/``EDGE_SE3:QUAT``, ``FIX``.

Reading returns the plain containers of ``core/pose_graph_data.py``. Information matrices are
stored upper-triangular row-major in the file (6 numbers in 2D, 21 in 3D) and returned full.
Quaternions are normalised on read.

Bad rows (wrong token count, non-numeric, NaN/inf, zero quaternion, duplicate vertex id, an
edge or FIX naming a vertex that the file does not define, records of the other dimension,
record types we do not model such as landmarks) are skipped and counted in the report with
file and line; ``strict=True`` raises ``InputError`` on the first instead.

Files holding edges only (no ``VERTEX_*`` lines, e.g. CSAIL, manhattan, kitti_00) get an
initial guess built by chaining the odometry edges ``i -> i+1`` in id order from the smallest
id at the origin (a reverse edge ``i+1 -> i`` is inverted); vertices the chain cannot reach are
then placed breadth-first through any other edge, and vertices connected to nothing placed at
the origin. ``guess_from_edges`` is set on the result so callers know the guess is synthetic.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se2, se3
from surveyor.core.errors import InputError
from surveyor.core.pose_graph_data import PoseGraph3D, PoseGraphFile
from surveyor.io.read_report import ReadReport

_NTOK = {"VERTEX_SE2": 5, "EDGE_SE2": 12, "VERTEX_SE3:QUAT": 9, "EDGE_SE3:QUAT": 31}
_DIM = {"VERTEX_SE2": 2, "EDGE_SE2": 2, "VERTEX_SE3:QUAT": 3, "EDGE_SE3:QUAT": 3}
_ID_RANGE = range(-(2**63), 2**63)  # ids are stored as int64


class _Rows:
    """Rows collected while parsing, with their line numbers."""

    def __init__(self) -> None:
        self.v_ids: list[int] = []
        self.v_vals: list[list[float]] = []
        self.v_lines: list[int] = []
        self.e_ij: list[tuple[int, int]] = []
        self.e_vals: list[list[float]] = []
        self.e_lines: list[int] = []
        self.fixed: list[tuple[int, int]] = []  # (id, line)


def _parse(path: Path, report: ReadReport, strict: bool) -> tuple[int, _Rows]:
    rows = _Rows()
    dim = 0
    seen: set[int] = set()

    def bad(reason: str, n: int, detail: str = "") -> None:
        if strict:
            raise InputError(str(path), reason + (f" ({detail})" if detail else ""), f"line {n}")
        report.skip(reason, f"line {n}", detail)

    try:
        f = path.open("r", encoding="utf-8", errors="replace")
    except OSError as e:
        raise InputError(str(path), f"cannot read: {e}") from e
    with f:
        for n, line in enumerate(f, start=1):
            tok = line.split()
            if not tok or tok[0].startswith("#"):
                continue
            tag = tok[0]
            if tag == "FIX":
                try:
                    fix_ids = [int(t) for t in tok[1:]]
                except ValueError:
                    bad("FIX with a non-integer id", n)
                    continue
                if not all(v in _ID_RANGE for v in fix_ids):
                    bad("FIX with an id out of the int64 range", n)
                    continue
                rows.fixed.extend((v, n) for v in fix_ids)
                continue
            if tag not in _NTOK:
                bad(f"unsupported record {tag}", n)
                continue
            if dim == 0:
                dim = _DIM[tag]
            elif _DIM[tag] != dim:
                bad(f"{tag} in a {dim}D graph", n)
                continue
            if len(tok) != _NTOK[tag]:
                bad(f"{tag} without {_NTOK[tag]} tokens", n, f"{len(tok)} found")
                continue
            nid = 2 if tag.startswith("EDGE") else 1
            try:
                ids = [int(t) for t in tok[1 : 1 + nid]]
                vals = [float(t) for t in tok[1 + nid :]]
            except ValueError:
                bad(f"{tag} that is not numeric", n, line.strip()[:40])
                continue
            if not all(v in _ID_RANGE for v in ids):
                bad(f"{tag} with an id out of the int64 range", n)
                continue
            if not np.all(np.isfinite(vals)):
                bad(f"{tag} with NaN/inf", n)
                continue
            if dim == 3 and np.linalg.norm(vals[3:7]) < 1e-12:
                bad(f"{tag} with a zero quaternion", n)
                continue
            if nid == 1:
                if ids[0] in seen:
                    bad("duplicate vertex id", n, str(ids[0]))
                    continue
                seen.add(ids[0])
                rows.v_ids.append(ids[0])
                rows.v_vals.append(vals)
                rows.v_lines.append(n)
            else:
                rows.e_ij.append((ids[0], ids[1]))
                rows.e_vals.append(vals)
                rows.e_lines.append(n)
            report.count(tag)
    if dim == 0:
        raise InputError(str(path), "no VERTEX_*/EDGE_* records")
    if not rows.v_ids and not rows.e_ij:  # every record was skipped: nothing to build on
        raise InputError(str(path), "no valid VERTEX_*/EDGE_* records (all skipped)")
    if rows.v_ids:
        _drop_dangling(
            path, rows, seen, report, strict, "EDGE_SE2" if dim == 2 else "EDGE_SE3:QUAT"
        )
    return dim, rows


def _drop_dangling(
    path: Path, rows: _Rows, known: set[int], report: ReadReport, strict: bool, tag: str
) -> None:
    keep = []
    for k, ((i, j), n) in enumerate(zip(rows.e_ij, rows.e_lines, strict=True)):
        if i in known and j in known:
            keep.append(k)
            continue
        missing = i if i not in known else j
        if strict:
            raise InputError(str(path), f"edge to unknown vertex {missing}", f"line {n}")
        report.skip("edge to an unknown vertex", f"line {n}", str(missing))
        report.read[tag] -= 1
    rows.e_ij = [rows.e_ij[k] for k in keep]
    rows.e_vals = [rows.e_vals[k] for k in keep]
    rows.e_lines = [rows.e_lines[k] for k in keep]


def _full_info(ut: NDArray[np.float64], d: int) -> NDArray[np.float64]:
    iu = np.triu_indices(d)
    info = np.zeros((len(ut), d, d))
    info[:, iu[0], iu[1]] = ut
    info[:, iu[1], iu[0]] = ut
    return info


def _fixed(
    path: Path, rows: _Rows, ids: set[int], report: ReadReport, strict: bool
) -> NDArray[np.int64]:
    out = []
    for vid, n in rows.fixed:
        if vid in ids:
            out.append(vid)
        elif strict:
            raise InputError(str(path), f"FIX of unknown vertex {vid}", f"line {n}")
        else:
            report.skip("FIX of an unknown vertex", f"line {n}", str(vid))
    return np.unique(np.asarray(out, dtype=np.int64))


def _chain_guess(
    ids: NDArray[np.int64],
    ei: NDArray[np.int64],
    ej: NDArray[np.int64],
    compose: Callable[[Any, Any], Any],
    invert: Callable[[Any], Any],
    meas: Callable[[int], Any],
    identity: Any,
) -> list[Any]:
    """Initial poses by odometry chaining, then breadth-first through the remaining edges."""
    n = len(ids)
    row = {int(v): k for k, v in enumerate(ids)}
    poses: list[Any] = [identity] * n
    placed = np.zeros(n, dtype=bool)
    first: dict[tuple[int, int], int] = {}
    adj: list[list[tuple[int, int, bool]]] = [[] for _ in range(n)]
    for k, (i, j) in enumerate(zip(ei.tolist(), ej.tolist(), strict=True)):
        first.setdefault((i, j), k)
        a, b = row[i], row[j]
        adj[a].append((b, k, False))
        adj[b].append((a, k, True))
    placed[0] = True
    for k in range(1, n):
        a, b = int(ids[k - 1]), int(ids[k])
        if not placed[k - 1]:
            continue
        if (a, b) in first:
            poses[k] = compose(poses[k - 1], meas(first[(a, b)]))
        elif (b, a) in first:
            poses[k] = compose(poses[k - 1], invert(meas(first[(b, a)])))
        else:
            continue
        placed[k] = True
    queue = deque(np.flatnonzero(placed).tolist())
    while True:
        while queue:
            a = queue.popleft()
            for b, k, reverse in adj[a]:
                if placed[b]:
                    continue
                m = meas(k)
                poses[b] = compose(poses[a], invert(m) if reverse else m)
                placed[b] = True
                queue.append(b)
        rest = np.flatnonzero(~placed)
        if len(rest) == 0:
            break
        placed[rest[0]] = True  # a component unconnected to the first: start it at the origin
        queue.append(int(rest[0]))
    return poses


def read_g2o(
    path: str | Path, report: ReadReport | None = None, *, strict: bool = False
) -> PoseGraphFile | PoseGraph3D:
    """Read a 2D or 3D g2o file (the dimension of its first vertex/edge record)."""
    path = Path(path)
    report = report if report is not None else ReadReport(str(path))
    dim, rows = _parse(path, report, strict)
    e_ij = np.asarray(rows.e_ij, dtype=np.int64).reshape(-1, 2)
    e_vals = np.asarray(rows.e_vals, dtype=np.float64)
    from_edges = not rows.v_ids
    ids = np.unique(e_ij) if from_edges else np.asarray(rows.v_ids, dtype=np.int64)
    fixed = _fixed(path, rows, {int(v) for v in ids}, report, strict)
    if dim == 2:
        e_vals = e_vals.reshape(-1, 9)
        meas = e_vals[:, :3]
        if from_edges:
            guess = _chain_guess(
                ids, e_ij[:, 0], e_ij[:, 1], se2.compose, se2.inverse,
                lambda k: meas[k], np.zeros(3),
            )  # fmt: skip
            poses = np.asarray(guess, dtype=np.float64).reshape(-1, 3)
        else:
            poses = np.asarray(rows.v_vals, dtype=np.float64).reshape(-1, 3)
        return PoseGraphFile(
            ids=ids,
            poses=poses,
            edge_i=e_ij[:, 0].copy(),
            edge_j=e_ij[:, 1].copy(),
            measurements=meas.copy(),
            information=_full_info(e_vals[:, 3:], 3),
            fixed=fixed,
            guess_from_edges=from_edges,
        )
    e_vals = e_vals.reshape(-1, 28)
    mq = se3.quat_normalize(e_vals[:, 3:7])
    if from_edges:
        mats = se3.from_translation_quat(e_vals[:, :3], mq)
        guess = _chain_guess(
            ids, e_ij[:, 0], e_ij[:, 1], se3.compose, se3.inverse, lambda k: mats[k], np.eye(4)
        )
        pos, quats = se3.to_translation_quat(np.asarray(guess).reshape(-1, 4, 4))
    else:
        v = np.asarray(rows.v_vals, dtype=np.float64).reshape(-1, 7)
        pos, quats = v[:, :3].copy(), se3.quat_normalize(v[:, 3:7])
    return PoseGraph3D(
        ids=ids,
        positions=pos,
        quats=quats,
        edge_i=e_ij[:, 0].copy(),
        edge_j=e_ij[:, 1].copy(),
        meas_positions=e_vals[:, :3].copy(),
        meas_quats=mq,
        information=_full_info(e_vals[:, 7:], 6),
        fixed=fixed,
        guess_from_edges=from_edges,
    )


def read_g2o_2d(path: str | Path, report: ReadReport | None = None, **kw: bool) -> PoseGraphFile:
    g = read_g2o(path, report, **kw)
    if not isinstance(g, PoseGraphFile):
        raise InputError(str(path), "expected a 2D (SE2) graph, found SE3 records")
    return g


def read_g2o_3d(path: str | Path, report: ReadReport | None = None, **kw: bool) -> PoseGraph3D:
    g = read_g2o(path, report, **kw)
    if not isinstance(g, PoseGraph3D):
        raise InputError(str(path), "expected a 3D (SE3:QUAT) graph, found SE2 records")
    return g


def _lines(tag: str, a: NDArray[np.int64], b: NDArray[np.float64]) -> list[str]:
    return [
        f"{tag} " + " ".join(str(v) for v in ids) + " " + " ".join(repr(v) for v in vals)
        for ids, vals in zip(a.tolist(), b.tolist(), strict=True)
    ]


def write_g2o(path: str | Path, graph: PoseGraphFile | PoseGraph3D, vertices: bool = True) -> None:
    """Write a graph (numbers in shortest round-trip form, so write → read is exact).

    ``vertices=False`` writes edges (and FIX) only, like the edges-only benchmark files.
    """
    if isinstance(graph, PoseGraphFile):
        vtag, etag, d = "VERTEX_SE2", "EDGE_SE2", 3
        vvals = graph.poses
        evals = graph.measurements
    else:
        vtag, etag, d = "VERTEX_SE3:QUAT", "EDGE_SE3:QUAT", 6
        vvals = np.column_stack([graph.positions, graph.quats])
        evals = np.column_stack([graph.meas_positions, graph.meas_quats])
    iu = np.triu_indices(d)
    ut = graph.information[:, iu[0], iu[1]].reshape(len(evals), -1)
    out: list[str] = []
    if vertices:
        out += _lines(vtag, graph.ids.reshape(-1, 1), vvals.reshape(len(graph.ids), -1))
    out += _lines(
        etag,
        np.column_stack([graph.edge_i, graph.edge_j]).astype(np.int64),
        np.column_stack([evals.reshape(len(evals), -1), ut]),
    )
    if len(graph.fixed):
        out.append("FIX " + " ".join(str(int(v)) for v in graph.fixed))
    try:
        Path(path).write_text("\n".join(out) + "\n")
    except OSError as e:
        raise InputError(str(path), f"cannot write: {e}") from e
