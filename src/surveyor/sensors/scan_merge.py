"""Multi-LiDAR merging: several LaserScans and/or PointClouds → one cloud or one scan.

Seed 002 §3.2.1 and §3.2.5: the shuttle's lidars were fused by IRA ``laserscan_multi_merger``
(scans → one scan) and a custom ``pcl_assembler`` (clouds transformed to a common frame with tf
and concatenated). Here each message is transformed with the transform tree at its own stamp:

* without ``fixed_frame``: ``target ← source`` at the message's stamp (what the ROS nodes do);
* with ``fixed_frame`` (e.g. ``odom``): ``target@stamp ← fixed ← source@message stamp``, so
  motion of the robot between the messages' stamps is compensated (tf2's "time travel").

The merged scan re-bins the merged points into beams of the target frame, nearest return per
beam (:mod:`surveyor.sensors.cloud_to_scan`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from surveyor.core.arrays import F64
from surveyor.core.errors import TransformError
from surveyor.core.messages import LaserScan, PointCloud
from surveyor.core.transform_tree import TransformTree
from surveyor.sensors.cloud_to_scan import VirtualScanOptions, points_to_ranges


@dataclass(slots=True)
class MergedCloud:
    cloud: PointCloud  # in the target frame; ``times`` relative to ``cloud.stamp``
    source: NDArray[np.int32]  # per point: index of its message in the input
    skipped: list[str] = field(default_factory=list)  # one line per message left out


@dataclass(slots=True)
class MergedScan:
    scan: LaserScan  # in the target frame
    source: NDArray[np.int32]  # per beam: index of the message of its return, -1 if none
    skipped: list[str] = field(default_factory=list)


@njit(cache=True)
def _transform_into(src, rot, trans, out, start):  # pragma: no cover - numba
    # One pass: rotate, translate and store (in the output's dtype); 2D points lie at z = 0.
    has_z = src.shape[1] >= 3
    for i in range(src.shape[0]):
        x = np.float64(src[i, 0])
        y = np.float64(src[i, 1])
        z = np.float64(src[i, 2]) if has_z else 0.0
        j = start + i
        out[j, 0] = rot[0, 0] * x + rot[0, 1] * y + rot[0, 2] * z + trans[0]
        out[j, 1] = rot[1, 0] * x + rot[1, 1] * y + rot[1, 2] * z + trans[1]
        out[j, 2] = rot[2, 0] * x + rot[2, 1] * y + rot[2, 2] * z + trans[2]


def _raw(msg: LaserScan | PointCloud) -> tuple[np.ndarray, np.ndarray | None, F64 | float]:
    """Points in the message's frame as stored (no copy for clouds), intensities, stamps."""
    if isinstance(msg, LaserScan):
        valid = msg.valid_mask()
        inten = None
        if msg.intensities is not None and len(msg.intensities) == len(msg.ranges):
            inten = np.asarray(msg.intensities)[valid]
        stamps: F64 | float = msg.stamp
        if msg.time_increment:
            stamps = msg.stamp + msg.time_increment * np.flatnonzero(valid)
        return msg.to_points(), inten, stamps
    pts = np.asarray(msg.points)
    if pts.dtype not in (np.float32, np.float64):
        pts = pts.astype(np.float64)
    if pts.ndim != 2:
        pts = pts.reshape(-1, 3)
    inten = None
    if msg.intensity is not None and len(msg.intensity) == len(pts):
        inten = np.asarray(msg.intensity)
    stamps = msg.stamp
    if msg.times is not None and len(msg.times) == len(pts):
        stamps = msg.stamp + np.asarray(msg.times, dtype=np.float64)
    return pts, inten, stamps


def _transform(
    tree: TransformTree,
    target: str,
    source: str,
    t_msg: float,
    t_out: float,
    fixed: str | None,
) -> F64:
    if fixed is None:
        return tree.lookup(target, source, t_msg)
    return tree.lookup(target, fixed, t_out) @ tree.lookup(fixed, source, t_msg)


@dataclass(slots=True)
class _Merged:
    stamp: float
    points: np.ndarray  # (N, 3) in the target frame
    intensity: np.ndarray | None  # float32, NaN for sources without intensities
    times: F64  # relative to ``stamp``
    source: NDArray[np.int32]
    skipped: list[str]


def _merge_points(
    messages: Sequence[LaserScan | PointCloud],
    tree: TransformTree,
    target_frame: str,
    stamp: float | None,
    fixed_frame: str | None,
    dtype: type,
) -> _Merged:
    t_out = stamp if stamp is not None else max((m.stamp for m in messages), default=0.0)
    used = []
    skipped: list[str] = []
    for k, msg in enumerate(messages):
        try:
            m = _transform(tree, target_frame, msg.frame_id, msg.stamp, t_out, fixed_frame)
        except TransformError as e:
            skipped.append(f"message {k} ({msg.frame_id} @ {msg.stamp:.6f}): {e}")
            continue
        used.append((k, m, *_raw(msg)))
    total = sum(len(u[2]) for u in used)
    points = np.empty((total, 3), dtype=dtype)
    times = np.empty(total)
    source = np.empty(total, dtype=np.int32)
    has_inten = any(u[3] is not None for u in used)
    # Sources without intensities read NaN, which an intensity filter then drops.
    intensity = np.full(total, np.nan, dtype=np.float32) if has_inten else None
    start = 0
    for k, m, pts, inten, stamps in used:
        end = start + len(pts)
        _transform_into(pts, np.ascontiguousarray(m[:3, :3]), m[:3, 3].copy(), points, start)
        times[start:end] = stamps
        source[start:end] = k
        if intensity is not None and inten is not None:
            intensity[start:end] = inten
        start = end
    times -= t_out
    return _Merged(t_out, points, intensity, times, source, skipped)


def merge_to_cloud(
    messages: Sequence[LaserScan | PointCloud],
    tree: TransformTree,
    target_frame: str,
    *,
    stamp: float | None = None,
    fixed_frame: str | None = None,
) -> MergedCloud:
    """All messages as one cloud in ``target_frame`` stamped ``stamp`` (default: the latest).

    A message whose transform cannot be looked up is left out and named in ``skipped``.
    """
    m = _merge_points(messages, tree, target_frame, stamp, fixed_frame, np.float32)
    cloud = PointCloud(m.stamp, target_frame, m.points, intensity=m.intensity, times=m.times)
    return MergedCloud(cloud, m.source, m.skipped)


def merge_to_scan(
    messages: Sequence[LaserScan | PointCloud],
    tree: TransformTree,
    target_frame: str,
    opt: VirtualScanOptions,
    *,
    stamp: float | None = None,
    fixed_frame: str | None = None,
) -> MergedScan:
    """All messages as one LaserScan of ``target_frame``: nearest return per beam.

    The height band of ``opt`` applies in the target frame (scans lie at their own z there).
    """
    m = _merge_points(messages, tree, target_frame, stamp, fixed_frame, np.float64)
    ranges, idx = points_to_ranges(m.points, opt)
    hit = idx >= 0
    beam_source = np.full(len(ranges), -1, dtype=np.int32)
    beam_source[hit] = m.source[idx[hit]]
    beam_inten = None
    if m.intensity is not None:
        beam_inten = np.full(len(ranges), np.nan, dtype=np.float32)
        beam_inten[hit] = m.intensity[idx[hit]]
    scan = LaserScan(
        stamp=m.stamp,
        frame_id=target_frame,
        angle_min=opt.angle_min,
        angle_increment=opt.angle_increment,
        ranges=ranges,
        range_min=opt.range_min,
        range_max=opt.range_max,
        intensities=beam_inten,
    )
    return MergedScan(scan, beam_source, m.skipped)
