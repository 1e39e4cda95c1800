"""Frame and field repair: frame ids, orientations, ranges, covariances, stamps."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from surveyor.core.messages import Imu, LaserScan, NavSatFix, Odometry, TransformStamped
from surveyor.sensors.field_repair import FieldRepair, RepairOptions, repair

Q = np.array([0.0, 0.0, 0.0, 1.0])


def _imu(t: float = 1.0, frame: str = "", q: np.ndarray | None = None) -> Imu:
    return Imu(t, frame, np.zeros(3), np.array([0.0, 0.0, 9.8]), q)


def _scan(ranges, t: float = 1.0) -> LaserScan:
    return LaserScan(t, "laser", -1.0, 0.01, np.asarray(ranges, dtype=np.float32), 0.1, 30.0)


def test_frame_id_by_topic_as_in_seed000_table3() -> None:
    fix = FieldRepair(RepairOptions(frame_ids={"/machine_2/imu": "imu_link"}))
    out = fix.repair("/machine_2/imu", _imu(frame=""))
    assert out is not None and out.frame_id == "imu_link"
    out = fix.repair("/machine_2/imu", _imu(t=2.0, frame="PandarQT"))  # remapped even when set
    assert out is not None and out.frame_id == "imu_link"
    assert fix.repaired["frame_id"] == 2


def test_empty_frame_gets_the_default_of_its_kind_and_set_frames_stay() -> None:
    fix = FieldRepair()
    assert fix.repair("/imu", _imu(frame="")).frame_id == "imu_link"  # type: ignore[union-attr]
    assert fix.repair("/imu2", _imu(frame="my")).frame_id == "my"  # type: ignore[union-attr]
    assert fix.repaired == {"frame_id": 1}


def test_all_zero_quaternion_means_no_orientation() -> None:
    fix = FieldRepair()
    out = fix.repair("/imu", _imu(q=np.zeros(4)))
    assert out is not None and out.orientation is None
    out = fix.repair("/imu", _imu(t=2.0, q=np.array([0.0, 0.0, 0.0, 2.0])))
    assert out is not None and out.orientation is not None
    assert np.allclose(out.orientation, Q)
    assert fix.repaired["orientation"] == 1 and fix.repaired["orientation_normalized"] == 1


def test_bad_ranges_become_no_return_and_plus_inf_stays() -> None:
    fix = FieldRepair()
    scan = _scan([1.0, np.nan, -np.inf, np.inf, -0.5, 2.0])
    out = fix.repair("/scan", scan)
    assert out is not None
    r = out.ranges
    assert r[0] == 1.0 and r[5] == 2.0 and r[3] == np.inf
    assert np.isnan(r[[1, 2, 4]]).all()
    assert fix.repaired == {"ranges": 1, "range_beams": 2}  # NaN was already "no return"
    inf_fix = FieldRepair(RepairOptions(bad_ranges="inf"))
    out = inf_fix.repair("/scan", _scan([np.nan, -1.0, 1.0]))
    assert out is not None and out.ranges.tolist() == [np.inf, np.inf, 1.0]


@settings(max_examples=60, deadline=None)
@given(
    ranges=arrays(
        np.float32,
        st.integers(1, 50),
        elements=st.one_of(
            st.floats(-100, 100, width=32), st.sampled_from([np.nan, np.inf, -np.inf])
        ),
    )
)
def test_repaired_ranges_are_never_negative_and_good_beams_are_untouched(ranges) -> None:
    before = ranges.copy()
    out = repair("/scan", _scan(ranges))
    assert out is not None
    r = out.ranges
    assert not (r < 0).any()
    good = before >= 0
    assert np.array_equal(r[good], before[good])
    assert np.isnan(r[~good]).all()


def test_unusable_scan_limits_are_reset() -> None:
    fix = FieldRepair()
    scan = _scan([1.0, 2.0])
    scan.range_min, scan.range_max = float("nan"), -3.0
    out = fix.repair("/scan", scan)
    assert out is not None and out.range_min == 0.0 and out.range_max == np.inf
    assert fix.repaired["scan_limits"] == 2


def test_invalid_messages_are_removed_and_counted() -> None:
    fix = FieldRepair()
    bad_imu = Imu(1.0, "imu", np.array([np.nan, 0, 0]), np.zeros(3))
    assert fix.repair("/imu", bad_imu) is None
    odom = Odometry(1.0, "odom", "base_link", np.zeros(3), np.zeros(4))
    assert fix.repair("/odom", odom) is None
    scan = _scan([1.0, 2.0])
    scan.angle_increment = float("nan")
    assert fix.repair("/scan", scan) is None
    assert fix.repaired["invalid"] == 3
    assert fix.removed == {"/imu": 1, "/odom": 1, "/scan": 1}


def test_missing_gps_covariance_gets_the_default() -> None:
    fix = FieldRepair(RepairOptions(navsat_covariance=(1.0, 2.0, 3.0)))
    out = fix.repair("/fix", NavSatFix(1.0, "gps", 48.1, 11.5, 520.0))
    assert out is not None and out.covariance is not None
    assert np.allclose(np.diag(out.covariance), [1.0, 2.0, 3.0])
    given_cov = np.eye(3) * 9.0
    out = fix.repair("/fix", NavSatFix(2.0, "gps", 48.1, 11.5, 520.0, 0, given_cov))
    assert out is not None and np.array_equal(out.covariance, given_cov)
    assert fix.repaired["covariance"] == 1


def test_duplicate_stamps_are_dropped_or_nudged() -> None:
    fix = FieldRepair()
    assert fix.repair("/imu", _imu(t=5.0, frame="imu")) is not None
    assert fix.repair("/imu", _imu(t=5.0, frame="imu")) is None
    assert fix.repair("/imu2", _imu(t=5.0, frame="imu")) is not None  # other topic: fine
    assert fix.repaired["duplicate_stamp"] == 1
    nudge = FieldRepair(RepairOptions(duplicates="nudge"))
    a = nudge.repair("/imu", _imu(t=5.0, frame="imu"))
    b = nudge.repair("/imu", _imu(t=5.0, frame="imu"))
    assert a is not None and b is not None and b.stamp == pytest.approx(5.0 + 1e-6)


def test_tf_duplicates_are_per_child_frame() -> None:
    fix = FieldRepair()
    a = TransformStamped(3.0, "odom", "base_link", np.zeros(3), Q)
    b = TransformStamped(3.0, "map", "odom", np.zeros(3), Q)
    assert fix.repair("/tf", a) is not None and fix.repair("/tf", b) is not None


def test_zero_stamps_take_the_receive_time_or_are_removed() -> None:
    fix = FieldRepair()
    out = fix.repair("/imu", _imu(t=0.0, frame="imu"), receive_time=123.5)
    assert out is not None and out.stamp == 123.5
    assert fix.repair("/imu", _imu(t=0.0, frame="imu"), receive_time=None) is None
    assert fix.repaired["zero_stamp"] == 2 and fix.removed == {"/imu": 1}
