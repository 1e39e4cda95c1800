"""GPS → ENU, the comparator (seed 002 §3.3), and fused-vs-wheel on the real Husky log."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from surveyor.core import se2
from surveyor.core.errors import SurveyorError
from surveyor.core.messages import NavSatFix
from surveyor.core.trajectory import Trajectory
from surveyor.eval.gps_comparison import compare_estimates, compare_to_gps, read_gps_track
from surveyor.odometry.gps_enu import (
    DROP_COVARIANCE,
    DROP_NONFINITE,
    DROP_STATUS,
    GpsToEnu,
    GpsTrack,
    fixes_to_enu,
)
from surveyor.pipelines.odometry_job import fuse_log
from tests.conftest import need

ORIGIN = (47.0, 8.0, 400.0)


def _fix(t: float, e: float, n: float, status: int = 0, var: float | None = 1.0) -> NavSatFix:
    lat, lon, alt = pymap3d.enu2geodetic(e, n, 0.0, *ORIGIN)
    cov = None if var is None else np.diag([var, var, 4 * var])
    return NavSatFix(t, "gps", float(lat), float(lon), float(alt), status, cov)


def test_enu_about_the_first_good_fix_and_the_drop_rules() -> None:
    fixes = [
        _fix(0.0, 5.0, 5.0, status=-1),  # no fix: dropped, and not the origin
        _fix(1.0, 10.0, 0.0),  # the origin
        _fix(2.0, 10.0, 100.0),
        _fix(3.0, 0.0, 0.0, var=400.0),  # 20 m std: dropped
        _fix(4.0, 13.0, 4.0, var=0.0),  # zero covariance: kept, noise unknown
        _fix(5.0, 13.0, 4.0, var=None),
        NavSatFix(6.0, "gps", math.nan, 8.0, 0.0),
    ]
    track = fixes_to_enu(fixes, max_horizontal_std=10.0)
    assert track.used == 4
    assert track.dropped == {DROP_STATUS: 1, DROP_COVARIANCE: 1, DROP_NONFINITE: 1}
    np.testing.assert_allclose(track.enu[0], [0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(track.enu[1, :2], [0.0, 100.0], atol=0.01)
    np.testing.assert_allclose(track.enu[2, :2], [3.0, 4.0], atol=0.01)
    assert track.horizontal_std[0] == pytest.approx(1.0)
    assert math.isnan(track.horizontal_std[2]) and math.isnan(track.horizontal_std[3])


def test_a_given_origin_is_used() -> None:
    conv = GpsToEnu(origin=ORIGIN)
    out = conv.convert(_fix(0.0, -7.0, 3.0))
    assert out is not None
    np.testing.assert_allclose(out.enu[:2], [-7.0, 3.0], atol=1e-3)
    assert out.cov is not None and out.cov[0, 0] == pytest.approx(1.0)


def _track(stamps: np.ndarray, xy: np.ndarray) -> GpsTrack:
    enu = np.column_stack([xy, np.zeros(len(xy))])
    return GpsTrack(stamps, enu, np.ones(len(stamps)), ORIGIN)


def _square_path() -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 100.0, 1001)
    s = t / 100.0 * 4
    side = np.floor(s).clip(0, 3)
    u = s - side
    corners = np.array([[0, 0], [20, 0], [20, 20], [0, 20], [0, 0]], dtype=float)
    xy = corners[side.astype(int)] + u[:, None] * (
        corners[side.astype(int) + 1] - corners[side.astype(int)]
    )
    return t, xy


def test_se2_alignment_recovers_a_rigid_offset() -> None:
    t, xy = _square_path()
    tf = np.array([3.0, -2.0, 0.7])  # trajectory frame → ENU
    est_xy = se2.transform_points(se2.inverse(tf), xy)
    traj = Trajectory.from_se2(t, np.column_stack([est_xy, np.zeros(len(t))]))
    fix_t = t[::10] + 0.05  # fixes between trajectory rows: interpolated
    track = _track(
        fix_t[:-1], np.column_stack([np.interp(fix_t[:-1], t, xy[:, i]) for i in (0, 1)])
    )
    c = compare_to_gps(traj, track)
    assert c.summary()["max_m"] < 1e-6
    np.testing.assert_allclose(c.transform, tf, atol=1e-6)
    given = compare_to_gps(traj, track, "given", tf)
    assert given.summary()["max_m"] < 1e-6
    none = compare_to_gps(traj, track, "none")
    assert none.summary()["mean_m"] > 1.0


def test_error_statistics_and_unmatched_fixes() -> None:
    t = np.linspace(0.0, 10.0, 101)
    traj = Trajectory.from_se2(t, np.column_stack([t, np.zeros((len(t), 2))]))
    fix_t = np.array([1.0, 2.0, 3.0, 4.0, 50.0])  # the last is outside the trajectory
    offsets = np.array([1.0, -3.0, 0.0, 2.0, 0.0])
    track = _track(fix_t, np.column_stack([fix_t, offsets]))
    c = compare_to_gps(traj, track, "none")
    assert c.fixes_matched == 4 and c.fixes_unmatched == 1
    s = c.summary()
    assert s["mean_m"] == pytest.approx(1.5)
    assert s["max_m"] == pytest.approx(3.0)
    assert s["std_m"] == pytest.approx(np.std([1.0, 3.0, 0.0, 2.0]))
    with pytest.raises(SurveyorError):
        compare_to_gps(traj, _track(np.array([99.0]), np.zeros((1, 2))))
    with pytest.raises(SurveyorError):
        compare_to_gps(traj, track, "given")


def test_fused_beats_wheel_only_against_husky_gps(data_dir: Path) -> None:
    """Real Husky log: wheel odometry + IMU (no GPS in the filter) vs the GPS track."""
    bag = need(data_dir / "fusion" / "husky_imu_odom_gps.bag")
    r = fuse_log(bag)
    assert r.gps is not None and r.gps.used == 989
    est = {"wheel": r.wheel, "fused": r.fused}
    assert r.imu_aided is not None
    est["imu_aided"] = r.imu_aided
    c = {k: v.summary() for k, v in compare_estimates(est, r.gps).items()}
    for stat in ("mean_m", "max_m", "std_m"):
        assert c["fused"][stat] < c["wheel"][stat], (stat, c)
        assert c["imu_aided"][stat] < c["wheel"][stat], (stat, c)
    assert c["fused"]["mean_m"] < 0.6 * c["wheel"]["mean_m"]
    assert c["fused"]["fixes"] == 989
    assert r.report()["messages_used"] == {
        "/imu/data": 11865,
        "/husky_velocity_controller/odom": 3952,
        "/fix": 989,
    }


def test_read_gps_track_from_the_husky_log(data_dir: Path) -> None:
    bag = need(data_dir / "fusion" / "husky_imu_odom_gps.bag")
    track = read_gps_track(bag)
    assert track.used == 989 and track.origin is not None
    np.testing.assert_allclose(track.enu[0], 0.0, atol=1e-9)
    spread = np.ptp(track.enu[:, :2], axis=0)
    assert 30 < spread[0] < 100 and 100 < spread[1] < 200  # a ~60 x 150 m loop
