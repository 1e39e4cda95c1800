"""The inflation layer: costs that decay with the distance to the nearest obstacle (Nav2's).

With ``d`` the distance between a cell's centre and the nearest ``LETHAL`` cell's centre:

- ``d = 0``: ``LETHAL`` (the obstacle itself);
- ``d ≤ inscribed_radius``: ``INSCRIBED`` (the robot centred there overlaps the obstacle);
- ``d ≤ inflation_radius``: ``⌊(INSCRIBED − 1) · exp(−cost_scaling_factor · (d −
  inscribed_radius))⌋``, so planners keep away from obstacles when they can;
- beyond: unchanged.

Each cell keeps the larger of its own cost and the inflated one. ``NO_INFORMATION`` cells are
never obstacles; what inflation writes into them is an option (``unknown_cells``).

The distances are an exact Euclidean distance transform truncated at the inflation radius: a
numba kernel (a column sweep, then the lower envelope of parabolas along each row, as
Felzenszwalb & Huttenlocher), several times faster than ``scipy.ndimage.distance_transform_edt``
on large maps; ``method="scipy"`` uses scipy's (the two agree cell for cell).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field
from scipy import ndimage

from surveyor.core.errors import ConfigError
from surveyor.navigation.costmap import FREE, INSCRIBED, LETHAL, NO_INFORMATION, U8, Costmap

_UNKNOWN_MODES = {"keep": 0, "inscribed": 1, "inflate": 2}


class InflationOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    # distance from an obstacle (m) up to which cells get an inflated cost
    inflation_radius: float = Field(0.55, ge=0.0, allow_inf_nan=False)
    # how fast the cost decays beyond the inscribed radius (1/m); larger keeps paths closer
    cost_scaling_factor: float = Field(10.0, ge=0.0, allow_inf_nan=False)
    # what an unknown (NO_INFORMATION) cell becomes near an obstacle: "keep" leaves it
    # unknown; "inscribed" takes INSCRIBED when within the inscribed radius (Nav2's default);
    # "inflate" takes any inflated cost above FREE (Nav2's inflate_unknown)
    unknown_cells: Literal["keep", "inscribed", "inflate"] = "keep"
    # distance transform: the truncated numba kernel, or scipy's (same result, slower)
    method: Literal["numba", "scipy"] = "numba"


def cost_lookup(
    resolution: float, inscribed_radius: float, options: InflationOptions
) -> np.ndarray:
    """Inflated cost ``uint8`` indexed by the squared distance in cells, up to the inflation
    radius; index ``len - 1`` (and anything beyond) is out of reach (``FREE``)."""
    reach = int(np.floor(options.inflation_radius / resolution + 1e-9))
    d2 = np.arange((reach + 1) ** 2 + 1)
    d = np.sqrt(d2) * resolution
    factor = np.exp(-options.cost_scaling_factor * (d - inscribed_radius))
    lut = np.floor((INSCRIBED - 1) * factor).astype(np.int64)
    lut[d > options.inflation_radius + 1e-9] = FREE
    lut[d <= inscribed_radius + 1e-9] = INSCRIBED
    lut[0] = LETHAL
    return np.clip(lut, FREE, LETHAL).astype(np.uint8)


@njit(cache=True)
def _column_distances(lethal: np.ndarray, cap: int) -> np.ndarray:
    """Per column, the cell distance to the nearest lethal cell in that column, at most
    ``cap`` (swept row by row so the inner loops stay contiguous)."""
    h, w = lethal.shape
    g = np.empty((h, w), np.int32)
    for ix in range(w):
        g[0, ix] = 0 if lethal[0, ix] else cap
    for iy in range(1, h):
        for ix in range(w):
            g[iy, ix] = 0 if lethal[iy, ix] else min(g[iy - 1, ix] + 1, cap)
    for iy in range(h - 2, -1, -1):
        for ix in range(w):
            g[iy, ix] = min(g[iy, ix], g[iy + 1, ix] + 1)
    return g


@njit(cache=True)
def _squared_distances(lethal: np.ndarray, cap: int) -> np.ndarray:
    """Squared cell distance to the nearest lethal cell; exact where it is below ``cap²``,
    at least ``cap²`` elsewhere."""
    g = _column_distances(lethal, cap)
    h, w = g.shape
    out = np.empty((h, w), np.int32)
    v = np.empty(w, np.int64)
    z = np.empty(w + 1, np.float64)
    f = np.empty(w, np.int64)
    for iy in range(h):
        near = False
        for ix in range(w):
            f[ix] = g[iy, ix] * g[iy, ix]
            near |= g[iy, ix] < cap
        if not near:  # no obstacle within reach of this row: nothing to envelope
            out[iy, :] = cap * cap
            continue
        # lower envelope of the parabolas (x − q)² + f[q]
        k = 0
        v[0] = 0
        z[0] = -np.inf
        z[1] = np.inf
        for q in range(1, w):
            # z[0] = -inf: the envelope never loses its first piece, so k stays >= 0
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
            while s <= z[k]:
                k -= 1
                s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
            k += 1
            v[k] = q
            z[k] = s
            z[k + 1] = np.inf
        k = 0
        for x in range(w):
            while z[k + 1] < x:
                k += 1
            dx = x - v[k]
            out[iy, x] = dx * dx + f[v[k]]
    return out


@njit(cache=True)
def _apply(costs: U8, d2: np.ndarray, lut: U8, unknown_mode: int) -> U8:
    h, w = costs.shape
    top = len(lut) - 1
    out = np.empty((h, w), np.uint8)
    for iy in range(h):
        for ix in range(w):
            old = costs[iy, ix]
            c = lut[min(d2[iy, ix], top)]
            if old == NO_INFORMATION:
                if (unknown_mode == 1 and c >= INSCRIBED) or (unknown_mode == 2 and c > FREE):
                    out[iy, ix] = c
                else:
                    out[iy, ix] = old
            else:
                out[iy, ix] = max(old, c)
    return out


def inflate(
    costmap: Costmap, inscribed_radius: float, options: InflationOptions | None = None
) -> Costmap:
    """A new costmap: ``costmap`` inflated about its ``LETHAL`` cells for a robot whose
    inscribed radius (m) is ``inscribed_radius``."""
    opts = options or InflationOptions()
    if not (inscribed_radius >= 0 and np.isfinite(inscribed_radius)):
        raise ConfigError(f"inscribed radius must be >= 0, got {inscribed_radius}")
    lethal = costmap.costs == LETHAL
    if not lethal.any():
        return costmap.copy()
    lut = cost_lookup(costmap.resolution, inscribed_radius, opts)
    cap = int(np.floor(opts.inflation_radius / costmap.resolution + 1e-9)) + 1
    if opts.method == "scipy":
        d = ndimage.distance_transform_edt(~lethal)
        d2 = np.minimum(np.rint(d * d), cap * cap).astype(np.int32)
    else:
        d2 = _squared_distances(lethal, cap)
    costs = _apply(costmap.costs, d2, lut, _UNKNOWN_MODES[opts.unknown_cells])
    return Costmap(costs, costmap.resolution, costmap.origin)
