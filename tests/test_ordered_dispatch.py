"""Ordered dispatch: sorted output, counts that add up, no crash on late data, no endless wait."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core.messages import Imu, LaserScan, Message, TransformStamped
from surveyor.sensors.ordered_dispatch import DispatchOptions, OrderedDispatcher
from surveyor.sensors.sensor_pipeline import SensorOptions, SensorPipeline
from tests.sensor_logs import shuffled_sensor_messages

Q = np.array([0.0, 0.0, 0.0, 1.0])


def _imu(t: float) -> Imu:
    return Imu(t, "imu", np.zeros(3), np.array([0.0, 0.0, 9.8]))


def _scan(t: float) -> LaserScan:
    return LaserScan(t, "laser", 0.0, 0.1, np.ones(4, dtype=np.float32))


def _run(d: OrderedDispatcher, items: list[tuple[str, Message]]) -> list[tuple[str, Message]]:
    out = []
    for topic, msg in items:
        out += d.push(topic, msg)
    return out + d.flush()


@settings(max_examples=200, deadline=None)
@given(
    data=st.lists(
        st.tuples(st.sampled_from(["/scan", "/imu", "/odom"]), st.floats(0.0, 20.0)),
        max_size=80,
    ),
    window=st.floats(0.0, 2.0),
    timeout=st.floats(0.0, 3.0),
)
def test_output_is_sorted_and_every_message_is_released_or_dropped(data, window, timeout) -> None:
    d = OrderedDispatcher(DispatchOptions(reorder_window_s=window, silent_timeout_s=timeout))
    msgs = [(topic, _imu(t)) for topic, t in data]
    out = _run(d, msgs)
    stamps = [m.stamp for _, m in out]
    assert stamps == sorted(stamps)
    assert len(out) + sum(d.dropped.values()) == len(msgs)
    assert d.buffered == 0
    for topic in {t for t, _ in data}:
        assert d.released[topic] + d.dropped[topic] == d.pushed[topic]
    # everything released is one of the inputs, each at most once
    assert len({id(m) for _, m in out}) == len(out)


def test_in_order_input_passes_unchanged() -> None:
    items = []
    for i in range(100):
        items.append(("/imu", _imu(0.01 * i)))
        if i % 10 == 0:
            items.append(("/scan", _scan(0.01 * i)))
    d = OrderedDispatcher()
    out = _run(d, items)
    assert [id(m) for _, m in out] == [id(m) for _, m in items]
    assert not d.dropped and not d.reordered


def test_late_message_within_the_window_is_put_back_in_order() -> None:
    d = OrderedDispatcher(DispatchOptions(reorder_window_s=0.5))
    stamps = [0.0, 0.1, 0.3, 0.4, 0.2, 0.5, 0.6, 1.0, 1.5]  # 0.2 arrives 0.2 s late
    out = _run(d, [("/scan", _scan(t)) for t in stamps])
    assert [m.stamp for _, m in out] == sorted(stamps)
    assert d.reordered == {"/scan": 1} and not d.dropped


def test_message_older_than_what_was_released_is_dropped_not_fatal() -> None:
    """Cartographer aborts here ("Non-sorted data added to queue"); surveyor counts it."""
    d = OrderedDispatcher(DispatchOptions(reorder_window_s=0.5))
    out = []
    for t in np.arange(0.0, 3.0, 0.1):
        out += d.push("/scan", _scan(float(t)))
    out += d.push("/imu", _imu(0.5))  # released up to ~2.4 already
    out += d.flush()
    assert d.dropped == {"/imu": 1}
    assert all(isinstance(m, LaserScan) for _, m in out)


def test_waits_for_a_lagging_stream_but_not_for_a_silent_one() -> None:
    opt = DispatchOptions(reorder_window_s=0.1, silent_timeout_s=1.0)
    d = OrderedDispatcher(opt)
    d.push("/imu", _imu(0.0))
    out = []
    for t in np.arange(0.0, 0.9, 0.1):  # the IMU lags: nothing after its stamp may go yet
        out += d.push("/scan", _scan(float(t)))
    assert all(m.stamp <= 0.0 for _, m in out)
    for t in np.arange(0.9, 3.0, 0.1):  # now the IMU has been silent > 1 s: stop waiting
        out += d.push("/scan", _scan(float(t)))
    assert max(m.stamp for _, m in out) > 1.5
    assert d.max_buffered <= 12  # about timeout / scan period
    # it speaks again: it is waited for again, and nothing is lost
    out += d.push("/imu", _imu(3.0))
    out += d.push("/scan", _scan(3.0))
    out += d.flush()
    assert not d.dropped
    stamps = [m.stamp for _, m in out]
    assert stamps == sorted(stamps) and len(out) == 2 + 30 + 1


def test_a_lone_stamp_far_in_the_future_does_not_flush_everything() -> None:
    d = OrderedDispatcher(DispatchOptions(reorder_window_s=0.5, max_jump_s=60.0))
    out = []
    for i, t in enumerate(np.arange(0.0, 5.0, 0.1)):
        out += d.push("/scan", _scan(float(t)))
        if i == 10:
            out += d.push("/imu", _imu(1e6))  # a corrupt stamp
        out += d.push("/imu", _imu(float(t) + 0.05))
    out += d.flush()
    assert not d.dropped
    assert out[-1][1].stamp == 1e6 and len(out) == 101


def test_tf_children_are_separate_streams_and_static_transforms_pass_through() -> None:
    d = OrderedDispatcher(DispatchOptions(reorder_window_s=0.2))
    items: list[tuple[str, Message]] = []
    for t in np.arange(0.0, 2.0, 0.1):
        # two publishers on /tf, one of them 50 ms behind in delivery: not "reordered"
        items.append(("/tf", TransformStamped(float(t), "odom", "base_link", np.zeros(3), Q)))
        items.append(("/tf", TransformStamped(float(t) - 0.05, "map", "odom", np.zeros(3), Q)))
    static = TransformStamped(0.0, "base_link", "laser", np.zeros(3), Q, static=True)
    first = d.push("/tf_static", static)
    assert first == [("/tf_static", static)]
    out = _run(d, items)
    assert not d.reordered and not d.dropped and len(out) == len(items)


def test_shuffled_scans_and_a_60_s_silent_imu_go_through_the_pipeline() -> None:
    """5 % of the scans late (half within the window, half beyond it), the IMU silent for 60 s:
    the run completes, the counts per topic are exact, the output is in order, and a virtual
    IMU fills the silence."""
    opt = SensorOptions()
    window = opt.dispatch.reorder_window_s
    stream = shuffled_sensor_messages(window=window)
    pipe = SensorPipeline(opt.resolved({"/scan": "LaserScan", "/imu": "Imu", "/odom": "Odometry"}))
    out = list(pipe.run(stream.messages))
    rep = pipe.report
    assert dict(rep.reordered) == stream.reordered
    assert dict(rep.dropped) == stream.dropped
    assert stream.reordered["/scan"] + stream.dropped["/scan"] == round(0.05 * stream.n_scans)
    stamps = [m.stamp for _, m in out]
    assert stamps == sorted(stamps)
    assert rep.messages_out["/scan"] == stream.n_scans - stream.dropped["/scan"]
    assert rep.messages_out["/odom"] == rep.messages_in["/odom"]
    # the whole silence is filled at 100 Hz, and nothing else
    virt = [m for t, m in out if t == "/imu" and isinstance(m, Imu) and m.virtual]
    lo, hi = stream.silent
    assert rep.virtual_imu == len(virt)
    assert len(virt) == pytest.approx((hi - lo) * opt.virtual_imu.rate, abs=1)
    assert all(lo - 0.01 < m.stamp < hi for m in virt)
    # memory stayed bounded while the IMU was silent (no endless wait)
    assert rep.max_buffered < 500
    d = rep.to_dict()
    assert d["dropped"] == stream.dropped and d["reordered"] == stream.reordered
