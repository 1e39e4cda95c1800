"""Issue #4 through ``surveyor map``: sensor problems are repaired and cost no accuracy.

Every log is cut from the first 250 s of ``intel.sort.bag`` (1263 scans, ~60 loop closures,
136 ground-truth relations) and written as MCAP:

* ``plain``: ``/scan`` + ``/odom`` as recorded, the clean run the others are scored against;
* ``shifted``: seed 000's case, plus an IMU synthesized from the odometry yaw rate whose clock
  runs 207,314,117 s ahead (log times = header stamps, so its records sit at the end);
* ``aligned``: the same IMU on the LiDAR's clock;
* ``late``: 5 % of the scans delivered up to 0.3 s late in log order (inside the dispatcher's
  0.5 s reorder window), each overtaking at least the next scan;
* ``perturbed``: ``late`` with 60 s of ``/odom`` removed mid-log as well;
* ``too_late``: the first 40 s with five scans 2 s late besides (beyond the window: dropped).

All runs are scored on the same relations: those within the clean run's span. No scan is lost
in the logs whose accuracy is compared: on 250 s of intel, leaving out 5 of the 1263 scans
alone moves the relation error by 10-15 % either way (measured), the size of the tolerance.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from surveyor.core.messages import Message
from surveyor.eval.relation_metric import relation_errors
from surveyor.io.log_reader import open_log, timed_messages
from surveyor.io.relations_file import Relations, read_relations
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from tests.conftest import LogMapper, need
from tests.sensor_logs import IMU_CLOCK_AHEAD_S, IntelImuLog, write_intel_imu_log

SECONDS = 250.0  # long enough for loop closures, short enough to map in ~8 s
LATE_FRACTION = 0.05
SMALL_DELAY_S = 0.3  # < the default reorder window (0.5 s): put back in order
BIG_DELAY_S = 2.0  # > window + silent timeout (2 s) of data time: too late to place
N_BIG = 5  # scans delayed by BIG_DELAY_S in the too_late log
TOO_LATE_SECONDS = 40.0
ODOM_SILENT = (95.0, 155.0)  # s after the first message: /odom removed in this span

Timed = tuple[str, Message, float]


@dataclass
class Injected:
    late_small: int
    late_big: int
    odom_removed: int
    reordered: dict[str, int]  # what a correct dispatcher reports
    dropped: dict[str, int]


@dataclass
class Logs:
    paths: dict[str, Path]
    imu: IntelImuLog
    late: Injected
    perturbed: Injected
    too_late: Injected
    relations: Relations


@dataclass
class MapRun:
    report: dict[str, Any]
    stamps: np.ndarray  # of the trajectory: one per mapped scan
    errors: dict[str, float | int]  # relation errors within the clean run's span (or none)


def _read(path: Path) -> list[Timed]:
    with open_log(path) as r:
        return list(timed_messages(r))


def _write(path: Path, messages: list[Timed]) -> Path:
    with Ros2McapWriter(path) as w:
        for topic, msg, receive in sorted(messages, key=lambda m: m[2]):  # stable on ties
            w.write(topic, msg, log_time=receive)
    return path


def _expected_reordered(messages: list[Timed], dropped: set[int]) -> int:
    """Scans delivered after a scan with a later stamp (the dispatcher's definition of
    "reordered"), among those it can still place (``dropped``: ids of the others)."""
    newest = -np.inf
    count = 0
    for topic, msg, _ in sorted(messages, key=lambda m: m[2]):
        if topic != "/scan" or id(msg) in dropped:
            continue
        count += msg.stamp < newest
        newest = max(newest, msg.stamp)
    return count


def _perturb(
    plain: list[Timed], path: Path, odom_gap: bool, n_big: int = 0, seed: int = 4
) -> Injected:
    """Delay 5 % of the scans by up to 0.3 s in log order, ``n_big`` more by 2 s, and remove
    60 s of /odom if ``odom_gap``; the same scans for the same seed and ``n_big``."""
    rng = np.random.default_rng(seed)
    t0 = plain[0][1].stamp
    silent = (t0 + ODOM_SILENT[0], t0 + ODOM_SILENT[1])
    out = list(plain)
    if odom_gap:
        out = [m for m in out if not (m[0] == "/odom" and silent[0] <= m[1].stamp < silent[1])]
    scans = [i for i, m in enumerate(out) if m[0] == "/scan"]
    stamps = np.array([out[i][1].stamp for i in scans])
    # Not at the ends of the log (nothing there to overtake); the 2 s ones also away from
    # odometry pauses (while the dispatcher still waits for a stream that just went quiet,
    # "too late" comes later).
    inner = (stamps > t0 + 5.0) & (stamps < stamps[-1] - 5.0)
    odom = np.array([m[1].stamp for m in plain if m[0] == "/odom"])
    pauses = np.array([*silent, *odom[:-1][np.diff(odom) > 0.5]])
    quiet = np.min(np.abs(stamps[:, None] - pauses[None, :]), axis=1) < 5.0
    big = rng.choice(np.flatnonzero(inner & ~quiet), n_big, replace=False)
    # the others overtake the next scan at least: out of order, not just late
    to_next = np.append(np.diff(stamps), np.inf)
    rest = np.setdiff1d(np.flatnonzero(inner & (to_next < SMALL_DELAY_S - 0.02)), big)
    small = rng.choice(rest, int(round(LATE_FRACTION * len(scans))), replace=False)
    delay = np.zeros(len(scans))
    lo = to_next[small] + 0.01
    delay[small] = lo + rng.uniform(0.0, 1.0, len(small)) * (SMALL_DELAY_S - lo)
    delay[big] = BIG_DELAY_S
    for k in np.flatnonzero(delay):
        topic, msg, receive = out[scans[k]]
        out[scans[k]] = (topic, msg, receive + float(delay[k]))
    _write(path, out)
    dropped = {id(out[scans[k]][1]) for k in big}
    return Injected(
        late_small=len(small),
        late_big=n_big,
        odom_removed=len(plain) - len(out),
        reordered={"/scan": _expected_reordered(out, dropped)},
        dropped={"/scan": n_big} if n_big else {},
    )


@pytest.fixture(scope="module")
def logs(data_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Logs:
    bag = need(data_dir / "slam2d" / "intel.sort.bag")
    rel = need(data_dir / "slam2d" / "intel.relations")
    d = tmp_path_factory.mktemp("map_sensors")
    imu = write_intel_imu_log(bag, d / "shifted.mcap", seconds=SECONDS, receive="stamps")
    msgs = _read(imu.path)
    plain = [m for m in msgs if m[0] != "/imu"]
    aligned = plain + [
        (t, dataclasses.replace(m, stamp=m.stamp - IMU_CLOCK_AHEAD_S), r - IMU_CLOCK_AHEAD_S)
        for t, m, r in msgs
        if t == "/imu"
    ]
    paths = {
        "shifted": imu.path,
        "plain": _write(d / "plain.mcap", plain),
        "aligned": _write(d / "aligned.mcap", aligned),
    }
    for name in ("late", "perturbed", "too_late"):
        paths[name] = d / f"{name}.mcap"
    late = _perturb(plain, paths["late"], odom_gap=False)
    perturbed = _perturb(plain, paths["perturbed"], odom_gap=True)
    head = [m for m in plain if m[1].stamp - plain[0][1].stamp < TOO_LATE_SECONDS]
    too_late = _perturb(head, paths["too_late"], odom_gap=False, n_big=N_BIG)
    return Logs(paths, imu, late, perturbed, too_late, read_relations(rel))


def _within(rel: Relations, t: np.ndarray) -> Relations:
    keep = (np.minimum(rel.t1, rel.t2) >= t.min()) & (np.maximum(rel.t1, rel.t2) <= t.max())
    return Relations(rel.t1[keep], rel.t2[keep], rel.motion[keep])


class Mapper:
    """``surveyor map`` on each log once (the session's ``mapped_log``), scored on the
    relations within the clean run's span."""

    def __init__(self, logs: Logs, mapped_log: LogMapper) -> None:
        self.logs, self.mapped_log = logs, mapped_log
        self.runs: dict[str, MapRun] = {}

    def __call__(self, name: str) -> MapRun:
        if name in self.runs:
            return self.runs[name]
        span = None if name == "plain" else self("plain").stamps
        run = self.mapped_log(self.logs.paths[name])
        traj = run.trajectory()
        errors: dict[str, float | int] = {}
        if name != "too_late":  # a shorter log: not compared
            rel = _within(self.logs.relations, traj.stamps if span is None else span)
            errors = relation_errors(traj, rel).summary()
        self.runs[name] = MapRun(run.report, traj.stamps, errors)
        return self.runs[name]


@pytest.fixture(scope="module")
def mapped(logs: Logs, mapped_log: LogMapper) -> Mapper:
    return Mapper(logs, mapped_log)


def _trans(run: MapRun) -> float:
    return float(run.errors["abs_trans_mean_m"])


def _rot(run: MapRun) -> float:
    return float(run.errors["abs_rot_mean_deg"])


# --- (a) seed 000: an IMU clock 207,314,117 s ahead -------------------------------------------


def test_map_reports_the_imu_clock_offset(logs: Logs, mapped: Mapper) -> None:
    rep = mapped("shifted").report
    assert "/imu" in rep["clock_offsets"], rep["clock_offsets"]
    err = rep["clock_offsets"]["/imu"] - logs.imu.true_imu_offset
    assert abs(err) < logs.imu.imu_period, (err, rep["sensors"]["clock_sync"]["/imu"])
    assert rep["sensors"]["clock_sync"]["/imu"]["method"] == "motion"
    # the scans and the odometry share the reference clock: untouched, nothing lost
    assert rep["clock_offsets"]["/scan"] == 0.0 and rep["clock_offsets"]["/odom"] == 0.0
    assert rep["dropped"] == {} and rep["reordered"] == {}
    assert rep["scans_used"] == rep["scans_read"] == logs.imu.scans


def test_imu_clock_shift_costs_no_accuracy(mapped: Mapper) -> None:
    shifted, aligned = mapped("shifted"), mapped("aligned")
    assert aligned.report["clock_offsets"]["/imu"] == pytest.approx(0.0, abs=0.01)
    assert shifted.report["scans_used"] == aligned.report["scans_used"]
    assert shifted.errors["used"] == aligned.errors["used"] > 100
    assert _trans(shifted) == pytest.approx(_trans(aligned), rel=0.02), (
        shifted.errors,
        aligned.errors,
    )
    assert _rot(shifted) == pytest.approx(_rot(aligned), rel=0.02), (shifted.errors, aligned.errors)


def test_repaired_imu_maps_as_well_as_no_imu(mapped: Mapper) -> None:
    shifted, plain = mapped("shifted"), mapped("plain")
    assert plain.errors["used"] > 100 and plain.errors["missing"] == 0
    assert _trans(plain) < 0.05  # the clean run is a good map (benchmarks: 0.022 m)
    assert plain.report["loop_closure_constraints"] > 0
    assert shifted.errors["used"] == plain.errors["used"]
    assert shifted.report["scans_used"] == plain.report["scans_used"]
    # As well as: no worse than the run without the IMU, within 6 %. Leveling by this
    # synthesized IMU (gravity only, while the motion-compensated leveling subtracts the robot's
    # own acceleration from matched poses at delivery-time stamps) moves the translation error
    # by about 4 % (0.0220 -> 0.0230 m) and the rotation error by -14 % (measured).
    assert _trans(shifted) <= 1.06 * _trans(plain), (shifted.errors, plain.errors)
    assert _rot(shifted) <= 1.06 * _rot(plain), (shifted.errors, plain.errors)


# --- (b) late scans and 60 s of silent odometry -----------------------------------------------


def test_late_scans_and_silent_odometry_are_counted(logs: Logs, mapped: Mapper) -> None:
    p, run, clean = logs.perturbed, mapped("perturbed"), mapped("plain")
    rep = run.report
    assert clean.report["reordered"] == {} and clean.report["dropped"] == {}
    assert p.reordered["/scan"] >= 0.9 * p.late_small > 50  # the injection did shuffle
    # all put back in order: nothing lost, to the dispatcher or to the odometry silence
    assert rep["reordered"] == p.reordered
    assert rep["dropped"] == p.dropped == {}
    assert rep["scans_read"] == rep["scans_used"] == clean.report["scans_read"]
    assert p.odom_removed > 500  # 60 s at ~10 Hz
    odom_in = rep["sensors"]["messages_in"]["/odom"]
    assert odom_in == rep["sensors"]["messages_out"]["/odom"]
    assert odom_in == clean.report["sensors"]["messages_in"]["/odom"] - p.odom_removed
    # late scans make receive times differ from stamps: that must not read as a clock offset
    assert rep["clock_offsets"] == {"/odom": 0.0, "/scan": 0.0}
    assert rep["loop_closure_constraints"] > 0
    assert run.errors["used"] == clean.errors["used"] and run.errors["missing"] == 0


def test_scans_too_late_to_place_are_dropped_and_counted(logs: Logs, mapped: Mapper) -> None:
    p, rep = logs.too_late, mapped("too_late").report
    assert rep["dropped"] == p.dropped == {"/scan": N_BIG}
    assert rep["reordered"] == p.reordered
    assert rep["sensors"]["messages_in"]["/scan"] == rep["scans_read"] + N_BIG
    assert rep["scans_used"] == rep["scans_read"] == rep["sensors"]["messages_out"]["/scan"]
    assert any(f"dropped /scan {N_BIG}" in w for w in rep["warnings"])


def test_late_scans_cost_no_accuracy(logs: Logs, mapped: Mapper) -> None:
    run, clean = mapped("late"), mapped("plain")
    assert run.report["reordered"] == logs.late.reordered and run.report["dropped"] == {}
    assert run.report["clock_offsets"] == {"/odom": 0.0, "/scan": 0.0}
    assert run.errors["used"] == clean.errors["used"]
    assert _trans(run) <= 1.10 * _trans(clean), (run.errors, clean.errors)
    assert _rot(run) <= 1.10 * _rot(clean), (run.errors, clean.errors)


def test_late_scans_and_silent_odometry_within_10_percent(mapped: Mapper) -> None:
    # During the 60 s the scans are matched blind from delivery-time stamps; taking scans that
    # land behind the robot as delivered late (local_slam.without_odometry.late_scans) brought
    # this span from 0.0275 to 0.0238 m against 0.0224 m clean.
    run, clean = mapped("perturbed"), mapped("plain")
    assert run.report["late_scans"] > 0
    assert _trans(run) <= 1.10 * _trans(clean), (run.errors, clean.errors)
    assert _rot(run) <= 1.10 * _rot(clean), (run.errors, clean.errors)
