"""The two filters of REP 105 fed from one stream of wheel, IMU, GPS and pose inputs.

The *odom* filter (``odom → base_link``) takes only continuous inputs (wheel speed, IMU yaw
rate), so its pose never jumps; the *global* filter (``map → base_link``, publishing
``map → odom``) takes the same inputs plus GPS in local ENU and/or absolute poses (SLAM, AMCL),
as seed 002 §3.3.1's second EKF.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.odometry.ekf import PlanarFilter, make_filter
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_inputs import WheelSample
from surveyor.odometry.gating import ChiSquaredGate
from surveyor.odometry.gps_enu import EnuFix
from surveyor.odometry.rest_gyro_bias import RestGyroBias


def fit_se2(src: F64, dst: F64) -> tuple[F64, float]:
    """SE(2) ``(x, y, θ)`` minimising Σ|dst − T·src|² (2D Kabsch/Umeyama), and the RMS residual.

    (``eval.alignment`` has the general Umeyama; this layer may not import ``eval``.)
    """
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - ms, dst - md
    th = math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])), float(np.sum(a * b)))
    c, s = math.cos(th), math.sin(th)
    t = md - np.array([c * ms[0] - s * ms[1], s * ms[0] + c * ms[1]])
    tf = np.array([t[0], t[1], th])
    res = se2.transform_points(tf, src) - dst
    return tf, float(np.sqrt(np.mean(np.sum(res * res, axis=1))))


def _gate(cfg: FusionConfig) -> ChiSquaredGate:
    g = cfg.gate
    kinds = frozenset(g.kinds) if g.kinds is not None else None
    return ChiSquaredGate(g.probability, g.enabled, g.max_consecutive_rejections, kinds)


def _new_filter(cfg: FusionConfig) -> PlanarFilter:
    return make_filter(cfg.filter, cfg.process_noise, cfg.initial_std, _gate(cfg))


class Rep105Fusion:
    """``odom → base_link`` (wheel + IMU, continuous) and ``map → base_link`` (+ GPS / poses).

    The global filter starts at the first absolute pose, or — GPS gives no heading — once the
    GPS track has spread over ``gps.init_distance`` metres: an SE(2) fit of the odom filter's
    positions at the fix times onto the fixes gives ``map → odom``, and the global filter starts
    at that transform applied to the odom filter's state.

    Wheel samples drive the clock: IMU, GPS and pose inputs wait in arrival (stamp) order until
    the next wheel sample and are fused with it. A wheel reading that is the *mean* over the
    interval since the previous one (a pose delta, or the WheelOdometer's twist) is fused at
    the interval's start, before the inputs that fall inside it, so the interval is predicted
    with its own velocity; fusing it at its end would apply each interval's velocity to the
    next one, and with irregular stamps (pose-only odometry at 0.06-0.33 s) the heading error
    random-walks, taking the filter far from the very wheel odometry it fused. A twist sampled
    at the message's stamp (a robot's own
    odometry) is fused at that stamp (``input.wheel_timing``).
    """

    def __init__(self, cfg: FusionConfig, use_imu_rate: bool, global_filter: bool) -> None:
        self.cfg = cfg
        self.odom = _new_filter(cfg)
        self.global_ = _new_filter(cfg) if global_filter else None
        self._imu_rate = use_imu_rate and cfg.fuse.imu_yaw_rate
        self._last_imu_rate = -math.inf
        self.wheel_w_fused = 0  # wheel samples whose yaw rate was fused
        self.at_rest = False  # the wheel sample being fused stood still
        self.last_wheel_w = math.inf
        self.bias = RestGyroBias(cfg.imu)
        self._pending: list[Callable[[], None]] = []
        self._prev_stamp: float | None = None
        self._last_interval = True
        self._init_odom: list[F64] = []
        self._init_gps: list[F64] = []
        self._init_std: list[float] = []

    def filters(self) -> list[PlanarFilter]:
        out = [self.odom]
        if self.global_ is not None and self.global_.initialized:
            out.append(self.global_)
        return out

    @property
    def global_ready(self) -> bool:
        return self.global_ is not None and self.global_.initialized

    def fuse_wheel_yaw_rate(self, t: float) -> bool:
        mode = self.cfg.fuse.wheel_yaw_rate
        if mode == "auto":
            return not (self._imu_rate and t - self._last_imu_rate <= self.cfg.fuse.imu_timeout)
        return bool(mode)

    def _flush(self) -> None:
        pending, self._pending = self._pending, []
        for fn in pending:
            fn()

    def finish(self) -> None:
        """Fuse what still waits for a wheel sample (the end of the log)."""
        self._flush()

    def _interval_reading(self, s: WheelSample, from_odometer: bool) -> bool:
        mode = self.cfg.input.wheel_timing
        if mode != "auto":
            return mode == "interval"
        if from_odometer or s.delta is not None:
            return True
        # A zero twist fits both readings; it keeps the stream's current one, so that a parked
        # robot's zero-velocity update and the next reading never land on the same stamp
        # (pose-only logs start with zeros, then deltas: intervals throughout).
        if s.v == 0.0 and s.w == 0.0:
            return self._last_interval
        return False

    # continuous inputs go to both filters
    def wheel(self, s: WheelSample, from_odometer: bool = False) -> None:
        n = self.cfg.noise
        stationary = abs(s.v) < n.zero_speed_threshold and abs(s.w) < n.zero_yaw_rate_threshold
        if not self.odom.initialized:
            # v and ω start at the wheel reading, as uncertain as a wheel reading: a loose
            # start would leave a heading uncertainty nothing in the odom frame ever removes
            self.odom.initialize(s.stamp, s.pose, velocity=(s.v, s.w))
            self.odom.p[3, 3] = n.wheel_speed**2
            self.odom.p[4, 4] = n.wheel_yaw_rate**2
            self._pending.clear()  # before the first wheel sample: nothing to fuse into
            self.at_rest, self.last_wheel_w = stationary, s.w
            self._prev_stamp = s.stamp
            return
        use_w = self.fuse_wheel_yaw_rate(s.stamp)
        self.wheel_w_fused += int(use_w)
        interval = self._interval_reading(s, from_odometer)
        self._last_interval = interval
        if not interval:
            self._flush()  # inputs up to this stamp first, with the previous sample's state
        self.at_rest, self.last_wheel_w = stationary, s.w
        t = self._prev_stamp if interval and self._prev_stamp is not None else s.stamp
        r = [n.wheel_speed, n.wheel_yaw_rate] if use_w else n.wheel_speed
        init = self.cfg.initial_std
        for f in self.filters():
            if interval and self.cfg.fuse.wheel_speed:
                f.forget_velocity(init.velocity, init.yaw_rate)
            if not self.cfg.fuse.wheel_speed:
                f.predict(t)
            elif s.delta is not None:
                f.update_pose_delta(t, s.delta, s.dt, r, use_yaw_rate=use_w)
            else:
                f.update_twist(t, s.v, s.w if use_w else None, r)
            if stationary and self.cfg.fuse.zero_velocity:
                f.update_zero_velocity(t, n.zero_yaw_rate)
        if interval:
            self._flush()
        for f in self.filters():
            f.predict(s.stamp)
        self._prev_stamp = s.stamp

    def imu(self, t: float, rate: float | None, yaw: float | None, accel: F64) -> None:
        if rate is not None and self.cfg.fuse.imu_yaw_rate:
            self._last_imu_rate = t
        self._pending.append(lambda: self._imu(t, rate, yaw, accel))

    def _imu(self, t: float, rate: float | None, yaw: float | None, accel: F64) -> None:
        fuse, n = self.cfg.fuse, self.cfg.noise
        if rate is not None and self.cfg.imu.rest_bias:
            self.bias.add(t, rate, accel, self.at_rest, self.last_wheel_w)
            rate -= self.bias.bias
        for f in self.filters():
            if rate is not None and fuse.imu_yaw_rate:
                f.update_yaw_rate(t, rate, n.imu_yaw_rate)
            if yaw is not None and fuse.imu_orientation:
                f.update_yaw(t, yaw, n.imu_yaw)

    # absolute inputs go to the global filter only
    def gps(self, fix: EnuFix) -> None:
        self._pending.append(lambda: self._gps(fix))

    def _gps(self, fix: EnuFix) -> None:
        g = self.global_
        if g is None or not self.odom.initialized:
            return
        std = self.cfg.noise.gps_position
        use_cov = self.cfg.gps.use_message_covariance and fix.cov is not None
        cov = fix.cov if use_cov else np.eye(2) * std * std
        assert cov is not None
        if not g.initialized:
            self._collect_gps(fix, cov)
            return
        g.update_position(fix.stamp, fix.enu[:2], cov, self.cfg.gps.antenna_offset)

    def _collect_gps(self, fix: EnuFix, cov: F64) -> None:
        self.odom.predict(fix.stamp)
        self._init_odom.append(self.odom.pose[:2])
        self._init_gps.append(fix.enu[:2])
        self._init_std.append(math.sqrt(max(cov[0, 0], cov[1, 1])))
        gps = np.asarray(self._init_gps)
        spread = float(np.max(np.linalg.norm(gps - gps[0], axis=1)))
        if len(gps) < 3 or spread < self.cfg.gps.init_distance:
            return
        odom = np.asarray(self._init_odom)
        tf, rms = fit_se2(odom, gps)
        # heading uncertainty of a line fit: position noise over the spread of the points
        sigma = max(rms, float(np.median(self._init_std)))
        spread_sq = float(np.sum((odom - odom.mean(axis=0)) ** 2))
        sigma_th = min(math.pi, sigma / math.sqrt(max(spread_sq, 1e-9)))
        cov = np.diag([sigma * sigma, sigma * sigma, sigma_th * sigma_th])
        self._start_global(fix.stamp, se2.compose(tf, self.odom.pose), cov)
        self._init_odom.clear()
        self._init_gps.clear()
        self._init_std.clear()

    def pose(self, t: float, pose: F64) -> None:
        self._pending.append(lambda: self._pose(t, pose))

    def _pose(self, t: float, pose: F64) -> None:
        g = self.global_
        if g is None or not self.odom.initialized:
            return
        n = self.cfg.noise
        cov = np.diag([n.pose_position**2, n.pose_position**2, n.pose_heading**2])
        if not g.initialized:
            self.odom.predict(t)
            self._start_global(t, pose, cov)
            return
        g.update_pose(t, pose, cov)

    def _start_global(self, t: float, pose: F64, cov: F64) -> None:
        g = self.global_
        assert g is not None
        g.x = self.odom.x.copy()
        g.p = self.odom.p.copy()
        g.yaw_offset = None
        g.initialize(t, pose, cov)

    def map_to_odom(self) -> F64 | None:
        """``map → odom`` = ``(map → base_link) ∘ (odom → base_link)⁻¹`` at the odom time."""
        g = self.global_
        if g is None or not g.initialized or self.odom.time is None:
            return None
        g.predict(self.odom.time)
        return se2.compose(g.pose, se2.inverse(self.odom.pose))
