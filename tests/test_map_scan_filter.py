"""The `sensors.filters` chain of `surveyor map` removes beams before mapping."""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

from surveyor.core.config import load_config
from surveyor.core.messages import LaserScan
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.scan_input import filter_scan
from surveyor.pipelines.scan_filters import LiveFilterChain, scan_filter


def _scan() -> LaserScan:
    r = np.array([0.3, 1.0, np.inf, 5.0, 0.25, np.nan], dtype=np.float32)
    return LaserScan(0.0, "laser", -1.0, 0.4, r, range_min=0.1, range_max=30.0)


def test_filters_from_yaml_turn_beams_into_no_returns(tmp_path: Path) -> None:
    cfg_file = tmp_path / "map.yaml"
    spec = {"sensors": {"filters": {"filters": [{"type": "range", "min_range": 0.5}]}}}
    cfg_file.write_text(yaml.safe_dump(spec))
    cfg = load_config(MapConfig, cfg_file)
    chain = scan_filter(cfg.sensors)
    assert chain is not None
    removed: Counter[str] = Counter()
    out = filter_scan(chain, _scan(), removed)
    # The two close returns (robot body) are gone: NaN, i.e. neither hit nor free-space miss.
    assert np.isnan(out.ranges[[0, 4]]).all()
    np.testing.assert_array_equal(out.ranges[[1, 3]], [1.0, 5.0])
    assert sum(removed.values()) == 2


def test_no_filters_no_chain() -> None:
    assert scan_filter(MapConfig().sensors) is None


def test_live_filter_file_is_reread(tmp_path: Path) -> None:
    f = tmp_path / "filters.yaml"
    f.write_text(yaml.safe_dump({"filters": [{"type": "range", "min_range": 0.5}]}))
    cfg = load_config(MapConfig, None, [f"sensors.filters_file={f}"])
    chain = scan_filter(cfg.sensors)
    assert isinstance(chain, LiveFilterChain)
    assert np.isfinite(filter_scan(chain, _scan(), Counter()).ranges).sum() == 2
    f.write_text(yaml.safe_dump({"filters": [{"type": "range", "min_range": 2.0}]}))
    os.utime(f, (1e9, 1e9))  # a new mtime even within the file system's resolution
    assert chain.poll(force=True)  # do not wait for the poll interval
    assert np.isfinite(filter_scan(chain, _scan(), Counter()).ranges).sum() == 1
