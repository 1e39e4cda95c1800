"""The shipped, commented configuration files (package data under ``surveyor/configs/``): read
their per-option comments, and write any configuration in the same commented layout.

Layout (one option per line, two-space indentation): ``key:  # comment`` opens a section,
``key: value  # comment`` is an option with its value in YAML flow style.
"""

from __future__ import annotations

import re
from importlib import resources
from typing import Any

import yaml

from surveyor.core.errors import ConfigError

_LINE = re.compile(r"^(?P<indent> *)(?P<key>[A-Za-z0-9_]+):(?P<rest>.*)$")


def config_text(name: str) -> str:
    """A shipped file, e.g. ``default.yaml`` or ``profiles/delivery_time_stamps.yaml``."""
    path = resources.files("surveyor").joinpath("configs", *name.split("/"))
    try:
        return path.read_text()
    except OSError as e:
        raise ConfigError(f"no shipped config {name!r}") from e


def profile_names() -> list[str]:
    folder = resources.files("surveyor").joinpath("configs", "profiles")
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def profile_data(name: str) -> dict[str, Any]:
    if name not in profile_names():
        raise ConfigError(f"no profile {name!r} (profiles: {', '.join(profile_names())}, none)")
    data = yaml.safe_load(config_text(f"profiles/{name}.yaml"))
    return data or {}


def read_comments(text: str) -> dict[str, str]:
    """``dotted key -> comment`` of every section and option line."""
    out: dict[str, str] = {}
    stack: list[str] = []
    for line in text.splitlines():
        m = _LINE.match(line)
        if m is None:
            continue
        level = len(m["indent"]) // 2
        stack = stack[:level] + [m["key"]]
        _, sep, comment = m["rest"].partition("  # ")
        if sep:
            out[".".join(stack)] = comment.strip()
    return out


def header(text: str) -> str:
    """The comment lines a file starts with."""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line)
    return "\n".join(lines)


def flow(value: Any) -> str:
    """One value in YAML flow style, on one line."""
    return yaml.safe_dump([value], default_flow_style=True, width=10**6).strip()[1:-1]


def render(
    data: dict[str, Any], comments: dict[str, str], notes: dict[str, str] | None = None
) -> str:
    """``data`` in the commented layout; ``notes`` (dotted key -> text) are added to the
    comments of those keys."""
    lines: list[str] = []
    _render(data, comments, notes or {}, [], lines)
    return "\n".join(lines) + "\n"


def _render(
    data: dict[str, Any],
    comments: dict[str, str],
    notes: dict[str, str],
    path: list[str],
    lines: list[str],
) -> None:
    for key, value in data.items():
        dotted = ".".join([*path, key])
        text = comments.get(dotted, "")
        if dotted in notes:
            text = f"{text} {notes[dotted]}" if text else notes[dotted]
        comment = f"  # {text}" if text else ""
        indent = "  " * len(path)
        if not path and lines:
            lines.append("")
        if isinstance(value, dict) and value:
            lines.append(f"{indent}{key}:{comment}")
            _render(value, comments, notes, [*path, key], lines)
        else:
            lines.append(f"{indent}{key}: {flow(value)}{comment}")
