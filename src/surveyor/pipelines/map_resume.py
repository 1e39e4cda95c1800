"""Mapping into a saved state: ``surveyor map --add-to DIR`` (DIR's trajectories held fixed)
and ``--resume DIR`` (a run stopped part way, optimized again with the rest of its log).

What the mapping job (:mod:`surveyor.pipelines.map_job`) needs for them: the state to load, the
stamp to read on from, and the whole log's trajectory once the rest is mapped.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from surveyor.core import se2
from surveyor.core.errors import InputError
from surveyor.core.trajectory import Trajectory
from surveyor.io.state_file import read_arrays
from surveyor.io.tum import read_tum
from surveyor.mapping.map_builder import MapBuilder, MapResult
from surveyor.mapping.map_state import MapState


def load_frozen_state(folder: Path, out_dir: Path) -> MapState:
    """The saved state of a ``surveyor map`` folder, to add logs to (``--add-to``)."""
    path = folder / "state.npz"
    if out_dir.resolve() == folder.resolve():
        raise InputError(str(out_dir), "write the joint map to another folder than --add-to's")
    state = MapState.from_arrays(read_arrays(path), str(path))
    if state.node_scans is None:
        raise InputError(str(path), "the state has no node scans (older surveyor): map it again")
    return state


def resume_point(folder: Path, paths: list[Path]) -> float:
    """The stamp of the last scan a stopped run in ``folder`` read, checking it read these."""
    path = folder / "report.json"
    try:
        stopped = json.loads(path.read_text()).get("interrupted")
    except (OSError, ValueError) as e:
        raise InputError(str(path), f"no report of a stopped run to resume ({e})") from None
    if not stopped or stopped.get("last_scan_stamp") is None:
        raise InputError(str(path), "that run was not stopped part way: nothing to resume")
    if len(paths) != 1 or Path(stopped["log"]).resolve() != paths[0].resolve():
        raise InputError(str(paths[0]), f"the stopped run read {stopped['log']}: resume that log")
    return float(stopped["last_scan_stamp"])


def resumed_result(
    result: MapResult, builder: MapBuilder, state: MapState, folder: Path
) -> MapResult:
    """``result`` with the stopped run's scans first (from its trajectory files), each moved
    as its newest node moved in this run's optimization."""
    old = state.node_global_pose
    new = np.array([n.global_pose for n in builder.graph.nodes[: len(old)]]).reshape(-1, 3)
    parts = []
    for name, mine in (
        ("trajectory.tum", result.trajectory),
        ("scan_poses.tum", result.scan_poses),
    ):
        before = read_tum(folder / name)
        k = np.clip(np.searchsorted(state.node_stamp, before.stamps, side="right") - 1, 0, None)
        delta = se2.compose(new[k], se2.inverse(old[k]))
        moved = Trajectory.from_se2(before.stamps, se2.compose(delta, before.se2()))
        both = np.concatenate([moved.se2(), mine.se2()])
        parts.append(Trajectory.from_se2(np.concatenate([moved.stamps, mine.stamps]), both))
    return replace(result, trajectory=parts[0], scan_poses=parts[1], graph_scan_poses=None)
