"""Patchwork++ (``pypatchworkpp``, optional) on the same clouds: a reference for the benchmark.

The package is imported when the function is called, not with this module; without it a
:class:`~surveyor.core.errors.MissingDependencyError` says how to install it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.c_stdout import silenced_c_stdout
from surveyor.core.errors import MissingDependencyError
from surveyor.sensors.ground_level import finite_rows

Mask = NDArray[np.bool_]


class PatchworkOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sensor_height: float = Field(1.73, gt=0.0, description="Sensor height above ground (m).")
    min_range: float = Field(
        0.5, ge=0.0, description="Points nearer (m, horizontal) are left out by Patchwork++."
    )  # fmt: skip
    max_range: float = Field(100.0, gt=0.0, description="Points farther (m) are left out.")
    reflected_noise_removal: bool = Field(
        False, description="Patchwork++'s RNR (needs real intensities; off for simulated ones)."
    )  # fmt: skip


def _module() -> Any:
    try:
        import pypatchworkpp  # type: ignore[import-not-found]
    except ImportError:
        raise MissingDependencyError(
            "pypatchworkpp is not installed (pip install pypatchworkpp, or the three_d extra)"
        ) from None
    return pypatchworkpp


def patchwork_ground(
    points: NDArray[np.floating],
    intensity: NDArray[np.floating] | None = None,
    opt: PatchworkOptions | None = None,
) -> Mask:
    """(N,) True for the points Patchwork++ calls ground; NaN/inf rows False."""
    opt = opt or PatchworkOptions()
    pw = _module()
    finite = finite_rows(points)
    out = np.zeros(len(finite), dtype=bool)
    if not finite.any():
        return out
    prm = pw.Parameters()
    prm.sensor_height = opt.sensor_height
    prm.min_range = opt.min_range
    prm.max_range = opt.max_range
    prm.enable_RNR = opt.reflected_noise_removal
    prm.verbose = False
    cloud = np.zeros((int(finite.sum()), 4), dtype=np.float32)
    cloud[:, :3] = np.asarray(points)[finite, :3]
    if intensity is not None:
        cloud[:, 3] = np.asarray(intensity)[finite]
    with silenced_c_stdout():  # its constructor writes a line to the C++ stdout
        est = pw.patchworkpp(prm)
    est.estimateGround(cloud)
    idx = np.asarray(est.getGroundIndices(), dtype=np.int64).reshape(-1)
    ground = np.zeros(len(cloud), dtype=bool)
    ground[idx] = True
    out[finite] = ground
    return out
