"""inspect_log on real and synthetic logs, and the ``surveyor info`` command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import typer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore
from typer.testing import CliRunner

from surveyor.cli import info_cmd
from surveyor.io.log_info import inspect_log
from tests.conftest import need

ROS2 = get_typestore(Stores.ROS2_HUMBLE)


def _stamp(t: float):  # type: ignore[no-untyped-def]
    sec = int(np.floor(t))
    return ROS2.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))


def _header(t: float, frame: str):  # type: ignore[no-untyped-def]
    return ROS2.types["std_msgs/msg/Header"](stamp=_stamp(t), frame_id=frame)


def _scan(t: float, frame: str, ranges: list[float]):  # type: ignore[no-untyped-def]
    return ROS2.types["sensor_msgs/msg/LaserScan"](
        header=_header(t, frame),
        angle_min=-1.0,
        angle_max=1.0,
        angle_increment=0.5,
        time_increment=0.0,
        scan_time=0.0,
        range_min=0.1,
        range_max=10.0,
        ranges=np.array(ranges, dtype=np.float32),
        intensities=np.array([], dtype=np.float32),
    )


def _wheel(t: float):  # type: ignore[no-untyped-def]
    v = ROS2.types["geometry_msgs/msg/Vector3"](x=1.0, y=0.0, z=0.0)
    return ROS2.types["geometry_msgs/msg/Vector3Stamped"](header=_header(t, "base_link"), vector=v)


# /scan at 10 Hz from t=100: stamps below, with one duplicate, one going backwards, one 2 s gap,
# one empty frame id, NaN/inf beams in two scans. /wheels on another clock (t=0..).
SCAN_STAMPS = [100.0 + 0.1 * k for k in range(40)]
SCAN_STAMPS[10] = SCAN_STAMPS[9]  # duplicate
SCAN_STAMPS[20] = SCAN_STAMPS[19] - 0.05  # out of order
SCAN_STAMPS = SCAN_STAMPS + [SCAN_STAMPS[-1] + 2.0 + 0.1 * k for k in range(10)]  # one gap
N_SCANS = len(SCAN_STAMPS)


def _write_problem_log(path: Path) -> Path:
    with Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cs = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ROS2)
        cw = w.add_connection("/wheels", "geometry_msgs/msg/Vector3Stamped", typestore=ROS2)
        cx = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ROS2)
        for k, t in enumerate(SCAN_STAMPS):
            ranges = [1.0, 2.0, 3.0, 4.0, 5.0]
            if k == 3:
                ranges[0] = float("nan")
            if k == 4:
                ranges[1:3] = [float("inf"), float("-inf")]
            frame = "" if k == 7 else "laser"
            raw = ROS2.serialize_cdr(_scan(t, frame, ranges), "sensor_msgs/msg/LaserScan")
            w.write(cs, int((1000 + k * 0.1) * 1e9), raw)
        for k in range(20):
            raw = ROS2.serialize_cdr(_wheel(0.5 + 0.05 * k), "geometry_msgs/msg/Vector3Stamped")
            w.write(cw, int((1000 + k * 0.05) * 1e9), raw)
        hello = ROS2.types["std_msgs/msg/String"](data="hi")
        for k in range(3):
            w.write(cx, int((1000 + k) * 1e9), ROS2.serialize_cdr(hello, "std_msgs/msg/String"))
        w.write(cs, int(1010 * 1e9), b"\x00\x01\x00\x00broken")
    return path


def test_problems_are_found_and_counted(tmp_path: Path) -> None:
    info = inspect_log(_write_problem_log(tmp_path / "bag"))
    scan = info.topic("/scan")
    assert scan.kind == "LaserScan" and scan.count == N_SCANS
    assert scan.duplicate_stamps == 1
    assert scan.out_of_order == 1
    assert scan.gaps == 1 and scan.largest_gap_s == pytest.approx(2.0, abs=1e-6)
    assert scan.median_period_s == pytest.approx(0.1, rel=0.04)
    assert scan.empty_frame_ids == 1
    assert (scan.scans_nonfinite, scan.beams_nonfinite) == (2, 3)
    assert scan.frame_ids == ["", "laser"]
    assert scan.first_stamp == pytest.approx(100.0)
    assert scan.last_stamp == pytest.approx(SCAN_STAMPS[-1], abs=1e-6)
    assert scan.rate_hz == pytest.approx((N_SCANS - 1) / (SCAN_STAMPS[-1] - 100.0), rel=1e-6)
    wheels = info.topic("/wheels")
    assert wheels.count == 20 and wheels.gaps == 0 and wheels.out_of_order == 0
    # two topics: the lower median of the first stamps is the wheel clock (0.5 s)
    assert wheels.clock_offset_s is None
    assert scan.clock_offset_s == pytest.approx(99.5, abs=1e-6)
    chatter = info.topic("/chatter")
    assert (chatter.kind, chatter.count) == ("", 3)
    assert info.skipped == {"undecodable message": 1}
    assert info.messages_read == N_SCANS + 20
    assert info.start == pytest.approx(0.5) and info.end == pytest.approx(SCAN_STAMPS[-1])
    text = "\n".join(info.problems)
    for needle in (
        "/scan: 1 duplicated",
        "/scan: 1 header stamps earlier",
        "/scan: 1 gaps",
        "/scan: 1 messages with an empty frame id",
        "/scan: 3 NaN/inf ranges in 2 scans",
        "/scan: first stamp 99.5 s after",
        "/chatter: type std_msgs/msg/String is not read",
        "reader skipped 1 records",
    ):
        assert needle in text, needle
    json.loads(json.dumps(info.to_dict(), allow_nan=False))


def test_clean_log_has_no_problems(tmp_path: Path) -> None:
    path = tmp_path / "clean"
    with Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/wheels", "geometry_msgs/msg/Vector3Stamped", typestore=ROS2)
        for k in range(50):
            raw = ROS2.serialize_cdr(_wheel(5.0 + 0.02 * k), "geometry_msgs/msg/Vector3Stamped")
            w.write(c, k + 1, raw)
    info = inspect_log(path)
    assert info.problems == []
    assert info.topic("/wheels").rate_hz == pytest.approx(50.0, rel=1e-6)
    assert info.duration_s == pytest.approx(0.98, abs=1e-6)


def test_intel_info(data_dir: Path) -> None:
    path = need(data_dir / "slam2d/intel.sort.bag")
    calls: list[tuple[int, int]] = []
    info = inspect_log(path, progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1] == (67462, 67462)
    counts = {t.name: t.count for t in info.topics}
    assert counts == {"/scan": 13631, "/odom": 26915, "/tf": 26915, "/tf_static": 1}
    scan = info.topic("/scan")
    assert scan.frame_ids == ["laser"] and scan.out_of_order == 0
    assert scan.rate_hz == pytest.approx(13630 / 2691.3, rel=1e-3)
    assert info.duration_s == pytest.approx(2691.3, abs=0.05)
    assert info.topic("/tf_static").static and info.topic("/tf").transforms == 26915
    assert info.skipped == {} and info.format == "ros1"
    # The README: the scan stamps are delivery times, many only ms apart -> gaps are reported.
    assert scan.gaps > 0 and scan.largest_gap_s is not None and scan.largest_gap_s > 1.0


def _app() -> typer.Typer:
    # Built locally so this test does not depend on every sub-command of cli/main.py existing.
    app = typer.Typer()
    info_cmd.register(app)

    @app.callback()
    def _root() -> None:
        pass

    return app


def test_cli_info_text_and_json(data_dir: Path) -> None:
    path = need(data_dir / "slam2d/intel.sort.bag")
    runner = CliRunner()
    res = runner.invoke(_app(), ["info", str(path)])
    assert res.exit_code == 0, res.output
    for needle in ("/scan", "13631", "/odom", "26915", "LaserScan"):
        assert needle in res.stdout
    # JSON on a smaller log (intel's counts are checked above and in test_intel_info)
    mcap = need(data_dir / "trajectories/nav2_turtlebot.mcap")
    res = runner.invoke(_app(), ["info", str(mcap), "--json"])
    assert res.exit_code == 0
    doc = json.loads(res.stdout)  # stdout holds exactly one JSON object
    assert {t["name"]: t["count"] for t in doc["topics"]} == {
        "/amcl_pose": 135,
        "/odom": 2639,
        "/tf": 5422,
        "/tf_static": 1,
    }
    assert doc["messages_read"] == 8197 and doc["format"] == "mcap"


def test_cli_info_errors_are_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "broken.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 64)
    runner = CliRunner()
    for target in (bad, tmp_path / "missing.bag"):
        res = runner.invoke(_app(), ["info", str(target), "--json"])
        assert res.exit_code == 2
        out = res.stderr if res.stderr_bytes is not None else res.output
        assert out.strip().count("\n") == 0 and str(target) in out
        assert "Traceback" not in res.output
