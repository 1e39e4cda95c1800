"""Localization figure (``viz.localization_plot``): a real PNG with map, paths and particles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from surveyor.io.map_files import OccupancyMap
from surveyor.viz.localization_plot import (
    ESTIMATE_COLOUR,
    PARTICLE_ALPHA,
    PARTICLE_COLOURS,
    TRUTH_ALPHA,
    TRUTH_COLOUR,
    plot_localization,
)

RES = 0.05
ORIGIN = (-1.0, -2.0, 0.0)


def _room() -> OccupancyMap:
    """6 m × 4 m: occupied border, free inside, an unknown block."""
    g = np.zeros((80, 120), dtype=np.float32)
    g[:2, :] = g[-2:, :] = g[:, :2] = g[:, -2:] = 1.0
    g[50:70, 80:100] = np.nan
    return OccupancyMap(g, RES, ORIGIN)


def _inputs() -> tuple[np.ndarray, np.ndarray, list[tuple[str, np.ndarray]]]:
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 60)
    truth = np.column_stack([-0.5 + 3.0 * t, -1.0 + 2.0 * t, np.full_like(t, 0.59)])
    est = truth + rng.normal(0.0, 0.03, truth.shape)
    est[:3] = np.nan  # not yet converged: no estimate
    spread = np.column_stack(
        [rng.uniform(-0.8, 4.8, 3000), rng.uniform(-1.8, 1.8, 3000), rng.uniform(-3, 3, 3000)]
    )
    tight = truth[-1] + rng.normal(0.0, 0.05, (500, 3))
    return est, truth, [("t = 0 s (global)", spread), ("t = 12 s", tight)]


def _rgb(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB")).astype(int)


def _has_colour(img: np.ndarray, colour: str, min_pixels: int = 20, alpha: float = 1.0) -> bool:
    """At least ``min_pixels`` pixels of ``colour`` (drawn with ``alpha`` over white)."""
    rgb = alpha * np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)]) + (1 - alpha) * 255
    return int(np.all(np.abs(img - rgb) <= 12, axis=-1).sum()) >= min_pixels


@pytest.mark.parametrize("with_truth", [True, False])
def test_png_is_written_with_map_paths_and_particles(tmp_path: Path, with_truth: bool) -> None:
    est, truth, snaps = _inputs()
    out = tmp_path / "figs" / "localization.png"
    plot_localization(_room(), est, truth if with_truth else None, snaps, out, title="amcl")
    img = _rgb(out)
    h, w, _ = img.shape
    # 9 in (longest side) at 120 dpi plus margins; the room is 6 × 4 m, so wider than tall
    assert 1000 <= w <= 1300 and 600 <= h <= 1000 and w > h
    assert img.std() > 20.0  # not blank: white free space, black walls, grey unknown
    assert _has_colour(img, "#000000", 500) and _has_colour(img, "#cdcdcd", 500)
    assert _has_colour(img, ESTIMATE_COLOUR)
    for colour, n in zip(PARTICLE_COLOURS[:2], (1000, 200), strict=True):
        assert _has_colour(img, colour, n, PARTICLE_ALPHA)
    assert not _has_colour(img, PARTICLE_COLOURS[2], 1, PARTICLE_ALPHA)  # only two snapshots
    assert _has_colour(img, TRUTH_COLOUR, 500, TRUTH_ALPHA) == with_truth


def test_empty_snapshots_and_bad_shapes(tmp_path: Path) -> None:
    est, _, _ = _inputs()
    out = tmp_path / "plain.png"
    plot_localization(_room(), est, None, [], out)
    assert _rgb(out).std() > 20.0
    with pytest.raises(ValueError, match="trajectory"):
        plot_localization(_room(), np.zeros(5), None, [], tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()
