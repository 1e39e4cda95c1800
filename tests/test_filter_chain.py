from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from surveyor.core.errors import ConfigError
from surveyor.core.messages import LaserScan
from surveyor.pipelines.scan_filters import (
    LiveFilterChain,
    filter_chain_from_yaml,
    load_filter_chain_options,
)
from surveyor.sensors import point_filters as pf
from surveyor.sensors.filter_chain import (
    EllipseSpec,
    FilterChain,
    FilterChainOptions,
    RangeSpec,
)

ALL_TYPES = """
filters:
  - {type: range, min_range: 0.1, max_range: 25}
  - {type: polygon, vertices: [[-0.3, -0.2], [0.4, -0.2], [0.4, 0.2], [-0.3, 0.2]]}
  - {type: ellipse, center: [5, 0], a: 7, b: 5, angle: -1.0471975512}
  - {type: box, lower: [-20, -20, -1], upper: [20, 20, 3], keep_inside: true, name: crop}
  - {type: intensity, min_intensity: 20}
  - {type: voxel, size: 0.2}
  - {type: adaptive_voxel, max_length: 1.0, min_num_points: 150, max_range: 40}
  - {type: range, max_range: 1.0, enabled: false}
"""


def cloud(n: int = 4000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Scattered points, plus returns off the robot's body and a dense cluster 14 m away."""
    rng = np.random.default_rng(seed)
    p = np.column_stack([rng.uniform(-30, 30, (n, 2)), rng.uniform(-2, 4, n)])
    body = np.column_stack([rng.uniform(0.15, 0.35, 200), rng.uniform(-0.15, 0.15, (200, 2))])
    cluster = np.column_stack([rng.uniform(10, 10.5, (300, 2)), rng.uniform(0, 0.5, 300)])
    p = np.concatenate([p, body, cluster])
    return p, rng.uniform(0, 100, len(p))


def write(path: Path, text: str, mtime_ns: int) -> None:
    path.write_text(text)
    # Explicit, distinct stamps: a test must not depend on the file system's mtime resolution.
    os.utime(path, ns=(mtime_ns, mtime_ns))


def test_chain_from_yaml_equals_filters_applied_by_hand(tmp_path: Path) -> None:
    f = tmp_path / "filters.yaml"
    f.write_text(ALL_TYPES)
    chain = filter_chain_from_yaml(f)
    assert chain.names == [
        "range",
        "polygon",
        "ellipse",
        "crop",
        "intensity",
        "voxel",
        "adaptive_voxel",
    ]
    p, i = cloud()
    out = chain.apply(p, i)

    q, qi, counts = p, i, []
    for keep in (
        lambda x, _: pf.range_filter(x, 0.1, 25),
        lambda x, _: pf.polygon_filter(x, [[-0.3, -0.2], [0.4, -0.2], [0.4, 0.2], [-0.3, 0.2]]),
        lambda x, _: pf.ellipse_filter(x, 7, 5, center=(5, 0), angle=-math.pi / 3),
        lambda x, _: pf.box_filter(x, np.array([-20, -20, -1]), np.array([20, 20, 3])),
        lambda _, xi: pf.intensity_filter(xi, 20),
        lambda x, _: pf.voxel_filter_indices(x, 0.2),
        lambda x, _: pf.adaptive_voxel_filter_indices(
            x, pf.AdaptiveVoxelFilterOptions(max_length=1.0, min_num_points=150, max_range=40)
        ),
    ):
        sel = keep(q, qi)
        n = len(q)
        q, qi = q[sel], qi[sel]
        counts.append(n - len(q))
    np.testing.assert_array_equal(out.points, q)
    np.testing.assert_array_equal(out.intensities, qi)
    assert [c for _, c in out.stats.removed] == counts
    assert sum(counts) == len(p) - len(out.points)
    assert all(c > 0 for c in counts)  # each filter did something here
    # The kept indices point at the survivors in the input.
    np.testing.assert_array_equal(p[out.stats.kept], out.points)
    assert out.stats.mask.sum() == len(out.points)


def test_chain_keeps_dtype_and_skips_intensity_without_intensities() -> None:
    opts = FilterChainOptions.model_validate(
        {"filters": [{"type": "intensity", "min_intensity": 5}, {"type": "range", "max_range": 10}]}
    )
    p = cloud()[0].astype(np.float32)
    out = FilterChain(opts).apply(p)
    assert out.points.dtype == np.float32 and out.intensities is None
    assert out.stats.skipped == ["intensity: no intensities"]
    assert out.stats.removed == [("range", int((np.hypot(p[:, 0], p[:, 1]) > 10).sum()))]


def test_empty_chain_passes_points_through() -> None:
    p = cloud(10)[0][:10, :2]
    out = FilterChain().apply(p)
    assert out.points is p or np.array_equal(out.points, p)
    assert out.stats.kept.tolist() == list(range(10)) and out.stats.removed == []
    with pytest.raises(ValueError):
        FilterChain().apply(np.zeros((3, 5)))


def test_apply_scan_filters_valid_returns_in_sensor_frame() -> None:
    ranges = np.array([0.1, 1.0, np.nan, 5.0, 20.0], dtype=np.float32)
    scan = LaserScan(0.0, "laser", -0.2, 0.1, ranges, 0.05, 30.0, intensities=np.arange(5.0))
    chain = FilterChain(
        FilterChainOptions(filters=[RangeSpec(min_range=0.5, max_range=10)])
    )  # python API
    out = chain.apply_scan(scan)
    assert len(out.points) == 2
    np.testing.assert_allclose(np.hypot(*out.points.T), [1.0, 5.0], rtol=1e-6)
    assert out.intensities.tolist() == [1.0, 3.0]


def test_bad_yaml_is_a_config_error_naming_the_file(tmp_path: Path) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("filters:\n  - {type: ellipse, a: 1}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*filters\.0"):
        filter_chain_from_yaml(f)
    f.write_text("filters:\n  - {type: elipse, a: 1, b: 1}\n")
    with pytest.raises(ConfigError, match="elipse"):
        filter_chain_from_yaml(f)
    f.write_text("filters:\n  - {type: box, lower: [1, 1], upper: [0, 2], keep_inside: true}\n")
    with pytest.raises(ConfigError, match="lower"):
        filter_chain_from_yaml(f)


def test_section_of_a_bigger_file(tmp_path: Path) -> None:
    f = tmp_path / "run.yaml"
    f.write_text(
        "mapping: {x: 1}\nsensors:\n  lidar1:\n    filters:\n      - {type: voxel, size: 0.1}\n"
        "  lidar2:\n    - {type: range, max_range: 4}\n"
    )
    assert load_filter_chain_options(f, "sensors.lidar1").filters[0].type == "voxel"
    assert load_filter_chain_options(f, "sensors.lidar2").filters[0].max_range == 4
    with pytest.raises(ConfigError, match="no section"):
        load_filter_chain_options(f, "sensors.nope")


def test_live_chain_reloads_on_change_keeps_last_good_and_takes_updates(tmp_path: Path) -> None:
    f = tmp_path / "filters.yaml"
    write(f, "filters:\n  - {type: range, max_range: 10}\n", 1_000_000_000)
    now = [0.0]
    live = LiveFilterChain(f, check_interval=0.5, clock=lambda: now[0])
    p = np.array([[3.0, 0.0], [8.0, 0.0], [15.0, 0.0]])
    assert len(live.apply(p).points) == 2 and live.version == 0

    # An edit is picked up on the first check after the interval, not before.
    write(f, "filters:\n  - {type: range, max_range: 5}\n", 2_000_000_000)
    now[0] = 0.2
    assert len(live.apply(p).points) == 2
    now[0] = 0.6
    assert len(live.apply(p).points) == 1 and live.version == 1 and live.last_error is None

    # A bad edit is reported, not raised; the last good chain stays.
    write(f, "filters:\n  - {type: range, max_range: -3}\n", 3_000_000_000)
    now[0] = 1.2
    assert len(live.apply(p).points) == 1
    assert live.errors == 1 and "max_range" in live.last_error and live.version == 1
    write(f, "filters: [ {type: range", 4_000_000_000)  # half-saved YAML
    now[0] = 1.8
    assert len(live.apply(p).points) == 1 and live.errors == 2

    # The API call: a valid update takes effect at once, an invalid one is reported.
    assert live.update({"filters": [{"type": "ellipse", "a": 9, "b": 1}]})
    assert len(live.apply(p).points) == 1 and live.version == 2  # only (15, 0) is outside
    assert live.update([EllipseSpec(a=20, b=1)])
    assert len(live.apply(p).points) == 0
    assert not live.update({"filters": [{"type": "voxel", "size": 0}]})
    assert live.errors == 3 and "size" in live.last_error
    assert len(live.apply(p).points) == 0

    # Fixing the file brings it back; deleting it keeps the chain and says so.
    write(f, "filters:\n  - {type: range, max_range: 100}\n", 5_000_000_000)
    now[0] = 2.4
    assert len(live.apply(p).points) == 3 and live.version == 4
    f.unlink()
    now[0] = 3.0
    assert len(live.apply(p).points) == 3 and "disappeared" in live.last_error


def test_live_chain_first_load_must_succeed(tmp_path: Path) -> None:
    with pytest.raises(ConfigError):
        LiveFilterChain(tmp_path / "missing.yaml")
