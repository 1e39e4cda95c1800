"""Simulated 3D sensors: a spinning multi-beam LiDAR and a tilted planar LiDAR.

Spinning LiDAR (VLP-16-like by default): ``rings`` beams evenly spread from ``elevation_min``
to ``elevation_max`` (ring 0 the lowest) fire together at each azimuth step; the head turns
counter-clockwise seen from above, starting straight behind (azimuth -180°), one turn per
sweep. Firing ``k`` of a sweep stamped ``t`` happens at ``t + k / (firings · rate)``: it is
cast from the sensor pose at that time, so a moving sensor's cloud is distorted exactly as a
real one is, and each point carries its time offset. Points are in the sensor frame at their
own time, in firing order (times non-decreasing), ring-major within a firing; rays with no
return (nothing within ``max_range``, or closer than ``min_range`` after noise) are left out.
With ``motion_distortion`` off every firing is cast from the stamp pose and the times are 0.

Tilted LiDAR: a planar scanner whose scan plane is pitched down by ``pitch`` (its frame is
base_link's axes turned about y), beams across ``fov`` centred ahead, each cast from the pose
at its own time (``time_increment`` apart: the mirror turns once per scan). No return is inf.

Noise: Gaussian range noise, one draw per ray whether it hits or not, so the random stream does
not depend on the scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F32, F64
from surveyor.sim.config3d import SpinningLidarConfig, TiltedLidarConfig
from surveyor.sim.raycast3d import cast_rays
from surveyor.sim.terrain_drive import TerrainMotion, rpy_matrices
from surveyor.sim.terrain_world import TerrainWorld


@dataclass(slots=True)
class Sweep:
    """One simulated rotation of the spinning LiDAR (times relative to the stamp)."""

    stamp: float  # true time of the first firing, seconds from the start of the run
    points: F32  # (N, 3) sensor frame at each point's time, noisy
    intensity: F32  # (N,) reflectivity x |cos incidence| scaled to 0..255
    ring: NDArray[np.uint16]  # (N,)
    times: F64  # (N,) offsets (s) from the stamp, non-decreasing
    labels: NDArray[np.uint8]  # (N,) 0 ground, 1 obstacle
    endpoints: F64  # (N, 3) noise-free hit points in the world frame


def cast_world(
    world: TerrainWorld, origins: F64, dirs: F64, max_range: float
) -> tuple[F64, NDArray[np.uint8], F64, F64]:
    """Ranges, labels, reflectivities and ``|cos incidence|`` of world-frame unit rays."""
    assert world.block_max is not None
    return cast_rays(  # type: ignore[no-any-return]
        np.ascontiguousarray(origins, dtype=np.float64),
        np.ascontiguousarray(dirs, dtype=np.float64),
        float(max_range),
        world.heights,
        world.block_max,
        float(world.x0),
        float(world.y0),
        float(world.resolution),
        float(world.ground_reflectivity),
        world.boxes,
        world.cylinders,
    )


def spinning_geometry(cfg: SpinningLidarConfig) -> tuple[F64, F64]:
    """``(unit directions (firings, rings, 3) in the sensor frame, firing offsets (s))``."""
    firings = int(round(360.0 / cfg.azimuth_step))
    az = -math.pi + np.radians(cfg.azimuth_step) * np.arange(firings)
    el = np.radians(np.linspace(cfg.elevation_min, cfg.elevation_max, cfg.rings))
    ce, se = np.cos(el)[None, :], np.sin(el)[None, :]
    d = np.stack(
        [
            ce * np.cos(az)[:, None],
            ce * np.sin(az)[:, None],
            np.broadcast_to(se, (firings, cfg.rings)),
        ],
        axis=-1,
    )
    return d, np.arange(firings) / (firings * cfg.rate)


def spinning_sweeps(
    world: TerrainWorld,
    motion: TerrainMotion,
    cfg: SpinningLidarConfig,
    stamps: F64,
    rng: np.random.Generator,
) -> list[Sweep]:
    """The sweeps starting at true times ``stamps`` (seconds from the start), cast in one call."""
    dirs, offsets = spinning_geometry(cfg)
    firings, rings = dirs.shape[:2]
    nb = len(stamps)
    fire_t = stamps[:, None] + (offsets if cfg.motion_distortion else 0 * offsets)[None, :]
    poses = motion.matrices_at(fire_t.reshape(-1), np.asarray(cfg.offset))
    world_dirs = np.matmul(np.tile(dirs, (nb, 1, 1)), np.swapaxes(poses[:, :3, :3], 1, 2))
    origins = np.repeat(poses[:, :3, 3], rings, axis=0)
    true_r, labels, refl, cosines = cast_world(
        world, origins, world_dirs.reshape(-1, 3), cfg.max_range
    )
    noisy = true_r + cfg.range_noise * rng.standard_normal(true_r.shape)
    ok = np.isfinite(true_r) & (noisy >= cfg.min_range) & (noisy < cfg.max_range)
    per = firings * rings
    local = np.tile(dirs.reshape(-1, 3), (nb, 1))
    ring = np.tile(np.arange(rings, dtype=np.uint16), firings)
    times = np.repeat(offsets if cfg.motion_distortion else 0 * offsets, rings)
    inten = np.clip(255.0 * refl * cosines, 0.0, 255.0).astype(np.float32)
    out = []
    for b in range(nb):  # per sweep, not per ray: slicing the batch
        sl = slice(b * per, (b + 1) * per)
        m = ok[sl]
        r_true = true_r[sl][m]
        out.append(
            Sweep(
                stamp=float(stamps[b]),
                points=(local[sl][m] * noisy[sl][m, None]).astype(np.float32),
                intensity=inten[sl][m],
                ring=ring[m],
                times=times[m],
                labels=labels[sl][m],
                endpoints=origins[sl][m] + world_dirs.reshape(-1, 3)[sl][m] * r_true[:, None],
            )
        )
    return out


def tilted_geometry(cfg: TiltedLidarConfig) -> tuple[F64, F64, F64]:
    """``(beam angles (rad), unit directions in base_link axes (B, 3), beam offsets (s))``."""
    step = math.radians(cfg.angle_step)
    beams = int(math.floor(cfg.fov / cfg.angle_step + 1e-9)) + 1
    ang = -math.radians(cfg.fov) / 2 + step * np.arange(beams)
    plane = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(beams)])
    mount = tilted_rotation(cfg)
    offsets = np.arange(beams) * (step / (2 * math.pi)) / cfg.rate
    return ang, plane @ mount.T, offsets


def tilted_rotation(cfg: TiltedLidarConfig) -> F64:
    """Rotation of the tilted LiDAR frame in base_link (pitched down about y)."""
    return rpy_matrices(np.array([[0.0, math.radians(cfg.pitch), 0.0]]))[0]


def tilted_ranges(
    world: TerrainWorld,
    motion: TerrainMotion,
    cfg: TiltedLidarConfig,
    stamps: F64,
    rng: np.random.Generator,
) -> F32:
    """Ranges ``(len(stamps), beams)`` as the scanner reports them (inf: no return)."""
    _, dirs, offsets = tilted_geometry(cfg)
    nb, beams = len(stamps), len(offsets)
    times = (stamps[:, None] + offsets[None, :]).reshape(-1)
    poses = motion.matrices_at(times, np.asarray(cfg.offset))
    world_dirs = np.einsum("nij,nj->ni", poses[:, :3, :3], np.tile(dirs, (nb, 1)))
    true_r, _, _, _ = cast_world(world, poses[:, :3, 3], world_dirs, cfg.max_range)
    noisy = true_r + cfg.range_noise * rng.standard_normal(true_r.shape)
    ok = np.isfinite(true_r) & (noisy >= cfg.min_range) & (noisy < cfg.max_range)
    return np.where(ok, noisy, np.inf).astype(np.float32).reshape(nb, beams)
