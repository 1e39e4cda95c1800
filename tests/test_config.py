from __future__ import annotations

import pytest
from pydantic import BaseModel, ConfigDict

from surveyor.core.config import dump_config, load_config
from surveyor.core.errors import ConfigError


class Inner(BaseModel):
    model_config = ConfigDict(extra="forbid")
    num_range_data: int = 90
    weights: list[float] = [1.0, 2.0]


class Outer(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = "x"
    submaps: Inner = Inner()


def test_yaml_then_overrides(tmp_path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("submaps:\n  num_range_data: 40\n")
    cfg = load_config(Outer, p, ["submaps.weights=[3, 4]", "name=abc"])
    assert cfg.submaps.num_range_data == 40
    assert cfg.submaps.weights == [3.0, 4.0]
    assert cfg.name == "abc"
    out = tmp_path / "used.yaml"
    dump_config(cfg, out)
    assert load_config(Outer, out) == cfg


@pytest.mark.parametrize(
    "override", ["submaps.num_range_data=abc", "submaps.typo=1", "noequals", "name.sub=1"]
)
def test_bad_overrides_raise_config_error(override: str) -> None:
    with pytest.raises(ConfigError):
        load_config(Outer, None, [override])


def test_bad_yaml_file(tmp_path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("- just\n- a list\n")
    with pytest.raises(ConfigError):
        load_config(Outer, p)
