"""The state of a finished mapping run, as plain arrays: what localization in a frozen map and
later runs load. No code is stored, only numbers and one JSON text, so loading executes nothing.

Format ``surveyor-map-state`` version 2 (version 1, without ``node_trajectory``, still reads:
one trajectory): a NumPy ``.npz`` archive of the arrays listed in
``docs/state_format.md`` (name, dtype, shape, meaning), read with ``allow_pickle=False``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.errors import InputError
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.sensors.scan_points import RangeData

FORMAT = "surveyor-map-state"
VERSION = 2
READABLE = (1, 2)  # versions this code reads


@dataclass
class FrozenSubmap:
    local_pose: F64  # (3,) submap frame in the local SLAM frame
    global_pose: F64  # (3,) submap frame in the map frame
    grid: ProbabilityGrid  # cells in the local SLAM frame
    finished: bool = True


@dataclass
class MapState:
    config: dict[str, Any]
    submaps: list[FrozenSubmap]
    node_stamp: F64
    node_local_pose: F64
    node_global_pose: F64
    node_points: list[F64]
    constraints: dict[str, np.ndarray] = field(default_factory=dict)
    tracking_frame: str = "base_link"
    node_trajectory: np.ndarray | None = None  # (N,) which trajectory each node is of; None: 0
    # Each node's whole scan (tracking frame), what the map is rendered from; None: not saved.
    node_scans: list[RangeData] | None = None

    def to_arrays(self) -> dict[str, np.ndarray]:
        s = self.submaps
        values = [sm.grid.values.reshape(-1) for sm in s]
        sizes = [len(v) for v in values]
        pts = [np.asarray(p, dtype=np.float32).reshape(-1, 2) for p in self.node_points]
        meta = {
            "format": FORMAT,
            "version": VERSION,
            "tracking_frame": self.tracking_frame,
            "submaps": len(s),
            "nodes": len(self.node_stamp),
            "config": self.config,
        }
        c = self.constraints
        return {
            "meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
            "submap_local_pose": _poses([sm.local_pose for sm in s]),
            "submap_global_pose": _poses([sm.global_pose for sm in s]),
            "submap_grid_origin": np.array([sm.grid.origin for sm in s]).reshape(-1, 2),
            "submap_grid_shape": np.array([sm.grid.values.shape for sm in s], np.int64).reshape(
                -1, 2
            ),
            "submap_grid_offset": np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
            "submap_grid_values": (
                np.concatenate(values) if values else np.zeros(0, np.uint16)
            ).astype(np.uint16),
            "submap_resolution": np.array([sm.grid.resolution for sm in s], np.float64),
            "submap_finished": np.array([sm.finished for sm in s], bool),
            "node_stamp": np.asarray(self.node_stamp, np.float64),
            "node_local_pose": _poses(self.node_local_pose),
            "node_global_pose": _poses(self.node_global_pose),
            "node_trajectory": (
                np.zeros(len(self.node_stamp), np.int64)
                if self.node_trajectory is None
                else np.asarray(self.node_trajectory, np.int64)
            ),
            "node_points_offset": np.concatenate([[0], np.cumsum([len(p) for p in pts])]).astype(
                np.int64
            ),
            "node_points": np.concatenate(pts) if pts else np.zeros((0, 2), np.float32),
            "constraint_submap": np.asarray(c.get("submap", []), np.int64),
            "constraint_node": np.asarray(c.get("node", []), np.int64),
            "constraint_relative": _poses(c.get("relative", [])),
            "constraint_weights": np.asarray(c.get("weights", []), np.float64).reshape(-1, 2),
            "constraint_loop_closure": np.asarray(c.get("loop_closure", []), bool),
            **_scan_arrays(self.node_scans),
        }

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray], source: str = "") -> MapState:
        """The state from its arrays; an InputError naming what is missing or inconsistent."""
        meta = _meta(a, source)
        n_sub, n_node = int(meta["submaps"]), int(meta["nodes"])
        _check_shapes(a, n_sub, n_node, source)
        off, shapes = a["submap_grid_offset"], a["submap_grid_shape"]
        submaps = []
        for k in range(n_sub):
            cells = a["submap_grid_values"][off[k] : off[k + 1]]
            h, w = (int(x) for x in shapes[k])
            if h * w != len(cells):
                raise InputError(source, f"submap {k}: {len(cells)} cells for a {h}×{w} grid")
            grid = ProbabilityGrid(
                float(a["submap_resolution"][k]),
                a["submap_grid_origin"][k],
                values=cells.reshape(h, w),
            )
            submaps.append(
                FrozenSubmap(
                    a["submap_local_pose"][k].copy(),
                    a["submap_global_pose"][k].copy(),
                    grid,
                    bool(a["submap_finished"][k]),
                )
            )
        po = a["node_points_offset"]
        points = [a["node_points"][po[i] : po[i + 1]].astype(np.float64) for i in range(n_node)]
        constraints = {
            "submap": a["constraint_submap"],
            "node": a["constraint_node"],
            "relative": a["constraint_relative"],
            "weights": a["constraint_weights"],
            "loop_closure": a["constraint_loop_closure"],
        }
        return cls(
            meta["config"],
            submaps,
            a["node_stamp"].copy(),
            a["node_local_pose"].copy(),
            a["node_global_pose"].copy(),
            points,
            constraints,
            str(meta.get("tracking_frame", "base_link")),
            a["node_trajectory"].copy() if "node_trajectory" in a else np.zeros(n_node, np.int64),
            _scans_from(a, n_node, source),
        )


SCAN_ARRAYS = (
    "node_scan_origin",
    "node_hits_offset",
    "node_hits",
    "node_misses_offset",
    "node_misses",
)


def _scan_arrays(scans: list[RangeData] | None) -> dict[str, np.ndarray]:
    """The nodes' whole scans as flat arrays (none when not kept)."""
    if scans is None:
        return {}
    hits = [np.asarray(d.hits, np.float32).reshape(-1, 2) for d in scans]
    misses = [np.asarray(d.misses, np.float32).reshape(-1, 2) for d in scans]

    def offsets(parts: list[np.ndarray]) -> np.ndarray:
        return np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64)

    def flat(parts: list[np.ndarray]) -> np.ndarray:
        return np.concatenate(parts) if parts else np.zeros((0, 2), np.float32)

    return {
        "node_scan_origin": np.array([d.origin for d in scans], np.float64).reshape(-1, 2),
        "node_hits_offset": offsets(hits),
        "node_hits": flat(hits),
        "node_misses_offset": offsets(misses),
        "node_misses": flat(misses),
    }


def _scans_from(a: dict[str, np.ndarray], n_node: int, source: str) -> list[RangeData] | None:
    """The nodes' whole scans, when the file has them."""
    if not all(k in a for k in SCAN_ARRAYS):
        return None
    origin, ho, mo = a["node_scan_origin"], a["node_hits_offset"], a["node_misses_offset"]
    if origin.shape != (n_node, 2) or ho.shape != (n_node + 1,) or mo.shape != (n_node + 1,):
        raise InputError(source, "node scan arrays do not match the number of nodes")
    if ho[-1] != len(a["node_hits"]) or mo[-1] != len(a["node_misses"]):
        raise InputError(source, "node_hits_offset / node_misses_offset do not match their arrays")
    if n_node == 0:
        return []
    hits = np.split(a["node_hits"].astype(np.float64), ho[1:-1])
    misses = np.split(a["node_misses"].astype(np.float64), mo[1:-1])
    return [
        RangeData(float(t), o.copy(), h, m)
        for t, o, h, m in zip(a["node_stamp"], origin, hits, misses, strict=True)
    ]


def _poses(p: object) -> F64:
    return np.asarray(p, dtype=np.float64).reshape(-1, 3)


ARRAYS = (
    "meta",
    "submap_local_pose",
    "submap_global_pose",
    "submap_grid_origin",
    "submap_grid_shape",
    "submap_grid_offset",
    "submap_grid_values",
    "submap_resolution",
    "submap_finished",
    "node_stamp",
    "node_local_pose",
    "node_global_pose",
    "node_points_offset",
    "node_points",
    "constraint_submap",
    "constraint_node",
    "constraint_relative",
    "constraint_weights",
    "constraint_loop_closure",
)


def _meta(a: dict[str, np.ndarray], source: str) -> dict[str, Any]:
    missing = [k for k in ARRAYS if k not in a]
    if missing:
        raise InputError(source, f"not a {FORMAT} file: no {', '.join(missing[:3])}")
    try:
        meta = json.loads(bytes(a["meta"].astype(np.uint8)).decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(source, f"unreadable state metadata: {e}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise InputError(source, f"not a {FORMAT} file")
    if meta.get("version") not in READABLE:
        raise InputError(
            source,
            f"state version {meta.get('version')} (this surveyor reads "
            f"{', '.join(map(str, READABLE))})",
        )
    if meta["version"] >= 2 and "node_trajectory" not in a:
        raise InputError(source, f"not a {FORMAT} version 2 file: no node_trajectory")
    return meta


def _check_shapes(a: dict[str, np.ndarray], n_sub: int, n_node: int, source: str) -> None:
    expect = {
        "submap_local_pose": (n_sub, 3),
        "submap_global_pose": (n_sub, 3),
        "submap_grid_origin": (n_sub, 2),
        "submap_grid_shape": (n_sub, 2),
        "submap_grid_offset": (n_sub + 1,),
        "submap_resolution": (n_sub,),
        "submap_finished": (n_sub,),
        "node_stamp": (n_node,),
        "node_local_pose": (n_node, 3),
        "node_global_pose": (n_node, 3),
        "node_points_offset": (n_node + 1,),
    }
    if "node_trajectory" in a:
        expect["node_trajectory"] = (n_node,)
    for name, shape in expect.items():
        if a[name].shape != shape:
            raise InputError(source, f"{name} has shape {a[name].shape}, expected {shape}")
    if n_sub and a["submap_grid_offset"][-1] != len(a["submap_grid_values"]):
        raise InputError(source, "submap_grid_offset does not match submap_grid_values")
    if n_node and a["node_points_offset"][-1] != len(a["node_points"]):
        raise InputError(source, "node_points_offset does not match node_points")
