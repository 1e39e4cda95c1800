"""Map comparison: alignment of a known transform, SSIM, map distances, typed errors, the CLI
on maps of simulated worlds (same world from two seeds, a different world)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.eval.map_compare import (
    EmptyMapError,
    MapCompareOptions,
    NoOverlapError,
    compare_maps,
    resample_into,
)
from surveyor.io.map_files import OccupancyMap, read_map

RES = 0.05
# an asymmetric floor plan (metres): outer L-shaped wall, inner walls, a box
WALLS = np.array(
    [
        [0.0, 0.0, 7.0, 0.0],
        [7.0, 0.0, 7.0, 3.5],
        [7.0, 3.5, 4.0, 3.5],
        [4.0, 3.5, 4.0, 6.0],
        [4.0, 6.0, 0.0, 6.0],
        [0.0, 6.0, 0.0, 0.0],
        [2.0, 0.0, 2.0, 2.5],
        [4.0, 1.5, 5.5, 1.5],
        [1.0, 4.5, 2.5, 4.5],
        [5.5, 2.5, 6.2, 2.5],
        [6.2, 2.5, 6.2, 3.0],
        [0.0, 3.0, 1.2, 3.0],
    ]
)


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def rasterize(walls: np.ndarray, pad: float = 1.0) -> OccupancyMap:
    """A fully known map (free 0, wall cells 1) of line segments, framed with ``pad`` m; the
    grid is offset by half a cell so walls on round coordinates run through cell centres."""
    pts = np.concatenate(
        [np.linspace(w[:2], w[2:], int(np.hypot(*(w[2:] - w[:2])) / (RES / 4)) + 2) for w in walls]
    )
    lo = np.floor((pts.min(axis=0) - pad) / RES) * RES - RES / 2
    hi = pts.max(axis=0) + pad
    w, h = (np.ceil((hi - lo) / RES)).astype(int)
    grid = np.zeros((h, w), dtype=np.float32)
    cells = np.floor((pts - lo) / RES).astype(int)
    grid[cells[:, 1], cells[:, 0]] = 1.0
    return OccupancyMap(grid, RES, (float(lo[0]), float(lo[1]), 0.0))


def moved_walls(t: tuple[float, float, float]) -> np.ndarray:
    """The walls in a frame B such that ``p_A = R(yaw) p_B + (x, y)``."""
    r = _rot(t[2])
    ends = WALLS.reshape(-1, 2)
    return ((ends - t[:2]) @ r).reshape(-1, 4)  # R^T (p - t), row vectors


MAP_A = rasterize(WALLS)


def yaw_diff(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


@settings(max_examples=6, deadline=None)
@given(
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.floats(-math.pi, math.pi, exclude_max=True),
)
def test_a_known_transform_is_recovered(x: float, y: float, yaw: float) -> None:
    b = rasterize(moved_walls((x, y, yaw)))
    r = compare_maps(MAP_A, b)
    tx, ty, tyaw = r.transform
    assert math.hypot(tx - x, ty - y) <= RES  # within one cell
    assert math.degrees(yaw_diff(tyaw, yaw)) <= 0.5
    assert r.aligned and r.distance_p95_m <= 2 * RES


def test_known_area_of_b_outside_a_is_measured_one_way() -> None:
    """A map that saw less (half of A cut away) is wholly known to A; one with a corridor A
    never saw (the grid grown by 2 m of free, walled space) is not."""
    g = MAP_A.grid
    half = OccupancyMap(g[:, : g.shape[1] // 2].copy(), MAP_A.resolution, MAP_A.origin)
    less = compare_maps(MAP_A, half, transform=(0.0, 0.0, 0.0))
    assert less.b_known_in_a == pytest.approx(1.0) and less.overlap < 0.6
    extra_cells = int(2.0 / RES)
    grown = np.pad(g, ((0, 0), (0, extra_cells)), constant_values=0.0)
    grown[[0, -1], g.shape[1] :] = 1.0
    more = compare_maps(MAP_A, OccupancyMap(grown, MAP_A.resolution, MAP_A.origin), (0.0, 0.0, 0.0))
    assert more.b_known_in_a == pytest.approx(g.shape[1] / grown.shape[1], abs=1e-6)


def test_known_area_near_a_forgives_a_cell_not_a_corridor() -> None:
    """B knowing one column of cells beyond A's known area (a ray's end a cell longer) is near
    A; B knowing a 2 m strip A never saw is not, beyond the tolerance of two cells."""
    g = MAP_A.grid
    cols = g.shape[1]

    def cut(k: int) -> OccupancyMap:  # A with its last k columns unknown
        a = g.copy()
        a[:, cols - k :] = np.nan
        return OccupancyMap(a, MAP_A.resolution, MAP_A.origin)

    one = compare_maps(cut(1), MAP_A, transform=(0.0, 0.0, 0.0))
    assert one.b_known_in_a < 1.0 and one.b_known_near_a == pytest.approx(1.0)
    strip = int(2.0 / RES)
    more = compare_maps(cut(strip), MAP_A, transform=(0.0, 0.0, 0.0))
    tolerated = int(round(MapCompareOptions().known_tolerance_m / RES))
    assert more.b_known_in_a == pytest.approx((cols - strip) / cols, abs=1e-6)
    assert more.b_known_near_a == pytest.approx((cols - strip + tolerated) / cols, abs=1e-6)


def test_ssim_of_a_map_with_itself_is_one() -> None:
    given_t = compare_maps(MAP_A, MAP_A, transform=(0.0, 0.0, 0.0))
    assert given_t.ssim == pytest.approx(1.0, abs=1e-9)
    assert given_t.overlap == 1.0 and given_t.distance_mean_m == 0.0
    aligned = compare_maps(MAP_A, MAP_A)
    assert aligned.ssim == pytest.approx(1.0, abs=1e-9)
    assert math.hypot(*aligned.transform[:2]) < RES / 2 and abs(aligned.transform[2]) < 1e-3


def test_distances_of_identical_maps_are_zero() -> None:
    r = compare_maps(MAP_A, MAP_A, transform=(0.0, 0.0, 0.0))
    assert r.distance_mean_m == r.distance_p95_m == 0.0
    assert r.distance_a_to_b_p95_m == r.distance_b_to_a_p95_m == 0.0


def test_a_shifted_copy_without_alignment_is_as_far_as_the_shift() -> None:
    # vertical walls 1 m apart: every wall cell is exactly the shift away from the copy's
    walls = np.array([[x, 0.0, x, 3.0] for x in (0.0, 1.0, 2.5, 3.5)])
    a = rasterize(walls)
    shift = 3 * RES
    b = OccupancyMap(a.grid, RES, (a.origin[0] + shift, a.origin[1], 0.0))
    r = compare_maps(a, b, transform=(0.0, 0.0, 0.0))
    for v in (r.distance_mean_m, r.distance_p95_m, r.distance_a_to_b_mean_m):
        assert v == pytest.approx(shift)
    assert r.distance_b_to_a_mean_m == pytest.approx(shift)
    assert r.ssim < 0.9
    # with alignment the shift is found and the distances vanish
    aligned = compare_maps(a, b)
    assert aligned.transform[0] == pytest.approx(-shift, abs=RES / 2)  # B lies +shift of A
    assert aligned.distance_p95_m == 0.0


def test_resampling_under_a_transform_moves_the_cells() -> None:
    b = OccupancyMap(MAP_A.grid, RES, (MAP_A.origin[0] + 1.0, MAP_A.origin[1], 0.0))
    back = resample_into(MAP_A, b, (-1.0, 0.0, 0.0))
    np.testing.assert_array_equal(back, MAP_A.grid)


def test_typed_errors() -> None:
    empty = OccupancyMap(np.zeros_like(MAP_A.grid), RES, MAP_A.origin)
    with pytest.raises(EmptyMapError, match="map B"):
        compare_maps(MAP_A, empty)
    with pytest.raises(EmptyMapError, match="map A"):
        compare_maps(empty, MAP_A, transform=(0.0, 0.0, 0.0))
    unknown = OccupancyMap(np.full_like(MAP_A.grid, np.nan), RES, MAP_A.origin)
    with pytest.raises(EmptyMapError):
        compare_maps(MAP_A, unknown)
    with pytest.raises(NoOverlapError):
        compare_maps(MAP_A, MAP_A, transform=(100.0, 0.0, 0.0))


# -- the CLI on maps of simulated worlds ------------------------------------------------------

# robot time of each simulated run: the office's in 25 s covers ~170 m² (the test below checks
# it is a real map), the corridor's in 15 s is enough to be a different world
SIM_SECONDS = {"office": "25", "corridor": "15"}
runner = CliRunner()


def _mapped(root: Path, world: str, seed: int) -> Path:
    sim, out = root / f"{world}{seed}", root / f"{world}{seed}_map"
    args = ["sim", world, "-o", str(sim), "--seed", str(seed), "--duration", SIM_SECONDS[world]]
    done = runner.invoke(app, args)
    assert done.exit_code == 0, done.output
    done = runner.invoke(app, ["map", str(sim), "-o", str(out), "--quiet"])
    assert done.exit_code == 0, done.output
    shutil.rmtree(sim)
    return out / "map.yaml"


@pytest.fixture(scope="module")
def sim_maps(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """``surveyor sim`` + ``surveyor map``: the office from seeds 1 and 2, the corridor."""
    root = tmp_path_factory.mktemp("sim_maps")
    return {
        "office1": _mapped(root, "office", 1),
        "office2": _mapped(root, "office", 2),
        "corridor": _mapped(root, "corridor", 1),
    }


def _compare(*args: str) -> dict:
    done = runner.invoke(app, ["compare-maps", *args, "--json"])
    assert done.exit_code == 0, done.output
    return json.loads(done.stdout)


def test_the_office_map_of_the_short_run_is_meaningful(sim_maps: dict[str, Path]) -> None:
    m = read_map(sim_maps["office1"])
    assert np.count_nonzero(m.known) * m.resolution**2 > 120.0  # m² of the office seen
    assert np.count_nonzero(m.grid > 0.65) * m.resolution > 40.0  # m of walls, roughly


def test_same_world_from_two_seeds_is_similar(sim_maps: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    r = _compare(str(sim_maps["office1"]), str(sim_maps["office2"]), "-o", str(out))
    assert r["ssim"] >= 0.8
    assert r["distance_mean_m"] < 0.1 and r["overlap"] > 0.7
    assert len(r["transform"]) == 3 and r["aligned"]
    assert (out / "overlay.png").stat().st_size > 0
    assert json.loads((out / "compare.json").read_text())["ssim"] == r["ssim"]


def test_different_worlds_are_not(sim_maps: dict[str, Path]) -> None:
    assert _compare(str(sim_maps["office1"]), str(sim_maps["corridor"]))["ssim"] <= 0.5


def test_the_cli_takes_a_given_transform_and_rejects_bad_input(
    sim_maps: dict[str, Path],
) -> None:
    a = str(sim_maps["office1"])
    r = _compare(a, a, "--transform", "0,0,0")
    assert r["transform"] == [0.0, 0.0, 0.0] and not r["aligned"]
    assert r["ssim"] == pytest.approx(1.0) and r["distance_p95_m"] == 0.0
    done = runner.invoke(app, ["compare-maps", a, a, "--transform", "1,2"])
    assert done.exit_code == 2 and "--transform" in done.output
    done = runner.invoke(app, ["compare-maps", a, a, "--transform", "500,0,0"])
    assert done.exit_code == 2 and "share no known cell" in done.output
