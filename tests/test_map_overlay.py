"""Trajectories over a map (``viz.map_overlay``, ``surveyor plot-map``) and the rover map itself."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.spatial import cKDTree
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.cli.plot_cmd import anchor_at_start, log_odometry
from surveyor.core import se2
from surveyor.core.messages import LaserScan, WheelState
from surveyor.core.trajectory import Trajectory
from surveyor.io.map_files import OccupancyMap, write_map
from surveyor.io.rover_dat import RoverDatReader
from surveyor.io.tum import read_tum, write_tum
from surveyor.odometry.wheel_odometry import integrate_wheel_states
from surveyor.odometry.wheel_params import WheelParams
from surveyor.sensors.scan_points import scan_to_range_data
from surveyor.viz.map_overlay import (
    COLOURS,
    OverlayPath,
    map_shades,
    nice_length,
    plot_map_overlay,
    to_grid_frame,
)
from tests.conftest import LogMapper, need

runner = CliRunner()
RES = 0.05
ORIGIN = (-1.0, -2.0, 0.0)


def _room() -> OccupancyMap:
    """5 m x 4 m: occupied border, free inside, an unknown block in the upper right."""
    g = np.zeros((80, 100), dtype=np.float32)
    g[:2, :] = g[-2:, :] = g[:, :2] = g[:, -2:] = 1.0
    g[50:70, 70:90] = np.nan
    return OccupancyMap(g, RES, ORIGIN)


def _rgb(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB")).astype(int)


def _hex(colour: str) -> np.ndarray:
    return np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)])


def _near(img: np.ndarray, px: np.ndarray, colour: np.ndarray, radius: int = 1) -> np.ndarray:
    """Per pixel: is ``colour`` (±25 per channel) within ``radius`` of it (antialiasing)?"""
    out = []
    for c, r in px:
        patch = img[r - radius : r + radius + 1, c - radius : c + radius + 1].reshape(-1, 3)
        out.append(bool(np.any(np.all(np.abs(patch - colour) <= 25, axis=1))))
    return np.array(out)


def test_overlay_draws_paths_where_they_are(tmp_path: Path) -> None:
    occ = _room()
    line = np.column_stack([np.linspace(0.0, 3.0, 50), np.full(50, -1.0)])  # in free space
    diag = np.column_stack([np.linspace(0.0, 2.0, 50), np.linspace(0.0, 1.5, 50)])
    fig = plot_map_overlay(
        tmp_path / "o.png",
        occ,
        [OverlayPath("slam", line), OverlayPath("odom", diag, colour="#d62728")],
        title="test",
    )
    img = _rgb(fig.path)
    assert img.shape == (fig.height, fig.width, 3)
    # Each path's colour is on the PNG along that path (skip the start/end markers)...
    blue, red = _hex(COLOURS[0]), _hex("#d62728")
    assert _near(img, fig.pixels(line[5:-5], occ.origin), blue).all()
    assert _near(img, fig.pixels(diag[5:-5], occ.origin), red).all()
    # ...and not elsewhere: a parallel line 0.5 m off is free space (white), no blue.
    off = fig.pixels(line[5:-5] + (0.0, 0.5), occ.origin)
    assert not _near(img, off, blue, radius=0).any()
    assert (img[off[:, 1], off[:, 0]] >= 250).all()
    # The map lands where its cells are: wall cells black, the unknown block map_saver grey.
    wall = fig.pixels(np.array([[1.5, -2.0 + RES]]), occ.origin)[0]  # bottom wall, row 1
    assert (img[wall[1], wall[0]] <= 20).all()
    unknown = fig.pixels(np.array([[-1 + 80 * RES, -2 + 60 * RES]]), occ.origin)[0]
    assert np.abs(img[unknown[1], unknown[0]] - 205).max() <= 3


def test_overlay_covers_paths_off_the_map(tmp_path: Path) -> None:
    occ = _room()
    far = np.array([[-1.0, 0.0], [8.0, 0.0]])  # runs 4 m past the map's right edge
    fig = plot_map_overlay(tmp_path / "far.png", occ, [OverlayPath("drift", far)])
    px = fig.pixels(far, occ.origin)
    assert (px[:, 0] >= 0).all() and (px[:, 0] < fig.width).all()


def test_rotated_map_origin() -> None:
    yaw = 0.3
    origin = (1.0, 2.0, yaw)
    ab = np.array([[0.5, 0.25], [2.0, -1.0]])
    c, s = math.cos(yaw), math.sin(yaw)
    world = np.column_stack([1 + c * ab[:, 0] - s * ab[:, 1], 2 + s * ab[:, 0] + c * ab[:, 1]])
    np.testing.assert_allclose(to_grid_frame(world, origin), ab + (1.0, 2.0), atol=1e-12)


def test_shades_and_scale_bar() -> None:
    occ = OccupancyMap(np.array([[0.0, 1.0, np.nan, 0.25]], dtype=np.float32), RES)
    np.testing.assert_allclose(map_shades(occ), [[1.0, 0.0, 205 / 255, 0.75]])
    assert nice_length(20.0) == 2.0 and nice_length(26.0) == 5.0 and nice_length(0.4) == 0.05


def test_anchor_at_start() -> None:
    t = np.linspace(0.0, 10.0, 11)
    odo = Trajectory.from_se2(t, np.column_stack([t, np.zeros(11), np.zeros(11)]))
    ref = Trajectory.from_se2(t[2:] + 0.5, np.tile([5.0, 1.0, math.pi / 2], (9, 1)))
    moved = anchor_at_start(odo, ref)
    # At the reference's first stamp (2.5 s) the odometry is at the reference's first pose...
    at = se2.interpolate_trajectory(t, moved, 2.5)[0]
    np.testing.assert_allclose(at, [5.0, 1.0, math.pi / 2], atol=1e-9)
    # ...and it keeps its own shape: straight ahead, now along +y.
    np.testing.assert_allclose(moved[-1, :2], [5.0, 1.0 + 7.5], atol=1e-9)


def _dat_line(stamp_us: int, left: int, right: int) -> str:
    return " ".join([str(stamp_us), "0", str(left), str(right)] + ["0"] * 20 + ["1500"] * 683)


def test_cli_plot_map_with_odometry_from_log(tmp_path: Path) -> None:
    write_map(_room(), tmp_path / "map.yaml")
    t = np.arange(10) * 0.1
    slam = Trajectory.from_se2(t, np.column_stack([0.5 * t, np.full(10, -1.0), np.zeros(10)]))
    write_tum(tmp_path / "slam.tum", slam)
    # A rover log driving straight: 1000 ticks on both wheels per line.
    dat = tmp_path / "drive.dat"
    dat.write_text("\n".join(_dat_line(int(s * 1e6), 1000 * i, 1000 * i) for i, s in enumerate(t)))
    out = tmp_path / "fig.png"
    res = runner.invoke(
        app,
        ["plot-map", str(tmp_path / "map.yaml"), str(tmp_path / "slam.tum"), "--label", "SLAM"]
        + ["--odometry-from", str(dat), "-o", str(out)],
    )
    assert res.exit_code == 0, res.output
    assert out.exists() and "2 paths" in res.output
    odo = log_odometry(dat)
    step = 2 * math.pi * 0.077 * 1000 / 2000  # the rover's wheels, known to its reader
    np.testing.assert_allclose(np.diff(odo.positions[:, 0]), step, rtol=1e-9)
    # Without any path to draw the command says so instead of writing an empty figure.
    res = runner.invoke(app, ["plot-map", str(tmp_path / "map.yaml"), "-o", str(out)])
    assert res.exit_code == 2


def test_cli_plot_map_bad_input(tmp_path: Path) -> None:
    res = runner.invoke(app, ["plot-map", str(tmp_path / "nope.yaml"), "x.tum", "-o", "o.png"])
    assert res.exit_code == 2 and "nope.yaml" in res.output


# --- the real rover log ---------------------------------------------------------------------


def _revisit_fraction(
    scans: list[LaserScan], poses: np.ndarray, block: int = 50, laser_x: float = 0.145
) -> float:
    """For scans mapped at ``poses``: the fraction of returns (every 5th scan, < 4 m) that have
    a return of a scan at least one ``block`` of scans (5 s) away within 10 cm.

    Walls seen again later land on themselves when the map is consistent; doubled walls, a
    misplaced laser, or drift lower the fraction. Measured on rover_exp1 (default SLAM): 0.30;
    odometry alone 0.21; laser-only SLAM 0.26; odometry stamps not shifted by the estimated lag
    0.24; SLAM with the laser at 0 m 0.28, at 0.145 m behind base_link 0.18.
    """
    sensor = np.array([laser_x, 0.0, 0.0])  # 0.145 m: BreezySLAM's mounting on this rover
    pts, ids = [], []
    for i, (s, p) in enumerate(zip(scans, poses, strict=True)):
        d = scan_to_range_data(s, sensor, 0.0, 30.0, 5.0)
        h = d.hits[np.hypot(d.hits[:, 0], d.hits[:, 1]) < 4.0]
        pts.append(se2.transform_points(p, h))
        ids.append(np.full(len(h), i))
    all_pts, all_ids = np.vstack(pts), np.concatenate(ids)
    blocks = all_ids // block
    close, total = 0, 0
    for b in np.unique(blocks):
        tree = cKDTree(all_pts[np.abs(blocks - b) >= 2])
        query = (blocks == b) & (all_ids % 5 == 0)
        d, _ = tree.query(all_pts[query], distance_upper_bound=0.1)
        close += int(np.isfinite(d).sum())
        total += int(query.sum())
    return close / total


@pytest.fixture
def rover_run(data_dir: Path, mapped_log: LogMapper) -> tuple[Path, dict]:
    # default SLAM parameters: nothing tuned for this log; mapped once per session
    run = mapped_log(need(data_dir / "laser" / "rover_exp1.dat"))
    return run.out, run.report


def test_rover_map_walls_agree_on_revisits(data_dir: Path, rover_run: tuple[Path, dict]) -> None:
    out, report = rover_run
    log = data_dir / "laser" / "rover_exp1.dat"
    assert report["scans_used"] == 756 and report["odom_topic"] == "/wheels"
    assert report["loop_closure_constraints"] >= 5  # the upper room is driven round twice
    with RoverDatReader(log) as r:
        msgs = list(r.messages())
    scans = [m for _, m in msgs if isinstance(m, LaserScan)]
    wheels = [m for _, m in msgs if isinstance(m, WheelState)]
    slam = read_tum(out / "trajectory.tum").se2()
    _, odo = integrate_wheel_states(wheels, WheelParams.rover())
    f_slam = _revisit_fraction(scans, slam)
    f_odo = _revisit_fraction(scans, odo)
    assert f_slam > 0.28, f"only {f_slam:.1%} of the returns land on walls seen before"
    assert f_slam > 1.3 * f_odo, (f_slam, f_odo)
    # The log drives 46 m; the SLAM path must not be shorter or longer by much (scale/odometry).
    length = float(np.linalg.norm(np.diff(slam[:, :2], axis=0), axis=1).sum())
    assert 40.0 < length < 52.0, length


def test_rover_overlay_figure(data_dir: Path, rover_run: tuple[Path, dict], tmp_path: Path) -> None:
    out, _ = rover_run
    png = tmp_path / "overlay.png"  # not into the shared run's folder
    res = runner.invoke(
        app,
        ["plot-map", str(out / "map.yaml"), str(out / "trajectory.tum"), "--label", "SLAM"]
        + ["--odometry-from", str(data_dir / "laser" / "rover_exp1.dat"), "-o", str(png)],
    )
    assert res.exit_code == 0, res.output
    img = _rgb(png)
    assert img.shape[0] > 500 and img.shape[1] > 500
    # Both paths are drawn: plenty of pixels in each path colour.
    for colour in COLOURS[:2]:
        hits = np.all(np.abs(img - _hex(colour)) <= 25, axis=-1).sum()
        assert hits > 500, (colour, hits)
