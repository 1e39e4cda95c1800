"""Several trajectories in one map: a log cut into parts whose start poses are unknown
(`--split`, seed 000 Table 5), and two simulated robots in one world, one log each. Each part
must be linked in by the search in every finished submap, and the trajectories must agree
with the truth under one alignment (a part placed wrong relative to the others would show)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.eval.ate import ate_in_one_frame
from surveyor.eval.map_compare import compare_maps
from surveyor.io.map_files import read_map
from surveyor.io.tum import read_tum
from surveyor.sim.worlds import get_world
from tests.conftest import LogMapper

DURATION = 60.0  # s of the office route per robot


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``surveyor sim office --robots 2``: robot 1 starts half way round the route."""
    out = tmp_path_factory.mktemp("robots")
    args = ["sim", "office", "-o", str(out), "--robots", "2", "--seed", "3"]
    r = CliRunner().invoke(app, [*args, "--duration", str(DURATION)])
    assert r.exit_code == 0, r.output
    return out


def test_robots_start_apart_on_the_same_route() -> None:
    w = get_world("office")
    half = w.starting_at(0.5)
    assert np.array_equal(half.route, np.roll(w.route, -round(len(w.route) / 2), axis=0))
    assert np.linalg.norm(half.start_pose[:2] - w.start_pose[:2]) > 5.0
    assert np.array_equal(w.starting_at(0.0).route, w.route)


def test_two_robots_make_one_map(robots: Path, mapped_log: LogMapper) -> None:
    """Measured 0.0024 / 0.0026 m mean (0.010 m max) under one alignment; linked at once."""
    logs = [robots / f"robot_{k}" / "sim.mcap" for k in (0, 1)]
    run = mapped_log(logs[0], str(logs[1]), "--no-mcap")
    links = run.report["trajectories"]
    assert [t["trajectory"] for t in links] == [0, 1] and links[1]["linked"]
    pairs = [
        (read_tum(run.out / f"trajectory_{k}.tum"), read_tum(logs[k].parent / "ground_truth.tum"))
        for k in (0, 1)
    ]
    for err in ate_in_one_frame(pairs):
        s = err.summary()
        assert s["missing"] == 0 and s["ate_mean_m"] < 0.02 and s["ate_max_m"] < 0.05, s
    # No doubled walls: the joint map's walls lie on those of robot 0's map alone.
    alone = mapped_log(logs[0], "--no-mcap")
    c = compare_maps(read_map(alone.out / "map.yaml"), read_map(run.out / "map.yaml"))
    assert c.distance_b_to_a_p95_m < 0.1 and c.distance_a_to_b_p95_m < 0.1


def test_a_log_split_in_three_is_linked_into_one_map(robots: Path, mapped_log: LogMapper) -> None:
    """No odometry across the cuts, each part starts at an arbitrary pose; measured: both
    later parts linked within a second, the whole trajectory as good as unsplit."""
    log = robots / "robot_0" / "sim.mcap"
    run = mapped_log(log, "--split", "3", "--no-mcap")
    links = run.report["trajectories"]
    assert len(links) == 3 and all(t["linked"] for t in links[1:]), links
    truth = read_tum(log.parent / "ground_truth.tum")
    whole = ate_in_one_frame([(run.trajectory(), truth)])[0].summary()
    single = ate_in_one_frame([(mapped_log(log, "--no-mcap").trajectory(), truth)])[0].summary()
    assert whole["ate_mean_m"] < max(2 * single["ate_mean_m"], 0.01), (whole, single)


def test_the_saved_state_loads_the_same_trajectories_in_a_new_process(
    robots: Path, mapped_log: LogMapper, tmp_path: Path
) -> None:
    """Both robots' nodes, their trajectory ids and poses, read back in another interpreter
    to 1e-9 (exactly: nothing is recomputed on loading)."""
    import subprocess
    import sys

    from surveyor.io.state_file import read_arrays
    from surveyor.mapping.map_state import MapState

    logs = [robots / f"robot_{k}" / "sim.mcap" for k in (0, 1)]
    run = mapped_log(logs[0], str(logs[1]), "--no-mcap")
    state = MapState.from_arrays(read_arrays(run.out / "state.npz"))
    assert state.node_trajectory is not None
    assert sorted(set(state.node_trajectory.tolist())) == [0, 1]
    assert len(state.node_stamp) == run.report["nodes"]
    code = (
        "import sys, numpy as np\n"
        "from surveyor.io.state_file import read_arrays\n"
        "from surveyor.mapping.map_state import MapState\n"
        "s = MapState.from_arrays(read_arrays(sys.argv[1]))\n"
        "np.savez(sys.argv[2], pose=s.node_global_pose, traj=s.node_trajectory)\n"
    )
    dst = tmp_path / "loaded.npz"
    subprocess.run([sys.executable, "-c", code, str(run.out / "state.npz"), str(dst)], check=True)
    loaded = np.load(dst)
    assert np.max(np.abs(loaded["pose"] - state.node_global_pose)) <= 1e-9
    assert np.array_equal(loaded["traj"], state.node_trajectory)


def test_a_truncated_or_hand_edited_state_is_one_clear_error(
    robots: Path, mapped_log: LogMapper, tmp_path: Path
) -> None:
    import json

    from surveyor.core.errors import InputError
    from surveyor.io.state_file import read_arrays, write_arrays
    from surveyor.mapping.map_state import MapState

    logs = [robots / f"robot_{k}" / "sim.mcap" for k in (0, 1)]
    src = mapped_log(logs[0], str(logs[1]), "--no-mcap").out / "state.npz"
    data = src.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="not a readable array archive"):
        read_arrays(cut)
    arrays = read_arrays(src)
    edited = dict(arrays, node_trajectory=arrays["node_trajectory"][:-3])
    write_arrays(tmp_path / "edited.npz", edited)
    with pytest.raises(InputError, match="node_trajectory has shape"):
        MapState.from_arrays(read_arrays(tmp_path / "edited.npz"), "edited.npz")
    meta = json.loads(bytes(arrays["meta"]).decode())
    meta["version"] = 7
    future = dict(arrays, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8))
    with pytest.raises(InputError, match="state version 7"):
        MapState.from_arrays(future, "future.npz")


def test_a_log_added_to_a_saved_map_joins_it_held_fixed(
    robots: Path, mapped_log: LogMapper, tmp_path: Path
) -> None:
    """`surveyor map robot_1 --add-to DIR`: DIR's trajectory stays exactly where it was, the
    new one is linked into it, both agree with the truth under one alignment."""
    import numpy as np

    first = mapped_log(robots / "robot_0" / "sim.mcap", "--no-mcap")
    out = tmp_path / "joint"
    log = robots / "robot_1" / "sim.mcap"
    args = ["map", str(log), "--add-to", str(first.out), "-o", str(out), "--quiet", "--no-mcap"]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    report = json.loads((out / "report.json").read_text())
    old, new = report["trajectories"]
    assert old["from_state"] and old["held"] and new["trajectory"] == 1 and new["linked"]
    before = np.load(first.out / "state.npz")["node_global_pose"]
    after = np.load(out / "state.npz")["node_global_pose"]
    assert np.array_equal(after[: len(before)], before)  # held: not moved at all
    pairs = [
        (read_tum(first.out / "trajectory.tum"), read_tum(robots / "robot_0" / "ground_truth.tum")),
        (read_tum(out / "trajectory.tum"), read_tum(robots / "robot_1" / "ground_truth.tum")),
    ]
    for err in ate_in_one_frame(pairs):
        assert err.summary()["ate_mean_m"] < 0.02
    same = ["map", str(log), "--add-to", str(first.out), "-o", str(first.out), "--quiet"]
    again = CliRunner().invoke(app, same)
    assert again.exit_code == 2 and "another folder" in again.output


def test_a_known_start_pose_needs_no_search(robots: Path, mapped_log: LogMapper) -> None:
    """Robot 1's start given relative to robot 0's (`--start-pose 1=X,Y,YAW`): linked at its
    first node with no wide search; measured 0.0019 / 0.0023 m mean under one alignment."""
    from surveyor.core import se2

    w = get_world("office")
    rel = se2.between(w.start_pose, w.starting_at(0.5).start_pose)
    logs = [robots / f"robot_{k}" / "sim.mcap" for k in (0, 1)]
    pose = ",".join(repr(float(v)) for v in rel)
    run = mapped_log(logs[0], str(logs[1]), "--start-pose", f"1={pose}", "--no-mcap")
    link = run.report["trajectories"][1]
    assert link["linked"] and link["searches"] == 0 and link["linked_at_node"] == 0
    pairs = [
        (read_tum(run.out / f"trajectory_{k}.tum"), read_tum(logs[k].parent / "ground_truth.tum"))
        for k in (0, 1)
    ]
    for err in ate_in_one_frame(pairs):
        assert err.summary()["ate_mean_m"] < 0.02
    bad = CliRunner().invoke(app, ["map", str(logs[0]), "-o", "x", "--start-pose", "1=2,3"])
    assert bad.exit_code == 2 and "K=X,Y,YAW" in bad.output
