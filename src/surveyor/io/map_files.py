"""map_server maps: PGM/PNG image + YAML, read and written as ROS map_server / nav2 do.

``OccupancyMap.grid[iy, ix]`` is the occupancy probability of the cell whose lower-left corner
is ``origin + (ix, iy) * resolution`` (rotated by the origin yaw), i.e. row 0 is the *bottom*
of the map (min y), like ``nav_msgs/OccupancyGrid.data``. Unknown cells are NaN (any negative
value or NaN is accepted as unknown on input). In the image, row 0 is the *top* (max y): the
files are flipped vertically on write and read.

Pixel semantics follow nav2_map_server ``map_io``: ``occ = 1 - shade`` (``shade`` = mean of
the colour channels / 255; ``occ = shade`` when ``negate``).
- trinary: ``occ > occupied_thresh`` → occupied (1.0), ``occ < free_thresh`` → free (0.0),
  else unknown. Written as 0 (occupied), 254 (free), 205 (unknown) like ``map_saver``.
- scale: like trinary but in-between values become ``(occ - free) / (occupied - free)`` and
  transparent pixels are unknown; written as ``255 * (1 - p)`` with unknown cells
  transparent (needs PNG; in a PGM, unknown is written 205 and reads back as a value).
- raw: the pixel value itself is the percentage 0..100, anything else unknown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from numpy.typing import NDArray

from surveyor.core.errors import InputError

Mode = Literal["trinary", "scale", "raw"]
OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196
PIXEL_OCCUPIED, PIXEL_FREE, PIXEL_UNKNOWN = 0, 254, 205


@dataclass(slots=True)
class OccupancyMap:
    grid: NDArray[np.float32]  # (H, W) probability in [0, 1], NaN unknown; row 0 = min y
    resolution: float  # m per cell
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y, yaw of cell (0, 0)'s corner

    def __post_init__(self) -> None:
        g = np.array(self.grid, dtype=np.float32, copy=True)
        if g.ndim != 2:
            raise ValueError(f"occupancy grid must be 2D, got shape {g.shape}")
        g[~(g >= 0)] = np.nan  # negative (ROS -1) and NaN are both "unknown"
        self.grid = np.minimum(g, 1.0)
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise ValueError(f"resolution must be positive, got {self.resolution}")
        self.origin = tuple(float(v) for v in self.origin)  # type: ignore[assignment]

    @property
    def width(self) -> int:
        return int(self.grid.shape[1])

    @property
    def height(self) -> int:
        return int(self.grid.shape[0])

    @property
    def known(self) -> NDArray[np.bool_]:
        return np.isfinite(self.grid)

    def to_int8(self) -> NDArray[np.int8]:
        """ROS ``OccupancyGrid.data`` values: -1 unknown, 0..100 occupancy percent."""
        out = np.full(self.grid.shape, -1, dtype=np.int8)
        k = self.known
        out[k] = np.rint(self.grid[k] * 100).astype(np.int8)
        return out

    @classmethod
    def from_int8(
        cls, data: NDArray[np.integer], resolution: float, origin: tuple[float, float, float]
    ) -> OccupancyMap:
        d = np.asarray(data)
        g = np.where((d >= 0) & (d <= 100), d / 100.0, np.nan).astype(np.float32)
        return cls(g, resolution, origin)

    def world_to_cell(self, xy: NDArray[np.float64]) -> NDArray[np.int64]:
        """``(N, 2)`` world points to integer ``(ix, iy)`` cells (may fall outside the grid)."""
        ox, oy, yaw = self.origin
        p = np.asarray(xy, dtype=np.float64) - (ox, oy)
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]], axis=1)
        return np.floor(local / self.resolution).astype(np.int64)


def _pixels(m: OccupancyMap, mode: Mode, thresholds: tuple[float, float]) -> NDArray[np.uint8]:
    """Grey levels (and, for scale, alpha) in image order (row 0 = top)."""
    occ_t, free_t = thresholds
    g = m.grid[::-1]
    known = np.isfinite(g)
    if mode == "trinary":
        px = np.full(g.shape, PIXEL_UNKNOWN, dtype=np.uint8)
        px[known & (g > occ_t)] = PIXEL_OCCUPIED
        px[known & (g < free_t)] = PIXEL_FREE
        return px
    if mode == "scale":
        grey = np.where(known, np.rint(255.0 * (1.0 - np.nan_to_num(g))), PIXEL_UNKNOWN)
        alpha = np.where(known, 255, 0)
        return np.stack([grey, alpha], axis=-1).astype(np.uint8)
    if mode == "raw":
        return np.where(known, np.rint(np.nan_to_num(g) * 100), 255).astype(np.uint8)
    raise ValueError(f"unknown map mode {mode!r}")


def write_pgm(path: str | Path, pixels: NDArray[np.uint8], comment: str = "") -> None:
    """8-bit binary PGM (P5), the format map_saver writes."""
    px = np.ascontiguousarray(pixels, dtype=np.uint8)
    head = "P5\n" + (f"# {comment}\n" if comment else "") + f"{px.shape[1]} {px.shape[0]}\n255\n"
    try:
        Path(path).write_bytes(head.encode("ascii") + px.tobytes())
    except OSError as e:
        raise InputError(str(path), f"cannot write: {e}") from e


def read_pgm(path: str | Path) -> NDArray[np.uint8]:
    """A P5 (binary) or P2 (ASCII) greymap as ``(H, W)`` uint8 (16-bit maxval scaled to 8)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(str(path), f"cannot read: {e}") from e
    fields: list[bytes] = []
    pos = 0
    while len(fields) < 4:  # magic, width, height, maxval; '#' comments run to end of line
        while pos < len(data) and data[pos : pos + 1].isspace():
            pos += 1
        if pos >= len(data):
            raise InputError(str(path), "truncated PGM header")
        if data[pos : pos + 1] == b"#":
            end = data.find(b"\n", pos)
            pos = len(data) if end < 0 else end + 1
            continue
        end = pos
        while end < len(data) and not data[end : end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    magic = fields[0]
    if magic not in (b"P5", b"P2"):
        raise InputError(str(path), f"not a PGM greymap (magic {magic!r})")
    try:
        w, h, maxval = (int(f) for f in fields[1:])
    except ValueError as e:
        raise InputError(str(path), "bad PGM header") from e
    if w <= 0 or h <= 0 or not 0 < maxval < 65536:
        raise InputError(str(path), f"bad PGM size/maxval {w}x{h}/{maxval}")
    if magic == b"P2":
        try:
            vals = np.array([int(v) for v in data[pos:].split()[: w * h]], dtype=np.int64)
        except (ValueError, OverflowError):
            raise InputError(str(path), "P2 raster value that is not an integer") from None
        if vals.size and not 0 <= vals.min() <= vals.max() <= maxval:
            raise InputError(str(path), f"P2 raster value outside 0..{maxval}")
    else:
        pos += 1  # exactly one whitespace byte separates the header from the raster
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        raster = data[pos : pos + w * h * dtype.itemsize]
        vals = np.frombuffer(raster[: len(raster) // dtype.itemsize * dtype.itemsize], dtype)
    if vals.size != w * h:
        raise InputError(str(path), f"PGM raster holds {vals.size} of {w * h} pixels")
    if maxval != 255:
        vals = np.rint(vals.astype(np.float64) * 255.0 / maxval)
    return vals.reshape(h, w).astype(np.uint8)


def _read_image(path: Path) -> tuple[NDArray[np.float64], NDArray[np.bool_] | None]:
    """Shade in [0, 1] per pixel (mean of colour channels) and an opacity mask if any."""
    pgm_error: InputError | None = None
    if path.suffix.lower() == ".pgm":
        try:
            return read_pgm(path) / 255.0, None
        except InputError as e:
            pgm_error = e  # fall back to pillow for PGM variants we do not parse
    try:
        from PIL import Image
    except ImportError as e:  # pragma: no cover - pillow is a core dependency
        raise InputError(str(path), "reading this image needs pillow") from e
    try:
        with Image.open(path) as im:
            im.load()
            bands = im.getbands()
            has_alpha = "A" in bands or "transparency" in im.info
            rgba = np.asarray(im.convert("RGBA") if has_alpha else im.convert("RGB"))
    except Exception as e:  # pillow's decoders raise OSError, ValueError, SyntaxError, ...
        if pgm_error is not None:  # a .pgm neither reader takes: ours says what is wrong
            raise pgm_error from e
        what = " ".join(str(e).split())[:160] or type(e).__name__
        raise InputError(str(path), f"cannot read image: {what}") from e
    shade = rgba[..., :3].astype(np.float64).mean(axis=-1) / 255.0
    opaque = rgba[..., 3] == 255 if has_alpha else None
    return shade, opaque


def occupancy_from_image(
    shade: NDArray[np.float64],
    opaque: NDArray[np.bool_] | None,
    mode: Mode = "trinary",
    negate: bool = False,
    occupied_thresh: float = OCCUPIED_THRESH,
    free_thresh: float = FREE_THRESH,
) -> NDArray[np.float32]:
    """Grid (row 0 = bottom) from image shades (row 0 = top), as nav2 ``loadMapFromFile``."""
    occ = shade if negate else 1.0 - shade
    out = np.full(shade.shape, np.nan, dtype=np.float32)
    if mode == "raw":
        pct = np.rint(shade * 255.0)
        ok = (pct >= 0) & (pct <= 100)
        out[ok] = pct[ok] / 100.0
    else:
        out[occ > occupied_thresh] = 1.0
        out[occ < free_thresh] = 0.0
        if mode == "scale":
            mid = (occ <= occupied_thresh) & (occ >= free_thresh)
            ratio = np.rint((occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0)
            out[mid] = ratio[mid] / 100.0
            if opaque is not None:
                out[~opaque] = np.nan
        elif mode != "trinary":
            raise ValueError(f"unknown map mode {mode!r}")
    return out[::-1].copy()


def _require(meta: dict[str, object], key: str, path: Path) -> object:
    if key not in meta:
        raise InputError(str(path), f"map YAML has no {key!r}")
    return meta[key]


def read_map(yaml_path: str | Path) -> OccupancyMap:
    """Read a map_server YAML and the image it names (relative to the YAML's folder)."""
    path = Path(yaml_path)
    try:
        meta = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError, ValueError, RecursionError) as e:
        # ValueError: a YAML timestamp that is no date (2001-02-30); RecursionError: nesting
        what = " ".join(str(e).split())  # YAML errors span several lines
        raise InputError(str(path), f"cannot read map YAML: {what}") from e
    if not isinstance(meta, dict):
        raise InputError(str(path), "map YAML is not a mapping")
    image = Path(str(_require(meta, "image", path)))
    if not image.is_absolute():
        image = path.parent / image
    try:
        res = float(_require(meta, "resolution", path))  # type: ignore[arg-type]
        origin_raw = _require(meta, "origin", path)
        origin = [float(v) for v in origin_raw]  # type: ignore[union-attr]
        negate = bool(int(meta.get("negate", 0)))  # type: ignore[call-overload]
        occ_t = float(meta.get("occupied_thresh", OCCUPIED_THRESH))  # type: ignore[arg-type]
        free_t = float(meta.get("free_thresh", FREE_THRESH))  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError) as e:
        raise InputError(str(path), f"bad map YAML value: {e}") from e
    if len(origin) != 3:
        raise InputError(str(path), f"origin must be [x, y, yaw], got {origin}")
    mode = str(meta.get("mode", "trinary"))
    if mode not in ("trinary", "scale", "raw"):
        raise InputError(str(path), f"unknown map mode {mode!r}")
    if not image.exists():
        raise InputError(str(path), f"map image {image} does not exist")
    shade, opaque = _read_image(image)
    grid = occupancy_from_image(shade, opaque, mode, negate, occ_t, free_t)  # type: ignore[arg-type]
    try:
        return OccupancyMap(grid, res, (origin[0], origin[1], origin[2]))
    except ValueError as e:
        raise InputError(str(path), str(e)) from e


def _fmt(v: float) -> str:
    return repr(float(v))


def write_map(
    m: OccupancyMap,
    yaml_path: str | Path,
    image_format: Literal["pgm", "png"] = "pgm",
    mode: Mode = "trinary",
    occupied_thresh: float = OCCUPIED_THRESH,
    free_thresh: float = FREE_THRESH,
) -> Path:
    """Write ``<stem>.pgm|png`` beside ``yaml_path`` and the YAML naming it; returns the image.

    The YAML carries the keys both ROS map_server and nav2_map_server read.
    """
    ypath = Path(yaml_path)
    img = ypath.with_suffix("." + image_format)
    if mode == "scale" and image_format == "pgm":
        px = _pixels(m, mode, (occupied_thresh, free_thresh))[..., 0]  # PGM has no alpha
    else:
        px = _pixels(m, mode, (occupied_thresh, free_thresh))
    if image_format == "pgm":
        write_pgm(img, px, f"surveyor map {m.resolution:.3f} m/pix")
    elif image_format == "png":
        _write_png_pixels(img, px)
    else:
        raise ValueError(f"unknown image format {image_format!r}")
    ox, oy, oyaw = m.origin
    text = (
        f"image: {img.name}\n"
        f"mode: {mode}\n"
        f"resolution: {_fmt(m.resolution)}\n"
        f"origin: [{_fmt(ox)}, {_fmt(oy)}, {_fmt(oyaw)}]\n"
        "negate: 0\n"
        f"occupied_thresh: {_fmt(occupied_thresh)}\n"
        f"free_thresh: {_fmt(free_thresh)}\n"
    )
    try:
        ypath.write_text(text)
    except OSError as e:
        raise InputError(str(ypath), f"cannot write: {e}") from e
    return img


def _write_png_pixels(path: Path, px: NDArray[np.uint8]) -> None:
    try:
        from PIL import Image
    except ImportError as e:  # pragma: no cover - pillow is a core dependency
        raise InputError(str(path), "writing PNG needs pillow") from e
    image_mode = "LA" if px.ndim == 3 else "L"
    try:
        Image.fromarray(np.ascontiguousarray(px), mode=image_mode).save(path)
    except OSError as e:
        raise InputError(str(path), f"cannot write: {e}") from e


def write_png(m: OccupancyMap, path: str | Path, mode: Mode = "trinary") -> None:
    """The map as a PNG image only (row 0 = top), with the same pixel values as the PGM."""
    _write_png_pixels(Path(path), _pixels(m, mode, (OCCUPIED_THRESH, FREE_THRESH)))
