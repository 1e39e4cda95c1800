"""A configurable chain of point filters.

YAML (top level, or under ``section`` of a bigger file)::

    filters:
      - {type: range, min_range: 0.3, max_range: 30}
      - {type: ellipse, center: [5, 0], a: 7, b: 5, angle: -1.0472}   # keep outside
      - {type: polygon, vertices: [[-0.3, -0.2], [0.4, -0.2], [0.4, 0.2], [-0.3, 0.2]]}
      - {type: box, lower: [-1, -1, -0.5], upper: [1, 1, 2], keep_inside: true}
      - {type: intensity, min_intensity: 10}
      - {type: voxel, size: 0.05}
      - {type: adaptive_voxel, max_length: 0.5, min_num_points: 200, max_range: 50}

Filters run in order on points in the sensor frame (``(N, 2)`` or ``(N, 3)``); each reports how
many points it removed. The chain that follows its file while a job runs is
:class:`surveyor.pipelines.scan_filters.LiveFilterChain`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
)

from surveyor.core.messages import LaserScan
from surveyor.sensors import point_filters as pf

Index = NDArray[np.intp]


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    enabled: bool = True
    name: str | None = None  # shown in reports instead of the type


class RangeSpec(_Spec):
    type: Literal["range"] = "range"
    min_range: float = Field(0.0, ge=0.0)
    max_range: float = Field(math.inf, gt=0.0)
    planar: bool = True  # x-y distance (Cartographer's circle); False: 3D distance


class EllipseSpec(_Spec):
    """Seed 000 Eq. 1-2; ``angle`` in rad, counter-clockwise (seed's "60° clockwise" = -1.047)."""

    type: Literal["ellipse"] = "ellipse"
    a: float = Field(gt=0.0)
    b: float = Field(gt=0.0)
    center: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0
    keep_inside: bool = False


class BoxSpec(_Spec):
    type: Literal["box"] = "box"
    lower: list[float] = Field(min_length=2, max_length=3)
    upper: list[float] = Field(min_length=2, max_length=3)
    keep_inside: bool  # no default: a crop box and a body box are both common

    @field_validator("upper")
    @classmethod
    def _ordered(cls, upper: list[float], info: ValidationInfo) -> list[float]:
        lower = info.data.get("lower")
        if lower is not None and any(lo > hi for lo, hi in zip(lower, upper, strict=False)):
            raise ValueError(f"box lower {lower} exceeds upper {upper}")
        return upper


class PolygonSpec(_Spec):
    """A robot footprint by default: points inside are removed."""

    type: Literal["polygon"] = "polygon"
    vertices: list[tuple[float, float]] = Field(min_length=3)
    keep_inside: bool = False


class VoxelSpec(_Spec):
    type: Literal["voxel"] = "voxel"
    size: float = Field(gt=0.0)


class AdaptiveVoxelSpec(_Spec):
    type: Literal["adaptive_voxel"] = "adaptive_voxel"
    max_length: float = Field(0.5, gt=0.0)
    min_num_points: int = Field(200, ge=0)
    max_range: float = Field(50.0, gt=0.0)


class IntensitySpec(_Spec):
    """Keeps returns with intensity in [min, max]; passes everything when there are none."""

    type: Literal["intensity"] = "intensity"
    min_intensity: float = -math.inf
    max_intensity: float = math.inf


FilterSpec = Annotated[
    RangeSpec | EllipseSpec | BoxSpec | PolygonSpec | VoxelSpec | AdaptiveVoxelSpec | IntensitySpec,
    Field(discriminator="type"),
]


class FilterChainOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    filters: list[FilterSpec] = Field(default_factory=list)


@dataclass(slots=True)
class FilterStats:
    """What a chain did to one batch of points."""

    num_input: int
    kept: Index  # ascending indices of the surviving input points
    removed: list[tuple[str, int]] = field(default_factory=list)  # (filter, points removed)
    skipped: list[str] = field(default_factory=list)  # filters that could not run, and why

    @property
    def mask(self) -> NDArray[np.bool_]:
        m = np.zeros(self.num_input, dtype=np.bool_)
        m[self.kept] = True
        return m


class FilterResult(NamedTuple):
    points: NDArray[np.floating]
    intensities: NDArray[np.floating] | None
    stats: FilterStats


def _select(spec: Any, const: Any, pts: np.ndarray, inten: np.ndarray | None) -> np.ndarray | None:
    """A keep-mask or survivor indices for ``pts``; None when the filter cannot run."""
    t = spec.type
    if t == "range":
        return pf.range_filter(pts, spec.min_range, spec.max_range, planar=spec.planar)
    if t == "ellipse":
        return pf.ellipse_filter(
            pts, spec.a, spec.b, spec.keep_inside, center=spec.center, angle=spec.angle
        )
    if t == "box":
        return pf.box_filter(pts, const[0], const[1], spec.keep_inside)
    if t == "polygon":
        return pf.polygon_filter(pts, const, spec.keep_inside)
    if t == "voxel":
        return pf.voxel_filter_indices(pts, spec.size)
    if t == "adaptive_voxel":
        return pf.adaptive_voxel_filter_indices(pts, const)
    if t == "intensity":
        if inten is None:
            return None
        return pf.intensity_filter(inten, spec.min_intensity, spec.max_intensity)
    raise AssertionError(f"unhandled filter type {t!r}")  # the discriminated union forbids it


class FilterChain:
    """Runs the enabled filters of ``options`` in order."""

    def __init__(self, options: FilterChainOptions | None = None) -> None:
        self.options = options if options is not None else FilterChainOptions()
        # (report name, spec, per-filter constants built once rather than per scan)
        self._specs: list[tuple[str, Any, Any]] = []
        for spec in self.options.filters:
            if not spec.enabled:
                continue
            const: Any = None
            if isinstance(spec, PolygonSpec):
                const = np.asarray(spec.vertices, dtype=np.float64)
            elif isinstance(spec, BoxSpec):
                const = (np.array(spec.lower), np.array(spec.upper))
            elif isinstance(spec, AdaptiveVoxelSpec):
                const = pf.AdaptiveVoxelFilterOptions(
                    max_length=spec.max_length,
                    min_num_points=spec.min_num_points,
                    max_range=spec.max_range,
                )
            self._specs.append((spec.name or spec.type, spec, const))

    @property
    def names(self) -> list[str]:
        return [name for name, _, _ in self._specs]

    def apply(
        self, points: NDArray[np.floating], intensities: NDArray[np.floating] | None = None
    ) -> FilterResult:
        """Filtered points (same dtype), their intensities, and per-filter counts."""
        pts = np.asarray(points)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise ValueError(f"points must be (N, 2) or (N, 3), got shape {pts.shape}")
        inten = None if intensities is None else np.asarray(intensities)
        if inten is not None and len(inten) != len(pts):
            raise ValueError(f"{len(inten)} intensities for {len(pts)} points")
        stats = FilterStats(len(pts), np.arange(len(pts)))
        for name, spec, const in self._specs:
            sel = _select(spec, const, pts, inten)
            if sel is None:
                stats.skipped.append(f"{name}: no intensities")
                continue
            if sel.dtype == np.bool_:
                sel = np.flatnonzero(sel)
            before = len(pts)
            if len(sel) != before:
                pts = pts[sel]
                inten = None if inten is None else inten[sel]
                stats.kept = stats.kept[sel]
            stats.removed.append((name, before - len(pts)))
        return FilterResult(pts, inten, stats)

    def apply_scan(self, scan: LaserScan) -> FilterResult:
        """The scan's valid returns as ``(N, 2)`` points in its own frame, filtered.

        ``stats.kept`` indexes the valid returns, not the beams: the surviving beams are
        ``np.flatnonzero(scan.valid_mask())[stats.kept]``.
        """
        valid = scan.valid_mask()
        inten = None
        if scan.intensities is not None and len(scan.intensities) == len(scan.ranges):
            inten = np.asarray(scan.intensities)[valid]
        return self.apply(scan.to_points(), inten)
