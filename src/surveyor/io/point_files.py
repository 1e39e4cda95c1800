"""Point files: one container for what a point file holds, and a reader chosen by extension.

``PointData.points`` is (N, 3) x y z, float32 unless the file stores doubles (then float64);
every other per-point property is in ``fields`` under its file name, with the file's dtype
((N,) or (N, count) for multi-count PCD fields). NaN points are returned as they are: the caller
filters. Formats: KITTI ``.bin`` (:mod:`surveyor.io.kitti_files`), PLY
(:mod:`surveyor.io.ply_files`) and PCD (:mod:`surveyor.io.pcd_files`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from surveyor.core.errors import InputError


@dataclass(slots=True)
class PointData:
    """The points of one file and their other per-point properties."""

    points: NDArray[np.floating]  # (N, 3)
    fields: dict[str, NDArray[np.generic]] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @property
    def intensity(self) -> NDArray[np.float32] | None:
        """The intensity channel as float32 when the file has one under a usual name."""
        for name in ("intensity", "scalar_intensity", "reflectance", "i"):
            if name in self.fields and self.fields[name].ndim == 1:
                return self.fields[name].astype(np.float32)
        return None


def checked_fields(
    points: NDArray[np.floating], fields: dict[str, NDArray[np.generic]] | None
) -> tuple[NDArray[np.float32], dict[str, NDArray[np.generic]]]:
    """``points`` as (N, 3) float32 and ``fields`` with one row per point, for the writers."""
    p = np.asarray(points, dtype=np.float32)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got shape {p.shape}")
    out: dict[str, NDArray[np.generic]] = {}
    for name, values in (fields or {}).items():
        v = np.asarray(values)
        if v.ndim not in (1, 2) or v.shape[0] != p.shape[0]:
            raise ValueError(f"field {name!r} has shape {v.shape}, expected ({p.shape[0]}, ...)")
        if name in ("x", "y", "z") or not name.isidentifier():
            raise ValueError(f"field name {name!r} is reserved or not a plain name")
        out[name] = v
    return p, out


def read_points(path: str | Path) -> PointData:
    """Read a ``.bin`` (KITTI), ``.ply`` or ``.pcd`` file by its extension."""
    from surveyor.io.kitti_files import read_kitti_bin
    from surveyor.io.pcd_files import read_pcd
    from surveyor.io.ply_files import read_ply

    p = Path(path)
    readers = {".bin": read_kitti_bin, ".ply": read_ply, ".pcd": read_pcd}
    reader = readers.get(p.suffix.lower())
    if reader is None:
        raise InputError(str(p), f"unknown point file extension {p.suffix!r} (.bin, .ply, .pcd)")
    return reader(p)


def read_bytes(path: Path) -> bytes:
    """The file's bytes, or an InputError naming it."""
    try:
        return path.read_bytes()
    except OSError as e:
        raise InputError(str(path), f"cannot read: {e.strerror or e}") from None
