"""Array archives on disk (NumPy ``.npz``): written atomically, read without unpickling.

Used for the saved mapping state (``docs/state_format.md``). Writing goes to a temporary file in
the same folder, is flushed to disk (fsync) and renamed over the target, so a crash leaves the
old file or the new one, never half of one.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np

from surveyor.core.errors import InputError


def write_arrays(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, p)


def read_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """Every array of the archive; an InputError naming the file when it is not one."""
    p = Path(path)
    if not p.is_file():
        raise InputError(str(p), "no such file")
    try:
        with np.load(p, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise InputError(str(p), f"not a readable array archive ({e})") from None
