"""Virtual IMU (seed 000 §3.2.2, Fig. 6, Table 4): gravity-only messages where a real IMU is
missing, stopped or dead; marked virtual, stream order kept."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from surveyor.core.messages import Imu, LaserScan, Message
from surveyor.io.log_reader import open_log
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.sensors.virtual_imu import VirtualImu, VirtualImuOptions, virtual_imu_message


def _scan(t: float) -> LaserScan:
    return LaserScan(t, "laser", 0.0, 0.1, np.ones(4, dtype=np.float32))


def _imu(t: float, zero: bool = False) -> Imu:
    acc = np.zeros(3) if zero else np.array([0.1, -0.2, 9.79])
    gyro = np.zeros(3) if zero else np.array([0.0, 0.0, 0.3])
    return Imu(t, "imu_frame", gyro, acc)


def _run(v: VirtualImu, items: list[tuple[str, Message]]) -> list[tuple[str, Message]]:
    out = []
    for topic, msg in items:
        out += v.process(topic, msg)
    return out + v.flush()


def _virtual(out: list[tuple[str, Message]]) -> list[Imu]:
    return [m for _, m in out if isinstance(m, Imu) and m.virtual]


def test_message_is_gravity_only_as_in_seed000_table4() -> None:
    m = virtual_imu_message(12.5, "imu_link")
    assert m.linear_acceleration.tolist() == [0.0, 0.0, 9.8]
    assert m.angular_velocity.tolist() == [0.0, 0.0, 0.0]
    assert m.orientation is None and m.virtual and m.stamp == 12.5


def test_log_without_imu_gets_one_at_the_rate_from_the_start_stamp() -> None:
    v = VirtualImu(VirtualImuOptions(rate=50.0, start_stamp=100.5))
    scans = [("/scan", _scan(100.0 + 0.1 * i)) for i in range(51)]  # 100.0 .. 105.0
    out = _run(v, scans)
    virt = _virtual(out)
    assert [t for t, m in out if isinstance(m, Imu)] == ["/imu"] * len(virt)
    assert virt[0].stamp == pytest.approx(100.5)
    assert np.allclose(np.diff([m.stamp for m in virt]), 0.02)
    assert len(virt) == v.generated == 226  # 100.5 .. 105.0 at 50 Hz
    stamps = [m.stamp for _, m in out]
    assert stamps == sorted(stamps)
    assert all(m.frame_id == "imu_link" for m in virt)


def test_imu_that_stops_is_filled_until_it_resumes() -> None:
    opt = VirtualImuOptions(rate=100.0, gap_s=0.1)
    v = VirtualImu(opt)
    items: list[tuple[str, Message]] = []
    for i in range(1000):  # 10 s; the IMU is silent from 3 s to 6 s
        t = 0.01 * i
        if i % 10 == 0:
            items.append(("/scan", _scan(t)))
        if not 300 <= i < 600:
            items.append(("/imu", _imu(t)))
    out = _run(v, items)
    virt = _virtual(out)
    # the silence is filled seamlessly: 3.00 .. 5.99 s, where the real messages are missing
    assert all(2.995 < m.stamp < 5.995 for m in virt)
    assert len(virt) == 300
    assert all(m.frame_id == "imu_frame" for m in virt)  # the real IMU's frame
    stamps = [m.stamp for _, m in out]
    assert stamps == sorted(stamps)
    assert len(out) == len(items) + len(virt)


def test_zero_readings_are_replaced() -> None:
    v = VirtualImu(VirtualImuOptions(rate=100.0))
    items: list[tuple[str, Message]] = []
    for i in range(500):
        t = 0.01 * i
        items.append(("/imu", _imu(t, zero=i >= 200)))  # the sensor dies at 2 s
    out = _run(v, items)
    real = [m for _, m in out if isinstance(m, Imu) and not m.virtual]
    assert len(real) == 200 and v.replaced == 300
    assert not any(np.all(m.linear_acceleration == 0) for _, m in out if isinstance(m, Imu))
    virt = _virtual(out)
    assert min(m.stamp for m in virt) == pytest.approx(2.0) and len(virt) == 300


def test_on_replaces_the_real_imu_and_off_changes_nothing() -> None:
    items: list[tuple[str, Message]] = [("/imu", _imu(0.01 * i)) for i in range(100)]
    on = VirtualImu(VirtualImuOptions(enabled="on", rate=100.0))
    out = _run(on, items)
    assert on.replaced == 100 and all(isinstance(m, Imu) and m.virtual for _, m in out)
    # the same 100 Hz grid from the first stamp: one virtual message per real one
    assert [m.stamp for _, m in out] == pytest.approx([m.stamp for _, m in items], abs=1e-12)
    off = VirtualImu(VirtualImuOptions(enabled="off"))
    assert [id(m) for _, m in _run(off, items)] == [id(m) for _, m in items]


def test_virtual_messages_already_in_the_input_are_not_doubled() -> None:
    first = _run(
        VirtualImu(VirtualImuOptions(rate=20.0)), [("/scan", _scan(0.1 * i)) for i in range(40)]
    )
    again = VirtualImu(VirtualImuOptions(rate=20.0))
    out = _run(again, first)
    assert again.generated == 0 and len(out) == len(first)


def test_no_fill_inside_a_gap_of_the_whole_log() -> None:
    v = VirtualImu(VirtualImuOptions(rate=100.0, max_stream_gap_s=5.0))
    items = [("/scan", _scan(t)) for t in (0.0, 0.5, 1.0, 1000.0, 1000.5)]
    out = _run(v, items)
    assert v.generated < 2 * 100  # ~0..1 s and 1000..1000.5 s, not the 999 s between
    assert len(out) == len(items) + v.generated


def test_virtual_flag_survives_an_mcap_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "v.mcap"
    with Ros2McapWriter(path) as w:
        w.write("/imu", virtual_imu_message(10.0, "imu_link"))
        w.write("/imu", _imu(10.01))
    with open_log(path) as r:
        msgs = [m for _, m in r.messages()]
    assert [m.virtual for m in msgs] == [True, False]  # type: ignore[union-attr]
    assert msgs[0].linear_acceleration.tolist() == [0.0, 0.0, 9.8]  # type: ignore[union-attr]
