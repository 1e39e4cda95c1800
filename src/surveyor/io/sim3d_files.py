"""The 3D simulator's truth files beside its log: per-point labels and true occupancy.

``labels.npz``: ``stamps`` (K,) float64, the header stamps of the ``/points`` messages in
log order, and ``sweep_000000`` ... ``sweep_{K-1:06d}``, the uint8 label of each point of that
message in point order (0 ground, 1 obstacle). Sweep ``k`` is the k-th ``/points`` message.

``occupancy.npz``: ``resolution`` (m), ``keys`` (M, 3) int64, the voxels the world's solid
surfaces pass through, ``observed_keys`` (M', 3) int64, the voxels holding a noise-free
``/points`` ray endpoint, with key = ``floor(coordinate / resolution)`` in the world (map)
frame; ``bounds`` (2, 3) the region ``keys`` covers (min corner, max corner).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F64, I64
from surveyor.core.errors import InputError


def write_labels(path: str | Path, stamps: F64, labels: Sequence[NDArray[np.uint8]]) -> None:
    if len(stamps) != len(labels):
        raise ValueError(f"{len(stamps)} stamps for {len(labels)} label arrays")
    arrays = {f"sweep_{k:06d}": np.asarray(a, dtype=np.uint8) for k, a in enumerate(labels)}
    np.savez_compressed(Path(path), stamps=np.asarray(stamps, dtype=np.float64), **arrays)


def read_labels(path: str | Path) -> tuple[F64, list[NDArray[np.uint8]]]:
    """``(stamps, labels)`` as :func:`write_labels` wrote them."""
    try:
        with np.load(Path(path)) as f:
            stamps = np.asarray(f["stamps"], dtype=np.float64)
            labels = [np.asarray(f[f"sweep_{k:06d}"]) for k in range(len(stamps))]
    except (OSError, KeyError, ValueError) as e:
        raise InputError(str(path), f"not a labels file: {e}") from None
    return stamps, labels


@dataclass(frozen=True, slots=True)
class TrueOccupancy:
    resolution: float
    keys: I64  # (M, 3) surface voxels
    observed_keys: I64  # (M', 3) voxels hit by a noise-free ray
    bounds: F64  # (2, 3)


def write_occupancy(path: str | Path, occupancy: TrueOccupancy) -> None:
    np.savez_compressed(
        Path(path),
        resolution=np.float64(occupancy.resolution),
        keys=np.asarray(occupancy.keys, dtype=np.int64).reshape(-1, 3),
        observed_keys=np.asarray(occupancy.observed_keys, dtype=np.int64).reshape(-1, 3),
        bounds=np.asarray(occupancy.bounds, dtype=np.float64).reshape(2, 3),
    )


def read_occupancy(path: str | Path) -> TrueOccupancy:
    try:
        with np.load(Path(path)) as f:
            return TrueOccupancy(
                resolution=float(f["resolution"]),
                keys=np.asarray(f["keys"], dtype=np.int64),
                observed_keys=np.asarray(f["observed_keys"], dtype=np.int64),
                bounds=np.asarray(f["bounds"], dtype=np.float64),
            )
    except (OSError, KeyError, ValueError) as e:
        raise InputError(str(path), f"not an occupancy file: {e}") from None
