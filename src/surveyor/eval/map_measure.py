"""Measuring on an occupancy map: wall segments, box-like objects, rooms, and a tape measure.

Every size is measured **between the centre lines of the occupied bands**: a LiDAR map marks
the cells that hold the surfaces its beams hit, so the mean position of a side's occupied
cells (across the band) is where that surface is, to a fraction of a cell once the scan noise
has spread the band over neighbouring cells. A box's width is the distance between the centre
lines of its two opposite sides; a room's length is the distance between the centre lines of
the walls bounding it. Compare with surfaces (e.g. the zero-thickness segments of a simulated
world), not with outer faces of cells (which would add about one cell).

- walls: probabilistic Hough on the occupied cells that are not boxes, collinear pieces merged,
  then a least-squares line through the cells within ``line_tolerance`` of each, split where
  the cells along it leave a gap wider than ``max_gap``. A segment's length runs between the
  outer faces of its end cells; its RMS is the cells' distance to the fitted line.
- boxes: compact occupied components (no side longer than ``max_box_size``) whose cells lie on
  the sides of their minimum-area rectangle (rotating calipers on the convex hull).
- rooms: the free cells, with doors closed (gaps of up to ``max_door_width`` between collinear
  walls), split into 4-connected regions; each region's minimum-area rectangle gives the axes,
  the bounding walls' centre lines the size.
- tape: the free span along a line through a point, between the first occupied cells met in
  both directions (their centres, projected on the line: one cell is the resolution).

Arrays in, numbers out: nothing here reads or writes files.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from pydantic import BaseModel
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError, InputError
from surveyor.io.map_files import FREE_THRESH, OCCUPIED_THRESH, OccupancyMap

__all__ = ["Box", "MapMeasurement", "MeasureOptions", "Room", "TapeMeasure", "WallSegment"]
__all__ += ["measure_map", "min_area_rect", "tape_measure"]


class MeasureOptions(BaseModel):
    occupied_thresh: float = OCCUPIED_THRESH  # probability above which a cell is occupied
    free_thresh: float = FREE_THRESH  # probability below which a cell is free
    min_wall_length: float = 0.5  # m, shortest wall segment reported
    line_tolerance: float = 1.5  # cells, distance from a line within which a cell is on it
    max_gap: float = 0.2  # m, widest gap between the cells of one wall segment
    merge_angle_deg: float = 4.0  # degrees, collinear pieces within this angle are merged
    hough_threshold: int = 8  # Hough votes a line needs
    max_box_size: float = 4.0  # m, longest side of a box-like object
    min_box_side: float = 0.15  # m, shortest side of a box-like object
    min_box_cells: int = 8  # occupied cells a box component needs at least
    box_on_sides: float = 0.9  # fraction of a box's cells within side_band of its rectangle
    side_band: float = 2.0  # cells, band inside a rectangle's side whose cells give that side
    max_door_width: float = 2.6  # m, gaps between collinear walls up to this are closed
    min_room_area: float = 2.0  # m², smaller free regions are not rooms


@dataclass(frozen=True, slots=True)
class WallSegment:
    start: tuple[float, float]  # m, world frame
    end: tuple[float, float]
    length: float  # m, between the outer faces of the end cells
    rms: float  # m, RMS distance of its cells to the fitted line
    cells: int  # occupied cells on it


@dataclass(frozen=True, slots=True)
class Box:
    centre: tuple[float, float]  # m, world frame
    width: float  # m, the longer side, between the sides' centre lines
    depth: float  # m, the shorter side
    yaw: float  # rad in (-pi/2, pi/2]: direction of the width
    cells: int  # occupied cells of its outline
    sides: int  # sides seen (4: both sizes measured; fewer: a size runs to a seen side's end)


@dataclass(frozen=True, slots=True)
class Room:
    centre: tuple[float, float]  # m, world frame
    length: float  # m, the longer side, between the bounding walls' centre lines
    width: float  # m, the shorter side
    yaw: float  # rad in (-pi/2, pi/2]: direction of the length
    area: float  # m², free cells of the region


@dataclass(frozen=True, slots=True)
class TapeMeasure:
    a: tuple[float, float]  # m, the first point
    b: tuple[float, float]  # m, the second point
    distance: float  # m, |b - a|
    hit_back: tuple[float, float] | None  # first occupied cell behind a (away from b)
    hit_ahead: tuple[float, float] | None  # first occupied cell from a towards b
    span: float | None  # m, between the two hits (None when a ray leaves the map)


@dataclass(frozen=True, slots=True)
class MapMeasurement:
    segments: list[WallSegment]
    boxes: list[Box]
    rooms: list[Room]
    resolution: float  # m per cell of the map measured

    def to_dict(self) -> dict[str, object]:
        return {
            "resolution": self.resolution,
            "segments": [asdict(s) for s in self.segments],
            "boxes": [asdict(b) for b in self.boxes],
            "rooms": [asdict(r) for r in self.rooms],
        }


# --- geometry ----------------------------------------------------------------------------------


def _hull(points: F64) -> F64:
    """Convex hull vertices; collinear input gives its two extremes."""
    from scipy.spatial import ConvexHull, QhullError

    p = np.unique(points, axis=0)
    if len(p) >= 3:
        try:
            return p[ConvexHull(p).vertices]
        except QhullError:
            pass  # collinear: the extremes along the line
    if len(p) < 2:
        return p
    t = (p - p[0]) @ (p[-1] - p[0])
    return p[[int(np.argmin(t)), int(np.argmax(t))]]


def _wrap_half(a: float) -> float:
    """An undirected angle in (-pi/2, pi/2]."""
    a = math.remainder(a, math.pi)
    return math.pi / 2 if a <= -math.pi / 2 else a


def min_area_rect(points: F64) -> tuple[F64, float, float, float]:
    """``(centre, width, depth, yaw)`` of the smallest rectangle holding ``points`` (rotating
    calipers: one side lies on a convex-hull edge); width is the longer side, ``yaw`` its
    direction in (-pi/2, pi/2]."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        raise ConfigError("min_area_rect: no points")
    h = _hull(pts)
    if len(h) < 2:
        return h[0].copy(), 0.0, 0.0, 0.0
    e = np.roll(h, -1, axis=0) - h
    ang = np.unique(np.mod(np.arctan2(e[:, 1], e[:, 0]), math.pi / 2))
    c, s = np.cos(ang), np.sin(ang)
    u = h[:, 0, None] * c + h[:, 1, None] * s  # (n, k) along each candidate axis
    v = -h[:, 0, None] * s + h[:, 1, None] * c
    du, dv = u.max(0) - u.min(0), v.max(0) - v.min(0)
    k = int(np.argmin(du * dv + 1e-12 * (du + dv)))
    mu, mv = (u[:, k].max() + u[:, k].min()) / 2, (v[:, k].max() + v[:, k].min()) / 2
    centre = np.array([mu * c[k] - mv * s[k], mu * s[k] + mv * c[k]])
    w, d, yaw = float(du[k]), float(dv[k]), float(ang[k])
    if d > w:
        w, d, yaw = d, w, yaw + math.pi / 2
    return centre, w, d, _wrap_half(yaw)


def _side_lines(
    pts: F64,
    centre: F64,
    yaw: float,
    window: tuple[float, float, float],
    sides: F64 | None = None,
) -> tuple[F64, float, float, int]:
    """Refined centre, the distances between opposite sides' centre lines and how many sides
    have cells (an unseen side falls back on the extreme of ``pts``): the mean
    offset of the cells ``sides`` (default ``pts``) from ``window[0]`` inside to ``window[1]``
    outside each extreme of ``pts`` along the rectangle's two axes, leaving out the cells
    within ``window[2]`` of the corners (the ends of the perpendicular sides)."""
    sides = pts if sides is None else sides
    inner, outer, corner = window
    axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    q, qs = (pts - centre) @ axes.T, (sides - centre) @ axes.T
    lo, hi = q.min(axis=0), q.max(axis=0)
    mid, size, seen = np.zeros(2), np.zeros(2), 0
    for i in range(2):
        o = 1 - i
        away = (qs[:, o] >= lo[o] + corner) & (qs[:, o] <= hi[o] - corner)
        near_hi = qs[away & (qs[:, i] >= hi[i] - inner) & (qs[:, i] <= hi[i] + outer), i]
        near_lo = qs[away & (qs[:, i] <= lo[i] + inner) & (qs[:, i] >= lo[i] - outer), i]
        a = near_hi.mean() if len(near_hi) else hi[i]
        b = near_lo.mean() if len(near_lo) else lo[i]
        mid[i], size[i] = (a + b) / 2, a - b
        seen += int(len(near_hi) > 0) + int(len(near_lo) > 0)
    return centre + mid @ axes, float(size[0]), float(size[1]), seen


# --- the map's frame ---------------------------------------------------------------------------


def _cell_xy(occ: OccupancyMap, iy: F64, ix: F64) -> F64:
    """World positions of cell centres (fractional cells allowed)."""
    ox, oy, yaw = occ.origin
    lx, ly = (np.asarray(ix) + 0.5) * occ.resolution, (np.asarray(iy) + 0.5) * occ.resolution
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([ox + c * lx - s * ly, oy + s * lx + c * ly])


def _xy(p: F64) -> tuple[float, float]:
    return float(p[0]), float(p[1])


# --- boxes -------------------------------------------------------------------------------------


def _find_boxes(
    occ: OccupancyMap, occupied: np.ndarray, opt: MeasureOptions
) -> tuple[list[Box], np.ndarray]:
    """Box-like components and the mask of their cells."""
    labels, n = ndimage.label(occupied, structure=np.ones((3, 3)))
    res = occ.resolution
    boxes: list[Box] = []
    mask = np.zeros_like(occupied)
    max_cells = 4 * opt.max_box_size / res * (1 + 2 * opt.side_band)
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None:
            continue
        span = max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start) * res
        if span > opt.max_box_size * 1.5 + res:
            continue
        iy, ix = np.nonzero(labels[sl] == k)
        if not opt.min_box_cells <= len(iy) <= max_cells:
            continue
        pts = _cell_xy(occ, iy + sl[0].start, ix + sl[1].start)
        c0, w0, d0, yaw = min_area_rect(pts)
        if w0 + res > opt.max_box_size or d0 + res < opt.min_box_side:
            continue
        band = opt.side_band * res
        axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
        q = np.abs((pts - c0) @ axes.T)
        on_side = (q[:, 0] >= w0 / 2 - band) | (q[:, 1] >= d0 / 2 - band)
        if on_side.mean() < opt.box_on_sides or d0 < 2 * band:
            continue  # a filled blob or a stub of wall, not the outline of a box
        centre, w, d, seen = _side_lines(pts, c0, yaw, (band, 0.5 * res, band + 0.5 * res))
        if d > w:
            w, d, yaw = d, w, _wrap_half(yaw + math.pi / 2)
        boxes.append(Box(_xy(centre), w, d, yaw, len(iy), seen))
        mask[sl] |= labels[sl] == k
    return boxes, mask


# --- walls -------------------------------------------------------------------------------------


def _hough_pieces(walls: np.ndarray, opt: MeasureOptions, res: float) -> F64:
    """``(K, 4)`` Hough segments ``x0 y0 x1 y1`` in cell units (column, row)."""
    from skimage.transform import probabilistic_hough_line

    lines = probabilistic_hough_line(
        walls,
        threshold=opt.hough_threshold,
        line_length=max(3, int(round(opt.min_wall_length / res))),
        line_gap=max(1, int(round(opt.max_gap / res))),
        theta=np.linspace(-math.pi / 2, math.pi / 2, 720, endpoint=False),
        rng=0,
    )
    return np.array([[*a, *b] for a, b in lines], dtype=np.float64).reshape(-1, 4)


def _group_collinear(p: F64, angle_tol: float, dist_tol: float) -> list[F64]:
    """Collinear pieces (close in direction and offset) joined, as unions of their rows."""
    d = p[:, 2:] - p[:, :2]
    ang = np.mod(np.arctan2(d[:, 1], d[:, 0]), math.pi)
    normal = np.column_stack([-np.sin(ang), np.cos(ang)])
    mid = (p[:, :2] + p[:, 2:]) / 2
    da = np.abs(ang[:, None] - ang[None, :])
    da = np.minimum(da, math.pi - da)
    off = np.abs(np.einsum("ik,ijk->ij", normal, mid[None, :, :] - mid[:, None, :]))
    near = (da < angle_tol) & (np.maximum(off, off.T) < dist_tol)
    _, comp = connected_components(csr_matrix(near), directed=False)
    return [p[comp == g] for g in np.unique(comp)]


def _line_fit(pts: F64) -> tuple[F64, F64]:
    """Centroid and unit direction of the total-least-squares line through ``pts``."""
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
    return c, vt[0]


def _runs_on_line(cells: F64, c: F64, u: F64, tol: float, gap: float, min_len: float) -> list[F64]:
    """The cells within ``tol`` of the line, split into runs along it at gaps over ``gap``."""
    n = np.array([-u[1], u[0]])
    rel = cells - c
    on = np.abs(rel @ n) <= tol
    pts = cells[on]
    t = rel[on] @ u
    order = np.argsort(t)
    pts, t = pts[order], t[order]
    cuts = np.nonzero(np.diff(t) > gap)[0] + 1
    return [r for r in np.split(pts, cuts) if len(r) >= 2 and np.ptp(r @ u) >= min_len]


def _find_walls(walls: np.ndarray, occ: OccupancyMap, opt: MeasureOptions) -> list[WallSegment]:
    res = occ.resolution
    pieces = _hough_pieces(walls, opt, res)
    if len(pieces) == 0:
        return []
    iy, ix = np.nonzero(walls)
    cells = np.column_stack([ix, iy]).astype(np.float64)  # cell units (column, row)
    tol, gap = opt.line_tolerance, opt.max_gap / res + 1.0
    out: list[tuple[F64, F64, float, int]] = []
    for g in _group_collinear(pieces, math.radians(opt.merge_angle_deg), 2 * tol):
        ends = g.reshape(-1, 2)
        lengths = np.repeat(np.linalg.norm(g[:, 2:] - g[:, :2], axis=1), 2)
        c, u = _line_fit(np.repeat(ends, np.maximum(1, lengths.astype(int)), axis=0))
        for run in _runs_on_line(cells, c, u, tol, gap, opt.min_wall_length / res - 1):
            rc, ru = _line_fit(run)
            t = (run - rc) @ ru
            rms = float(np.sqrt(np.mean(((run - rc) @ np.array([-ru[1], ru[0]])) ** 2)))
            a, b = rc + (t.min() - 0.5) * ru, rc + (t.max() + 0.5) * ru
            out.append((a, b, rms, len(run)))
    segs: list[WallSegment] = []
    kept: list[F64] = []
    for a, b, rms, n in sorted(out, key=lambda s: -s[3]):
        key = np.concatenate([a, b])
        if any(
            min(np.abs(key - k).max(), np.abs(key - k[[2, 3, 0, 1]]).max()) < 2 * tol for k in kept
        ):
            continue  # the same run found from two groups
        kept.append(key)
        xy = _cell_xy(occ, np.array([a[1], b[1]]) - 0.5, np.array([a[0], b[0]]) - 0.5)
        length = float(np.linalg.norm(b - a)) * res
        segs.append(WallSegment(_xy(xy[0]), _xy(xy[1]), length, rms * res, n))
    return segs


# --- rooms -------------------------------------------------------------------------------------


def _door_lines(segs: list[WallSegment], opt: MeasureOptions) -> list[tuple[F64, F64]]:
    """Gaps of up to ``max_door_width`` between collinear wall segments, except where a wall
    crosses both ends of the gap (a corridor between two aligned walls, not a door)."""
    if len(segs) < 2:
        return []
    p = np.array([[*s.start, *s.end] for s in segs])
    a, b = p[:, :2], p[:, 2:]
    u = (b - a) / np.maximum(np.linalg.norm(b - a, axis=1), 1e-12)[:, None]
    n = np.column_stack([-u[:, 1], u[:, 0]])
    # pair (i, j): j's ends in i's frame (along u_i from a_i, across n_i)
    ta = np.einsum("ik,ijk->ij", u, a[None] - a[:, None])
    tb = np.einsum("ik,ijk->ij", u, b[None] - a[:, None])
    off = np.maximum(
        np.abs(np.einsum("ik,ijk->ij", n, a[None] - a[:, None])),
        np.abs(np.einsum("ik,ijk->ij", n, b[None] - a[:, None])),
    )
    length = np.linalg.norm(b - a, axis=1)
    lo, hi = np.minimum(ta, tb), np.maximum(ta, tb)
    ahead = lo > length[:, None]  # j lies beyond i's end, else behind its start
    gap = np.where(ahead, lo - length[:, None], -hi)
    cos_tol = math.cos(math.radians(opt.merge_angle_deg))
    ok = (np.abs(u @ u.T) >= cos_tol) & (off <= 0.15) & (gap > 0) & (gap <= opt.max_door_width)
    ok &= np.triu(np.ones_like(ok), 1)  # each pair once
    out: list[tuple[F64, F64]] = []
    for i, j in zip(*np.nonzero(ok), strict=True):
        t1, t2 = (length[i], lo[i, j]) if ahead[i, j] else (hi[i, j], 0.0)
        e1, e2 = a[i] + t1 * u[i], a[i] + t2 * u[i]
        if not (_crossed(e1, n[i], p) and _crossed(e2, n[i], p)):
            out.append((e1, e2))
    return out


def _crossed(e: F64, n: F64, p: F64, reach: float = 0.3, near: float = 0.2) -> bool:
    """A wall segment (rows of ``p``) passes within ``near`` of ``e`` and reaches ``reach`` to
    both sides of it along ``n``."""
    a, b = p[:, :2], p[:, 2:]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", e - a, d) / np.maximum((d * d).sum(1), 1e-12), 0, 1)
    close = np.linalg.norm(a + t[:, None] * d - e, axis=1) < near
    sa, sb = (a - e) @ n, (b - e) @ n
    return bool(np.any(close & (np.minimum(sa, sb) < -reach) & (np.maximum(sa, sb) > reach)))


def _rasterize(
    occ: OccupancyMap, lines: list[tuple[F64, F64]], shape: tuple[int, int]
) -> np.ndarray:
    """Cells the lines cross, thickened to block 4-connected leaks."""
    out = np.zeros(shape, dtype=bool)
    for a, b in lines:
        n = int(np.ceil(np.linalg.norm(b - a) / (occ.resolution / 3))) + 2
        p = a + np.linspace(0, 1, n)[:, None] * (b - a)
        c = occ.world_to_cell(p)
        ok = (c[:, 0] >= 0) & (c[:, 1] >= 0) & (c[:, 0] < shape[1]) & (c[:, 1] < shape[0])
        out[c[ok, 1], c[ok, 0]] = True
    return ndimage.binary_dilation(out)


def _find_rooms(
    occ: OccupancyMap,
    free: np.ndarray,
    occupied: np.ndarray,
    segs: list[WallSegment],
    opt: MeasureOptions,
) -> list[Room]:
    res = occ.resolution
    doors = _rasterize(occ, _door_lines(segs, opt), free.shape)
    labels, _ = ndimage.label(free & ~doors)  # 4-connected
    rooms: list[Room] = []
    grown = ndimage.binary_dilation
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None:
            continue
        region = labels[sl] == k
        area = float(region.sum()) * res * res
        if area < opt.min_room_area:
            continue
        pad = tuple(slice(max(0, s.start - 4), s.stop + 4) for s in sl)
        reg = labels[pad] == k
        iy, ix = np.nonzero(reg & ~ndimage.binary_erosion(reg))  # its outline is enough
        pts = _cell_xy(occ, iy + pad[0].start, ix + pad[1].start)
        wy, wx = np.nonzero(grown(reg, iterations=3) & occupied[pad])
        wall = _cell_xy(occ, wy + pad[0].start, wx + pad[1].start)
        c0, _, _, yaw = min_area_rect(pts)
        # the wall cells just outside each side of the free cells give that side's centre line
        centre, length, width, _ = _side_lines(pts, c0, yaw, (-0.25 * res, 3.5 * res, 0.0), wall)
        if width > length:
            length, width, yaw = width, length, _wrap_half(yaw + math.pi / 2)
        rooms.append(Room(_xy(centre), length, width, yaw, area))
    return sorted(rooms, key=lambda r: -r.area)


# --- the entry points --------------------------------------------------------------------------


def measure_map(occ: OccupancyMap, options: MeasureOptions | None = None) -> MapMeasurement:
    """Wall segments, boxes and rooms of ``occ`` (positions in its world frame, metres)."""
    opt = options or MeasureOptions()
    g = occ.grid
    occupied = np.isfinite(g) & (g > opt.occupied_thresh)
    if not occupied.any():
        raise InputError("map", "no occupied cells: nothing to measure")
    free = np.isfinite(g) & (g < opt.free_thresh)
    boxes, box_mask = _find_boxes(occ, occupied, opt)
    segs = _find_walls(occupied & ~box_mask, occ, opt)
    rooms = _find_rooms(occ, free, occupied, segs, opt)
    return MapMeasurement(segs, boxes, rooms, occ.resolution)


def tape_measure(
    occ: OccupancyMap,
    a: tuple[float, float],
    b: tuple[float, float],
    opt: MeasureOptions | None = None,
) -> TapeMeasure:
    """The distance from ``a`` to ``b`` and the free span through ``a`` along that line."""
    thresh = (opt or MeasureOptions()).occupied_thresh
    pa, pb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    dist = float(np.linalg.norm(pb - pa))
    if not dist > 0:
        raise ConfigError("the two points of a tape measure must differ")
    u = (pb - pa) / dist
    g = occ.grid
    occupied = np.isfinite(g) & (g > thresh)
    ca = occ.world_to_cell(pa[None])[0]
    if 0 <= ca[0] < occ.width and 0 <= ca[1] < occ.height and occupied[ca[1], ca[0]]:
        raise ConfigError(f"the first point {a} lies in an occupied cell")
    reach = math.hypot(occ.width, occ.height) * occ.resolution + dist
    t = np.arange(0.0, reach, occ.resolution / 4)
    hits: list[tuple[float, F64] | None] = []
    for sign in (-1.0, 1.0):
        c = occ.world_to_cell(pa + sign * t[:, None] * u)
        inside = (c[:, 0] >= 0) & (c[:, 1] >= 0) & (c[:, 0] < occ.width) & (c[:, 1] < occ.height)
        hit = np.zeros(len(t), dtype=bool)
        hit[inside] = occupied[c[inside, 1], c[inside, 0]]
        k = int(np.argmax(hit)) if hit.any() else -1
        if k < 0 or not inside[: k + 1].all():
            hits.append(None)
            continue
        centre = _cell_xy(occ, np.array([c[k, 1]]), np.array([c[k, 0]]))[0]
        s = float((centre - pa) @ u)  # the cell centre projected on the line
        hits.append((s, pa + s * u))
    back, ahead = hits
    span = None if back is None or ahead is None else ahead[0] - back[0]
    return TapeMeasure(
        _xy(pa),
        _xy(pb),
        dist,
        None if back is None else _xy(back[1]),
        None if ahead is None else _xy(ahead[1]),
        span,
    )
