"""Wheel geometry and encoder calibration shared by the differential-drive and Ackermann models.

Defaults match the simulator's robot (``sim/config.py``: ``RobotConfig`` wheel radius 0.1 m,
track width 0.5 m, wheelbase 1.0 m; ``OdometryConfig`` 2048 ticks per revolution), so a
simulated log integrates without configuration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Protocol

from pydantic import BaseModel, ConfigDict, Field


class _RobotGeometry(Protocol):
    wheel_radius: float
    track_width: float
    wheelbase: float


class _EncoderConfig(Protocol):
    ticks_per_rev: int


class WheelParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    wheel_radius: float = Field(0.1, gt=0, description="m")
    half_track: float = Field(0.25, gt=0, description="m, half the distance between the wheels")
    ticks_per_rev: int = Field(2048, ge=1, description="encoder counts per wheel revolution")
    wheelbase: float = Field(1.0, gt=0, description="m, rear axle to front axle (Ackermann)")
    left_scale: float = Field(1.0, gt=0, description="calibration factor on the left travel")
    right_scale: float = Field(1.0, gt=0, description="calibration factor on the right travel")
    ticks_wrap: int | None = Field(
        None, ge=2, description="modulus of the encoder counter (e.g. 65536), None: never wraps"
    )

    @property
    def metres_per_tick(self) -> float:
        return 2.0 * math.pi * self.wheel_radius / self.ticks_per_rev

    @property
    def track_width(self) -> float:
        return 2.0 * self.half_track

    @classmethod
    def for_sim(cls, robot: _RobotGeometry, encoder: _EncoderConfig | None = None) -> WheelParams:
        """Nominal parameters of a simulator ``RobotConfig`` (+ ``OdometryConfig`` for ticks).

        Duck-typed so this layer does not import ``sim``.
        """
        return cls(
            wheel_radius=robot.wheel_radius,
            half_track=robot.track_width / 2.0,
            wheelbase=robot.wheelbase,
            ticks_per_rev=encoder.ticks_per_rev if encoder is not None else 2048,
        )

    @classmethod
    def from_geometry(cls, geometry: Mapping[str, float]) -> WheelParams:
        """From a reader's ``wheel_geometry`` (``wheel_radius``, ``half_axle``,
        ``ticks_per_rev``), as the rover reader publishes it."""
        return cls(
            wheel_radius=geometry["wheel_radius"],
            half_track=geometry["half_axle"],
            ticks_per_rev=int(geometry["ticks_per_rev"]),
        )

    @classmethod
    def of_reader(cls, reader: object) -> WheelParams:
        """The robot the reader knows (``wheel_geometry``), else the simulator's defaults."""
        geometry = getattr(reader, "wheel_geometry", None)
        return cls.from_geometry(geometry) if geometry else cls()

    @classmethod
    def rover(cls) -> WheelParams:
        """BreezySLAM's rover (``io.rover_dat.ROVER_WHEELS``: 2000 ticks/rev, r 0.077 m)."""
        from surveyor.io.rover_dat import ROVER_WHEELS

        return cls.from_geometry(ROVER_WHEELS)
