"""Options of AMCL: nav2_amcl's parameter names and defaults, one comment per option.

Where a default differs from nav2 the comment says so (recovery is on, selective resampling is
on, the Ackermann model is ours).
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class AmclOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    # --- particle filter ------------------------------------------------------------------
    # Fewest particles the KLD adaptation keeps (count).
    min_particles: int = Field(500, ge=1)
    # Most particles: global initialisation and an uncertain filter use this many (count).
    max_particles: int = Field(2000, ge=1)
    # KLD bound ε between the true and the sampled distribution (dimensionless).
    pf_err: float = Field(0.05, gt=0.0)
    # KLD z: nav2 passes this value as the normal quantile z itself (as we do), where Fox 2003
    # would use the (1 - δ) quantile (2.33 for 0.99): a smaller particle count than Fox's.
    pf_z: float = Field(0.99, gt=0.0)
    # Translation (m) the odometry must report since the last filter update before the next.
    # nav2's 0.25 m / 0.2 rad save CPU; an update here costs a few ms, so the filter updates
    # more often and the poses between updates lean less on the odometry.
    update_min_d: float = Field(0.1, ge=0.0)
    # Rotation (rad) the odometry must report since the last filter update before the next.
    update_min_a: float = Field(0.1, ge=0.0)
    # Resample every this many filter updates (count).
    resample_interval: int = Field(1, ge=1)
    # Resample only when the effective sample size falls below half the particle count
    # (ROS 1 amcl's option, off by default there; seed 002 runs with it on).
    selective_resampling: bool = True
    # Decay rate of the slow average of the measurement likelihood (augmented MCL; 1/update).
    # nav2's default is 0 (recovery off); 0.001 / 0.1 are its documented suggestion.
    recovery_alpha_slow: float = Field(0.001, ge=0.0, le=1.0)
    # Decay rate of the fast average; random particles are injected with probability
    # max(0, 1 - w_fast / w_slow) (1/update).
    recovery_alpha_fast: float = Field(0.1, ge=0.0, le=1.0)
    # Particles per m² of the map's free space in a global initialisation: 50 puts about 4
    # particles within 0.5 m and 20° of any pose. nav2 spreads max_particles, whatever the
    # map's size (1/m²).
    global_particles_per_m2: float = Field(50.0, ge=0.0)
    # Most particles of a global initialisation (count). The count is the density times the
    # free area, at least max_particles; it stays the KLD bound until the KLD count first
    # falls below max_particles (the cloud has gathered), then max_particles is.
    global_max_particles: int = Field(100_000, ge=1)
    # The filter counts as lost while its fit drop 1 - w_fast / w_slow exceeds this: the
    # recent scans fit 30 % worse than the long-term level (unmapped obstacles and people
    # stay below it, a kidnapping passes it within about a metre). While lost, the KLD bound
    # is the global count, so the random particles cover the map as densely as a global
    # initialisation (dimensionless).
    lost_fit_drop: float = Field(0.3, gt=0.0, le=1.0)
    # Seed of the filter's random numbers (same seed, same inputs: same particles).
    seed: int = 0

    # --- laser model ----------------------------------------------------------------------
    # "likelihood_field" (endpoint model, fast) or "beam" (ray casting).
    laser_model_type: Literal["likelihood_field", "beam"] = "likelihood_field"
    # Beams used per scan, evenly subsampled as nav2 does (count).
    max_beams: int = Field(60, ge=2)
    # Mixture weight of the Gaussian hit component (dimensionless).
    z_hit: float = Field(0.5, ge=0.0)
    # Mixture weight of the short-reading exponential (beam model only; dimensionless).
    z_short: float = Field(0.05, ge=0.0)
    # Mixture weight of max-range readings (beam model only; dimensionless).
    z_max: float = Field(0.05, ge=0.0)
    # Mixture weight of uniformly random readings (dimensionless).
    z_rand: float = Field(0.5, ge=0.0)
    # Standard deviation of the hit Gaussian (m).
    sigma_hit: float = Field(0.2, gt=0.0)
    # Rate of the short-reading exponential (1/m).
    lambda_short: float = Field(0.1, gt=0.0)
    # Distance to the nearest obstacle beyond which the likelihood field is flat (m).
    laser_likelihood_max_dist: float = Field(2.0, gt=0.0)
    # The hit field on unknown cells (dimensionless, 0..1; None: from the distance to the
    # nearest occupied cell, as nav2).
    unknown_cell_hit: float | None = Field(None, ge=0.0, le=1.0)
    # Longest range used (m); <= 0: the scan's own range_max.
    laser_max_range: float = 100.0
    # Shortest range used (m); <= 0: the scan's own range_min. Shorter readings count as
    # max-range readings, as nav2 does.
    laser_min_range: float = -1.0

    # --- motion model ---------------------------------------------------------------------
    # "differential" (Thrun's odometry model), "omnidirectional" (nav2's), "ackermann" (ours:
    # bicycle arcs).
    robot_model_type: Literal["differential", "omnidirectional", "ackermann"] = "differential"
    # Rotation noise from rotation (rad²/rad²); Ackermann: curvature noise from curvature.
    alpha1: float = Field(0.2, ge=0.0)
    # Rotation noise from translation (rad²/m²); Ackermann: curvature noise (1/m²).
    alpha2: float = Field(0.2, ge=0.0)
    # Translation noise from translation (m²/m²).
    alpha3: float = Field(0.2, ge=0.0)
    # Translation noise from rotation (m²/rad²).
    alpha4: float = Field(0.2, ge=0.0)
    # Strafe noise from translation, omnidirectional model only (m²/m²).
    alpha5: float = Field(0.2, ge=0.0)
    # Distance between the axles of an Ackermann vehicle (m).
    wheelbase: float = Field(1.0, gt=0.0)
    # Largest steering angle of an Ackermann vehicle (rad): sampled curvatures are clamped to
    # tan(max_steering_angle) / wheelbase, or to the odometry's own curvature if larger.
    max_steering_angle: float = Field(0.7, gt=0.0, lt=math.pi / 2)

    # --- initial pose ---------------------------------------------------------------------
    # Standard deviations of set_pose's Gaussian when none is given (m, m, rad); nav2's
    # initial covariance 0.5², 0.5², (π/12)².
    initial_std: tuple[float, float, float] = (0.5, 0.5, 0.2618)

    @model_validator(mode="after")
    def _check(self) -> AmclOptions:
        if self.min_particles > self.max_particles:
            raise ValueError("min_particles must not exceed max_particles")
        if any(s < 0 for s in self.initial_std):
            raise ValueError("initial_std must not be negative")
        return self
