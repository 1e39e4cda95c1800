"""``surveyor preprocess``: repaired MCAP + report; ``surveyor info`` suggests the fixes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from surveyor.cli import info_cmd, preprocess_cmd
from surveyor.core.messages import Imu, LaserScan
from surveyor.io.log_reader import open_log
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import simulate
from surveyor.sim.worlds import get_world
from tests.conftest import need
from tests.sensor_logs import shuffled_sensor_messages, write_intel_imu_log

app = typer.Typer()
preprocess_cmd.register(app)
info_cmd.register(app)
runner = CliRunner()


def _preprocess(*args: str):
    r = runner.invoke(app, ["preprocess", *args, "--quiet"])
    assert r.exit_code == 0, r.output
    return r


def _read(path: Path) -> list[tuple[str, object]]:
    with open_log(path) as reader:
        return list(reader.messages())


@pytest.fixture(scope="module")
def intel_log(data_dir: Path, tmp_path_factory: pytest.TempPathFactory):
    bag = need(data_dir / "slam2d" / "intel.sort.bag")
    path = tmp_path_factory.mktemp("intel") / "intel_imu.mcap"
    return write_intel_imu_log(bag, path, seconds=200.0, receive="stamps")


@pytest.fixture(scope="module")
def intel_fixed(intel_log, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fixed") / "fixed.mcap"
    _preprocess(str(intel_log.path), "-o", str(out))
    return out


def test_seed000_log_is_repaired_end_to_end(intel_log, intel_fixed: Path) -> None:
    out = intel_fixed
    report = json.loads(out.with_suffix(".report.json").read_text())
    assert abs(report["clock_offsets"]["/imu"] - intel_log.true_imu_offset) < intel_log.imu_period
    assert report["clock_sync"]["/imu"]["method"] == "motion"
    assert report["merged_by_topic"]  # the IMU records sit at the end of the input log
    assert report["dropped"] == {}
    assert report["messages_out"]["/imu"] == intel_log.imus + report["virtual_imu"]
    msgs = _read(out)
    scans = [m.stamp for t, m in msgs if isinstance(m, LaserScan)]
    imus = [m.stamp for t, m in msgs if isinstance(m, Imu) and not m.virtual]
    virtual = [m.stamp for t, m in msgs if isinstance(m, Imu) and m.virtual]
    assert len(scans) == intel_log.scans and len(imus) == intel_log.imus
    # the IMU starts 0.35 s after the LiDAR and stops 1 s before it: virtual messages fill
    # exactly those ends (less gap_s), nothing in between
    assert all(t < imus[0] or t > imus[-1] for t in virtual)
    assert 0 < len(virtual) < 150
    # the IMU now lives on the LiDAR's clock, inside the scans' span
    assert scans[0] < imus[0] < imus[-1] < scans[-1] + 1.0
    stamps = [m.stamp for _, m in msgs]
    assert stamps == sorted(stamps)  # log order = stamp order in the repaired log


def test_info_suggests_clock_sync_before_and_not_after(intel_log, intel_fixed: Path) -> None:
    r = runner.invoke(app, ["info", str(intel_log.path), "--json"])
    assert r.exit_code == 0, r.output
    before = json.loads(r.output)["suggestions"]
    assert any("--sync auto" in s and "/imu" in s for s in before)
    r = runner.invoke(app, ["info", str(intel_fixed)])
    assert r.exit_code == 0 and "suggested fixes" not in r.output


def test_shuffled_scans_and_silent_imu_report_exact_counts(tmp_path: Path) -> None:
    stream = shuffled_sensor_messages(window=0.5, duration=150.0)
    src = tmp_path / "shuffled.mcap"
    with Ros2McapWriter(src) as w:
        for topic, msg, receive in stream.messages:
            w.write(topic, msg, log_time=receive)
    out_dir = tmp_path / "out"
    _preprocess(str(src), "-o", str(out_dir), "--set", "sensors.dispatch.reorder_window_s=0.5")
    report = json.loads((out_dir / "preprocessed.report.json").read_text())
    assert report["dropped"] == stream.dropped
    assert report["reordered"] == stream.reordered
    assert not report["merged_by_topic"]  # single late scans: the dispatcher's job
    assert report["virtual_imu"] > 5900  # 60 s of silence at 100 Hz, less the margins
    assert report["messages_out"]["/scan"] == stream.n_scans - stream.dropped["/scan"]
    msgs = _read(out_dir / "preprocessed.mcap")
    virtual = [m for t, m in msgs if isinstance(m, Imu) and m.virtual]
    assert len(virtual) == report["virtual_imu"]


def test_simulator_offsets_are_removed_and_frames_repaired(tmp_path: Path) -> None:
    cfg = SimConfig(duration=45.0)
    cfg.clock.offsets.imu = 0.25
    cfg.clock.offsets.odometry = -0.1
    cfg.imu.frame_id = ""  # seed 000 Table 3: an IMU without a frame id
    src = tmp_path / "sim.mcap"
    with Ros2McapWriter(src) as w:
        simulate(get_world("office"), cfg, seed=1, sink=w)
    out = tmp_path / "fixed.mcap"
    r = _preprocess(str(src), "-o", str(out), "--frame", "/imu=imu_link", "--json")
    report = json.loads(r.output)
    assert report["clock_offsets"]["/imu"] == pytest.approx(-0.25, abs=0.005)
    assert report["clock_offsets"]["/odom"] == pytest.approx(0.1, abs=1e-4)
    assert report["repaired"]["frame_id"] == report["messages_in"]["/imu"]
    inp = [m for t, m in _read(src) if t == "/imu"]
    outp = [m for t, m in _read(out) if t == "/imu"]
    assert len(inp) == len(outp)
    shift = np.array([b.stamp - a.stamp for a, b in zip(inp, outp, strict=True)])
    assert np.allclose(shift, report["clock_offsets"]["/imu"], atol=1e-6)
    assert all(m.frame_id == "imu_link" for m in outp)


def test_options_and_errors(tmp_path: Path) -> None:
    src = tmp_path / "tiny.mcap"
    with Ros2McapWriter(src) as w:
        for i in range(50):
            scan = LaserScan(100.0 + 0.1 * i, "laser", 0.0, 0.1, np.ones(8, np.float32))
            w.write("/scan", scan)
    r = runner.invoke(app, ["preprocess", str(src), "-o", str(src), "--quiet"])
    assert r.exit_code == 2 and "overwrite" in r.output
    r = runner.invoke(app, ["preprocess", str(src), "-o", str(tmp_path / "x.mcap"), "--sync", "x"])
    assert r.exit_code == 2 and "error" in r.output
    r = runner.invoke(app, ["preprocess", str(tmp_path / "nope.bag"), "-o", str(tmp_path / "y")])
    assert r.exit_code == 2 and "no such file" in r.output
    # no IMU: with the virtual IMU off nothing is added; the summary lists what changed
    r = runner.invoke(
        app, ["preprocess", str(src), "-o", str(tmp_path / "z.mcap"), "--virtual-imu", "off"]
    )
    assert r.exit_code == 0, r.output
    assert "changed: nothing" in r.output
    r = runner.invoke(app, ["preprocess", str(src), "-o", str(tmp_path / "v.mcap")])
    assert r.exit_code == 0 and "virtual IMU messages" in r.output
    report = json.loads((tmp_path / "v.report.json").read_text())
    assert report["virtual_imu"] == 491  # 100.0 .. 104.9 s at 100 Hz


def test_config_file_sensors_section(tmp_path: Path) -> None:
    src = tmp_path / "tiny.mcap"
    with Ros2McapWriter(src) as w:
        for i in range(20):
            w.write("/scan", LaserScan(50.0 + 0.1 * i, "", 0.0, 0.1, np.ones(8, np.float32)))
    cfg = tmp_path / "job.yaml"
    cfg.write_text(
        "mapping: {ignored: here}\n"  # other jobs' sections may share the file
        "sensors:\n  virtual_imu: {enabled: off}\n  repair: {frame_ids: {/scan: base_laser}}\n"
    )
    out = tmp_path / "o.mcap"
    _preprocess(str(src), "-o", str(out), "--config", str(cfg))
    report = json.loads(out.with_suffix(".report.json").read_text())
    assert report["virtual_imu"] == 0 and report["repaired"] == {"frame_id": 20}
    assert report["options"]["virtual_imu"]["enabled"] == "off"
    assert all(m.frame_id == "base_laser" for _, m in _read(out))
