"""The shipped configuration files: the defaults documented option by option, profiles that
name only real options, and the layering default → profile → user."""

from __future__ import annotations

import math

import pytest
import yaml
from pydantic import BaseModel

from surveyor.core.config import apply_profile, closest_keys, config_keys, load_config
from surveyor.core.config_docs import (
    config_text,
    profile_data,
    profile_names,
    read_comments,
    render,
)
from surveyor.core.errors import ConfigError
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping3d.map3d_config import Map3dConfig
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.pipelines.profiles import (
    AUTO,
    DELIVERY_TIME_STAMPS,
    ScanStampProperties,
    choose_map_profile,
    with_profile,
)

SHIPPED = [
    ("default.yaml", MapConfig),
    ("odometry.yaml", FusionConfig),
    ("map3d.yaml", Map3dConfig),
]


@pytest.mark.parametrize(("name", "model"), SHIPPED)
def test_shipped_file_holds_exactly_the_defaults(name: str, model: type[BaseModel]) -> None:
    assert yaml.safe_load(config_text(name)) == model().model_dump(mode="json")


@pytest.mark.parametrize(("name", "model"), SHIPPED)
def test_every_option_and_section_has_a_comment(name: str, model: type[BaseModel]) -> None:
    comments = read_comments(config_text(name))
    keys = config_keys(model)
    sections = {".".join(k.split(".")[:i]) for k in keys for i in range(1, k.count(".") + 1)}
    missing = [k for k in [*keys, *sections] if not comments.get(k)]
    assert missing == []


@pytest.mark.parametrize(("name", "model"), SHIPPED)
def test_rendering_round_trips(name: str, model: type[BaseModel]) -> None:
    text = config_text(name)
    out = render(model().model_dump(mode="json"), read_comments(text))
    assert yaml.safe_load(out) == model().model_dump(mode="json")
    assert read_comments(out) == read_comments(text)


@pytest.mark.parametrize("name", profile_names())
def test_profiles_name_only_real_options(name: str) -> None:
    keys = set(config_keys(MapConfig))
    data = profile_data(name)
    cfg, changed = apply_profile(MapConfig(), data)
    assert changed and set(changed) <= keys
    assert cfg != MapConfig()


def test_profile_leaves_what_the_user_set() -> None:
    user = load_config(MapConfig, None, ["local_slam.least_squares.translation_weight=7"])
    cfg, changed = apply_profile(user, profile_data(DELIVERY_TIME_STAMPS))
    assert cfg.local_slam.least_squares.translation_weight == 7.0
    assert cfg.local_slam.least_squares.rotation_weight == 10.0  # the profile's
    assert math.isinf(cfg.local_slam.odometry_doubt_distance)
    assert "local_slam.least_squares.translation_weight" not in changed
    assert cfg.local_slam.without_odometry.late_scans is True


def test_a_run_config_reloaded_keeps_its_values() -> None:
    cfg = with_profile(
        MapConfig(),
        choose_map_profile(DELIVERY_TIME_STAMPS, ScanStampProperties("/scan", 0.0), 0.1),
    )
    again = MapConfig.model_validate(yaml.safe_load(yaml.safe_dump(cfg.model_dump(mode="json"))))
    assert again == cfg


def test_profile_choice_follows_the_measured_bursts() -> None:
    bursty = ScanStampProperties("/scan", 0.34)
    steady = ScanStampProperties("/scan", 0.01)
    assert choose_map_profile(AUTO, bursty, 0.1).name == DELIVERY_TIME_STAMPS
    assert "34%" in choose_map_profile(AUTO, bursty, 0.1).reasons[0]
    assert choose_map_profile(AUTO, steady, 0.1).name is None
    assert choose_map_profile("none", bursty, 0.1).name is None
    assert choose_map_profile(DELIVERY_TIME_STAMPS, steady, 0.1).name == DELIVERY_TIME_STAMPS
    with pytest.raises(ConfigError, match="no profile 'fast'"):
        choose_map_profile("fast", steady, 0.1)


def test_a_misspelt_key_names_the_closest_valid_ones() -> None:
    with pytest.raises(ConfigError) as e:
        load_config(MapConfig, None, ["local_slam.submaps.num_range_dat=60"])
    assert "local_slam.submaps.num_range_data" in str(e.value)
    assert "local_slam.submaps.num_range_data" in closest_keys(
        MapConfig, "local_slam.submap.num_range_data"
    )
