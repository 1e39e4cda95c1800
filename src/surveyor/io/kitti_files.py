"""KITTI odometry files: velodyne ``.bin`` sweeps, a sequence folder, poses and calibration.

A ``.bin`` is float32 records ``x y z reflectance`` in the velodyne frame. A sequence folder
holds the sweeps (``velodyne/*.bin`` or ``*.bin`` in the folder itself, sorted by name), an
optional ``times.txt`` (one stamp in seconds per sweep), an optional poses file (one 3x4
row-major matrix per line: the pose of camera 0 in the first camera-0 frame) and an optional
``calib.txt`` whose ``Tr:`` line is the velodyne → camera-0 transform. Velodyne poses in the
first velodyne frame are ``Tr⁻¹ · P · Tr``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from surveyor.core.errors import InputError
from surveyor.io.point_files import PointData, read_bytes
from surveyor.io.tum import read_kitti

F64 = NDArray[np.float64]


def read_kitti_bin(path: str | Path) -> PointData:
    """One KITTI sweep: points (N, 3) float32 and ``fields["intensity"]`` (N,) float32."""
    p = Path(path)
    raw = read_bytes(p)
    if len(raw) % 16:
        raise InputError(str(p), f"size {len(raw)} is not a multiple of 16 (float32 x y z i)")
    rec = np.frombuffer(raw, dtype="<f4").reshape(-1, 4)
    return PointData(rec[:, :3].copy(), {"intensity": rec[:, 3].copy()})


def _numbers(path: Path, line: str, lineno: int, count: int) -> F64:
    try:
        values = np.array([float(t) for t in line.split()], dtype=np.float64)
    except ValueError:
        raise InputError(str(path), "not a number", lineno) from None
    if values.size != count:
        raise InputError(str(path), f"{values.size} numbers, expected {count}", lineno)
    return values


def _to_4x4(rows: F64) -> F64:
    out = np.tile(np.eye(4), (rows.shape[0], 1, 1))
    out[:, :3, :] = rows.reshape(-1, 3, 4)
    return out


def read_kitti_poses(path: str | Path) -> F64:
    """A KITTI poses file: (M, 4, 4) homogeneous matrices, one per non-empty line (the
    project's KITTI trajectory reader, :func:`surveyor.io.tum.read_kitti`, strict: a bad row
    is an error here, since a sequence's poses pair with its sweeps by line)."""
    return read_kitti(path, strict=True).matrices()


def read_kitti_calib(path: str | Path, key: str = "Tr") -> F64:
    """The 4x4 matrix of the ``key:`` line of a KITTI calibration file (``Tr``: velo → cam0)."""
    p = Path(path)
    text = read_bytes(p).decode("utf-8", errors="replace")
    for i, line in enumerate(text.splitlines()):
        name, sep, rest = line.partition(":")
        if sep and name.strip() == key:
            return _to_4x4(_numbers(p, rest, i + 1, 12).reshape(1, 12))[0]
    raise InputError(str(p), f"no {key!r} line")


def read_kitti_times(path: str | Path) -> F64:
    p = Path(path)
    text = read_bytes(p).decode("utf-8", errors="replace")
    lines = [(i + 1, t) for i, t in enumerate(text.splitlines()) if t.strip()]
    return np.array([_numbers(p, t, i, 1)[0] for i, t in lines], dtype=np.float64)


@dataclass(slots=True)
class KittiSequence:
    """A KITTI sequence folder; sweeps are read on demand with :meth:`read`."""

    folder: Path
    scans: list[Path]
    times: F64 | None = None  # (M,) seconds
    poses_cam: F64 | None = None  # (M, 4, 4) camera-0 poses as in the poses file
    tr_velo_to_cam: F64 | None = None  # (4, 4)

    def __len__(self) -> int:
        return len(self.scans)

    def read(self, index: int) -> PointData:
        return read_kitti_bin(self.scans[index])

    def velodyne_poses(self) -> F64 | None:
        """(M, 4, 4) velodyne poses in the first velodyne frame, if poses and ``Tr`` are known."""
        if self.poses_cam is None or self.tr_velo_to_cam is None:
            return None
        tr = self.tr_velo_to_cam
        return np.linalg.inv(tr) @ self.poses_cam @ tr


def _check_count(path: Path, what: str, n: int, scans: int) -> None:
    if n != scans:
        raise InputError(str(path), f"{n} {what} for {scans} sweeps")


def read_kitti_sequence(
    folder: str | Path, poses: str | Path | None = None, calib: str | Path | None = None
) -> KittiSequence:
    """The sweeps of ``folder`` (or ``folder/velodyne``) with its times, poses and calibration.

    ``poses`` and ``calib`` default to ``poses.txt`` and ``calib.txt`` in the folder when they
    exist; ``times.txt`` is read when present. Counts that differ from the sweeps' raise.
    """
    root = Path(folder)
    if not root.is_dir():
        raise InputError(str(root), "not a folder")
    scan_dir = root / "velodyne" if (root / "velodyne").is_dir() else root
    scans = sorted(scan_dir.glob("*.bin"))
    if not scans:
        raise InputError(str(scan_dir), "no *.bin sweeps")
    seq = KittiSequence(root, scans)
    if (root / "times.txt").is_file():
        seq.times = read_kitti_times(root / "times.txt")
        _check_count(root / "times.txt", "stamps", len(seq.times), len(scans))
    pose_path = Path(poses) if poses is not None else root / "poses.txt"
    if poses is not None or pose_path.is_file():
        seq.poses_cam = read_kitti_poses(pose_path)
        _check_count(pose_path, "poses", len(seq.poses_cam), len(scans))
    calib_path = Path(calib) if calib is not None else root / "calib.txt"
    if calib is not None or calib_path.is_file():
        seq.tr_velo_to_cam = read_kitti_calib(calib_path)
    return seq
