"""CARMEN reader: record formats, garbage lines, time order, and the real corrected logs."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from surveyor.core import se2, se3
from surveyor.core.messages import LaserScan, Odometry, PoseStamped, TransformStamped
from surveyor.io.carmen import SICK_ERROR_RANGE, CarmenReader
from surveyor.io.log_reader import LogReader, open_log
from tests.conftest import LogMapper, need


def flaser(ranges, pose, odom, t, name="FLASER"):
    r = " ".join(str(v) for v in ranges)
    p = " ".join(str(v) for v in (*pose, *odom))
    return f"{name} {len(ranges)} {r} {p} {t} host {t + 0.001}"


def odom(x, y, th, t, tv=0.0, rv=0.0):
    return f"ODOM {x} {y} {th} {tv} {rv} 0 {t} host {t + 0.001}"


def robotlaser(ranges, laser_pose, robot_pose, t, remissions=None, name="ROBOTLASER1"):
    rem = remissions or []
    head = f"{name} 0 -1.5 3.0 0.75 30.0 0.01 0 {len(ranges)} " + " ".join(map(str, ranges))
    rem_s = f" {len(rem)}" + "".join(f" {v}" for v in rem)
    poses = " ".join(str(v) for v in (*laser_pose, *robot_pose))
    return f"{head}{rem_s} {poses} 0.3 0.1 0.5 0.2 0.4 {t} host {t + 0.001}"


def rawlaser(ranges, t, name="RAWLASER1"):
    return (
        f"{name} 0 -1.5 3.0 0.75 30.0 0.01 0 {len(ranges)} "
        + " ".join(map(str, ranges))
        + f" 0 {t} host {t + 0.001}"
    )


GOOD = [
    "# CARMEN Logfile",
    "PARAM robot_frontlaser_offset 0.25 nohost 0",
    "PARAM robot_front_laser_max 50 nohost 0",
    odom(0, 0, 0, 10.0, 0.5, 0.1),
    flaser([1.0, 2.0, 3.0, 4.0, 5.0], (1.0, 2.0, 0.5), (1.1, 2.1, 0.6), 10.1),
    "NEFF 12.5",
    odom(0.1, 0, 0, 10.2),
    "TRUEPOS 1 2 0.5 1.1 2.1 0.6 10.25 host 10.3",
    robotlaser([1.0, 2.0, 3.0, 4.0, 5.0], (0.3, 0.0, 0.1), (0.0, 0.0, 0.1), 10.3, [9, 8, 7, 6, 5]),
    rawlaser([1.5, 2.5, 3.5], 10.35),
    "SYNC 1 2 3",
    odom(0.2, 0, 0, 10.4),
]


def write_log(path: Path, lines: list[str], gz: bool = False) -> Path:
    data = ("\n".join(lines) + "\n").encode()
    path.write_bytes(gzip.compress(data) if gz else data)
    return path


def test_open_log_dispatches_and_protocol(tmp_path: Path) -> None:
    p = write_log(tmp_path / "a.log", GOOD)
    r = open_log(p)
    assert isinstance(r, CarmenReader)
    assert isinstance(r, LogReader)
    with r:
        kinds = {t.name: (t.kind, t.count) for t in r.topics()}
    assert kinds["/scan"] == ("LaserScan", 2)  # FLASER + ROBOTLASER1 share the front laser
    assert kinds["/odom"] == ("Odometry", 3)
    assert kinds["/raw_scan"] == ("LaserScan", 1)
    assert kinds["/truepos"] == ("PoseStamped", 1)
    assert kinds["NEFF"] == ("", 1)
    assert kinds["SYNC"] == ("", 1)
    assert kinds["/tf_static"][0] == "TransformStamped"


def test_record_contents(tmp_path: Path) -> None:
    p = write_log(tmp_path / "robot.log", GOOD)
    with CarmenReader(p) as r:
        msgs = list(r.messages())
    topics = [t for t, _ in msgs]
    assert topics.count("/scan") == 2
    assert topics.count("/tf_static") == 1
    assert r.ignored == {"NEFF": 1, "SYNC": 1}
    assert r.report.total_skipped == 0
    assert r.report.read["/odom"] == 3
    assert r.params["robot_frontlaser_offset"] == "0.25"

    scans = [m for t, m in msgs if t == "/scan"]
    old, new = scans
    assert isinstance(old, LaserScan) and old.frame_id == "laser"
    np.testing.assert_allclose(old.ranges, [1, 2, 3, 4, 5])
    # No FOV on old lines: 180° spread evenly, first beam at -90°.
    assert old.angle_min == pytest.approx(-math.pi / 2)
    assert old.angles[-1] == pytest.approx(math.pi / 2)
    assert old.range_max == 50.0  # PARAM robot_front_laser_max
    assert old.stamp == pytest.approx(10.1)  # the ipc timestamp, not the logger's
    # ROBOTLASER carries its own geometry, max range and remissions.
    assert new.angle_min == pytest.approx(-1.5) and new.angle_increment == pytest.approx(0.75)
    assert new.range_max == pytest.approx(30.0)
    np.testing.assert_allclose(new.intensities, [9, 8, 7, 6, 5])

    tf = next(m for t, m in msgs if t == "/tf_static")
    assert isinstance(tf, TransformStamped) and tf.static
    assert (tf.parent, tf.child) == ("base_link", "laser")
    np.testing.assert_allclose(tf.translation, [0.25, 0, 0])  # from the PARAM offset
    assert topics.index("/tf_static") < topics.index("/scan")

    od = [m for t, m in msgs if t == "/odom_laser"]
    assert isinstance(od[0], Odometry)
    np.testing.assert_allclose(od[0].pose2d, [1.1, 2.1, 0.6])
    lp = [m for t, m in msgs if t == "/laser_pose"]
    assert isinstance(lp[0], PoseStamped) and lp[0].frame_id == "odom"
    np.testing.assert_allclose(lp[0].position[:2], [1.0, 2.0])
    assert se3.quat_to_yaw(lp[0].orientation) == pytest.approx(0.5)
    # ROBOTLASER robot pose and velocities
    np.testing.assert_allclose(od[1].pose2d, [0, 0, 0.1])
    assert od[1].linear_velocity[0] == pytest.approx(0.3)
    first_odom = next(m for t, m in msgs if t == "/odom")
    assert first_odom.linear_velocity[0] == 0.5 and first_odom.angular_velocity[2] == 0.1
    truepos = next(m for t, m in msgs if t == "/truepos")
    assert truepos.frame_id == "map"
    raw = next(m for t, m in msgs if t == "/raw_scan")
    assert len(raw.ranges) == 3

    with CarmenReader(p, stamp="logger") as r:
        s = next(m for t, m in r.messages(["/scan"]))
    assert s.stamp == pytest.approx(10.101)


def test_tf_from_robotlaser_pose_difference(tmp_path: Path) -> None:
    lines = [robotlaser([1.0, 2.0], (1.0, 2.2, 0.4), (1.0, 2.0, 0.3), 5.0)]
    with CarmenReader(write_log(tmp_path / "r.log", lines)) as r:
        tf = next(m for t, m in r.messages(["/tf_static"]))
    want = se2.between([1.0, 2.0, 0.3], [1.0, 2.2, 0.4])
    np.testing.assert_allclose(tf.translation[:2], want[:2], atol=1e-12)
    assert se3.quat_to_yaw(tf.rotation) == pytest.approx(0.1)


def test_fov_params(tmp_path: Path) -> None:
    ranges = [1.0] * 181
    pose = (0, 0, 0)
    lines = ["PARAM laser_front_laser_fov 90", flaser(ranges, pose, pose, 1.0)]
    with CarmenReader(write_log(tmp_path / "f.log", lines)) as r:
        s = next(m for t, m in r.messages(["/scan"]))
    assert s.angle_min == pytest.approx(-math.pi / 4)  # degrees (> 2π) converted
    assert s.angle_increment == pytest.approx(math.radians(0.5))
    lines = ["PARAM laser_front_laser_resolution 0.25", flaser(ranges, pose, pose, 1.0)]
    with CarmenReader(write_log(tmp_path / "g.log", lines)) as r:
        s = next(m for t, m in r.messages(["/scan"]))
    assert s.angle_increment == pytest.approx(math.radians(0.25))  # 181 x 0.25° = 45°
    with CarmenReader(write_log(tmp_path / "h.log", lines), fov=1.0, max_range=9.0) as r:
        s = next(m for t, m in r.messages(["/scan"]))
    assert s.angle_min == pytest.approx(-0.5) and s.range_max == 9.0


def test_garbage_lines_skipped_with_file_and_line(tmp_path: Path) -> None:
    lines = [
        odom(0, 0, 0, 1.0),  # 1
        flaser([1.0, 2.0, 3.0], (0, 0, 0), (0, 0, 0), 1.1)[:-20],  # 2: truncated tokens
        "ODOM 0 0 zero 0 0 0 1.2 host 1.2",  # 3: non-numeric
        "hello world",  # 4: unknown record
        "FLASER -3 1 2 3",  # 5: negative count
        "FLASER 2 1 x 0 0 0 0 0 0 1.3 host 1.3",  # 6: non-numeric range
        "",  # 7: blank, ignored silently
        odom(0, 0, 0, 1.4),  # 8
        "ODOM 0 0 nan 0 0 0 1.5 host 1.5",  # 9: NaN
        odom(0, 0, 0, 1.6)[:15],  # 10: truncated last line
    ]
    p = write_log(tmp_path / "garbage.log", lines)
    with CarmenReader(p) as r:
        msgs = list(r.messages())
    assert [t for t, _ in msgs] == ["/odom", "/odom"]
    assert r.report.total_skipped == 7
    lines_named = [int(m.split("record line ")[1].split(":")[0]) for m in r.report.problems]
    assert lines_named == [2, 3, 4, 5, 6, 9, 10]
    assert all(m.startswith(str(p)) and "\n" not in m for m in r.report.problems)
    assert "7 skipped" in r.report.summary()


def test_gzip_detected_by_magic_and_truncated_stream(tmp_path: Path) -> None:
    many = [odom(0.01 * k, 0, 0, 1.0 + 0.1 * k) for k in range(2000)]
    p = write_log(tmp_path / "plain-name.log", many, gz=True)  # gzip content, .log name
    with CarmenReader(p) as r:
        assert sum(1 for _ in r.messages()) == 2000
    data = p.read_bytes()
    cut = tmp_path / "cut.log.gz"
    cut.write_bytes(data[: len(data) // 2])
    with CarmenReader(cut) as r:
        got = list(r.messages())
    assert 0 < len(got) < 2000
    assert r.report.skipped["truncated or corrupt file"] == 1


def test_time_order_and_zero_stamp_echo(tmp_path: Path) -> None:
    lines = [
        odom(0, 0, 0, 10.0),
        odom(0, 0, 0, 10.5),
        odom(0, 0, 0, 10.2),  # 0.3 s late: reordered
        flaser([1.0, 2.0], (1, 1, 0), (1, 1, 0), 10.6),
        "ODOM 1 1 0 0 0 0 0 pippo 0",  # corrected-log echo stamped 0: skipped
        odom(0, 0, 0, 3.0),  # far in the past: skipped
        odom(0, 0, 0, 11.0),
    ]
    with CarmenReader(write_log(tmp_path / "t.log", lines)) as r:
        stamps = [m.stamp for t, m in r.messages(["/odom"])]
    assert stamps == [10.0, 10.2, 10.5, 11.0]
    assert r.report.total_skipped == 2


def test_stamps_too_coarse_to_order_are_replaced_by_file_order(tmp_path: Path) -> None:
    # Six significant digits of a Unix time ("%g"): every record on one 10,000 s step.
    t = "1.13486e+09"
    lines = [
        f"ODOM 0 0 0 0 0 0 {t} host {t}",
        f"ODOM 0.1 0 0 0 0 0 {t} host {t}",
        f"FLASER 2 1.0 2.0 0.1 0 0 0.1 0 0 {t} host {t}",
        "ODOM 0.1 0 0 0 0 0 0 pippo 0",  # corrected-log echo stamped 0: still skipped
        f"ODOM 0.2 0 0 0 0 0 {t} host {t}",
    ]
    with CarmenReader(write_log(tmp_path / "coarse.log", lines)) as r:
        got = [(topic, m.stamp) for topic, m in r.messages(["/odom", "/scan"])]
    assert [topic for topic, _ in got] == ["/odom", "/odom", "/scan", "/odom"]
    stamps = np.array([s for _, s in got])
    assert np.all(np.diff(stamps) > 0) and stamps[0] == pytest.approx(1.13486e9)
    assert r.report.total_skipped == 1
    assert any("stamped by file order" in p for p in r.report.problems)


def test_a_log_stamped_all_zero_is_stamped_by_file_order(tmp_path: Path) -> None:
    lines = [
        "ODOM 0 0 0 0 0 0 0 host 0",
        "FLASER 2 1.0 2.0 0 0 0 0 0 0 0 host 0",
        "ODOM 0.1 0 0 0 0 0 0 host 0",
        "FLASER 2 1.0 2.0 0.1 0 0 0.1 0 0 0 host 0",
    ]
    with CarmenReader(write_log(tmp_path / "zero.log", lines)) as r:
        got = [(topic, m.stamp) for topic, m in r.messages(["/odom", "/scan"])]
    assert [topic for topic, _ in got] == ["/odom", "/scan", "/odom", "/scan"]
    stamps = np.array([s for _, s in got])
    assert np.all(np.diff(stamps) > 0)
    assert r.report.total_skipped == 0
    assert any("every record is stamped 0 s" in p for p in r.report.problems)


def test_exact_stamps_are_left_alone(tmp_path: Path) -> None:
    lines = [odom(0, 0, 0, 976052857.337284), odom(0, 0, 0, 976052857.5)]
    with CarmenReader(write_log(tmp_path / "fine.log", lines)) as r:
        stamps = [m.stamp for _, m in r.messages(["/odom"])]
    assert stamps == [976052857.337284, 976052857.5]
    assert not r.report.problems


# -- real logs ----------------------------------------------------------------------------------
# Expected counts from the files themselves, e.g. for intel:
#   zcat intel-corrected.log.gz | grep -c '^FLASER '                      -> 910
#   zcat intel-corrected.log.gz | grep -c '^ODOM '                        -> 14541
#   zcat intel-corrected.log.gz | grep -A1 '^FLASER ' | grep -c '^ODOM '  -> 910 (pose echoes)
# Every echo is stamped 0 (or garbage) and skipped, so /odom = ODOM - echoes.
REAL = {
    # name: (FLASER, ODOM lines, echoes, NEFF, beams, range_max)
    "aces": (440, 7814, 440, 440, 180, SICK_ERROR_RANGE),
    "csail": (406, 2394, 406, 406, 361, 50.0),
    "intel": (910, 14541, 910, 910, 180, SICK_ERROR_RANGE),
    "freiburg-079": (4791, 9725, 4791, 4791, 360, 80.99),
}


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_corrected_logs(data_dir: Path, name: str) -> None:
    nscan, nodom, echoes, neff, beams, rmax = REAL[name]
    path = need(data_dir / "carmen" / f"{name}-corrected.log.gz")
    with open_log(path) as r:
        counts = {t.name: t.count for t in r.topics()}
        assert counts["/scan"] == nscan and counts["/odom"] == nodom
        last = -math.inf
        first_scan = None
        nbeams = set()
        for topic, m in r.messages():
            assert m.stamp >= last
            last = m.stamp
            if topic == "/scan":
                first_scan = first_scan or m
                nbeams.add(len(m.ranges))
    rep = r.report
    assert rep.read["/scan"] == nscan
    assert rep.read["/odom_laser"] == nscan and rep.read["/laser_pose"] == nscan
    assert rep.read["/odom"] == nodom - echoes
    assert rep.total_skipped == echoes
    assert r.ignored["NEFF"] == neff
    assert rep.read["/tf_static"] == 1
    assert nbeams == {beams}
    assert first_scan is not None
    assert first_scan.range_max == pytest.approx(rmax)
    assert first_scan.angle_min == pytest.approx(-math.pi / 2, abs=1e-5)
    assert first_scan.angles[-1] == pytest.approx(math.pi / 2, abs=1e-5)
    r_ok = first_scan.ranges[first_scan.valid_mask()]
    assert len(r_ok) > beams // 2 and r_ok.min() > 0.0 and r_ok.max() < 81.0


def _world_points(scan: LaserScan, pose: PoseStamped, mirror: bool) -> np.ndarray:
    pts = scan.to_points()
    if mirror:
        pts[:, 1] *= -1.0
    yaw = float(se3.quat_to_yaw(pose.orientation))
    return se2.transform_points([pose.position[0], pose.position[1], yaw], pts)


def test_intel_scans_overlap_at_corrected_poses(data_dir: Path) -> None:
    """Consecutive scans placed at their corrected poses see the same walls (~cm apart);
    mirrored beam angles do not (so the check can fail)."""
    path = need(data_dir / "carmen" / "intel-corrected.log.gz")
    scans, poses = [], []
    with CarmenReader(path) as r:
        for topic, m in r.messages(["/scan", "/laser_pose"]):
            (scans if topic == "/scan" else poses).append(m)
            if len(poses) >= 200:
                break
    assert len(scans) == len(poses)
    err = {}
    for mirror in (False, True):
        med = []
        for k in range(0, len(scans) - 1, 4):
            a = _world_points(scans[k], poses[k], mirror)
            b = _world_points(scans[k + 1], poses[k + 1], mirror)
            med.append(np.median(cKDTree(a).query(b)[0]))
        err[mirror] = float(np.median(med))
    assert err[False] < 0.05
    assert err[True] > 0.2


def test_csail_with_coarse_stamps_maps_every_scan(data_dir: Path, mapped_log: LogMapper) -> None:
    """csail-corrected prints its stamps as 1.13486e+09: before file-order stamping,
    mapping used 2 of its 406 scans (every scan had the same stamp)."""
    report = mapped_log(need(data_dir / "carmen" / "csail-corrected.log.gz")).report
    assert report["scans_used"] == 406
    assert report["nodes"] > 300
