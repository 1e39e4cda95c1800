"""Measuring on a map: walls, boxes, rooms and the tape measure (surveyor.eval.map_measure).

Also holds how the simulated office's true sizes are derived from its exact segments
(``office_truth``) and how a measured map is put in the world's frame (``map_to_world``); the
benchmark (benchmarks/bench_map_measure.py) uses the same helpers.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core.errors import InputError
from surveyor.eval.alignment import umeyama
from surveyor.eval.map_measure import MapMeasurement, measure_map, min_area_rect, tape_measure
from surveyor.io.map_files import OccupancyMap, read_map, write_map
from surveyor.io.tum import read_tum

runner = CliRunner()
RES = 0.05
OFF = 0.013  # the synthetic maps' origin: no line falls on a cell border
TOL = RES + 1e-9


# --- the truth of the simulated office --------------------------------------------------------


def true_boxes(segments: np.ndarray, max_side: float = 4.0) -> list[dict[str, float]]:
    """Rectangles drawn as four consecutive chained segments (``worlds.box``), no side over
    ``max_side``: centre, width (longer side), depth."""
    out = []
    for i in range(len(segments) - 3):
        s = segments[i : i + 4]
        chained = np.allclose(s[:, 2:], np.roll(s[:, :2], -1, axis=0), atol=1e-9)
        sides = np.linalg.norm(s[:, 2:] - s[:, :2], axis=1)
        d = s[:, 2:] - s[:, :2]
        square = abs(d[0] @ d[1]) < 1e-9 * sides[0] * sides[1] + 1e-12
        if chained and square and sides.max() <= max_side and np.isclose(sides[0], sides[2]):
            c = s[:, :2].mean(axis=0)
            out.append({"x": c[0], "y": c[1], "w": max(sides[:2]), "d": min(sides[:2])})
    return out


def _door_gaps(segments: np.ndarray, max_door: float = 2.6) -> list[np.ndarray]:
    """Gaps of up to ``max_door`` between segments on one axis-aligned line, unless walls
    cross both ends of the gap (a corridor between aligned walls)."""

    def crossed(p: np.ndarray, along: int) -> bool:  # a wall running along ``along`` through p
        c = 1 - along  # its constant coordinate
        on = (np.abs(segments[:, c] - segments[:, c + 2]) < 1e-9) & (
            np.abs(segments[:, c] - p[c]) < 1e-6
        )
        lo = np.minimum(segments[:, along], segments[:, along + 2])
        hi = np.maximum(segments[:, along], segments[:, along + 2])
        return bool(np.any(on & (lo < p[along] - 0.3) & (hi > p[along] + 0.3)))

    gaps = []
    for axis in (0, 1):  # segments running along x (axis 0) or y (axis 1)
        o = 1 - axis
        along = np.abs(segments[:, o] - segments[:, o + 2]) < 1e-9
        for line in np.unique(np.round(segments[along, o], 6)):
            s = segments[along & (np.abs(segments[:, o] - line) < 1e-6)]
            iv = np.sort(np.sort(s[:, [axis, axis + 2]], axis=1), axis=0)
            for (_, e1), (s2, _) in zip(iv[:-1], iv[1:], strict=True):
                if 0 < s2 - e1 <= max_door:
                    a, b = np.zeros(2), np.zeros(2)
                    a[axis], b[axis], a[o], b[o] = e1, s2, line, line
                    if not (crossed(a, o) and crossed(b, o)):
                        gaps.append(np.array([*a, *b]))
    return gaps


def true_rooms(segments: np.ndarray, res: float = 0.02, min_area: float = 2.0) -> list[dict]:
    """Free regions of the world (axis-aligned walls) with the doors closed and the boxes
    filled, each as its bounding box snapped to the wall lines: centre, length, width."""
    from skimage.draw import polygon

    lo = segments.reshape(-1, 2).min(axis=0) - 0.5
    shape = tuple(np.ceil((segments.reshape(-1, 2).max(axis=0) + 0.5 - lo) / res).astype(int))
    wall = np.zeros(shape[::-1], dtype=bool)
    for s in [*segments, *_door_gaps(segments)]:
        t = np.linspace(0, 1, int(np.hypot(s[2] - s[0], s[3] - s[1]) / (res / 4)) + 2)
        c = np.floor((s[:2] + t[:, None] * (s[2:] - s[:2]) - lo) / res).astype(int)
        wall[c[:, 1], c[:, 0]] = True
    for i in range(len(segments) - 3):  # fill every box outline's inside
        s = segments[i : i + 4]
        if np.allclose(s[:, 2:], np.roll(s[:, :2], -1, axis=0)) and np.ptp(s[:, 0]) < 4.1:
            p = (s[:, :2] - lo) / res
            rr, cc = polygon(p[:, 1], p[:, 0], wall.shape)
            wall[rr, cc] = True
    labels, _ = ndimage.label(~wall)
    xs = np.unique(segments[np.abs(segments[:, 0] - segments[:, 2]) < 1e-9, 0])
    ys = np.unique(segments[np.abs(segments[:, 1] - segments[:, 3]) < 1e-9, 1])
    snap = lambda v, lines: float(lines[np.argmin(np.abs(lines - v))])  # noqa: E731
    out = []
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        area = float((labels[sl] == k).sum()) * res * res
        if area < min_area or sl[0].start == 0 or sl[1].start == 0:
            continue  # a sliver, or the outside (it touches the border)
        x0, x1 = snap(lo[0] + sl[1].start * res, xs), snap(lo[0] + sl[1].stop * res, xs)
        y0, y1 = snap(lo[1] + sl[0].start * res, ys), snap(lo[1] + sl[0].stop * res, ys)
        w, h = x1 - x0, y1 - y0
        out.append({"x": (x0 + x1) / 2, "y": (y0 + y1) / 2, "l": max(w, h), "w": min(w, h)})
    return out


def map_to_world(map_dir: Path, sim_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """``R, t`` taking map-frame points to the world: the mapped trajectory aligned (SE(2)) on
    the ground truth at the same stamps."""
    est, gt = read_tum(map_dir / "trajectory.tum"), read_tum(sim_dir / "ground_truth.tum")
    ref = np.column_stack([np.interp(est.stamps, gt.stamps, gt.positions[:, i]) for i in (0, 1)])
    r, t, _ = umeyama(est.positions[:, :2], ref)
    return r, t


def compare_office(m: MapMeasurement, segments: np.ndarray, r: np.ndarray, t: np.ndarray):
    """Rows (kind, true centre, true dims, measured dims, errors) for every true box and room
    with a measured one within 0.3 m (boxes) / 1 m (rooms) of it; None where none is."""
    rows = []
    for kind, truth, found, dims in (
        ("box", true_boxes(segments), m.boxes, ("w", "d")),
        ("room", true_rooms(segments), m.rooms, ("l", "w")),
    ):
        got = [(r @ np.array(f.centre) + t, f) for f in found]
        for tr in truth:
            c = np.array([tr["x"], tr["y"]])
            d = [np.linalg.norm(g - c) for g, _ in got]
            k = int(np.argmin(d)) if d else -1
            near = k >= 0 and d[k] < (0.3 if kind == "box" else 1.0)
            meas = None
            if near:
                f = got[k][1]
                meas = (f.width, f.depth) if kind == "box" else (f.length, f.width)
            true = (tr[dims[0]], tr[dims[1]])
            err = None if meas is None else (meas[0] - true[0], meas[1] - true[1])
            rows.append({"kind": kind, "centre": c.tolist(), "true": true, "measured": meas,
                         "error": err})  # fmt: skip
    return rows


# --- synthetic maps ----------------------------------------------------------------------------


def rect_sides(cx: float, cy: float, w: float, d: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    k = np.array([(-w / 2, -d / 2), (w / 2, -d / 2), (w / 2, d / 2), (-w / 2, d / 2)])
    p = k @ np.array([[c, s], [-s, c]]) + (cx, cy)
    return np.array([[*p[i], *p[(i + 1) % 4]] for i in range(4)])


def raster(
    segments: np.ndarray,
    size: tuple[float, float],
    holes: list[np.ndarray] = (),
    outside: np.ndarray | None = None,
):
    """A map (``RES`` cells, origin ``OFF``) free everywhere but the cells the segments cross
    (occupied), the insides of the ``holes`` rectangles and what is outside the rectangle
    ``outside`` (x0, y0, x1, y1) (unknown)."""
    from skimage.draw import polygon

    w, h = int(round(size[0] / RES)), int(round(size[1] / RES))
    g = np.zeros((h, w), dtype=np.float32)
    if outside is not None:
        x, y = (np.arange(w) + 0.5) * RES + OFF, (np.arange(h) + 0.5) * RES + OFF
        inside_x = (x > outside[0]) & (x < outside[2])
        g[~(((y > outside[1]) & (y < outside[3]))[:, None] & inside_x[None, :])] = np.nan
    for sides in holes:
        p = (sides[:, :2] - OFF) / RES - 0.5
        rr, cc = polygon(p[:, 1], p[:, 0], g.shape)
        g[rr, cc] = np.nan
    for s in segments:
        t = np.linspace(0, 1, int(np.hypot(s[2] - s[0], s[3] - s[1]) / (RES / 8)) + 2)
        c = np.floor((s[:2] + t[:, None] * (s[2:] - s[:2]) - OFF) / RES).astype(int)
        g[c[:, 1], c[:, 0]] = 1.0
    return OccupancyMap(g, RES, (OFF, OFF, 0.0))


ROOM = np.array([[1, 1, 9, 1], [9, 1, 9, 7], [9, 7, 1, 7], [1, 7, 1, 1]], dtype=float)
BOXES = [(3.0, 3.0, 1.2, 0.6, 0.0), (6.5, 4.5, 1.0, 0.5, 0.4), (3.5, 5.6, 0.8, 0.8, 1.1)]


@pytest.fixture(scope="module")
def synthetic() -> tuple[OccupancyMap, MapMeasurement]:
    boxes = [rect_sides(*b) for b in BOXES]
    stub = np.array([[5.0, 1.0, 5.0, 3.2]])  # a wall standing out of the bottom one, 2.2 m
    occ = raster(np.vstack([ROOM, stub, *boxes]), (10.0, 8.0), boxes, np.array([1, 1, 9, 7.0]))
    return occ, measure_map(occ)


def test_boxes_recovered_within_one_cell(synthetic) -> None:
    _, m = synthetic
    assert len(m.boxes) == len(BOXES)
    for cx, cy, w, d, yaw in BOXES:
        b = min(m.boxes, key=lambda b: math.dist(b.centre, (cx, cy)))
        assert math.dist(b.centre, (cx, cy)) <= TOL
        assert abs(b.width - w) <= TOL and abs(b.depth - d) <= TOL, (b, w, d)
        assert b.sides == 4
        if w > d:  # a square's heading is defined modulo 90°
            assert abs(math.remainder(b.yaw - yaw, math.pi)) < math.radians(3)


def test_wall_lengths(synthetic) -> None:
    _, m = synthetic
    for s in ROOM:
        hits = [
            g
            for g in m.segments
            if min(
                math.dist(g.start, s[:2]) + math.dist(g.end, s[2:]),
                math.dist(g.start, s[2:]) + math.dist(g.end, s[:2]),
            )
            < 4 * RES
        ]
        assert hits, f"wall {s} not found"
        assert abs(hits[0].length - math.dist(s[:2], s[2:])) <= TOL
        assert hits[0].rms < RES / 2
    stub = [g for g in m.segments if abs(g.start[0] - 5.0) < RES and abs(g.end[0] - 5.0) < RES]
    assert stub and abs(max(g.length for g in stub) - 2.2) <= 2 * TOL  # meets the bottom wall


def test_room_between_wall_centre_lines(synthetic) -> None:
    _, m = synthetic
    big = m.rooms[0]
    assert abs(big.length - 8.0) <= TOL and abs(big.width - 6.0) <= TOL
    assert math.dist(big.centre, (5.0, 4.0)) <= TOL


def test_tape_measures_corridor_width() -> None:
    walls = np.array([[0.5, 1.0, 9.5, 1.0], [0.5, 3.2, 9.5, 3.2]])
    occ = raster(walls, (10.0, 4.5))
    t = tape_measure(occ, (5.0, 2.0), (5.3, 2.9))  # slanted: the span is along that line
    assert t.distance == pytest.approx(math.hypot(0.3, 0.9))
    slant = 2.2 / (0.9 / math.hypot(0.3, 0.9))
    assert t.span is not None and abs(t.span - slant) <= 2 * TOL
    t = tape_measure(occ, (5.0, 2.0), (5.0, 3.0))
    assert t.span is not None and abs(t.span - 2.2) <= TOL
    assert t.hit_back is not None and abs(t.hit_back[1] - 1.0) <= TOL
    open_end = tape_measure(occ, (5.0, 2.0), (6.0, 2.0))  # along the corridor: off the map
    assert open_end.span is None


def test_cli_json_and_between(tmp_path: Path) -> None:
    walls = np.array([[0.5, 1.0, 9.5, 1.0], [0.5, 3.2, 9.5, 3.2]])
    write_map(raster(walls, (10.0, 4.5)), tmp_path / "corridor.yaml")
    r = runner.invoke(
        app,
        ["measure", str(tmp_path / "corridor.yaml"), "--json", "--between", "5,2,5,3",
         "-o", str(tmp_path / "out")],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert abs(res["between"][0]["span"] - 2.2) <= TOL
    assert len(res["segments"]) == 2
    assert all(abs(s["length"] - 9.0) <= TOL for s in res["segments"])
    assert (tmp_path / "out" / "measure.png").stat().st_size > 10_000
    table = runner.invoke(app, ["measure", str(tmp_path / "corridor.yaml")])
    assert table.exit_code == 0 and "2 wall segments" in table.stdout


def test_empty_map_is_a_typed_error(tmp_path: Path) -> None:
    occ = OccupancyMap(np.zeros((40, 40), dtype=np.float32), RES)
    with pytest.raises(InputError, match="no occupied cells"):
        measure_map(occ)
    write_map(occ, tmp_path / "empty.yaml")
    r = runner.invoke(app, ["measure", str(tmp_path / "empty.yaml")])
    assert r.exit_code == 2 and "no occupied cells" in r.output
    bad = runner.invoke(app, ["measure", str(tmp_path / "empty.yaml"), "--between", "1,2,3"])
    assert bad.exit_code == 2 and "x1,y1,x2,y2" in bad.output


@settings(max_examples=60, deadline=None)
@given(
    w=st.floats(0.1, 20.0),
    d=st.floats(0.1, 20.0),
    yaw=st.floats(-math.pi, math.pi),
    cx=st.floats(-50, 50),
    cy=st.floats(-50, 50),
    seed=st.integers(0, 2**31),
)
def test_min_area_rect_recovers_rectangles(w, d, yaw, cx, cy, seed) -> None:
    rng = np.random.default_rng(seed)
    s = rect_sides(cx, cy, w, d, yaw)
    inside = rng.uniform(-0.5, 0.5, (30, 2)) * (w, d)
    c, sn = math.cos(yaw), math.sin(yaw)
    pts = np.vstack([s[:, :2], inside @ np.array([[c, sn], [-sn, c]]) + (cx, cy)])
    centre, mw, md, myaw = min_area_rect(pts)
    assert mw == pytest.approx(max(w, d), abs=1e-6) and md == pytest.approx(min(w, d), abs=1e-6)
    assert np.allclose(centre, (cx, cy), atol=1e-6)
    assert -math.pi / 2 < myaw <= math.pi / 2
    if abs(w - d) > 1e-3:
        along = yaw if w > d else yaw + math.pi / 2
        assert abs(math.remainder(myaw - along, math.pi)) < 1e-6


# --- the simulated office ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def office(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[dict], Path]:
    """``surveyor sim office --seed 1`` mapped by ``surveyor map``, measured, compared."""
    from surveyor.sim.worlds import get_world

    root = tmp_path_factory.mktemp("office")
    r = runner.invoke(app, ["sim", "office", "-o", str(root / "sim"), "--seed", "1"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["map", str(root / "sim"), "-o", str(root / "map"), "--quiet"])
    assert r.exit_code == 0, r.output
    m = measure_map(read_map(root / "map" / "map.yaml"))
    rot, t = map_to_world(root / "map", root / "sim")
    return compare_office(m, get_world("office").segments, rot, t), root


def test_office_sizes_within_3_cm(office) -> None:
    rows, _ = office
    for kind, least in (("box", 6), ("room", 6)):
        found = [r for r in rows if r["kind"] == kind and r["error"] is not None]
        assert len(found) >= least, f"only {len(found)} {kind}es matched"
        mean = float(np.mean(np.abs([e for r in found for e in r["error"]])))
        assert mean <= 0.03, f"{kind} mean error {mean:.4f} m"
