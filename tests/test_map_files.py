"""map_server maps: PGM/PNG + YAML as ROS map_server / nav2 read and write them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from PIL import Image

from surveyor.core.errors import InputError
from surveyor.io.map_files import OccupancyMap, read_map, read_pgm, write_map, write_png


def expected_trinary(g: np.ndarray) -> np.ndarray:
    out = np.full(g.shape, np.nan, dtype=np.float32)
    out[g > 0.65] = 1.0
    out[g < 0.196] = 0.0
    return out


def test_trinary_pgm_roundtrip_and_yaml(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    g = rng.random((30, 40)).astype(np.float32)
    g[rng.random(g.shape) < 0.2] = np.nan
    g[0, 0] = -1  # ROS-style unknown
    m = OccupancyMap(g, 0.05, (-1.5, 2.25, 0.0))
    img = write_map(m, tmp_path / "map.yaml")
    assert img == tmp_path / "map.pgm"
    meta = yaml.safe_load((tmp_path / "map.yaml").read_text())
    assert meta == {
        "image": "map.pgm",
        "mode": "trinary",
        "resolution": 0.05,
        "origin": [-1.5, 2.25, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    assert img.read_bytes().startswith(b"P5\n")
    back = read_map(tmp_path / "map.yaml")
    assert back.resolution == 0.05 and back.origin == (-1.5, 2.25, 0.0)
    np.testing.assert_array_equal(back.grid, expected_trinary(np.where(g >= 0, g, 0.5)))
    # map_saver's three grey levels and nothing else
    assert set(np.unique(read_pgm(img)).tolist()) <= {0, 205, 254}


def test_image_row_zero_is_top(tmp_path: Path) -> None:
    g = np.zeros((4, 3), dtype=np.float32)
    g[0, 0] = 1.0  # cell at the origin corner: min x, min y
    write_map(OccupancyMap(g, 1.0), tmp_path / "m.yaml")
    px = np.asarray(Image.open(tmp_path / "m.pgm"))  # an independent PGM reader
    assert px.shape == (4, 3)
    assert px[3, 0] == 0  # bottom-left pixel is occupied (black)
    assert (px == 254).sum() == 11
    np.testing.assert_array_equal(read_pgm(tmp_path / "m.pgm"), px)


def test_reads_map_saver_output(tmp_path: Path) -> None:
    # What ROS 1 map_saver writes (header comment, fixed-point YAML values, no mode key).
    px = np.array([[0, 205, 254], [254, 254, 0]], dtype=np.uint8)
    (tmp_path / "ros.pgm").write_bytes(
        b"P5\n# CREATOR: map_saver.cpp 0.050 m/pix\n3 2\n255\n" + px.tobytes()
    )
    (tmp_path / "ros.yaml").write_text(
        "image: ros.pgm\nresolution: 0.050000\norigin: [-10.000000, -10.000000, 0.000000]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n\n"
    )
    m = read_map(tmp_path / "ros.yaml")
    # image row 0 (top) is grid row 1
    np.testing.assert_array_equal(m.grid, [[0, 0, 1], [1, np.nan, 0]])
    assert m.origin == (-10.0, -10.0, 0.0)
    np.testing.assert_array_equal(m.to_int8(), [[0, 0, 100], [100, -1, 0]])
    # negate swaps black and white
    (tmp_path / "neg.yaml").write_text(
        f"image: {tmp_path / 'ros.pgm'}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 1\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    neg = read_map(tmp_path / "neg.yaml")
    # (205 grey then reads as occ = 0.80 > 0.65: occupied, as in nav2)
    np.testing.assert_array_equal(neg.grid, [[1, 1, 0], [0, 1, 1]])


def test_ascii_pgm_and_png(tmp_path: Path) -> None:
    (tmp_path / "a.pgm").write_text("P2\n# comment\n2 2\n15\n0 15\n15 0\n")
    np.testing.assert_array_equal(read_pgm(tmp_path / "a.pgm"), [[0, 255], [255, 0]])
    g = np.array([[0.0, 1.0], [np.nan, 0.3]], dtype=np.float32)
    m = OccupancyMap(g, 0.1)
    write_png(m, tmp_path / "only.png")
    assert np.asarray(Image.open(tmp_path / "only.png")).tolist() == [[205, 205], [254, 0]]
    write_map(m, tmp_path / "p.yaml", image_format="png")
    np.testing.assert_array_equal(read_map(tmp_path / "p.yaml").grid, [[0, 1], [np.nan, np.nan]])


def test_scale_and_raw_modes(tmp_path: Path) -> None:
    g = np.array([[0.0, 0.1, 0.4, 0.9, np.nan]], dtype=np.float32)
    m = OccupancyMap(g, 0.1)
    write_map(m, tmp_path / "s.yaml", image_format="png", mode="scale")
    s = read_map(tmp_path / "s.yaml").grid[0]
    # nav2 scale: free below 0.196, occupied above 0.65, linear between, transparent = unknown
    occ = 1 - np.rint(255 * (1 - 0.4)) / 255
    assert s[0] == 0 and s[1] == 0 and s[3] == 1 and np.isnan(s[4])
    assert s[2] == pytest.approx(np.rint((occ - 0.196) / (0.65 - 0.196) * 100) / 100)
    write_map(m, tmp_path / "r.yaml", mode="raw")
    np.testing.assert_allclose(read_map(tmp_path / "r.yaml").grid, g)


def test_bad_yaml(tmp_path: Path) -> None:
    y = tmp_path / "bad.yaml"
    y.write_text("image: nothere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="does not exist"):
        read_map(y)
    y.write_text("image: x.pgm\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="resolution"):
        read_map(y)
    y.write_text("- just\n- a list\n")
    with pytest.raises(InputError):
        read_map(y)
    (tmp_path / "t.pgm").write_bytes(b"P5\n4 4\n255\n" + bytes(5))  # truncated raster
    y.write_text("image: t.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError):
        read_pgm(tmp_path / "t.pgm")


def test_cells_and_int8() -> None:
    m = OccupancyMap(np.zeros((10, 10)), 0.5, (-1.0, -2.0, 0.0))
    np.testing.assert_array_equal(
        m.world_to_cell(np.array([[0.0, 0.0], [-0.9, -1.9]])), [[2, 4], [0, 0]]
    )
    data = np.array([[-1, 0, 50, 100]], dtype=np.int8)
    back = OccupancyMap.from_int8(data, 0.5, (0, 0, 0))
    np.testing.assert_array_equal(back.to_int8(), data)


@settings(max_examples=40, deadline=None)
@given(
    grid=arrays(
        np.float32,
        st.tuples(st.integers(1, 12), st.integers(1, 12)),
        elements=st.sampled_from([0.0, 1.0, np.nan]),
    ),
    res=st.floats(1e-3, 10, allow_nan=False),
    origin=st.tuples(*[st.floats(-1e4, 1e4, allow_nan=False)] * 3),
    fmt=st.sampled_from(["pgm", "png"]),
)
def test_trinary_roundtrip_exact(
    tmp_path_factory: pytest.TempPathFactory, grid, res, origin, fmt
) -> None:
    d = tmp_path_factory.mktemp("map")
    m = OccupancyMap(grid, res, origin)
    write_map(m, d / "m.yaml", image_format=fmt)
    back = read_map(d / "m.yaml")
    np.testing.assert_array_equal(back.grid, m.grid)
    assert back.resolution == res and back.origin == tuple(float(v) for v in origin)
