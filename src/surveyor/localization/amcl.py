"""AMCL: adaptive (KLD-sampling) Monte Carlo localization on a frozen map, with augmented
MCL's random particles (Thrun, Burgard, Fox, Probabilistic Robotics ch. 8; nav2_amcl).

One ``update`` per scan, with the odometry pose at the scan's time:

1. the first call records the odometry pose and weighs the initial particles by the scan;
2. later calls do nothing (and return False) until the odometry has moved more than
   ``update_min_d`` or turned more than ``update_min_a`` since the last filter update; then
   the motion model moves every particle by that delta;
3. the laser model weighs the particles (``p = 1 + Σ pz³``); the running averages ``w_slow``
   and ``w_fast`` of the mean likelihood follow;
4. every ``resample_interval`` updates (with ``selective_resampling``, only while the effective
   sample size is below half the count) the set is resampled: KLD-adaptive size, each particle
   random from the free space with probability max(0, 1 - w_fast / w_slow).

Where this differs from nav2: the update test compares the distance travelled with
``update_min_d`` (nav2 compares |Δx| and |Δy| in the odom frame separately, which depends on the
heading); ``w_slow`` / ``w_fast`` are bias-corrected averages (nav2's start at the first
update's likelihood, so with α_slow = 0.001 w_slow keeps the value of a poorly initialised first
update for ~1000 updates), and an injection leaves them as they are (Thrun's Table 8.3) where
nav2 zeroes both, so that a filter that has settled on a wrong pose keeps injecting; a global
initialisation spreads ``global_particles_per_m2`` over the free space (nav2: max_particles
whatever the map's size, which leaves a large map's true pose without a particle near it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.io.map_files import OccupancyMap
from surveyor.localization import sensor_models
from surveyor.localization.amcl_options import AmclOptions
from surveyor.localization.clusters import best_cluster, clusters
from surveyor.localization.likelihood_field import build_map_model
from surveyor.localization.motion_models import sample_motion
from surveyor.localization.resampling import (
    RunningAverage,
    effective_sample_size,
    kld_limit,
    random_particle_probability,
    resample,
)


@dataclass
class ScanObservation:
    origin: F64  # (2,) sensor position in base_link
    heading: float  # sensor yaw in base_link
    angles: F64  # (N,) beam angles in the sensor frame
    ranges: F64  # (N,) metres; NaN = no return; >= range_max = max reading
    range_max: float
    range_min: float = 0.0


@dataclass
class AmclStats:
    updates: int = 0  # filter updates run (motion and/or sensor model)
    skipped: int = 0  # update calls that moved too little to run the filter
    resamples: int = 0
    injected: int = 0  # random particles injected, in total
    particle_counts: list[int] = field(default_factory=list)  # after each filter update


class Amcl:
    """The filter on one map. It starts globally initialised (``set_global``) until
    ``set_pose`` says where the robot is; ``particles`` (N, 3) and ``weights`` (N,) are in the
    map frame, ``estimate`` gives the heaviest cluster's mean and covariance."""

    def __init__(self, occupancy: OccupancyMap, options: AmclOptions | None = None) -> None:
        self.options = o = options or AmclOptions()
        self.map = build_map_model(
            occupancy, o.laser_likelihood_max_dist, o.sigma_hit, o.unknown_cell_hit
        )
        self.rng = np.random.default_rng(o.seed)
        self._limits = kld_limit(
            np.arange(o.max_particles + 1), o.pf_err, o.pf_z, o.min_particles, o.max_particles
        )
        free_m2 = len(self.map.free_cells) * self.map.resolution**2
        self.global_count = max(
            o.max_particles, min(o.global_max_particles, round(o.global_particles_per_m2 * free_m2))
        )
        self._global_limits = kld_limit(
            np.arange(self.global_count + 1), o.pf_err, o.pf_z, o.min_particles, self.global_count
        )
        self._in_global_phase = False
        self.particles: F64 = np.zeros((0, 3))
        self.weights: F64 = np.zeros(0)
        self._slow = RunningAverage(o.recovery_alpha_slow)
        self._fast = RunningAverage(o.recovery_alpha_fast)
        self.stats = AmclStats()
        self._odom: F64 | None = None
        self._resample_count = 0
        self.set_global()

    # --- initialisation -------------------------------------------------------------------
    def set_pose(self, pose: F64, std: F64 | None = None) -> None:
        """max_particles drawn from a Gaussian around ``pose`` (std (x, y, yaw); default
        ``initial_std``); the next update starts from the odometry pose it is given."""
        p = np.asarray(pose, dtype=np.float64).reshape(3)
        s = np.asarray(self.options.initial_std if std is None else std, dtype=np.float64)
        n = self.options.max_particles
        parts = p + self.rng.standard_normal((n, 3)) * s.reshape(3)
        parts[:, 2] = se2.wrap_angle(parts[:, 2])
        self._reset(parts)

    def set_global(self) -> None:
        """``global_count`` particles uniform over the free space, headings uniform (global
        localization); the KLD bound stays that count until the cloud has gathered."""
        self._reset(self.map.random_free_poses(self.global_count, self.rng))
        self._in_global_phase = self.global_count > self.options.max_particles

    def _reset(self, particles: F64) -> None:
        self.particles = np.ascontiguousarray(particles)
        self.weights = np.full(len(particles), 1.0 / len(particles))
        self._slow.reset()
        self._fast.reset()
        self._odom = None
        self._resample_count = 0
        self._in_global_phase = False

    # --- the filter -----------------------------------------------------------------------
    def update(self, odom_pose: F64, scan: ScanObservation) -> bool:
        """One scan with the odometry pose (base_link in odom) at its time; True if the filter
        ran (the first call, or the odometry moved enough since the last filter update)."""
        o = self.options
        odom = np.asarray(odom_pose, dtype=np.float64).reshape(3)
        if self._odom is not None:
            delta = se2.between(self._odom, odom)
            moved = math.hypot(delta[0], delta[1]) > o.update_min_d
            if not (moved or abs(delta[2]) > o.update_min_a):
                self.stats.skipped += 1
                return False
            self.particles = sample_motion(self.particles, delta, o, self.rng)
        self._odom = odom.copy()
        self._sensor_update(scan)
        self._resample_count += 1
        if self._resample_count % o.resample_interval == 0:
            self._maybe_resample()
        self.stats.updates += 1
        self.stats.particle_counts.append(len(self.particles))
        return True

    def prepare(self, scan: ScanObservation) -> sensor_models.PreparedScan:
        """The beams the laser model uses (nav2's subsampling and range limits)."""
        o = self.options
        r_max = min(scan.range_max, o.laser_max_range) if o.laser_max_range > 0 else scan.range_max
        r_min = max(scan.range_min, o.laser_min_range) if o.laser_min_range > 0 else scan.range_min
        return sensor_models.prepare_scan(
            scan.origin, scan.heading, scan.angles, scan.ranges, r_min, r_max, o.max_beams
        )

    def likelihood(self, particles: F64, scan: ScanObservation) -> F64:
        """The laser model's ``p = 1 + Σ pz³`` of each of ``particles`` (map frame)."""
        o = self.options
        prepared = self.prepare(scan)
        if o.laser_model_type == "beam":
            return sensor_models.beam(particles, prepared, self.map, o)
        return sensor_models.likelihood_field(particles, prepared, self.map, o.z_hit, o.z_rand)

    def _sensor_update(self, scan: ScanObservation) -> None:
        p = self.likelihood(self.particles, scan)
        self.weights, w_avg = sensor_models.weigh(self.weights, p)
        if w_avg > 0.0:
            # The mean likelihood under the current weights. nav2 divides the same sum by the
            # particle count (its weights are 1/N after resampling): the ratio w_fast / w_slow
            # is the same, but ours does not jump when the KLD count changes.
            self._slow.add(w_avg)
            self._fast.add(w_avg)

    def _maybe_resample(self) -> None:
        n = len(self.particles)
        if self.options.selective_resampling and effective_sample_size(self.weights) >= n / 2:
            return
        out = resample(
            self.particles,
            self.weights,
            self.fit_drop,
            lambda k: self.map.random_free_poses(k, self.rng),
            self._global_limits if self._in_global_phase or self.lost else self._limits,
            self.rng,
        )
        if len(out.particles) < self.options.max_particles:
            self._in_global_phase = False
        self.particles = out.particles
        self.weights = np.full(len(out.particles), 1.0 / len(out.particles))
        # nav2 zeroes w_slow and w_fast after an injection, so the next update's likelihood
        # becomes the new reference: a filter kidnapped onto a wrong pose then sees nothing
        # amiss and stops injecting. Thrun's Augmented MCL keeps both averages: the injection
        # goes on while the likelihood stays below its long-term level.
        self.stats.resamples += 1
        self.stats.injected += out.injected

    # --- results --------------------------------------------------------------------------
    def estimate(self) -> tuple[F64, F64]:
        """Weighted mean pose (3,) and covariance (3, 3) of the heaviest cluster."""
        c = best_cluster(self.particles, self.weights)
        return c.mean, c.cov

    def hypotheses(self) -> list[tuple[float, F64, F64]]:
        """Every cluster as (total weight, mean, covariance), heaviest first."""
        return [(c.weight, c.mean, c.cov) for c in clusters(self.particles, self.weights)]

    @property
    def w_slow(self) -> float:
        return self._slow.value

    @property
    def w_fast(self) -> float:
        return self._fast.value

    @property
    def fit_drop(self) -> float:
        """max(0, 1 - w_fast / w_slow): the probability of a random particle at resampling."""
        return random_particle_probability(self.w_slow, self.w_fast)

    @property
    def lost(self) -> bool:
        """The recent fit has dropped by more than ``lost_fit_drop``."""
        return self.fit_drop > self.options.lost_fit_drop

    @property
    def effective_sample_size(self) -> float:
        return effective_sample_size(self.weights)
