"""MRPT occupancy grid maps (``.gridmap`` / ``.gridmap.gz``) as :class:`OccupancyGrid`.

The Mobile Robot Programming Toolkit saves a ``COccupancyGridMap2D`` as one
serialized object, usually gzip-compressed. The layout, all little-endian::

    uint8   0x80 | n            n = length of the class name
    char[n] "COccupancyGridMap2D"
    uint8   version             0..7 (Debian's maps are version 3)
    uint8   bits per cell       8 or 16 (version >= 2; 8 before)
    uint32  size_x, size_y      cells
    float32 x_min, x_max, y_min, y_max, resolution   metres
    int8|int16 cells[size_y][size_x]   row 0 at y_min (the bottom)
    ...     insertion/likelihood options (ignored)

A cell holds the log-odds of the cell being *free* in MRPT's fixed-point
scale: ``p_free = 1 / (1 + exp(-v / 16))`` for 8-bit cells (16-bit cells
are scaled down by 256 first, as MRPT itself does). ``v = 0`` is the
untouched prior, p = 0.5.

Thresholds follow ROS map_server's defaults on the occupied probability
``p = 1 - p_free``: occupied when ``p > occupied_thresh`` (0.65, ``v <
-9.9``), free when ``p < free_thresh`` (0.196, ``v > 22.6``), unknown in
between. So cells the laser swept only once or twice stay unknown, which
keeps faint, noisy rays out of the free space.

Examples
--------
>>> import struct
>>> cells = bytes([127, 0, 0x80, 127])  # free, unknown, occupied, free; bottom row first
>>> blob = (bytes([0x80 | 19]) + b"COccupancyGridMap2D" + bytes([3, 8]) + struct.pack("<II", 2, 2)
...         + struct.pack("<5f", -1.0, 0.0, 2.0, 3.0, 0.5) + cells)
>>> grid = parse_mrpt_gridmap(blob, "example.gridmap")
>>> grid.state.tolist(), grid.origin, grid.resolution
([[1, 0], [0, -1]], (-1.0, 2.0), 0.5)
"""

from __future__ import annotations

import math
import os
import struct
import zlib
from pathlib import Path

import numpy as np

from tsm_kg.errors import MapError
from tsm_kg.io.files import MAX_COORDINATE, MAX_IMAGE_BYTES, read_bytes
from tsm_kg.io.rosmap import MAX_CELLS, MAX_RESOLUTION, MIN_RESOLUTION
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

CLASS_NAME = b"COccupancyGridMap2D"
#: MRPT's log-odds scale of 8-bit cells: p_free = 1 / (1 + exp(-v / LOGODDS_SCALE)).
LOGODDS_SCALE = 16.0
#: Serialization versions this reader understands.
VERSIONS = range(0, 8)


def _f32(value: float) -> float:
    """A float32 header value as the decimal it was meant to be (0.04, not 0.03999999910593033)."""
    return float(f"{value:.7g}")


def parse_mrpt_gridmap(
    data: bytes,
    source: str = "<bytes>",
    *,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> OccupancyGrid:
    """Decode an uncompressed MRPT ``COccupancyGridMap2D`` object into a trinary grid."""
    if not 0 <= free_thresh <= occupied_thresh <= 1:
        raise MapError(
            f"{source}: thresholds must satisfy 0 <= free_thresh ({free_thresh}) <= occupied_thresh ({occupied_thresh}) <= 1"
        )
    bits, size_x, size_y, x_min, y_min, res, pos = _header(data, source)
    count = size_x * size_y
    dtype = np.dtype("<i1") if bits == 8 else np.dtype("<i2")
    if len(data) < pos + count * dtype.itemsize:
        raise MapError(f"{source}: truncated: {size_x} x {size_y} cells need {count * dtype.itemsize} bytes, {len(data) - pos} left")
    cells = np.frombuffer(data, dtype=dtype, count=count, offset=pos)
    if bits == 16:
        cells = np.floor_divide(cells, 256)  # as MRPT scales 16-bit cells to 8 bits
    # p_occ = 1 - 1 / (1 + exp(-v / 16)) is decreasing in v: one table over the 256 possible values.
    v = np.arange(-128, 128, dtype=np.float64)
    p_occ = 1.0 - 1.0 / (1.0 + np.exp(-v / LOGODDS_SCALE))
    table = np.full(256, UNKNOWN, dtype=np.int8)
    table[p_occ > occupied_thresh] = OCCUPIED
    table[p_occ < free_thresh] = FREE
    state = table[cells.astype(np.int16) + 128]
    # MRPT's row 0 is the bottom (y_min); the grid's row 0 is the top.
    state = state.reshape(size_y, size_x)[::-1].copy()
    return OccupancyGrid(state=state, resolution=_f32(res), origin=(_f32(x_min), _f32(y_min)), source=source)


def _header(data: bytes, source: str) -> tuple[int, int, int, float, float, float, int]:
    """Bits per cell, size, lower-left corner, resolution and the offset of the cells; checks them."""
    if len(data) < 1 or not data[0] & 0x80:
        raise MapError(f"{source}: not an MRPT serialized object (first byte {data[:1].hex() or 'missing'})")
    n = data[0] & 0x7F
    name = data[1 : 1 + n]
    if name != CLASS_NAME:
        raise MapError(f"{source}: holds an MRPT {name.decode('latin-1')!r}, not a {CLASS_NAME.decode()}")
    pos = 1 + n
    if len(data) < pos + 1:
        raise MapError(f"{source}: truncated before the version byte")
    version = data[pos]
    pos += 1
    if version not in VERSIONS:
        raise MapError(f"{source}: COccupancyGridMap2D version {version} is not supported (0..7)")
    bits = 8
    if version >= 2:
        if len(data) < pos + 1:
            raise MapError(f"{source}: truncated before the bits-per-cell byte")
        bits = data[pos]
        pos += 1
    if bits not in (8, 16):
        raise MapError(f"{source}: bits per cell is {bits}, expected 8 or 16")
    header = struct.Struct("<II5f")
    if len(data) < pos + header.size:
        raise MapError(f"{source}: truncated in the map header")
    size_x, size_y, x_min, x_max, y_min, y_max, res = header.unpack_from(data, pos)
    pos += header.size
    if not (math.isfinite(res) and res > 0):
        raise MapError(f"{source}: resolution {res!r} must be positive")
    if not MIN_RESOLUTION <= res <= MAX_RESOLUTION:
        raise MapError(f"{source}: resolution {res!r} m is outside [{MIN_RESOLUTION:g}, {MAX_RESOLUTION:g}] m")
    if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in (x_min, x_max, y_min, y_max)):
        raise MapError(f"{source}: limits x [{x_min}, {x_max}], y [{y_min}, {y_max}] are not finite numbers "
                       f"within {MAX_COORDINATE:g} m")
    if size_x == 0 or size_y == 0:
        raise MapError(f"{source}: map size {size_x} x {size_y} is empty")
    if size_x * size_y > MAX_CELLS:
        raise MapError(f"{source}: map of {size_x} x {size_y} = {size_x * size_y:,} cells is larger than the limit "
                       f"of {MAX_CELLS:,} cells (docs/limits.md)")
    expected_x = round((x_max - x_min) / res)
    expected_y = round((y_max - y_min) / res)
    if abs(expected_x - size_x) > 1 or abs(expected_y - size_y) > 1:
        raise MapError(
            f"{source}: size {size_x} x {size_y} cells disagrees with limits "
            f"x [{x_min}, {x_max}], y [{y_min}, {y_max}] at resolution {res}"
        )
    return bits, size_x, size_y, x_min, y_min, res, pos


def load_mrpt_gridmap(
    path: str | os.PathLike[str], *, occupied_thresh: float = 0.65, free_thresh: float = 0.196
) -> OccupancyGrid:
    """Read an MRPT grid map file (gzip-compressed or not) as a trinary :class:`OccupancyGrid`.

    Parameters
    ----------
    path : path-like
        A ``.gridmap`` or ``.gridmap.gz`` file.
    occupied_thresh, free_thresh : float
        Thresholds on the occupied probability, as in ROS map_server (see
        the module docstring).

    Raises
    ------
    MapError
        The file is missing, not an MRPT ``COccupancyGridMap2D``, of an
        unknown version, or truncated; the message names the file.
    """
    p = Path(path)
    raw = read_bytes(p, "MRPT grid map", limit=MAX_IMAGE_BYTES, error=MapError, missing="cannot read: no such file")
    if raw[:2] == b"\x1f\x8b":
        # Inflate only what the header declares: a small file may inflate to gigabytes.
        head = _gunzip(raw, _HEADER_BYTES, p)
        bits, size_x, size_y, *_, pos = _header(head, str(p))
        raw = _gunzip(raw, pos + size_x * size_y * bits // 8, p)
    return parse_mrpt_gridmap(raw, str(p), occupied_thresh=occupied_thresh, free_thresh=free_thresh)


#: More than the largest MRPT header (class name, version, bits, sizes, limits).
_HEADER_BYTES = 256


def _gunzip(data: bytes, size: int, source: Path) -> bytes:
    """The first ``size`` bytes (or fewer, if the stream ends) that gzip ``data`` inflates to."""
    inflater = zlib.decompressobj(wbits=16 + zlib.MAX_WBITS)
    try:
        out = inflater.decompress(data, size)
    except zlib.error as exc:
        raise MapError(f"{source}: broken gzip data: {exc}") from None
    if len(out) < size and not inflater.eof:
        raise MapError(f"{source}: broken gzip data: the stream ends early")
    return out


def convert_mrpt(
    path: str | os.PathLike[str],
    yaml_out: str | os.PathLike[str],
    *,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> OccupancyGrid:
    """Convert an MRPT grid map into ROS map_server files (``yaml_out`` + a PGM beside it).

    Returns the grid that was written. Both files are written atomically.
    """
    from tsm_kg.io.rosmap import write_map

    grid = load_mrpt_gridmap(path, occupied_thresh=occupied_thresh, free_thresh=free_thresh)
    write_map(grid, yaml_out)
    return grid
