"""Compare two occupancy maps: align B onto A by scan matching, then SSIM and map distances.

Transform convention: ``transform = (x, y, yaw)`` takes a point of B's world frame into A's
world frame, ``p_A = R(yaw) p_B + (x, y)``.

Alignment (skipped when a transform is given): B's occupied cells are a point set matched
against A's occupied cells.
1. Coarse search: A is pooled to cells of ``coarse_cell_m`` (or coarser, so the larger side of
   either map spans at most ``coarse_max_cells`` cells) and turned into a score field
   ``exp(-d² / 2σ²)`` of the distance ``d`` to A's nearest occupied coarse cell
   (σ = ``coarse_sigma_cells`` cells). For every rotation in ``rotation_step_deg`` steps over
   360°, the rotated points are counted into a coarse image and the best translation is the
   peak of its FFT cross-correlation with the score field.
2. Refinement: the ``candidates`` best distinct coarse poses are refined by robust least squares
   (scipy ``least_squares``, Huber loss) on A's Euclidean distance transform at full resolution
   (bilinear, capped at ``distance_cap_m``), with the analytic Jacobian, on 1000 of the points;
   the lowest cost wins and is refined again on all of them.

Comparison, on A's grid with B resampled into it (nearest cell) under the transform:
- ``overlap``: cells known in both over cells known in either (intersection over union);
  ``b_known_in_a``: the share of B's known area that A knows too (B's own cells, so parts of B
  beyond A's grid count as unknown to A). A corridor B mapped twice or turned lies where A knows
  nothing; a B that saw less than A (a log with stretches cut out) still scores near 1.
  ``b_known_near_a`` counts B's known cells within ``known_tolerance_m`` of A's known area: the
  fans of single rays through doors and windows, one cell wide, miss each other by a cell in
  two maps of one building, while a turned corridor lies metres off;
- SSIM (``skimage.metrics.structural_similarity``, square window of ``ssim_win_size`` cells,
  default 7, uniform weights, ``data_range=1`` on the probabilities): the SSIM map of the two
  grids with every cell outside the overlap read as 0.5 in both. ``ssim`` is its mean over the
  overlap cells whose window holds an occupied cell of either map; ``ssim_overlap`` its mean
  over every overlap cell. The first is the figure: free space is a uniform 0 in both maps,
  so its windows score 1 whatever the walls do (office vs loop scores 0.91 over the whole
  overlap when aligned, 0.17 near structure);
- map distance: for every occupied cell of A within ``known_margin_m`` of B's known area, the
  distance (m) to the nearest occupied cell of B (``distance_transform_edt``), and vice versa;
  mean and 95th percentile each way and of both sets pooled (the symmetric figures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field
from scipy import fft as sfft
from scipy import ndimage, optimize

from surveyor.core.arrays import F64
from surveyor.core.errors import InputError
from surveyor.io.map_files import OccupancyMap

Transform = tuple[float, float, float]


class EmptyMapError(InputError):
    """A map has no occupied cell: nothing to align or measure distances to."""


class NoOverlapError(InputError):
    """The two maps share no known cell under the transform."""


class MapCompareOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    # a cell with an occupancy probability above this is occupied (map_server's default)
    occupied_threshold: float = Field(0.65, gt=0.0, lt=1.0)
    # SSIM window side in cells (odd, ≥ 3)
    ssim_win_size: int = Field(7, ge=3)
    # rotation step of the coarse search (degrees, over the full circle)
    rotation_step_deg: float = Field(1.0, gt=0.0, le=45.0)
    # cell size of the coarse search (m); coarser if the map would exceed coarse_max_cells
    coarse_cell_m: float = Field(0.2, gt=0.0)
    # the larger side of either map at most this many coarse cells
    coarse_max_cells: int = Field(200, ge=16)
    # width of the coarse score field around A's occupied cells (coarse cells)
    coarse_sigma_cells: float = Field(1.0, gt=0.0)
    # coarse poses refined at full resolution (the best distinct peaks)
    candidates: int = Field(6, ge=1)
    # at most this many of B's occupied cells are used for alignment (an even subsample)
    max_points: int = Field(6000, ge=10)
    # refinement: distances beyond this (m) count as this (outliers do not pull)
    distance_cap_m: float = Field(0.5, gt=0.0)
    # distances: an occupied cell counts if it is within this (m) of the other map's known area
    known_margin_m: float = Field(0.3, ge=0.0)
    # b_known_near_a: B's known cells within this (m) of A's known area count as known to A
    # (two cells of a 5 cm map: a cell of alignment error and one of the rays' discretization)
    known_tolerance_m: float = Field(0.1, ge=0.0)


@dataclass(frozen=True, slots=True)
class MapComparison:
    transform: Transform  # B's world frame → A's world frame (m, m, rad)
    aligned: bool  # True when the transform was found by scan matching
    ssim: float  # mean SSIM over the overlap cells near structure (see the module doc)
    ssim_overlap: float  # mean SSIM over every overlap cell (free space counts as agreement)
    overlap: float  # known in both / known in either (on A's grid)
    overlap_area_m2: float
    b_known_in_a: float  # B's known area that A knows too / B's known area
    b_known_near_a: float  # the same, A's known area grown by known_tolerance_m
    known_tolerance_m: float
    distance_mean_m: float  # both directions pooled
    distance_p95_m: float
    distance_a_to_b_mean_m: float  # A's occupied cells to B's nearest occupied cell
    distance_a_to_b_p95_m: float
    distance_b_to_a_mean_m: float
    distance_b_to_a_p95_m: float
    match_inliers: float  # fraction of B's occupied cells within 1.5 cells of A's under it
    b_in_a: NDArray[np.float32]  # B resampled into A's grid (NaN unknown)

    def summary(self) -> dict[str, object]:
        """The figures as JSON-ready values (everything but the resampled grid)."""
        return {
            "ssim": self.ssim,
            "ssim_overlap": self.ssim_overlap,
            "distance_mean_m": self.distance_mean_m,
            "distance_p95_m": self.distance_p95_m,
            "distance_a_to_b_mean_m": self.distance_a_to_b_mean_m,
            "distance_a_to_b_p95_m": self.distance_a_to_b_p95_m,
            "distance_b_to_a_mean_m": self.distance_b_to_a_mean_m,
            "distance_b_to_a_p95_m": self.distance_b_to_a_p95_m,
            "transform": list(self.transform),
            "aligned": self.aligned,
            "overlap": self.overlap,
            "overlap_area_m2": self.overlap_area_m2,
            "b_known_in_a": self.b_known_in_a,
            "b_known_near_a": self.b_known_near_a,
            "known_tolerance_m": self.known_tolerance_m,
            "match_inliers": self.match_inliers,
        }


def _rot(yaw: float) -> F64:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def occupied_points(m: OccupancyMap, threshold: float) -> F64:
    """``(N, 2)`` world centres of the cells above ``threshold``."""
    iy, ix = np.nonzero(np.nan_to_num(m.grid, nan=0.0) > threshold)
    local = (np.column_stack([ix, iy]).astype(np.float64) + 0.5) * m.resolution
    ox, oy, yaw = m.origin
    return local @ _rot(yaw).T + (ox, oy)


def _cell_centres(m: OccupancyMap) -> F64:
    """``(H, W, 2)`` world centres of every cell of ``m``."""
    ys, xs = np.mgrid[0 : m.height, 0 : m.width].astype(np.float64)
    local = (np.stack([xs, ys], axis=-1) + 0.5) * m.resolution
    ox, oy, yaw = m.origin
    return local @ _rot(yaw).T + (ox, oy)


def to_grid_frame(m: OccupancyMap, world: F64) -> F64:
    """World points → metres in ``m``'s grid axes (from cell (0, 0)'s corner)."""
    ox, oy, yaw = m.origin
    return (np.asarray(world, dtype=np.float64) - (ox, oy)) @ _rot(yaw)


def apply_transform(t: Transform, xy: F64) -> F64:
    return np.asarray(xy, dtype=np.float64) @ _rot(t[2]).T + (t[0], t[1])


def resample_into(a: OccupancyMap, b: OccupancyMap, t: Transform) -> NDArray[np.float32]:
    """B's grid on A's cells under ``t`` (nearest cell; NaN where B has no cell or knows none)."""
    centres = _cell_centres(a).reshape(-1, 2)
    inv = _rot(t[2]).T
    in_b = (centres - (t[0], t[1])) @ inv.T  # A world → B world
    cell = np.floor(to_grid_frame(b, in_b) / b.resolution).astype(np.int64)
    ok = (cell[:, 0] >= 0) & (cell[:, 0] < b.width) & (cell[:, 1] >= 0) & (cell[:, 1] < b.height)
    out = np.full(len(centres), np.nan, dtype=np.float32)
    out[ok] = b.grid[cell[ok, 1], cell[ok, 0]]
    return out.reshape(a.grid.shape)


def _subsample(points: F64, n: int) -> F64:
    if len(points) <= n:
        return points
    idx = np.random.default_rng(0).choice(len(points), n, replace=False)
    return points[np.sort(idx)]


def _coarse_field(a: OccupancyMap, b: OccupancyMap, opts: MapCompareOptions) -> tuple[F64, float]:
    """A's coarse score field (rows = y) and its cell size (m)."""
    extent = max(max(m.width, m.height) * m.resolution for m in (a, b))
    cell = max(opts.coarse_cell_m, a.resolution, extent / opts.coarse_max_cells)
    k = max(1, int(round(cell / a.resolution)))
    cell = k * a.resolution
    occ = np.nan_to_num(a.grid, nan=0.0) > opts.occupied_threshold
    h, w = -(-a.height // k), -(-a.width // k)
    padded = np.zeros((h * k, w * k), dtype=bool)
    padded[: a.height, : a.width] = occ
    pooled = padded.reshape(h, k, w, k).any(axis=(1, 3))
    d = ndimage.distance_transform_edt(~pooled)
    return np.exp(-0.5 * (d / opts.coarse_sigma_cells) ** 2), cell


def _coarse_search(field: F64, cell: float, pts: F64, opts: MapCompareOptions) -> list[Transform]:
    """Best (yaw, translation) per rotation by FFT cross-correlation; the best distinct ones.

    ``pts`` are B's points; returned transforms take them into A's grid frame (metres)."""
    h, w = field.shape
    radius = float(np.max(np.linalg.norm(pts - pts.mean(axis=0), axis=1))) + 2 * cell
    nb = int(math.ceil(2 * radius / cell)) + 2
    shape = (sfft.next_fast_len(h + nb), sfft.next_fast_len(w + nb))
    fa = sfft.rfft2(field, shape)
    centred = pts - pts.mean(axis=0)
    yaws = np.deg2rad(np.arange(0.0, 360.0, opts.rotation_step_deg))
    scores = np.empty(len(yaws))
    shifts = np.empty((len(yaws), 2))
    for i, yaw in enumerate(yaws):
        q = centred @ _rot(float(yaw)).T + radius  # inside [0, 2 radius)
        iq = np.floor(q / cell).astype(np.int64)
        img = np.bincount(iq[:, 1] * nb + iq[:, 0], minlength=nb * nb).reshape(nb, nb)
        corr = sfft.irfft2(fa * np.conj(sfft.rfft2(img, shape)), shape)
        k = int(np.argmax(corr))
        sy, sx = divmod(k, shape[1])
        sy, sx = (sy if sy < h else sy - shape[0]), (sx if sx < w else sx - shape[1])
        scores[i] = corr.flat[k]
        shifts[i] = (sx * cell, sy * cell)  # grid frame: q_cell + shift → A cell
    order = np.argsort(-scores)
    picked: list[int] = []
    min_sep = max(5.0, 3 * opts.rotation_step_deg)
    for i in order:
        d = [abs((yaws[i] - yaws[j] + math.pi) % (2 * math.pi) - math.pi) for j in picked]
        if all(math.degrees(x) >= min_sep for x in d):
            picked.append(int(i))
        if len(picked) == opts.candidates:
            break
    out: list[Transform] = []
    for i in picked:
        yaw = float(yaws[i])
        # grid point = R(yaw) (p - mean) + radius + shift
        t = -_rot(yaw) @ pts.mean(axis=0) + radius + shifts[i]
        out.append((float(t[0]), float(t[1]), yaw))
    return out


def _refine(dist: F64, grads: tuple[F64, F64], res: float, pts: F64, start: Transform, cap: float):
    """Least squares of the capped distance of the moved points to A's occupied cells."""
    gy, gx = grads

    def sample(x: F64) -> tuple[F64, F64, F64]:
        g = pts @ _rot(x[2]).T + x[:2]
        coords = np.stack([g[:, 1] / res - 0.5, g[:, 0] / res - 0.5])
        d = ndimage.map_coordinates(dist, coords, order=1, mode="nearest")
        dx = ndimage.map_coordinates(gx, coords, order=1, mode="nearest")
        dy = ndimage.map_coordinates(gy, coords, order=1, mode="nearest")
        return g, d, np.column_stack([dx, dy])

    def fun(x: F64) -> F64:
        return np.minimum(sample(x)[1], cap)

    def jac(x: F64) -> F64:
        g, d, grad = sample(x)
        rel = g - x[:2]  # R(yaw) p
        dyaw = grad[:, 0] * -rel[:, 1] + grad[:, 1] * rel[:, 0]
        j = np.column_stack([grad, dyaw])
        j[d >= cap] = 0.0
        return j

    r = optimize.least_squares(
        fun, np.array(start), jac=jac, loss="huber", f_scale=2 * res, x_scale=[1.0, 1.0, 0.1]
    )
    return r.x, float(r.cost)


def align_maps(
    a: OccupancyMap, b: OccupancyMap, opts: MapCompareOptions | None = None
) -> tuple[Transform, float]:
    """The transform taking B onto A (B world → A world) and the fraction of B's occupied
    cells it puts within 1.5 cells of A's occupied cells."""
    opts = opts or MapCompareOptions()
    pa = occupied_points(a, opts.occupied_threshold)
    pb = occupied_points(b, opts.occupied_threshold)
    if len(pa) == 0 or len(pb) == 0:
        raise EmptyMapError("map A" if len(pa) == 0 else "map B", "the map has no occupied cell")
    pts = _subsample(pb, opts.max_points)
    field, cell = _coarse_field(a, b, opts)
    occ = np.nan_to_num(a.grid, nan=0.0) > opts.occupied_threshold
    dist = ndimage.distance_transform_edt(~occ) * a.resolution
    grads = (np.gradient(dist, axis=0) / a.resolution, np.gradient(dist, axis=1) / a.resolution)
    few = _subsample(pts, 1000)  # the candidates are told apart on a sample, the best refined
    best: tuple[float, F64] | None = None
    for start in _coarse_search(field, cell, pts, opts):
        x, cost = _refine(dist, grads, a.resolution, few, start, opts.distance_cap_m)
        if best is None or cost < best[0]:
            best = (cost, x)
    assert best is not None
    x, _ = _refine(dist, grads, a.resolution, pts, tuple(best[1]), opts.distance_cap_m)
    yaw_a = a.origin[2]
    t_world = _rot(yaw_a) @ x[:2] + a.origin[:2]
    yaw = float((x[2] + yaw_a + math.pi) % (2 * math.pi) - math.pi)
    t: Transform = (float(t_world[0]), float(t_world[1]), yaw)
    return t, inlier_fraction(a, dist, apply_transform(t, pts))


def inlier_fraction(a: OccupancyMap, dist: F64, world: F64) -> float:
    """Fraction of ``world`` points within 1.5 cells of A's occupied cells."""
    cells = np.floor(to_grid_frame(a, world) / a.resolution).astype(np.int64)
    ok = (cells[:, 0] >= 0) & (cells[:, 0] < a.width) & (cells[:, 1] >= 0)
    ok &= cells[:, 1] < a.height
    d = dist[cells[ok, 1], cells[ok, 0]]
    return float(np.count_nonzero(d <= 1.5 * a.resolution)) / max(len(world), 1)


def ssim_map(ga: F64, gb: F64, overlap: NDArray[np.bool_], win_size: int) -> F64:
    """The SSIM map of two probability grids with every cell outside ``overlap`` read as 0.5
    in both (window ``win_size``, or the largest odd one the grids hold)."""
    from skimage.metrics import structural_similarity

    fa = np.where(overlap, np.nan_to_num(ga, nan=0.5), 0.5)
    fb = np.where(overlap, np.nan_to_num(gb, nan=0.5), 0.5)
    win = min(win_size, *(s - (1 - s % 2) for s in fa.shape))
    if win < 3:
        raise NoOverlapError("map B", f"the maps are smaller than the SSIM window {win_size}")
    _, smap = structural_similarity(fa, fb, win_size=win, data_range=1.0, full=True)
    return np.asarray(smap, dtype=np.float64)


def structure_mask(occ: NDArray[np.bool_], overlap: NDArray[np.bool_], win_size: int):
    """Overlap cells whose SSIM window holds an occupied cell (``occ``: of either map)."""
    near = ndimage.binary_dilation(occ, np.ones((win_size, win_size), dtype=bool))
    return near & overlap


def _one_way(occ_from: NDArray[np.bool_], occ_to: NDArray[np.bool_], res: float) -> F64:
    """Distances (m) from each ``occ_from`` cell to the nearest ``occ_to`` cell."""
    if not occ_to.any():
        return np.full(np.count_nonzero(occ_from), np.inf)
    return ndimage.distance_transform_edt(~occ_to)[occ_from] * res


def map_distances(ga: F64, gb: F64, res: float, opts: MapCompareOptions) -> tuple[F64, F64]:
    """A→B and B→A distances (m) between the occupied cells of two grids on the same cells."""
    occ_a = np.nan_to_num(ga, nan=0.0) > opts.occupied_threshold
    occ_b = np.nan_to_num(gb, nan=0.0) > opts.occupied_threshold
    margin = opts.known_margin_m / res

    def near_known(g: F64) -> NDArray[np.bool_]:
        unknown = ~np.isfinite(g)
        return ndimage.distance_transform_edt(unknown) <= margin if unknown.any() else ~unknown

    from_a = occ_a & near_known(gb)
    from_b = occ_b & near_known(ga)
    if not from_a.any() and not from_b.any():
        raise NoOverlapError("map B", "no occupied cell of either map lies in the other's area")
    return _one_way(from_a, occ_b, res), _one_way(from_b, occ_a, res)


def _stats(d: F64) -> tuple[float, float]:
    if len(d) == 0:
        return math.nan, math.nan
    return float(np.mean(d)), float(np.percentile(d, 95))


def _known_share(cells: NDArray[np.bool_], a: OccupancyMap, b: OccupancyMap) -> float:
    """The area of ``cells`` (on A's grid) over B's known area, at most 1."""
    b_area = float(np.count_nonzero(np.isfinite(b.grid))) * b.resolution**2
    return min(1.0, float(np.count_nonzero(cells)) * a.resolution**2 / b_area)


def compare_maps(
    a: OccupancyMap,
    b: OccupancyMap,
    transform: Transform | None = None,
    opts: MapCompareOptions | None = None,
) -> MapComparison:
    """Align B onto A (unless ``transform`` is given), then SSIM, distances and overlap."""
    opts = opts or MapCompareOptions()
    for name, m in (("map A", a), ("map B", b)):
        if not np.any(np.nan_to_num(m.grid, nan=0.0) > opts.occupied_threshold):
            raise EmptyMapError(name, "the map has no occupied cell")
    if transform is None:
        t, inliers = align_maps(a, b, opts)
    else:
        t = (float(transform[0]), float(transform[1]), float(transform[2]))
        occ = np.nan_to_num(a.grid, nan=0.0) > opts.occupied_threshold
        dist = ndimage.distance_transform_edt(~occ) * a.resolution
        pts = occupied_points(b, opts.occupied_threshold)
        inliers = inlier_fraction(a, dist, apply_transform(t, pts))
    gb = resample_into(a, b, t)
    ga = a.grid
    both = np.isfinite(ga) & np.isfinite(gb)
    either = np.isfinite(ga) | np.isfinite(gb)
    if not both.any():
        raise NoOverlapError("map B", "the maps share no known cell under the transform")
    smap = ssim_map(ga.astype(np.float64), gb.astype(np.float64), both, opts.ssim_win_size)
    occ = (np.nan_to_num(ga, nan=0.0) > opts.occupied_threshold) | (
        np.nan_to_num(gb, nan=0.0) > opts.occupied_threshold
    )
    near = structure_mask(occ, both, opts.ssim_win_size)
    ssim = float(np.mean(smap[near])) if near.any() else float(np.mean(smap[both]))
    d_ab, d_ba = map_distances(ga, gb, a.resolution, opts)
    near_a = ndimage.distance_transform_edt(~np.isfinite(ga)) * a.resolution
    near_a = near_a <= opts.known_tolerance_m
    m_all, p_all = _stats(np.concatenate([d_ab, d_ba]))
    m_ab, p_ab = _stats(d_ab)
    m_ba, p_ba = _stats(d_ba)
    return MapComparison(
        transform=t,
        aligned=transform is None,
        ssim=ssim,
        ssim_overlap=float(np.mean(smap[both])),
        overlap=float(np.count_nonzero(both)) / float(np.count_nonzero(either)),
        overlap_area_m2=float(np.count_nonzero(both)) * a.resolution**2,
        b_known_in_a=_known_share(both, a, b),
        b_known_near_a=_known_share(near_a & np.isfinite(gb), a, b),
        known_tolerance_m=opts.known_tolerance_m,
        distance_mean_m=m_all,
        distance_p95_m=p_all,
        distance_a_to_b_mean_m=m_ab,
        distance_a_to_b_p95_m=p_ab,
        distance_b_to_a_mean_m=m_ba,
        distance_b_to_a_p95_m=p_ba,
        match_inliers=inliers,
        b_in_a=gb,
    )
