"""The layered costmap: static map, obstacle layers and inflation combined into one master
costmap each update, as Nav2's ``LayeredCostmap`` with its default plugins.

Each update: (rolling window) the window re-centres on the robot; the scans update their
obstacle layers; the cells under the robot are freed in them (``footprint_clearing``); the
master starts from the static costs and takes each obstacle layer's cost where it is higher
or where the master knows nothing (a layer's ``NO_INFORMATION`` leaves the master alone —
Nav2's ``updateWithMax``); then inflation runs on the result.

A global costmap (``rolling_window=False``) with a static map takes the static map's
geometry, as Nav2's static layer resizes its master. A rolling window (the local costmap)
keeps its own size and resolution and reads the static map at its cells' centres.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError
from surveyor.navigation.costmap import FREE, NO_INFORMATION, Costmap
from surveyor.navigation.footprint import (
    check_footprint,
    circumscribed_radius,
    inscribed_radius,
)
from surveyor.navigation.inflation import InflationOptions, inflate
from surveyor.navigation.obstacle_layer import (
    ObstacleLayer,
    ObstacleLayerOptions,
    shift_window,
    window_origin,
)

_CIRCLE_SIDES = 16  # polygon standing for a circular robot where cells under it are needed


def _default_layers() -> dict[str, ObstacleLayerOptions]:
    return {"obstacles": ObstacleLayerOptions()}


class LayeredCostmapOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    # cell size (m); a global costmap with a static map uses the map's instead
    resolution: float = Field(0.05, gt=0.0, allow_inf_nan=False)
    # True: a window of width × height that follows the robot (Nav2's local costmap)
    rolling_window: bool = False
    # size (m) of the rolling window, or of a global costmap without a static map
    width: float = Field(3.0, gt=0.0, allow_inf_nan=False)
    height: float = Field(3.0, gt=0.0, allow_inf_nan=False)
    # corner (m) of a global costmap without a static map
    origin: tuple[float, float] = (0.0, 0.0)
    # robot outline in the robot frame [(x, y), ...]; None: a circle of robot_radius
    footprint: list[tuple[float, float]] | None = None
    # radius (m) of a circular robot (used when footprint is None)
    robot_radius: float = Field(0.1, gt=0.0, allow_inf_nan=False)
    # free the obstacle layers' cells under the robot at each update
    footprint_clearing: bool = True
    # the master's cells nothing has observed are NO_INFORMATION (True) or FREE (False)
    track_unknown: bool = False
    # obstacle layers by name; each observation names the layer it feeds
    obstacle_layers: dict[str, ObstacleLayerOptions] = Field(default_factory=_default_layers)
    # inflation radius, cost scaling factor, unknown-cell handling
    inflation: InflationOptions = Field(default_factory=InflationOptions)
    # run the inflation layer at all
    inflate: bool = True


@dataclass(slots=True)
class Observation:
    """One scan for an obstacle layer: beam ends ``(N, 2)`` and sensor position ``(2,)`` in
    the map frame; ``no_return`` ``bool (N,)`` flags beams that saw nothing."""

    endpoints: F64
    origin: F64
    no_return: np.ndarray | None = None
    layer: str = "obstacles"


class LayeredCostmap:
    def __init__(
        self, options: LayeredCostmapOptions | None = None, static: Costmap | None = None
    ) -> None:
        self.options = opts = options or LayeredCostmapOptions()
        self.static = static
        if opts.footprint is not None:
            self.footprint = check_footprint(np.asarray(opts.footprint, dtype=np.float64))
            self.inscribed_radius = inscribed_radius(self.footprint)
        else:
            a = np.linspace(0.0, 2.0 * np.pi, _CIRCLE_SIDES, endpoint=False)
            self.footprint = opts.robot_radius * np.stack([np.cos(a), np.sin(a)], axis=1)
            self.inscribed_radius = float(opts.robot_radius)
        self.circumscribed_radius = circumscribed_radius(self.footprint)
        self.default = NO_INFORMATION if opts.track_unknown else FREE
        if static is not None and not opts.rolling_window:
            like = Costmap(static.costs, static.resolution, static.origin)
        else:
            corner = opts.origin
            if opts.rolling_window:
                corner = (-0.5 * opts.width, -0.5 * opts.height)
            like = Costmap.empty(opts.width, opts.height, opts.resolution, corner)
        # the master's geometry (its costs unused); layers share it and move with it
        self._like = Costmap(np.zeros(like.shape, np.uint8), like.resolution, like.origin)
        self.layers = {
            name: ObstacleLayer(like, lopts) for name, lopts in opts.obstacle_layers.items()
        }
        self.master = self._combine()

    def update(self, pose: F64, observations: Sequence[Observation] = ()) -> Costmap:
        """The master costmap after the robot at ``pose`` (x, y, yaw) saw ``observations``."""
        p = np.asarray(pose, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ConfigError(f"a pose is a finite (x, y, yaw), got {pose}")
        if self.options.rolling_window:
            g = self._like
            self._like = shift_window(g, window_origin(p[:2], g.shape, g.resolution), 0)
            for layer in self.layers.values():
                layer.recentre(p[:2])
        # the area this update can change (m): x0, y0, x1, y1
        area = [np.inf, np.inf, -np.inf, -np.inf]
        for obs in observations:
            if obs.layer not in self.layers:
                known = ", ".join(sorted(self.layers))
                raise ConfigError(f"no obstacle layer {obs.layer!r} (layers: {known})")
            layer = self.layers[obs.layer]
            layer.update(obs.endpoints, obs.origin, obs.no_return)
            lo = layer.options
            _grow(
                area,
                np.asarray(obs.origin, dtype=np.float64).reshape(-1)[:2],
                max(lo.raytrace_max_range, lo.obstacle_max_range),
            )
        if self.options.footprint_clearing:
            for layer in self.layers.values():
                layer.clear_footprint(p, self.footprint)
            _grow(area, p[:2], self.circumscribed_radius)
        if self.options.rolling_window:
            self.master = self._combine()
        else:
            self.master = self._refresh(area)
        return self.master

    def clear(self, pose: F64, radius: float, outside: bool = False) -> Costmap:
        """The "clear costmap" recovery: forget the obstacles seen within ``radius`` (m) of
        ``pose`` (beyond it, with ``outside``); the static map stays. Returns the new master."""
        if not radius >= 0:
            raise ConfigError(f"clearing radius must be >= 0, got {radius}")
        centre = np.asarray(pose, dtype=np.float64).reshape(-1)[:2]
        for layer in self.layers.values():
            layer.reset(centre, radius, outside)
        self.master = self._combine()
        return self.master

    def clear_all(self) -> Costmap:
        """Forget every obstacle seen (Nav2's ``clear_entirely``)."""
        for layer in self.layers.values():
            layer.reset()
        self.master = self._combine()
        return self.master

    def _base(self, like: Costmap, rows: slice, cols: slice) -> np.ndarray:
        """The static costs on ``like``'s cells (the default where there is no static map)."""
        if self.static is None:
            return np.full(like.costs[rows, cols].shape, self.default, np.uint8)
        if not self.options.rolling_window:
            return self.static.costs[rows, cols].copy()
        h, w = like.shape
        iy, ix = np.mgrid[0:h, 0:w]
        centres = like.cell_to_world(np.stack([ix.ravel(), iy.ravel()], axis=1))
        return self.static.cost_at(centres, outside=self.default).reshape(h, w)

    def _combine(self, rows: slice = slice(None), cols: slice = slice(None)) -> Costmap:
        """The master on the cells ``[rows, cols]`` (whole cells from the map's corner)."""
        like = self._like
        master = self._base(like, rows, cols)
        for layer in self.layers.values():
            lc = layer.grid.costs[rows, cols]
            take = (lc != NO_INFORMATION) & ((master == NO_INFORMATION) | (master < lc))
            master[take] = lc[take]
        y0, x0 = rows.start or 0, cols.start or 0
        corner = (like.origin[0] + x0 * like.resolution, like.origin[1] + y0 * like.resolution)
        out = Costmap(master, like.resolution, corner)
        if self.options.inflate:
            out = inflate(out, self.inscribed_radius, self.options.inflation)
        return out

    def _refresh(self, area: list[float]) -> Costmap:
        """The master with only the cells an update of ``area`` (x0, y0, x1, y1 in m) can
        change recomputed, as Nav2 updates its bounds: an obstacle that came or went there
        changes inflation up to its radius around, which reads obstacles up to the radius
        beyond."""
        like = self._like
        res = like.resolution
        h, w = like.shape
        pad = int(np.ceil(self.options.inflation.inflation_radius / res)) + 1
        if not self.options.inflate:
            pad = 0
        lo = np.floor((np.array(area[:2]) - like.origin) / res).astype(int) - pad
        hi = np.floor((np.array(area[2:]) - like.origin) / res).astype(int) + 1 + pad
        x0, y0 = max(lo[0], 0), max(lo[1], 0)
        x1, y1 = min(hi[0], w), min(hi[1], h)
        if x0 >= x1 or y0 >= y1:
            return self.master
        px0, py0, px1, py1 = max(x0 - pad, 0), max(y0 - pad, 0), min(x1 + pad, w), min(y1 + pad, h)
        part = self._combine(slice(py0, py1), slice(px0, px1))
        costs = self.master.costs.copy()  # a master handed out earlier stays as it was
        costs[y0:y1, x0:x1] = part.costs[y0 - py0 : y1 - py0, x0 - px0 : x1 - px0]
        return Costmap(costs, res, like.origin)


def _grow(area: list[float], centre: F64, radius: float) -> None:
    """Extend ``area`` (x0, y0, x1, y1) to hold the square of half-side ``radius`` at
    ``centre``."""
    area[0] = min(area[0], float(centre[0]) - radius)
    area[1] = min(area[1], float(centre[1]) - radius)
    area[2] = max(area[2], float(centre[0]) + radius)
    area[3] = max(area[3], float(centre[1]) + radius)


__all__ = ["LayeredCostmap", "LayeredCostmapOptions", "Observation"]
