"""AMCL's laser models on a synthetic room: the likelihood field and the beam model prefer the
true pose, nav2's beam selection, and the ray caster against exact ray-segment distances.

The room helpers here (``asymmetric_room``, ``room_map``, ``room_scan``) are shared with
``test_amcl``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from surveyor.io.map_files import OccupancyMap
from surveyor.localization import Amcl, AmclOptions, ScanObservation
from surveyor.localization.sensor_models import cast_rays, prepare_scan
from tests.room_scans import cast as _cast

RES = 0.05


def asymmetric_room(shift: float = 0.025) -> np.ndarray:
    """A 10 × 7 m room with a cut corner, two boxes, a pillar and a wall stub: no pose looks
    like another. ``shift`` puts the walls on 5 cm cell centres."""
    s = [
        (0, 0, 10, 0),
        (10, 0, 10, 4.5),
        (10, 4.5, 7.5, 7),
        (7.5, 7, 0, 7),
        (0, 7, 0, 0),
        (3, 7, 3, 5.8),
    ]
    for x0, y0, x1, y1 in ((6, 1, 7.5, 2.2), (2, 4.5, 2.6, 5.3), (4.4, 1.2, 4.7, 1.5)):
        s += [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
    return np.asarray(s, dtype=np.float64) + shift


def room_map(segments: np.ndarray, inside: tuple[float, float], pad: float = 0.5) -> OccupancyMap:
    """Occupied under the segments, free where reachable from ``inside``, unknown elsewhere."""
    pts = segments.reshape(-1, 2)
    lo = np.floor((pts.min(axis=0) - pad) / RES) * RES
    w, h = np.ceil((pts.max(axis=0) + pad - lo) / RES).astype(int)
    occ = np.zeros((h, w), dtype=bool)
    for x1, y1, x2, y2 in segments:
        t = np.linspace(0.0, 1.0, int(math.hypot(x2 - x1, y2 - y1) / (RES / 4)) + 2)
        occ[
            np.floor((y1 + t * (y2 - y1) - lo[1]) / RES).astype(int),
            np.floor((x1 + t * (x2 - x1) - lo[0]) / RES).astype(int),
        ] = True
    labels, _ = ndimage.label(~occ)
    c = np.floor((np.asarray(inside) - lo) / RES).astype(int)
    grid = np.full((h, w), np.nan, dtype=np.float32)
    grid[labels == labels[c[1], c[0]]] = 0.0
    grid[occ] = 1.0
    return OccupancyMap(grid, RES, (float(lo[0]), float(lo[1]), 0.0))


def room_scan(
    pose: np.ndarray,
    segments: np.ndarray,
    rng: np.random.Generator | None = None,
    beams: int = 360,
    range_max: float = 12.0,
    noise: float = 0.01,
) -> ScanObservation:
    """A 360° scan from ``pose`` (sensor at base_link), NaN where nothing is in range."""
    r, ang = cast(np.asarray(pose, dtype=np.float64), segments, beams, range_max)
    if rng is not None:
        r = r + noise * rng.standard_normal(beams)
    return ScanObservation(np.zeros(2), 0.0, ang, np.where(np.isfinite(r), r, np.nan), range_max)


def cast(pose: np.ndarray, segments: np.ndarray, beams: int, range_max: float):
    """``room_scans.cast`` without its overflow warnings (rays parallel to a wall)."""
    with np.errstate(over="ignore"):
        return _cast(pose, segments, beams, range_max)


SEGMENTS = asymmetric_room()
MAP = room_map(SEGMENTS, (5.0, 3.5))
LF = Amcl(MAP, AmclOptions())
BEAM = Amcl(MAP, AmclOptions(laser_model_type="beam"))

# poses well inside the free space (clear of the boxes)
inner_pose = st.tuples(
    st.floats(1.0, 5.5), st.floats(2.6, 4.2), st.floats(-math.pi, math.pi, allow_nan=False)
)


@pytest.mark.parametrize("amcl", [LF, BEAM], ids=["likelihood_field", "beam"])
@settings(max_examples=40, deadline=None)
@given(pose=inner_pose, direction=st.floats(-math.pi, math.pi))
def test_the_true_pose_scores_higher_than_a_pose_20cm_off(amcl, pose, direction) -> None:
    truth = np.array(pose)
    scan = room_scan(truth, SEGMENTS, np.random.default_rng(0))
    off = truth + [0.2 * math.cos(direction), 0.2 * math.sin(direction), 0.0]
    p = amcl.likelihood(np.stack([truth, off]), scan)
    assert p[0] > p[1]


@pytest.mark.parametrize("amcl", [LF, BEAM], ids=["likelihood_field", "beam"])
def test_the_true_heading_scores_higher_than_5_degrees_off(amcl) -> None:
    truth = np.array([4.0, 3.5, 0.3])
    scan = room_scan(truth, SEGMENTS)
    turn = np.array([0.0, 0.0, math.radians(5.0)])
    p = amcl.likelihood(np.stack([truth, truth + turn, truth - turn]), scan)
    assert p[0] > p[1] and p[0] > p[2]


def test_likelihood_field_skips_max_range_beams_and_combines_as_nav2() -> None:
    pose = np.array([[4.0, 3.5, 0.0]])
    ang = np.linspace(-math.pi, math.pi, 60, endpoint=False)
    nothing = ScanObservation(np.zeros(2), 0.0, ang, np.full(60, np.nan), 12.0)
    assert LF.likelihood(pose, nothing)[0] == 1.0  # no used beam: p = 1 + Σ pz³ = 1
    maxed = ScanObservation(np.zeros(2), 0.0, ang, np.full(60, 12.0), 12.0)
    assert LF.likelihood(pose, maxed)[0] == 1.0
    # every endpoint exactly on an occupied cell: pz = z_hit + z_rand / range_max
    r, a = cast(pose[0], SEGMENTS, 60, 12.0)
    perfect = ScanObservation(np.zeros(2), 0.0, a, r, 12.0)
    pz = 0.5 + 0.5 / 12.0
    assert LF.likelihood(pose, perfect)[0] == pytest.approx(1 + 60 * pz**3, rel=0.02)


def test_a_mounted_sensor_is_used_where_it_sits() -> None:
    """The same scan from a sensor 0.3 m ahead, turned 90°, scores the robot pose that puts
    the sensor where the scan was taken."""
    sensor = np.array([4.0, 3.5, 0.5])
    r, a = cast(sensor, SEGMENTS, 360, 12.0)
    scan = ScanObservation(np.array([0.3, 0.0]), math.pi / 2, a, r, 12.0)
    base_yaw = sensor[2] - math.pi / 2
    base = np.array(
        [sensor[0] - 0.3 * math.cos(base_yaw), sensor[1] - 0.3 * math.sin(base_yaw), base_yaw]
    )
    for amcl in (LF, BEAM):
        p = amcl.likelihood(np.stack([base, sensor]), scan)
        assert p[0] > p[1]


def test_beams_are_subsampled_and_cleaned_as_nav2() -> None:
    ang = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    r = np.full(360, 3.0)
    r[0], r[6], r[12], r[18] = np.nan, 0.05, 40.0, np.inf
    s = prepare_scan(np.zeros(2), 0.1, ang, r, 0.1, 30.0, 60)
    assert len(s.ranges) == 60  # every (360 - 1) // (60 - 1) = 6th beam
    assert np.allclose(s.angles, ang[::6] + 0.1)
    # no return, shorter than range_min and beyond range_max: all max readings
    assert s.is_max[:4].all() and not s.is_max[4:].any()
    assert np.all(s.ranges[:4] == 30.0)


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(0.6, 9.0),
    y=st.floats(0.6, 4.0),
    angle=st.floats(-math.pi, math.pi, allow_nan=False),
)
def test_ray_caster_stops_at_the_first_wall(x, y, angle) -> None:
    """The beam model's ray caster reaches the first occupied cell on the way to the wall
    (never past it) and stops within a cell diagonal of a wall line."""
    start = np.array([x, y])
    if LF.map.clearance[tuple(LF.map.world_to_cell(start[None])[0][::-1])] == 0:
        return  # started in a wall or box
    exact, _ = cast(np.array([x, y, angle + math.pi]), SEGMENTS, 1, 30.0)  # its one beam: -π
    if not np.isfinite(exact[0]) or exact[0] < 0.1:
        return
    got = cast_rays(LF.map, start[None], np.array([angle]), 30.0)[0]
    assert got <= exact[0] + 1e-6
    hit = start + got * np.array([math.cos(angle), math.sin(angle)])
    assert _distance_to_segments(hit, SEGMENTS) <= math.sqrt(2) * RES + 1e-6


def _distance_to_segments(p: np.ndarray, seg: np.ndarray) -> float:
    a, b = seg[:, :2], seg[:, 2:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    return float(np.min(np.hypot(*(a + t[:, None] * ab - p).T)))


def test_rays_leaving_the_map_or_starting_blocked() -> None:
    m = LF.map
    outside = m.cell_to_world(np.array([[0, 0]]))  # unknown corner cell: blocked
    assert cast_rays(m, outside, np.array([0.0]), 12.0)[0] == 0.0
    # free everywhere: a ray runs off the map and reports the maximum range
    free = OccupancyMap(np.zeros((40, 40), dtype=np.float32), 0.05)
    open_map = Amcl(free, AmclOptions()).map
    assert cast_rays(open_map, np.array([[1.0, 1.0]]), np.array([0.3]), 5.0)[0] == 5.0


def test_unknown_cells_can_score_as_uninformative() -> None:
    """By default an endpoint on an unknown cell scores by its distance to the nearest wall
    (nav2); ``unknown_cell_hit`` gives every unknown cell that one value instead."""
    grid = np.zeros((40, 40), dtype=np.float32)
    grid[:, 20] = 1.0  # a wall
    grid[:, 30:] = np.nan  # unknown beyond x = 1.5 m
    occ = OccupancyMap(grid, 0.05)
    nav2 = Amcl(occ).map.hit_field
    flat = Amcl(occ, AmclOptions(unknown_cell_hit=0.6)).map.hit_field
    assert np.all(nav2[:, 35:] < 0.01)  # 0.25 m and more from the wall: little
    assert np.all(flat[:, 30:] == np.float32(0.6))
    assert np.array_equal(flat[:, :30], nav2[:, :30])  # known cells unchanged
