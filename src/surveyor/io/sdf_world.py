"""Gazebo SDF worlds read as 2D obstacles: vertical cylinders become circles, boxes rectangles.

Only the parse tree is read (``xml.etree``); nothing in the file is executed or fetched.
Every ``<model>`` directly under ``<world>`` counts, with its nested models; the ``<state>``
block Gazebo saves at the end repeats the same models' poses and is not read again.

Frames follow SDF: a model's ``<pose>`` is in its parent's frame (the world, or the enclosing
model), a link's in its model's, a collision's in its link's; ``x y z roll pitch yaw`` with
``R = Rz(yaw) · Ry(pitch) · Rx(roll)``; an absent ``<pose>`` is the identity. A pose may name
its frame (``relative_to``, or SDF 1.6's ``frame``): empty is the parent, ``world`` the world;
other named frames are not resolved and their subtree is skipped (counted as ``pose_frame``).

Each collision's ``<geometry>``:
- ``<cylinder>`` whose axis stays vertical → a circle ``(x, y, radius)``;
- ``<box>`` whose z axis stays vertical → an oriented rectangle ``(x, y, yaw, sx, sy)``;
- anything else (``plane``, ``mesh``, ``sphere``, ``capsule``, ...) is skipped and counted under
  its tag name; a tilted cylinder or box is counted as ``tilted``.
Heights are not checked: every obstacle is taken to reach the LiDAR's plane.

``<include>`` is followed only to local files: ``file://`` or plain paths (relative to the
world file), and ``model://NAME`` found in ``model_paths`` or beside the world file; anything
else (remote URIs, models not found) is skipped and counted as ``include``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F64
from surveyor.core.errors import InputError

MAX_INCLUDE_DEPTH = 8  # nested includes followed before the file counts as a cycle
TILT_COS = 1.0 - 1e-9  # |z axis · world z| above this counts as vertical
GEOMETRIES = ("cylinder", "box")  # the shapes that become 2D obstacles


@dataclass(slots=True)
class SdfWorld:
    """The obstacles of one SDF world in its world frame (metres, radians)."""

    name: str
    circles: F64  # (N, 3) x, y, radius
    boxes: F64  # (M, 5) x, y, yaw, size x, size y
    skipped: dict[str, int]  # what was not turned into an obstacle, by kind
    circle_static: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    box_static: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    models: int = 0  # models read (nested ones included)


@dataclass(slots=True)
class _Reader:
    """The state of one read: where errors point, what was found and what skipped."""

    source: str
    base: Path  # directory relative includes resolve against
    model_paths: tuple[Path, ...]
    circles: list[tuple[float, float, float, bool]] = field(default_factory=list)
    boxes: list[tuple[float, float, float, float, float, bool]] = field(default_factory=list)
    skipped: Counter[str] = field(default_factory=Counter)
    models: int = 0
    stack: tuple[str, ...] = ()  # files being included, outermost first

    def fail(self, what: str) -> InputError:
        return InputError(self.source, what)


def _matrix(v: Sequence[float]) -> F64:
    """4×4 transform of ``x y z roll pitch yaw``."""
    x, y, z, r, p, w = v
    cr, sr, cp, sp, cw, sw = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(w),
        math.sin(w),
    )
    m = np.eye(4)
    m[:3, :3] = [
        [cw * cp, cw * sp * sr - sw * cr, cw * sp * cr + sw * sr],
        [sw * cp, sw * sp * sr + cw * cr, sw * sp * cr - cw * sr],
        [-sp, cp * sr, cp * cr],
    ]
    m[:3, 3] = (x, y, z)
    return m


def _quat_matrix(v: Sequence[float]) -> F64:
    """4×4 transform of ``x y z qx qy qz qw`` (normalised)."""
    x, y, z, qx, qy, qz, qw = v
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if n < 1e-12:
        raise ValueError("a zero quaternion")
    qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ]
    m[:3, 3] = (x, y, z)
    return m


def _numbers(rd: _Reader, text: str | None, what: str) -> list[float]:
    parts = (text or "").split()
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise rd.fail(f"{what}: {' '.join(parts)[:60]!r} is not numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise rd.fail(f"{what}: {' '.join(parts)[:60]!r} is not finite")
    return values


def _pose(rd: _Reader, elem: ET.Element, parent: F64, what: str) -> F64 | None:
    """The world transform of ``elem``'s frame; None where its pose names an unknown frame."""
    p = elem.find("pose")
    if p is None:
        return parent
    frame = (p.get("relative_to") or p.get("frame") or "").strip()
    if frame not in ("", "world"):
        rd.skipped["pose_frame"] += 1
        return None
    quat = p.get("rotation_format", "euler_rpy") == "quat_xyzw"
    need = 7 if quat else 6
    v = _numbers(rd, p.text, f"{what} <pose>")
    if len(v) != need:
        fields = "x y z qx qy qz qw" if quat else "x y z roll pitch yaw"
        raise rd.fail(f"{what} <pose> has {len(v)} values, needs {need} ({fields})")
    if quat:
        try:
            local = _quat_matrix(v)
        except ValueError:
            raise rd.fail(f"{what} <pose> has a zero quaternion") from None
    else:
        if p.get("degrees", "false").strip().lower() in ("true", "1"):
            v[3:] = [math.radians(a) for a in v[3:]]
        local = _matrix(v)
    return local if frame == "world" else parent @ local


def _flag(rd: _Reader, elem: ET.Element, tag: str, default: bool, what: str) -> bool:
    e = elem.find(tag)
    if e is None:
        return default
    text = (e.text or "").strip().lower()
    if text in ("1", "true"):
        return True
    if text in ("0", "false"):
        return False
    raise rd.fail(f"{what} <{tag}> is {text[:20]!r}, not true/false/1/0")


def _positive(rd: _Reader, elem: ET.Element, tag: str, count: int, what: str) -> list[float]:
    e = elem.find(tag)
    if e is None:
        raise rd.fail(f"{what} has no <{tag}>")
    v = _numbers(rd, e.text, f"{what} <{tag}>")
    if len(v) != count:
        raise rd.fail(f"{what} <{tag}> has {len(v)} values, needs {count}")
    if min(v) <= 0:
        raise rd.fail(f"{what} <{tag}> must be positive, got {' '.join(f'{a:g}' for a in v)}")
    return v


def _collision(rd: _Reader, col: ET.Element, frame: F64, static: bool, what: str) -> None:
    geo = col.find("geometry")
    if geo is None:
        raise rd.fail(f"{what} has no <geometry>")
    shapes = [g for g in geo if isinstance(g.tag, str)]
    if not shapes:
        raise rd.fail(f"{what} <geometry> is empty")
    shape = shapes[0]
    if shape.tag not in GEOMETRIES:
        rd.skipped[shape.tag] += 1
        return
    if abs(frame[2, 2]) < TILT_COS:
        rd.skipped["tilted"] += 1
        return
    x, y = float(frame[0, 3]), float(frame[1, 3])
    if shape.tag == "cylinder":
        (r,) = _positive(rd, shape, "radius", 1, f"{what} <cylinder>")
        rd.circles.append((x, y, r, static))
    else:
        sx, sy, _ = _positive(rd, shape, "size", 3, f"{what} <box>")
        yaw = math.atan2(frame[1, 0], frame[0, 0])
        rd.boxes.append((x, y, yaw, sx, sy, static))


def _name(elem: ET.Element, kind: str) -> str:
    return f"{kind} {elem.get('name', '')!r}"


def _model(
    rd: _Reader, model: ET.Element, parent: F64, static: bool, pose: F64 | None = None
) -> None:
    """Read one model (and its nested models) placed in ``parent``; ``pose`` overrides its own
    ``<pose>`` (an ``<include>``'s pose replaces the included model's)."""
    what = _name(model, "model")
    frame = pose if pose is not None else _pose(rd, model, parent, what)
    if frame is None:
        return
    rd.models += 1
    static = _flag(rd, model, "static", static, what) or static
    for link in model.findall("link"):
        lwhat = f"{what} {_name(link, 'link')}"
        lframe = _pose(rd, link, frame, lwhat)
        if lframe is None:
            continue
        for col in link.findall("collision"):
            cwhat = f"{lwhat} {_name(col, 'collision')}"
            cframe = _pose(rd, col, lframe, cwhat)
            if cframe is not None:
                _collision(rd, col, cframe, static, cwhat)
    for child in model:
        if child.tag == "model":
            _model(rd, child, frame, static)
        elif child.tag == "include":
            _include(rd, child, frame, static)


def _parse(rd: _Reader, path: Path | None, text: str | bytes) -> ET.Element:
    try:
        return ET.fromstring(text)
    except ET.ParseError as e:
        line, col = e.position
        reason = str(e).split(":")[0]
        where = str(path) if path is not None else rd.source
        raise InputError(
            where, f"not well-formed XML at line {line}, column {col}: {reason}"
        ) from None


def _resolve(rd: _Reader, uri: str) -> Path | None:
    """The local file an include URI names, or None (remote, or not found)."""
    if uri.startswith("model://"):
        name = uri[len("model://") :].strip("/")
        dirs = (*rd.model_paths, rd.base, rd.base / "models")
        hits = [d / name for d in dirs if (d / name).exists()]
        target = hits[0] if hits else None
    elif "://" in uri and not uri.startswith("file://"):
        return None
    else:
        p = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
        target = p if p.is_absolute() else rd.base / p
    if target is None or not target.exists():
        return None
    if target.is_dir():
        return _model_file(target)
    return target


def _model_file(directory: Path) -> Path | None:
    """The SDF file of a Gazebo model directory (``model.config``'s ``<sdf>``, else model.sdf)."""
    config = directory / "model.config"
    if config.is_file():
        try:
            root = ET.fromstring(config.read_bytes())
            sdf = root.find("sdf")
            if sdf is not None and (sdf.text or "").strip():
                return directory / (sdf.text or "").strip()
        except ET.ParseError:
            pass
    candidate = directory / "model.sdf"
    return candidate if candidate.is_file() else None


def _include(rd: _Reader, inc: ET.Element, parent: F64, static: bool) -> None:
    uri = (inc.findtext("uri") or "").strip()
    target = _resolve(rd, uri) if uri else None
    if target is None or not target.is_file():
        rd.skipped["include"] += 1
        return
    key = str(target.resolve())
    if key in rd.stack or len(rd.stack) >= MAX_INCLUDE_DEPTH:
        raise rd.fail(
            f"<include> {uri!r} includes itself (or nests deeper than {MAX_INCLUDE_DEPTH})"
        )
    root = _parse(rd, target, target.read_bytes())
    model = root if root.tag == "model" else root.find("model")
    if model is None:
        rd.skipped["include"] += 1
        return
    what = f"<include> {uri!r}"
    pose = _pose(rd, inc, parent, what) if inc.find("pose") is not None else None
    if inc.find("pose") is not None and pose is None:
        return
    static = _flag(rd, inc, "static", static, what) or static
    inner = _Reader(key, target.parent, rd.model_paths, rd.circles, rd.boxes, rd.skipped)
    inner.stack = (*rd.stack, key)
    _model(inner, model, parent, static, pose)
    rd.models += inner.models


def parse_sdf_world(
    text: str | bytes,
    source: str = "<sdf>",
    base: str | Path = ".",
    model_paths: Sequence[str | Path] = (),
) -> SdfWorld:
    """The obstacles of an SDF document; ``source`` names it in errors, ``base`` is where its
    relative includes resolve, ``model_paths`` where ``model://`` URIs are looked up."""
    rd = _Reader(source, Path(base), tuple(Path(p) for p in model_paths))
    rd.stack = (str(Path(source).resolve()),)
    root = _parse(rd, None, text)
    world = root if root.tag == "world" else root.find("world")
    if world is None:
        raise rd.fail(f"no <world> element (the root is <{root.tag}>)")
    try:
        for child in world:
            if child.tag == "model":
                _model(rd, child, np.eye(4), False)
            elif child.tag == "include":
                _include(rd, child, np.eye(4), False)
            elif child.tag == "population":
                rd.skipped["population"] += 1
    except RecursionError:
        raise rd.fail("models nest too deeply to read") from None
    c = np.array([row[:3] for row in rd.circles], dtype=np.float64).reshape(-1, 3)
    b = np.array([row[:5] for row in rd.boxes], dtype=np.float64).reshape(-1, 5)
    return SdfWorld(
        name=world.get("name", ""),
        circles=c,
        boxes=b,
        skipped=dict(sorted(rd.skipped.items())),
        circle_static=np.array([row[3] for row in rd.circles], dtype=bool),
        box_static=np.array([row[5] for row in rd.boxes], dtype=bool),
        models=rd.models,
    )


def read_sdf_world(path: str | Path, model_paths: Sequence[str | Path] = ()) -> SdfWorld:
    """:func:`parse_sdf_world` of a ``.world`` / ``.sdf`` file."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except IsADirectoryError:
        raise InputError(str(p), "is a directory, not an SDF world file") from None
    except OSError as e:
        raise InputError(str(p), f"cannot read: {e.strerror or e}") from None
    return parse_sdf_world(data, str(p), p.parent, model_paths)
