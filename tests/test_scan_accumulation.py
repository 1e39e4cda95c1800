"""Scan accumulation (num_accumulated_range_data): partial scans merged before matching."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from surveyor.core import se2
from surveyor.core.messages import LaserScan
from surveyor.core.trajectory import Trajectory
from surveyor.eval.alignment import Alignment
from surveyor.eval.ate import ate
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.mapping.local_trajectory_builder import LocalSlamOptions, LocalTrajectoryBuilder
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_data_accumulator import RangeDataAccumulator, merge_range_data
from surveyor.mapping.range_insertion import RangeDataInserter
from surveyor.mapping.submaps import ActiveSubmaps, SubmapsOptions
from surveyor.odometry.odometry_buffer import OdometryBuffer
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from surveyor.pipelines.map_job import map_log
from surveyor.sensors.scan_points import RangeData
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import simulate
from surveyor.sim.worlds import get_world
from tests.room_scans import room_segments, scan_points


def _halves(pose: np.ndarray, segs: np.ndarray, stamps: tuple[float, float]) -> list[RangeData]:
    """A 360-beam room scan from ``pose`` cut into two halves by beam index (sensor frame)."""
    pts = scan_points(pose, segs)
    h = len(pts) // 2
    miss = np.array([[5.0, 0.0]]), np.array([[0.0, -5.0]])
    halves = zip(stamps, (pts[:h], pts[h:]), miss, strict=True)
    return [RangeData(t, np.zeros(2), p, m) for t, p, m in halves]


def test_same_stamp_halves_merge_into_the_full_scan() -> None:
    segs = room_segments()
    pose = np.array([3.0, 2.5, 0.4])
    parts = _halves(pose, segs, (5.0, 5.0))
    acc = merge_range_data(parts, lambda a, b: np.zeros(3))
    np.testing.assert_array_equal(acc.merged.hits, scan_points(pose, segs))
    np.testing.assert_array_equal(acc.merged.misses, [[5.0, 0.0], [0.0, -5.0]])
    assert acc.merged.stamp == 5.0 and len(acc.parts) == 2 and acc.sources == parts


def test_each_part_is_moved_to_the_last_stamp_with_its_own_origin() -> None:
    segs = room_segments()
    a, b = np.array([3.0, 2.5, 0.4]), np.array([3.1, 2.55, 0.45])  # robot moved between halves
    parts = _halves(a, segs, (5.0, 5.05))
    parts[1] = _halves(b, segs, (5.0, 5.05))[1]
    motions: list[tuple[float, float]] = []

    def motion(t_part: float, t_last: float) -> np.ndarray:
        motions.append((t_part, t_last))
        return se2.between(b, a)

    acc = merge_range_data(parts, motion)
    assert motions == [(5.0, 5.05)]
    # In the frame at the last stamp every point lands on the world point it was measured at.
    world = se2.transform_points(b, acc.merged.hits)
    h = len(parts[0].hits)
    np.testing.assert_allclose(world[:h], se2.transform_points(a, parts[0].hits), atol=1e-12)
    np.testing.assert_allclose(world[h:], se2.transform_points(b, parts[1].hits), atol=1e-12)
    np.testing.assert_allclose(se2.transform_points(b, acc.parts[0].origin[None]), [a[:2]])
    np.testing.assert_array_equal(acc.merged.origin, [0.0, 0.0])  # the last part's
    np.testing.assert_allclose(acc.part_poses[0], se2.between(b, a))


def test_accumulator_waits_for_num_parts_and_flushes_the_rest() -> None:
    with pytest.raises(ValueError):
        RangeDataAccumulator(0)
    acc = RangeDataAccumulator(3)
    d = [RangeData(float(t), np.zeros(2), np.ones((2, 2)), np.zeros((0, 2))) for t in range(5)]
    assert [acc.add(x) for x in d[:3]] == [False, False, True]
    assert acc.take(lambda a, b: np.zeros(3)).merged.hits.shape == (6, 2)
    assert not acc.add(d[3]) and not acc.add(d[4]) and len(acc) == 2
    assert acc.take(lambda a, b: np.zeros(3)).merged.stamp == 4.0  # fewer than num, at the end
    assert acc.take(lambda a, b: np.zeros(3)) is None


def test_parts_are_inserted_from_their_own_origins_as_one_scan() -> None:
    segs = room_segments()
    a, b = np.array([2.5, 2.5, 0.0]), np.array([4.5, 3.0, 1.0])
    pa, pb = _halves(a, segs, (0.0, 0.0))[0], _halves(b, segs, (0.0, 0.0))[1]
    parts = [
        (se2.transform_points(p, d.hits), p[:2], se2.transform_points(p, d.misses))
        for p, d in ((a, pa), (b, pb))
    ]
    active = ActiveSubmaps(SubmapsOptions(num_range_data=10))
    inserted = active.insert_parts(parts)
    assert len(inserted) == 1 and inserted[0].num_range_data == 1
    np.testing.assert_allclose(inserted[0].local_pose, [*b[:2], 0.0])  # the last part's origin
    # The same cells as the two parts inserted one by one, each from where it was seen.
    ref = ProbabilityGrid.centered(0.05, b[:2], 100)
    ins = RangeDataInserter()
    for hits, origin, misses in parts:
        ins.insert(ref, hits, origin, misses)
    got = inserted[0].grid
    assert got.values.shape == ref.values.shape
    np.testing.assert_array_equal(got.values, ref.values)


def test_local_slam_gives_every_accumulated_scan_a_pose() -> None:
    """Half scans 0.05 s apart on a straight drive with exact odometry: the builder emits the
    pair's two results once the second half is in; the first half's pose is the matched one
    moved back by the odometry between the halves."""
    segs = room_segments(0.025)
    odom = OdometryBuffer()
    truth = [
        np.array([2.5 + 0.8 * t, 2.6 + 0.1 * t, 0.2 + 0.3 * t]) for t in np.arange(0, 4.0, 0.01)
    ]
    for k, p in enumerate(truth):
        odom.add(k * 0.01, p)
    opts = LocalSlamOptions(num_accumulated_range_data=2)
    b = LocalTrajectoryBuilder(opts, PoseExtrapolator(odom))
    rows = []
    for i in range(60):
        t = 0.05 * i
        part = _halves(truth[round(t * 100)], segs, (t, t))[i % 2]
        out = b.add_scan(part)
        assert len(out) == (2 if i % 2 else 0)
        rows += out
    b.add_scan(_halves(truth[300], segs, (3.0, 3.0))[0])
    rows += b.flush()
    assert [r.stamp for r in rows] == pytest.approx([0.05 * i for i in range(61)])
    assert b.flush() == []
    start = truth[5]  # the local frame: the tracking frame of the first merged scan
    for i, r in enumerate(rows):
        expect = se2.between(start, truth[round(r.stamp * 100)])
        assert math.hypot(*(r.local_pose[:2] - expect[:2])) < 0.01, (i, r.local_pose, expect)
        assert abs(r.local_pose[2] - expect[2]) < math.radians(0.6)  # measured ≤ 0.46°
        if i % 2 == 0 and i < 60:
            assert not r.inserted_into and not math.isfinite(r.score)  # only merged scans count
            # the first half: the second's matched pose moved back by the odometry
            moved = se2.compose(
                rows[i + 1].local_pose, se2.between(odom.at(r.stamp + 0.05), odom.at(r.stamp))
            )
            np.testing.assert_allclose(r.local_pose, moved, atol=1e-9)
    assert b.num_scans == 31


# -------------------------------------------------------------- a scanner publishing halves


class _SplitScans:
    """Passes the simulated log on with every scan cut to one half of its beams, alternately
    the first and the second: a scanner publishing each revolution as two messages."""

    def __init__(self, writer: Ros2McapWriter) -> None:
        self.writer = writer
        self.count = 0

    def write(self, topic: str, message, log_time: float | None = None) -> None:
        if isinstance(message, LaserScan):
            h = len(message.ranges) // 2
            k = self.count % 2
            self.count += 1
            message = replace(
                message,
                ranges=message.ranges[k * h : (k + 1) * h],
                angle_min=message.angle_min + k * h * message.angle_increment,
            )
        self.writer.write(topic, message, log_time)


def _office(out: Path, scan_rate: float, split: bool, seconds: float) -> Trajectory:
    cfg = SimConfig.model_validate({"lidar": {"rate": scan_rate}, "duration": seconds})
    out.mkdir(parents=True, exist_ok=True)
    with Ros2McapWriter(out / "sim.mcap") as w:
        res = simulate(get_world("office"), cfg, seed=2, sink=_SplitScans(w) if split else w)
    return res.scan_truth


def _ate(log: Path, truth: Trajectory, out: Path, accumulate: int) -> float:
    cfg = MapConfig.model_validate({"local_slam": {"num_accumulated_range_data": accumulate}})
    traj = map_log(log, out, cfg).trajectory
    assert len(traj) == len(truth)  # one row per input scan
    np.testing.assert_allclose(traj.stamps, truth.stamps)
    return float(np.sqrt(np.mean(ate(traj, truth, Alignment.SE2).trans ** 2)))


def office_figures(tmp: Path, seconds: float = 40.0, with_single: bool = False) -> dict[str, float]:
    """ATE RMSE of: full scans at 10 Hz; half scans at 20 Hz accumulated by 2 (and alone)."""
    whole = _office(tmp / "whole", 10.0, False, seconds)
    halves = _office(tmp / "halves", 20.0, True, seconds)
    res = {
        "unsplit": _ate(tmp / "whole" / "sim.mcap", whole, tmp / "m_whole", 1),
        "halves_accumulated": _ate(tmp / "halves" / "sim.mcap", halves, tmp / "m_acc2", 2),
    }
    if with_single:
        res["halves_alone"] = _ate(tmp / "halves" / "sim.mcap", halves, tmp / "m_acc1", 1)
    return res


def test_half_scans_accumulated_map_as_well_as_whole_ones(tmp_path: Path) -> None:
    # Measured (40 s of the office): unsplit 0.013 m, halves accumulated 0.011 m; the halves
    # matched one by one (accumulation 1) lose the track: 0.28 m (python -m this module).
    res = office_figures(tmp_path)
    assert res["halves_accumulated"] <= 0.05, res
    assert res["halves_accumulated"] <= 2.0 * res["unsplit"], res


if __name__ == "__main__":  # the figures above, with the halves matched alone too
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        for secs in (40.0, None):
            print(secs or "whole route", office_figures(Path(d) / str(secs), secs, True))
