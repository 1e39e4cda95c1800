"""Options of the 3D LiDAR odometry. Sizes left ``None`` are derived from ``max_range``."""

from __future__ import annotations

from typing import Self

from pydantic import BaseModel, ConfigDict, Field, model_validator


class LidarOdometryOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    max_range: float = Field(
        100.0,
        gt=0.0,
        description="Points farther than this from the sensor (m) are dropped. It also sets the "
        "scale of the map: the voxel size and the map radius derive from it.",
    )
    min_range: float = Field(
        0.0,
        ge=0.0,
        description="Points nearer than this (m) are dropped: returns from the vehicle itself.",
    )
    deskew: bool = Field(
        True,
        description="Correct each point for the motion during the sweep when per-point times are "
        "given (constant velocity over the sweep).",
    )
    voxel_size: float | None = Field(
        None,
        gt=0.0,
        description="Voxel edge of the local map (m); None: max_range / 100, so a sensor that "
        "sees far gets a coarser map and keeps a similar point count.",
    )
    frame_voxel_factor: float = Field(
        0.5,
        gt=0.0,
        description="The frame added to the map is downsampled at this times voxel_size: "
        "finer than the map voxel so a voxel collects several real points.",
    )
    source_voxel_factor: float = Field(
        1.5,
        gt=0.0,
        description="The points registered are downsampled at this times voxel_size: coarser "
        "than the map, about one point per voxel, which keeps ICP cheap and its pairs apart.",
    )
    max_points_per_voxel: int = Field(
        20,
        ge=1,
        description="Most points a map voxel keeps; later points of a full voxel are dropped.",
    )
    map_radius: float | None = Field(
        None,
        gt=0.0,
        description="Map voxels farther than this (m) from the sensor are removed; None: "
        "max_range, the farthest the next frame can see.",
    )
    max_iterations: int = Field(500, ge=1, description="Most ICP iterations per frame.")
    convergence: float = Field(
        1e-4,
        gt=0.0,
        description="ICP stops when the norm of a pose increment (m and rad mixed) is below this.",
    )
    initial_threshold: float = Field(
        2.0,
        gt=0.0,
        description="Correspondence threshold σ (m) before any frame has moved enough to "
        "estimate it: generous, since the first motions are unknown.",
    )
    min_motion: float = Field(
        0.1,
        ge=0.0,
        description="A frame's deviation from the prediction (m, translation plus rotation "
        "reach at max_range) updates σ only when larger than this, as KISS-ICP: the many "
        "near-perfect predictions of smooth driving would otherwise shrink σ below the noise.",
    )
    fixed_threshold: float | None = Field(
        None,
        gt=0.0,
        description="Use this σ (m) instead of the adaptive one (None: adaptive).",
    )
    correspondence_factor: float = Field(
        3.0,
        gt=0.0,
        description="Pairs farther apart than this times σ are not formed (3σ: the bulk of a "
        "Gaussian's mass).",
    )
    kernel_factor: float = Field(
        1.0,
        gt=0.0,
        description="Scale c of the Geman-McClure kernel as a fraction of σ (KISS-ICP: σ); "
        "smaller trusts only the closest pairs and makes each frame's pose noisier.",
    )

    recovery_inliers: float = Field(
        0.75,
        ge=0.0,
        le=1.0,
        description="When fewer than this fraction of the registered points find a pair, the "
        "prediction was likely far off (a sudden turn): ICP runs again from a threshold of "
        "initial_threshold, then refines at σ, and the result pairing more points is kept. "
        "0 never retries (KISS-ICP's behaviour); on KITTI over 95 % pair up.",
    )

    @model_validator(mode="after")
    def _check_ranges(self) -> Self:
        if self.min_range >= self.max_range:
            raise ValueError(f"min_range {self.min_range} must be below max_range {self.max_range}")
        return self

    @property
    def voxel(self) -> float:
        """The map voxel edge (m), derived when it was not given."""
        return self.max_range / 100.0 if self.voxel_size is None else self.voxel_size

    @property
    def radius(self) -> float:
        """The map radius (m), derived when it was not given."""
        return self.max_range if self.map_radius is None else self.map_radius
