"""BARN benchmark files besides the worlds: the reference paths (``path_N.npy``).

A path file is an int array ``(n, 2)`` of obstacle-grid cells ``(col, row)``; the BARN
challenge places them in the Gazebo world with ``x = col·0.15 − 0.075 − 4.5`` and
``y = row·0.15 + 0.075 + 5`` (its ``path_coord_to_gazebo_coord``: cells of one cylinder
diameter, the grid's corner 30 cells left of and 5 m ahead of the world origin).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.errors import InputError

CELL = 0.15  # m, one cylinder diameter: the pitch of the BARN obstacle grid
X_SHIFT = -CELL / 2 - 30 * CELL  # m, world x of column 0's centre is X_SHIFT
Y_SHIFT = CELL / 2 + 5.0  # m, world y of row 0's centre


def barn_cells_to_world(cells: F64) -> F64:
    """``(n, 2)`` grid cells ``(col, row)`` to world ``(x, y)`` metres."""
    c = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    return np.stack([c[:, 0] * CELL + X_SHIFT, c[:, 1] * CELL + Y_SHIFT], axis=1)


def read_barn_path(npy_file: str | Path) -> F64:
    """The reference path of a BARN world in world coordinates, ``(n, 2)`` metres."""
    p = Path(npy_file)
    try:
        cells = np.load(p, allow_pickle=False)
    except (OSError, EOFError) as e:
        raise InputError(str(p), f"cannot read as .npy: {e}") from None
    except (ValueError, zipfile.BadZipFile) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise InputError(str(p), f"not a numeric .npy array: {reason}") from None
    if not isinstance(cells, np.ndarray):
        raise InputError(str(p), "holds several arrays (.npz), not one path")
    if cells.ndim != 2 or cells.shape[1] != 2 or len(cells) == 0:
        raise InputError(str(p), f"shape {cells.shape}, expected (n, 2) grid cells (col, row)")
    if cells.dtype.kind not in "iuf":
        raise InputError(str(p), f"dtype {cells.dtype}, expected integer grid cells")
    if not np.isfinite(cells).all():
        raise InputError(str(p), "has non-finite cells")
    return barn_cells_to_world(cells)
