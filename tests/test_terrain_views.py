"""The terrain map's pictures: the height image holds the highest cell per column; the
perspective view draws the nearest point per pixel; both PNGs are written."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image

from surveyor.viz.terrain_views import height_image, perspective_image, plot_terrain_views


def test_height_image_keeps_the_highest_cell_per_column() -> None:
    c = np.array([[0.05, 0.05, 0.0], [0.05, 0.05, 1.5], [0.35, 0.05, 0.2]])
    img, (x0, y0) = height_image(c, 0.1)
    assert (x0, y0) == (0.0, 0.0)
    assert img.shape == (1, 4)
    assert img[0, 0] == 1.5 and img[0, 3] == 0.2
    assert np.isnan(img[0, 1]) and np.isnan(img[0, 2])


def test_the_nearest_point_hides_the_one_behind() -> None:
    # two points on the camera's line of sight: the nearer one's value is drawn
    rot_view = perspective_image(np.zeros((1, 3)), np.array([7.0]), 0.1)[0]
    assert np.nansum(rot_view) > 0
    az, el = math.radians(-60.0), math.radians(35.0)
    toward_camera = np.array(
        [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]
    )
    # symmetric about the origin, so the camera looks at it along toward_camera
    pts = np.array(
        [[0, 0, 0], 0.5 * toward_camera, -0.5 * toward_camera, [3, 3, 0], [-3, -3, 0]], float
    )
    view, depth = perspective_image(pts, np.array([1.0, 2.0, 1.0, 3.0, 3.0]), 0.01)
    drawn = set(np.unique(view[~np.isnan(view)]).tolist())
    assert 2.0 in drawn and 1.0 not in drawn  # the far point on the same ray is hidden
    assert np.all(np.isnan(view) == np.isnan(depth))


def test_plot_writes_both_pngs(tmp_path: Path) -> None:
    x, y = np.meshgrid(np.arange(0, 10, 0.1), np.arange(0, 8, 0.1))
    ground = np.column_stack([x.ravel(), y.ravel(), 0.05 * x.ravel()])
    path = np.column_stack([np.linspace(1, 9, 20), np.full(20, 4.0), np.full(20, 0.8)])
    top, persp = plot_terrain_views(tmp_path / "top.png", tmp_path / "p.png", ground, 0.1, path)
    for p in (top, persp):
        with Image.open(p) as im:
            assert im.size[0] > 200 and im.size[1] > 200
            assert len(np.unique(np.asarray(im.convert("RGB")).reshape(-1, 3), axis=0)) > 20
