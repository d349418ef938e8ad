"""Occupancy grids as MVSim loads them: images, MRPT ``.gridmap[.gz]`` files and ROS map YAMLs.

Everything ends in a :class:`~practica.sim.spec.GridMap` whose ``p_free`` follows MRPT's
``COccupancyGridMap2D``: MRPT stores each cell as an int8 log-odds ``l`` and reads it back as
``p_free = 1 / (1 + exp(-l/16))``. We reproduce that quantisation (also for images, where MRPT
converts the grey level to log-odds through a 128-entry table), so the unknown grey 128 comes out
as exactly 0.5, like in MVSim, and so do cells with ``l = 0`` in gridmap files.

Decoded grids are cached (bounded, keyed by path, mtime, size and parameters); the returned
``p_free`` arrays are read-only views shared between loads: copy before modifying.

Map files are untrusted like the worlds naming them: an image's pixel count is checked from its
header before any pixel is decoded, a ``.gridmap.gz`` is decompressed at most up to the bytes a
grid within the limits can need (no gzip bomb), files are read with a size cap and only if they
are regular files (see :mod:`.limits`).
"""

from __future__ import annotations

import functools
import math
import os
import stat
import struct
import warnings
import zlib
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from ..spec import GridMap, WorldFileError, WorldWarning
from .limits import MAX_GRID_CELLS, MAX_MAP_FILE_BYTES, MAX_YAML_FILE_BYTES, read_at_most

LOGODD_K = 16.0
_P2L_TABLE_SIZE = 127  # MRPT's int8 log-odds traits: P2LTABLE_SIZE = CELLTYPE_MAX
CACHE_SIZE = 8


class GridMapError(WorldFileError):
    """A map file (image, gridmap, yaml) that cannot be decoded."""

    def __init__(self, file: str | Path, message: str):
        super().__init__(file, None, None, message)


# --------------------------------------------------------------------------- log-odds tables


def _build_p2l_table() -> np.ndarray:
    """MRPT's probability -> int8 log-odds table (index = int(p * 127))."""
    j = np.arange(_P2L_TABLE_SIZE + 1, dtype=np.float64)
    p = np.clip(j / _P2L_TABLE_SIZE, 1e-14, 1.0 - 1e-14)
    logodd = np.log(p) - np.log(1.0 - p)
    # C's round(): halves away from zero.
    scaled = logodd * LOGODD_K
    rounded = np.sign(scaled) * np.floor(np.abs(scaled) + 0.5)
    return np.clip(rounded, -127, 127).astype(np.int16)


def _build_l2p_table() -> np.ndarray:
    """int8 log-odds (index l + 128) -> p_free, float32; -128 reads as -127 like MRPT."""
    lvals = np.clip(np.arange(-128, 128, dtype=np.float64), -127, 127)
    return (1.0 / (1.0 + np.exp(-lvals / LOGODD_K))).astype(np.float32)


_P2L = _build_p2l_table()
_L2P = _build_l2p_table()


def logodds_to_p_free(cells: np.ndarray) -> np.ndarray:
    """Vectorised MRPT l2p: integer log-odds cells -> float32 probability of being free.

    ``l = 0`` gives exactly 0.5 (unknown). int16 cells (16-bit gridmaps) use the same K = 16.
    """
    if cells.dtype == np.int8:
        return _L2P[cells.astype(np.int16) + 128]
    lv = np.clip(cells.astype(np.float64), -32767, 32767)
    out = (1.0 / (1.0 + np.exp(-lv / LOGODD_K))).astype(np.float32)
    out[cells == 0] = 0.5
    return out


def quantize_p_free(p_free: np.ndarray) -> np.ndarray:
    """What MRPT stores and returns for a requested free-probability (``setCell`` then ``getCell``)."""
    p = np.clip(np.asarray(p_free, dtype=np.float32), np.float32(0.0), np.float32(1.0))
    idx = (p * np.float32(_P2L_TABLE_SIZE)).astype(np.int32)  # truncation, as the C++ cast
    return _L2P[_P2L[np.clip(idx, 0, _P2L_TABLE_SIZE)] + 128]


# --------------------------------------------------------------------------- images


def _open_image(path: Path, what: str = "image"):
    """PIL image of ``path``, header read only, refused if it has more than MAX_GRID_CELLS pixels.

    PIL's own decompression-bomb guard (a warning, then an error, at 89 M / 179 M pixels) is
    replaced by this lower limit, reported as a GridMapError like any other bad map.
    """
    _check_regular_file(path, what)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        try:
            im = Image.open(path)
        except Image.DecompressionBombError as exc:
            raise GridMapError(
                path, f"{what} exceeds the limit of {MAX_GRID_CELLS} cells ({exc})"
            ) from None
    width, height = im.size
    if width * height > MAX_GRID_CELLS:
        im.close()
        raise GridMapError(
            path,
            f"{what} of {width} x {height} = {width * height} pixels exceeds the limit of "
            f"{MAX_GRID_CELLS} cells",
        )
    return im


def _check_regular_file(path: Path, what: str) -> None:
    """Only regular files are opened (a FIFO or device could block or never end)."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise GridMapError(path, f"{what} file not found") from None
    except OSError as exc:
        raise GridMapError(path, f"cannot access {what} file: {exc}") from None
    if not stat.S_ISREG(mode):
        raise GridMapError(path, f"{what} file is not a regular file")


def _read_capped(path: Path, what: str, max_bytes: int) -> bytes:
    _check_regular_file(path, what)
    try:
        with open(path, "rb") as f:
            raw = read_at_most(f, max_bytes)
    except OSError as exc:
        raise GridMapError(path, f"cannot read {what}: {exc}") from None
    if len(raw) > max_bytes:
        raise GridMapError(path, f"{what} file is larger than the limit of {max_bytes} bytes")
    return raw


IMAGE_ROWS_PER_CHUNK = 256  # rows converted at a time: float64 temporaries stay small


def _grey_to_p_free(grey: np.ndarray) -> np.ndarray:
    """Grey level in [0, 1] -> stored p_free (clamped to [0.01, 0.99], then quantised)."""
    return quantize_p_free(np.clip(grey, 0.01, 0.99))


def _by_rows(shape: tuple[int, ...], band_p_free) -> np.ndarray:
    """p_free of an image (row 0 = top) computed a band of rows at a time by
    ``band_p_free(first_row, end_row)``, written bottom row first (memory: the output plus one
    band; a 4096 x 4096 colour map would otherwise hold several full-size float64 copies)."""
    height = shape[0]
    out = np.empty(shape[:2], dtype=np.float32)
    for r in range(0, height, IMAGE_ROWS_PER_CHUNK):
        band = band_p_free(r, min(height, r + IMAGE_ROWS_PER_CHUNK))
        out[height - r - len(band) : height - r] = band[::-1]
    return out


def _grey_by_rows(pixels: np.ndarray, to_grey) -> np.ndarray:
    return _by_rows(pixels.shape, lambda a, b: _grey_to_p_free(to_grey(pixels[a:b])))


_GREY8_P_FREE = _grey_to_p_free(np.arange(256, dtype=np.float64) / 255.0)  # 8-bit grey lookup


def _image_p_free(path: Path) -> np.ndarray:
    """p_free of every pixel of an image, row 0 = bottom (y_min): the grey level is the
    probability of being free; colour uses 0.3 R + 0.59 G + 0.11 B; 16-bit images are scaled by
    65535."""
    try:
        with _open_image(path) as im:
            im.load()
            mode = im.mode
            if mode in ("I;16", "I;16B", "I;16L", "I"):
                arr = np.asarray(im)
                scale = 65535.0 if mode.startswith("I;16") or arr.max() > 255 else 255.0
                return _grey_by_rows(arr, lambda band: band.astype(np.float64) / scale)
            if mode == "F":
                arr = np.asarray(im)
                return _grey_by_rows(
                    arr, lambda band: np.clip(band.astype(np.float64), 0.0, 1.0)
                )
            if mode in ("1", "L", "LA"):
                return _GREY8_P_FREE[np.asarray(im.convert("L"))[::-1]]
            rgb = np.asarray(im.convert("RGB"))
    except FileNotFoundError:
        raise GridMapError(path, "image file not found") from None
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise GridMapError(path, f"cannot read image: {exc}") from None

    def weighted(band: np.ndarray) -> np.ndarray:
        c = band.astype(np.float64)
        return (0.3 * c[..., 0] + 0.59 * c[..., 1] + 0.11 * c[..., 2]) / 255.0

    return _grey_by_rows(rgb, weighted)


def grid_from_image(
    path: Path, resolution: float = 0.10, centerpixel_x: float = -1.0, centerpixel_y: float = -1.0
) -> GridMap:
    """An MVSim occupancy grid from an image (MRPT ``loadFromBitmapFile``).

    The grey level is the probability of being free (clamped to [0.01, 0.99], then quantised).
    Pixel (centerpixel_x, centerpixel_y), the row counted from the bottom, is the world origin;
    MVSim's default of -1 therefore puts the map at x in [res, (W+1) res], y likewise.
    """
    if not resolution > 0 or not math.isfinite(resolution):
        raise GridMapError(path, f"resolution must be a positive number, got {resolution}")
    p_free = _image_p_free(path)
    if p_free.ndim != 2 or p_free.size == 0:
        raise GridMapError(path, "image has no pixels")
    return GridMap(
        p_free=p_free,
        x_min=-centerpixel_x * resolution,
        y_min=-centerpixel_y * resolution,
        resolution=float(resolution),
        source=str(path),
    )


# --------------------------------------------------------------------------- MRPT gridmap


def _f32(value: float) -> float:
    """A float32 as the decimal number it was written from (0.08, not 0.0799999982)."""
    return float(str(np.float32(value)))


def grid_from_mrpt_gridmap(path: Path) -> GridMap:
    """Decode MRPT's serialised ``COccupancyGridMap2D`` (optionally gzip-compressed).

    Layout: 0x80|len(name), class name, version byte, bits-per-cell byte, uint32 size_x, size_y,
    float32 x_min, x_max, y_min, y_max, resolution, then size_x*size_y log-odds cells row-major
    with row 0 at y_min (little-endian); optional trailing blocks we do not need.
    """
    raw = _read_capped(path, "gridmap", MAX_MAP_FILE_BYTES)
    inflater: _Inflater | None = None
    if raw[:2] == b"\x1f\x8b":
        # The header first, then exactly the cells it announces (once checked against the
        # limits): a gzip bomb is never decompressed beyond what a valid grid needs.
        inflater = _Inflater(path, raw)
        raw = inflater.read(_MAX_HEADER_BYTES)
    if len(raw) < 2 or not raw[0] & 0x80:
        raise GridMapError(path, "not an MRPT serialised object")
    n = raw[0] & 0x7F
    name = raw[1 : 1 + n].decode("latin-1", errors="replace")
    if name != "COccupancyGridMap2D":
        raise GridMapError(path, f"expected a COccupancyGridMap2D, found '{name}'")
    off = 1 + n
    header = 2 + 8 + 20
    if len(raw) < off + header:
        raise GridMapError(path, "truncated gridmap header")
    version = raw[off]
    bits = raw[off + 1]
    off += 2
    if version > 6:
        raise GridMapError(path, f"unsupported COccupancyGridMap2D version {version}")
    if bits not in (8, 16):
        raise GridMapError(path, f"unsupported {bits} bits per cell")
    size_x, size_y = struct.unpack_from("<II", raw, off)
    off += 8
    x_min, x_max, y_min, y_max, res = struct.unpack_from("<5f", raw, off)
    off += 20
    if size_x == 0 or size_y == 0:
        raise GridMapError(path, f"implausible grid size {size_x} x {size_y}")
    if size_x * size_y > MAX_GRID_CELLS:
        raise GridMapError(
            path,
            f"grid of {size_x} x {size_y} = {size_x * size_y} cells exceeds the limit of "
            f"{MAX_GRID_CELLS} cells",
        )
    if not (res > 0 and all(math.isfinite(v) for v in (x_min, x_max, y_min, y_max, res))):
        raise GridMapError(path, "invalid grid limits or resolution")
    dtype = np.dtype("<i1") if bits == 8 else np.dtype("<i2")
    nbytes = size_x * size_y * dtype.itemsize
    if inflater is not None:
        raw += inflater.read(off + nbytes - len(raw))
    if len(raw) < off + nbytes:
        raise GridMapError(
            path,
            f"truncated gridmap: {size_x} x {size_y} cells need {nbytes} bytes, "
            f"{len(raw) - off} present",
        )
    cells = np.frombuffer(raw, dtype=dtype, count=size_x * size_y, offset=off)
    cells = cells.astype(np.int8 if bits == 8 else np.int16).reshape(size_y, size_x)
    return GridMap(
        p_free=logodds_to_p_free(cells),
        x_min=_f32(x_min),
        y_min=_f32(y_min),
        resolution=_f32(res),
        source=str(path),
    )


_MAX_HEADER_BYTES = 1 + 127 + 2 + 8 + 20  # name length byte, name, version, bits, sizes, limits


class _Inflater:
    """Incremental gunzip of a byte string: ``read(n)`` gives at most the next n bytes."""

    def __init__(self, path: Path, compressed: bytes):
        self.path = path
        self.pending = compressed
        self.unpack = zlib.decompressobj(wbits=16 + zlib.MAX_WBITS)

    def read(self, n: int) -> bytes:
        if n <= 0:
            return b""
        try:
            out = self.unpack.decompress(self.pending, n)
        except zlib.error as exc:
            raise GridMapError(self.path, f"corrupt gzip data: {exc}") from None
        self.pending = self.unpack.unconsumed_tail
        return out


# --------------------------------------------------------------------------- ROS map_server


def grid_from_ros_yaml(path: Path) -> GridMap:
    """A ROS ``map_server`` map (YAML + image) with MVSim/MRPT semantics.

    ``occ = (255 - grey)/255`` (``grey/255`` with ``negate``); ``trinary``: occ > occupied_thresh is
    occupied, occ < free_thresh free, else unknown; ``scale``: like trinary but in-between cells
    keep a graded probability; ``raw``: the pixel value is the occupancy in percent (> 100 =
    unknown). ``origin`` is the pose of the lower-left pixel; a non-zero yaw is not supported
    (warned and ignored).
    """
    raw = _read_capped(path, "map yaml", MAX_YAML_FILE_BYTES)
    try:
        meta = yaml.safe_load(raw.decode("utf-8", errors="replace"))
    except (yaml.YAMLError, RecursionError) as exc:
        raise GridMapError(path, f"cannot read map yaml: {exc}") from None
    if not isinstance(meta, dict):
        raise GridMapError(path, "map yaml must be a mapping")
    # Only plain scalars where scalars are expected: str() of a YAML alias bomb (nested lists
    # referring to each other) would take forever, float() of one fails at once.
    for key in ("image", "mode"):
        if key in meta and not isinstance(meta[key], str):
            raise GridMapError(path, f"'{key}' must be a string in the map yaml")
    origin_value = meta.get("origin", [0.0, 0.0, 0.0])
    if not isinstance(origin_value, list) or len(origin_value) > 3:
        raise GridMapError(path, "origin must be [x, y, yaw]")
    try:
        image = meta["image"]
        resolution = float(meta["resolution"])
        origin = [float(v) for v in origin_value]
        negate = int(meta.get("negate", 0))
        occ_th = float(meta.get("occupied_thresh", 0.65))
        free_th = float(meta.get("free_thresh", 0.196))
        mode = str(meta.get("mode", "trinary"))
    except KeyError as exc:
        raise GridMapError(path, f"map yaml lacks the mandatory key {exc}") from None
    except (TypeError, ValueError) as exc:
        raise GridMapError(path, f"bad value in map yaml: {exc}") from None
    if not resolution > 0:
        raise GridMapError(path, f"resolution must be positive, got {resolution}")
    if len(origin) < 2:
        raise GridMapError(path, "origin must be [x, y, yaw]")
    if mode not in ("trinary", "scale", "raw"):
        raise GridMapError(path, f"unknown mode '{mode}' (trinary, scale or raw)")
    if len(origin) > 2 and origin[2] != 0.0:
        warnings.warn(
            f"{path}: rotated ROS map origin (yaw={origin[2]}) is not supported; ignoring the yaw",
            WorldWarning,
            stacklevel=3,
        )
    img_path = Path(image)
    if not img_path.is_absolute():
        img_path = path.parent / img_path
    try:
        with _open_image(img_path, "map image") as im:
            im.load()
            has_alpha = im.mode in ("RGBA", "LA") or (im.mode == "P" and "transparency" in im.info)
            alpha = np.asarray(im.convert("RGBA"))[..., 3] if has_alpha else None
            if im.mode in ("1", "L", "LA", "P", "RGB", "RGBA"):
                conv = im.convert("RGB") if im.mode in ("P", "RGB", "RGBA") else im.convert("L")
                arr = np.asarray(conv)
            else:
                arr = np.asarray(im)
    except FileNotFoundError:
        raise GridMapError(path, f"map image '{img_path}' not found") from None
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise GridMapError(path, f"cannot read map image '{img_path}': {exc}") from None

    def band_p_free(a: int, b: int) -> np.ndarray:
        band = arr[a:b].astype(np.float64)
        value = band.mean(axis=2) if band.ndim == 3 else band  # map_server averages channels
        if mode == "raw":
            occ_pct = value
            p_free = np.where(occ_pct > 100, 0.5, 1.0 - np.clip(occ_pct, 0, 100) / 100.0)
            unknown = occ_pct > 100
        else:
            occ = value / 255.0 if negate else (255.0 - value) / 255.0
            occupied = occ > occ_th
            free = occ < free_th
            if mode == "trinary":
                p_free = np.where(occupied, 0.0, np.where(free, 1.0, 0.5))
                unknown = ~(occupied | free)
            else:
                p_free = np.where(occupied, 0.0, np.where(free, 1.0, 1.0 - occ))
                unknown = np.zeros_like(occupied)
            if alpha is not None:
                unknown = unknown | (alpha[a:b] == 0)
        q = quantize_p_free(p_free)
        q[unknown] = 0.5
        return q

    return GridMap(
        p_free=_by_rows(arr.shape, band_p_free),
        x_min=origin[0],
        y_min=origin[1],
        resolution=resolution,
        source=str(path),
    )


# --------------------------------------------------------------------------- dispatch + cache


def grid_kind(path: Path) -> str:
    """'yaml', 'gridmap' or 'image', by extension (ignoring a trailing .gz), as MVSim decides."""
    name = path.name.lower()
    if name.endswith(".gz"):
        name = name[:-3]
    if name.endswith(".yaml") or name.endswith(".yml"):
        return "yaml"
    if name.endswith(".gridmap"):
        return "gridmap"
    return "image"


@functools.lru_cache(maxsize=CACHE_SIZE)
def _load_cached(
    path: str, mtime_ns: int, size: int, resolution: float, cx: float, cy: float
) -> GridMap:
    p = Path(path)
    kind = grid_kind(p)
    if kind == "yaml":
        grid = grid_from_ros_yaml(p)
    elif kind == "gridmap":
        grid = grid_from_mrpt_gridmap(p)
    else:
        grid = grid_from_image(p, resolution, cx, cy)
    grid.p_free.setflags(write=False)
    return grid


def load_grid(
    path: str | Path,
    *,
    resolution: float = 0.10,
    centerpixel_x: float = -1.0,
    centerpixel_y: float = -1.0,
) -> GridMap:
    """Load any map file MVSim's ``occupancy_grid`` accepts (resolution/centre: images only).

    Cached: loading the same unchanged file with the same parameters again is cheap. The
    returned GridMap is a fresh object, its ``p_free`` a shared read-only array.
    """
    p = Path(path).resolve()
    try:
        st = p.stat()
    except FileNotFoundError:
        raise GridMapError(p, "map file not found") from None
    except OSError as exc:
        raise GridMapError(p, f"cannot access map file: {exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise GridMapError(p, "map file is not a regular file")
    kind = grid_kind(p)
    if kind != "image":
        resolution, centerpixel_x, centerpixel_y = 0.0, 0.0, 0.0  # irrelevant: one cache entry
    g = _load_cached(
        str(p),
        st.st_mtime_ns,
        st.st_size,
        float(resolution),
        float(centerpixel_x),
        float(centerpixel_y),
    )
    return GridMap(
        p_free=g.p_free, x_min=g.x_min, y_min=g.y_min, resolution=g.resolution, source=g.source
    )


def clear_cache() -> None:
    """Forget cached grids (tests, or to free memory)."""
    _load_cached.cache_clear()
