"""Numba kernel of OctoMap's scan insertion (``insertPointCloud``) into the leaf table.

It follows ``computeUpdate`` then one ``updateNode`` per cell: every endpoint's cell is
occupied; every ray from the origin to an endpoint frees the cells it crosses (3D DDA,
Amanatides & Woo, endpoint cell excluded); a point beyond the maximum range gives a ray
clipped at that range, all free. Each cell is updated at most once per scan, and a cell that
is an endpoint is not freed by any ray of the same scan. Coordinates are float32 and the
DDA's arithmetic mirrors OctoMap's (float32 points and direction, float64 voxel borders), so
the cells crossed are the same ones.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from surveyor.mapping3d.octree_kernels import ROOM, update_cell
from surveyor.mapping3d.octree_table import COARSE, KEY_OFFSET, needs_room, rehash

# scan statistics (indices into the int64 array insert_scan_kernel returns)
NONFINITE, OUT_OF_BOUNDS, CLIPPED, OCCUPIED, FREE = 0, 1, 2, 3, 4


@njit(cache=True)
def coord_key(c: float, inv_res: float) -> int:
    """OctoMap's ``coordToKeyChecked`` of one coordinate: the key, or -1 when outside."""
    v = math.floor(inv_res * c)
    if not (-KEY_OFFSET <= v < KEY_OFFSET):
        return -1
    return int(v) + KEY_OFFSET


@njit(cache=True)
def ray_keys(
    o: np.ndarray, e: np.ndarray, ko: np.ndarray, ke: np.ndarray, res: float, buf: np.ndarray
) -> int:
    """OctoMap's ``computeRayKeys``: the keys of the cells from origin ``o`` to end ``e``
    (float32 (3,)), origin cell included, end cell excluded, into ``buf`` (K,3); returns K.
    ``ko``/``ke`` are the origin's and the end's keys."""
    if ko[0] == ke[0] and ko[1] == ke[1] and ko[2] == ke[2]:
        return 0
    d = np.empty(3, dtype=np.float32)
    for i in range(3):
        d[i] = e[i] - o[i]
    nsq = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    length = np.float32(math.sqrt(np.float64(nsq)))
    step = np.zeros(3, dtype=np.int64)
    t_max = np.empty(3, dtype=np.float64)
    t_delta = np.empty(3, dtype=np.float64)
    cur = ko.copy()
    for i in range(3):
        d[i] = d[i] / length
        if d[i] > 0.0:
            step[i] = 1
        elif d[i] < 0.0:
            step[i] = -1
        if step[i] != 0:
            border = (np.float64(cur[i] - KEY_OFFSET) + 0.5) * res
            border += np.float64(np.float32(step[i] * res * 0.5))
            t_max[i] = (border - np.float64(o[i])) / np.float64(d[i])
            t_delta[i] = res / abs(np.float64(d[i]))
        else:
            t_max[i] = np.inf
            t_delta[i] = np.inf
    n = 0
    buf[n, 0], buf[n, 1], buf[n, 2] = cur[0], cur[1], cur[2]
    n += 1
    while n < buf.shape[0]:
        if t_max[0] < t_max[1]:
            dim = 0 if t_max[0] < t_max[2] else 2
        else:
            dim = 1 if t_max[1] < t_max[2] else 2
        cur[dim] += step[dim]
        t_max[dim] += t_delta[dim]
        if cur[0] == ke[0] and cur[1] == ke[1] and cur[2] == ke[2]:
            break
        if min(t_max[0], min(t_max[1], t_max[2])) > length:
            break
        buf[n, 0], buf[n, 1], buf[n, 2] = cur[0], cur[1], cur[2]
        n += 1
    return n


@njit(cache=True)
def _point_key(p: np.ndarray, inv_res: float, k: np.ndarray) -> bool:
    for a in range(3):
        k[a] = coord_key(np.float64(p[a]), inv_res)
        if k[a] < 0:
            return False
    return True


@njit(cache=True)
def _ray_end(p: np.ndarray, o: np.ndarray, max_range: float, end: np.ndarray) -> bool:
    """``end`` = ``p``, or the point at ``max_range`` towards it; True when clipped."""
    d = np.empty(3, dtype=np.float32)
    for a in range(3):
        d[a] = p[a] - o[a]
    norm = math.sqrt(np.float64(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]))
    if max_range < 0.0 or norm <= max_range:
        end[:] = p
        return False
    inv = np.float32(norm)
    r = np.float32(max_range)
    for a in range(3):
        end[a] = o[a] + (d[a] / inv) * r
    return True


@njit(cache=True)
def _scan_box(
    points: np.ndarray,
    valid: np.ndarray,
    origin: np.ndarray,
    max_range: float,
    inv_res: float,
    max_bits: int,
) -> np.ndarray:
    """Key box (lo x, y, z, size x, y, z) of a scan's rays, shrunk about the origin until it
    holds at most ``max_bits`` cells: the cells whose per-scan mark is a bit, not a stamp."""
    lo = np.full(3, KEY_OFFSET * 2, dtype=np.int64)
    hi = np.zeros(3, dtype=np.int64)
    end = np.empty(3, dtype=np.float32)
    k = np.empty(3, dtype=np.int64)
    ko = np.empty(3, dtype=np.int64)
    _point_key(origin, inv_res, ko)
    for a in range(3):
        lo[a], hi[a] = ko[a], ko[a]
    for i in range(points.shape[0]):
        if valid[i]:
            _ray_end(points[i], origin, max_range, end)
            if _point_key(end, inv_res, k):
                for a in range(3):
                    lo[a], hi[a] = min(lo[a], k[a]), max(hi[a], k[a])
    box = np.empty(6, dtype=np.int64)
    for a in range(3):
        box[a], box[3 + a] = lo[a], hi[a] - lo[a] + 1
    while box[3] * box[4] * box[5] > max_bits:
        for a in range(3):  # halve each side about the origin
            if box[3 + a] > 1:
                box[3 + a] = (box[3 + a] + 1) // 2
                box[a] = max(box[a], ko[a] - box[3 + a] // 2)
                box[a] = min(box[a], ko[a])
    return box


@njit(cache=True, inline="always")
def _first_visit(bits: np.ndarray, box: np.ndarray, x: int, y: int, z: int) -> int:
    """1 the first time a scan reaches cell (x, y, z) of its box, 0 after; -1 outside it."""
    dx, dy, dz = x - box[0], y - box[1], z - box[2]
    if dx < 0 or dy < 0 or dz < 0 or dx >= box[3] or dy >= box[4] or dz >= box[5]:
        return -1
    idx = (dx * box[4] + dy) * box[5] + dz
    w, b = idx >> 6, np.uint64(1) << np.uint64(idx & 63)
    if bits[w] & b:
        return 0
    bits[w] |= b
    return 1


@njit(cache=True)
def _free_ray(
    codes, vals, stamps, meta, depth_count, bits, box, buf, m, miss, stamp, cmin, cmax
) -> int:  # noqa: ANN001
    """The misses of one ray's cells ``buf[:m]`` (the table has room for them); how many
    cells were updated."""
    n = 0
    for j in range(m):
        x, y, z = buf[j, 0], buf[j, 1], buf[j, 2]
        first = _first_visit(bits, box, x, y, z)
        if first != 0:
            n += update_cell(
                codes,
                vals,
                stamps,
                meta,
                depth_count,
                x,
                y,
                z,
                miss,
                stamp if first < 0 else 0,
                cmin,
                cmax,
            )
    return n


@njit(cache=True)
def insert_scan_kernel(
    codes: np.ndarray,
    vals: np.ndarray,
    stamps: np.ndarray,
    meta: np.ndarray,
    depth_count: np.ndarray,
    points: np.ndarray,
    ray_ends: np.ndarray,
    origin: np.ndarray,
    max_range: float,
    res: float,
    hit: float,
    miss: float,
    cmin: float,
    cmax: float,
    stamp: int,
    max_bits: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Insert one scan: ``points`` (N,3) float32 in the map frame, ``origin`` (3,) float32.
    Endpoints first (hits), then the rays to ``ray_ends`` (N,3; ``points`` for OctoMap's
    behaviour, nearer to keep the cells before a point from being cleared) (misses, skipping
    cells this scan already updated:
    a bit per cell of the scan's box of at most ``max_bits`` cells, a stamp outside it).
    Returns the table's arrays and the counts (see NONFINITE ... FREE)."""
    stats = np.zeros(5, dtype=np.int64)
    inv_res = 1.0 / res
    n = points.shape[0]
    valid = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        p = points[i]
        valid[i] = np.isfinite(p[0]) and np.isfinite(p[1]) and np.isfinite(p[2])
        stats[NONFINITE] += not valid[i]
    box = _scan_box(points, valid, origin, max_range, inv_res, max_bits)
    bits = np.zeros((box[3] * box[4] * box[5] + 63) // 64, dtype=np.uint64)
    end = np.empty(3, dtype=np.float32)
    k = np.empty(3, dtype=np.int64)
    for i in range(n):
        if not valid[i]:
            continue
        if _ray_end(points[i], origin, max_range, end):
            stats[CLIPPED] += 1
            continue
        if not _point_key(points[i], inv_res, k):
            stats[OUT_OF_BOUNDS] += 1
            continue
        if needs_room(codes, meta, ROOM):
            codes, vals, stamps = rehash(codes, vals, stamps, meta, meta[0] + ROOM)
        first = _first_visit(bits, box, k[0], k[1], k[2])
        if first != 0:
            s = stamp if first < 0 else 0
            stats[OCCUPIED] += update_cell(
                codes, vals, stamps, meta, depth_count, k[0], k[1], k[2], hit, s, cmin, cmax
            )
    ko = np.empty(3, dtype=np.int64)
    if not _point_key(origin, inv_res, ko):
        return codes, vals, stamps, stats
    buf = np.empty((1024, 3), dtype=np.int64)
    for i in range(n):
        if not valid[i]:
            continue
        _ray_end(ray_ends[i], origin, max_range, end)
        if not _point_key(end, inv_res, k):
            continue
        need = abs(k[0] - ko[0]) + abs(k[1] - ko[1]) + abs(k[2] - ko[2]) + 2
        if need > buf.shape[0]:
            buf = np.empty((2 * need, 3), dtype=np.int64)
        m = ray_keys(origin, end, ko, k, res, buf)
        per_cell = ROOM if meta[COARSE] > 0 else 1
        if needs_room(codes, meta, m * per_cell):
            codes, vals, stamps = rehash(codes, vals, stamps, meta, meta[0] + m * per_cell)
        stats[FREE] += _free_ray(
            codes, vals, stamps, meta, depth_count, bits, box, buf, m, miss, stamp, cmin, cmax
        )
    return codes, vals, stamps, stats


@njit(cache=True)
def _spread10(v: int) -> int:
    v &= 0x3FF
    v = (v | (v << 16)) & 0x030000FF
    v = (v | (v << 8)) & 0x0300F00F
    v = (v | (v << 4)) & 0x030C30C3
    return (v | (v << 2)) & 0x09249249


@njit(cache=True)
def ray_order(points: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Order of the rays by direction (Morton code of the direction quantised on a cube's
    faces), so consecutive rays cross neighbouring cells; the result does not depend on it."""
    codes = np.empty(points.shape[0], dtype=np.int64)
    for i in range(points.shape[0]):
        d = np.empty(3, dtype=np.float64)
        for a in range(3):
            d[a] = np.float64(points[i, a]) - np.float64(origin[a])
        m = max(abs(d[0]), max(abs(d[1]), abs(d[2])))
        if not (m > 0.0 and np.isfinite(m)):
            codes[i] = 0
            continue
        q = np.empty(3, dtype=np.int64)
        for a in range(3):
            q[a] = int((d[a] / m + 1.0) * 511.5)
        codes[i] = _spread10(q[0]) | (_spread10(q[1]) << 1) | (_spread10(q[2]) << 2)
    return np.argsort(codes)
