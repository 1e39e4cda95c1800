"""What a g2o pose-graph file holds, for ``surveyor info``: its dimension, vertices, edges
(sequential ones and the others, the loop closures), fixed vertices, extent and what the
reader skipped."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core.pose_graph_data import PoseGraphFile
from surveyor.io.g2o import read_g2o
from surveyor.io.read_report import ReadReport


def g2o_summary(path: str | Path) -> dict[str, Any]:
    """One JSON-ready dict describing the graph in ``path``."""
    path = Path(path)
    report = ReadReport(str(path))
    graph = read_g2o(path, report)
    two_d = isinstance(graph, PoseGraphFile)
    xyz = graph.poses[:, :2] if isinstance(graph, PoseGraphFile) else graph.positions
    sequential = int(np.count_nonzero(np.abs(graph.edge_j - graph.edge_i) == 1))
    extent = (xyz.max(axis=0) - xyz.min(axis=0)).tolist() if len(xyz) else []
    return {
        "path": str(path),
        "format": "g2o " + ("2D (VERTEX_SE2 / EDGE_SE2)" if two_d else "3D (SE3:QUAT)"),
        "size_bytes": path.stat().st_size,
        "vertices": int(len(graph.ids)),
        "vertices_from_edges": bool(graph.guess_from_edges),
        "edges": int(len(graph.edge_i)),
        "sequential_edges": sequential,
        "loop_closure_edges": int(len(graph.edge_i)) - sequential,
        "fixed_vertices": [int(v) for v in graph.fixed],
        "extent_m": extent,
        "skipped": dict(report.skipped),
        "problems": list(report.problems),
    }


def g2o_lines(summary: dict[str, Any]) -> list[str]:
    """The summary as lines for a person."""
    s = summary
    lines = [f"{s['path']}  ({s['format']}, {s['size_bytes'] / 1e6:.1f} MB)"]
    guessed = " (none in the file: chained from the edges)" if s["vertices_from_edges"] else ""
    lines.append(f"{s['vertices']} vertices{guessed}")
    lines.append(
        f"{s['edges']} edges: {s['sequential_edges']} sequential (i → i+1), "
        f"{s['loop_closure_edges']} others (loop closures)"
    )
    fixed = s["fixed_vertices"]
    lines.append("fixed vertices: " + (", ".join(map(str, fixed[:10])) if fixed else "none"))
    if s["extent_m"]:
        lines.append("extent: " + " x ".join(f"{v:.1f}" for v in s["extent_m"]) + " m")
    if s["skipped"]:
        why = ", ".join(f"{n} {k}" for k, n in s["skipped"].items())
        lines.append(f"skipped {sum(s['skipped'].values())} records ({why})")
    lines.extend(f"  ! {p}" for p in s["problems"][:8])
    return lines
