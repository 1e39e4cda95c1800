"""YAML → pydantic configuration with ``--set a.b=c`` overrides, and profiles.

A job's configuration is layered: the model's defaults (documented, one comment per option, in
the job's YAML under ``surveyor/configs/``), then a profile chosen from the log's measured
properties (``configs/profiles/NAME.yaml``), then the user's config file, then ``--set``
overrides. The user's layers are validated on their own, so the model remembers which keys the
user set (pydantic's ``model_fields_set``) and a profile changes only the keys the user left at
their defaults.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from surveyor.core.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


def parse_override(text: str) -> tuple[list[str], Any]:
    if "=" not in text:
        raise ConfigError(f"override {text!r} is not of the form key.path=value")
    key, value = text.split("=", 1)
    key = key.strip()
    if not key:
        raise ConfigError(f"override {text!r} has an empty key")
    # YAML parsing gives numbers, booleans, lists ("[1, 2]") and null the way a user means them.
    try:
        parsed = yaml.safe_load(value) if value.strip() else ""
    except yaml.YAMLError:
        parsed = value
    return key.split("."), parsed


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    for text in overrides:
        path, value = parse_override(text)
        node = data
        for part in path[:-1]:
            nxt = node.get(part)
            if nxt is None:
                nxt = {}
                node[part] = nxt
            if not isinstance(nxt, dict):
                raise ConfigError(f"override {text!r}: {part!r} is not a section")
            node = nxt
        node[path[-1]] = value
    return data


def read_yaml_mapping(path: str | Path) -> dict[str, Any]:
    try:
        loaded = yaml.safe_load(Path(path).read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError, ValueError, RecursionError) as e:
        # ValueError: a YAML timestamp that is no date (2001-02-30); RecursionError: nesting
        what = " ".join(str(e).split())[:200]
        raise ConfigError(f"{path}: cannot read config: {what}") from e
    if loaded is not None and not isinstance(loaded, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    return loaded or {}


def load_config(
    model: type[M], path: str | Path | None = None, overrides: list[str] | None = None
) -> M:
    """The model's defaults, then the YAML file, then the overrides; validated once. Only the
    keys the file and the overrides give count as set by the user."""
    data = read_yaml_mapping(path) if path is not None else {}
    apply_overrides(data, overrides or [])
    return validate(model, data)


def validate(model: type[M], data: dict[str, Any]) -> M:
    """``model`` from ``data``; a ConfigError naming the key, with the closest valid keys when
    the key does not exist."""
    try:
        return model.model_validate(data)
    except ValidationError as e:
        first = e.errors()[0]
        loc = ".".join(str(p) for p in first["loc"])
        if first["type"] == "extra_forbidden":
            near = closest_keys(model, loc)
            hint = f"; closest: {', '.join(near)}" if near else ""
            raise ConfigError(f"unknown config key {loc}{hint}") from e
        raise ConfigError(f"config value {loc}: {first['msg']}") from e


def config_keys(model: type[BaseModel] | BaseModel) -> list[str]:
    """Every option of ``model`` as a dotted key, sections first-to-last as declared."""
    inst = model() if isinstance(model, type) else model
    return [k for k, _ in _leaves(inst.model_dump(), "")]


def closest_keys(model: type[BaseModel], key: str, n: int = 3) -> list[str]:
    """Valid keys most like ``key``: by the whole path, then by the last part alone."""
    keys = config_keys(model)
    near = difflib.get_close_matches(key, keys, n=n, cutoff=0.6)
    last = key.split(".")[-1]
    by_leaf = {k.split(".")[-1]: k for k in keys}
    for m in difflib.get_close_matches(last, list(by_leaf), n=n, cutoff=0.6):
        if by_leaf[m] not in near:
            near.append(by_leaf[m])
    return near[:n]


def _leaves(data: dict[str, Any], prefix: str) -> Iterator[tuple[str, Any]]:
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            yield from _leaves(v, key + ".")
        else:
            yield key, v


def is_user_set(cfg: BaseModel, path: list[str]) -> bool:
    """Whether every part of ``path`` was given by the user (pydantic's fields_set)."""
    node: Any = cfg
    for part in path:
        if not isinstance(node, BaseModel) or part not in node.model_fields_set:
            return False
        node = getattr(node, part)
    return True


def apply_profile(cfg: M, profile: dict[str, Any]) -> tuple[M, list[str]]:
    """``cfg`` with the profile's values for the keys the user did not set; also the keys
    changed. A profile key that is not an option is a ConfigError."""
    data = cfg.model_dump()
    changed = []
    for key, value in _leaves(profile, ""):
        path = key.split(".")
        if is_user_set(cfg, path):
            continue
        node = data
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"profile key {key}: {part!r} is not a section")
        node[path[-1]] = value
        changed.append(key)
    return validate(type(cfg), data), changed


def dump_config(cfg: BaseModel, path: str | Path) -> None:
    Path(path).write_text(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))
