"""Configuration of the 3D mapping job (``surveyor map3d``): input, LiDAR odometry, ground
removal, the occupancy octree and how scans become the terrain map. The shipped
``configs/map3d.yaml`` holds these defaults with a comment per option."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from surveyor.mapping3d.lidar_odometry_options import LidarOdometryOptions
from surveyor.mapping3d.octree_options import OctreeOptions
from surveyor.sensors.ground_removal import GroundRemovalOptions


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Map3dInput(_Section):
    cloud_topic: str | None = Field(
        None, description="PointCloud2 topic to map; None: the log's first PointCloud2 topic."
    )
    imu_topic: str | None = Field(
        None, description="Imu topic for the rotation prior; None: the log's first Imu topic."
    )
    use_imu: bool = Field(
        True,
        description="Use the IMU's gyro as the rotation between scans when the log has one "
        "(without it the odometry predicts with constant velocity).",
    )


class TerrainOptions(_Section):
    insert_max_range: float = Field(
        40.0,
        description="m: rays longer than this are inserted as free space up to this range only "
        "(their endpoint is not marked); ≤ 0: no limit. Far rays cost the most cells and are "
        "the least accurate.",
    )
    ground_guard_max: float = Field(
        3.0,
        ge=0.0,
        description="m: the longest stretch before a ground point its free-space ray leaves "
        "uncleared (the ray skims the ground there; see TerrainMapper._ray_ends); 0: clear "
        "every ray to its endpoint, as OctoMap.",
    )
    cloud_voxel: float = Field(
        0.05, gt=0.0, description="m: the accumulated cloud (cloud.ply) keeps one point per voxel."
    )
    prune_every: int = Field(
        100,
        ge=0,
        description="Prune the octree (merge 8 equal children into one leaf, as OctoMap) every "
        "this many scans, so free space stays coarse in memory; 0: only before writing.",
    )
    max_pose_gap: float = Field(
        0.5,
        gt=0.0,
        description="s: with given poses, a scan between two poses further apart than this has "
        "no pose (skipped, counted) rather than a guessed one.",
    )


class GroundOptions(_Section):
    enabled: bool = Field(
        True,
        description="Mark the ground points of every scan (cloud.ply's ground flag, the 2D "
        "projection of the rest).",
    )
    removal: GroundRemovalOptions = Field(
        default_factory=GroundRemovalOptions, description="How ground points are found."
    )


class Scan2dOptions(_Section):
    enabled: bool = Field(
        True,
        description="Write scan2d.mcap: every scan's non-ground points as a LaserScan (/scan) "
        "in a level frame at the sensor, for the 2D stack (surveyor map DIR/scan2d.mcap).",
    )
    z_min: float = Field(
        -1.5, description="m below the sensor: lower end of the height band projected."
    )
    z_max: float = Field(
        0.5, description="m above the sensor: upper end of the height band projected."
    )
    angle_increment_deg: float = Field(
        0.25, gt=0.0, description="Angle between the virtual scan's beams (deg)."
    )
    range_max: float = Field(40.0, gt=0.0, description="m: farther points are left out.")


class Map3dConfig(_Section):
    input: Map3dInput = Field(default_factory=Map3dInput)
    odometry: LidarOdometryOptions = Field(default_factory=LidarOdometryOptions)
    ground: GroundOptions = Field(default_factory=GroundOptions)
    octree: OctreeOptions = Field(default_factory=OctreeOptions)
    terrain: TerrainOptions = Field(default_factory=TerrainOptions)
    scan2d: Scan2dOptions = Field(default_factory=Scan2dOptions)
