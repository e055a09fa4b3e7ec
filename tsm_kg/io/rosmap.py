"""ROS ``map_server`` maps: load a YAML + image into an :class:`OccupancyGrid`, write one back.

The format (FORMATS.md section 1) is the one ROS's ``map_server`` and
Nav2's ``map_io`` read: a YAML file with the keys

``image``
    the image file, relative to the YAML file (or absolute);
``resolution``
    metres per cell;
``origin``
    ``[x, y, yaw]``, the world pose of the lower-left corner of the image;
    only ``yaw == 0`` is supported;
``negate``
    ``0``/``1`` (or a boolean): whether black means free;
``occupied_thresh``, ``free_thresh``
    the probability thresholds of the trinary rule;
``mode`` (optional)
    ``trinary`` (the default), ``scale`` or ``raw``.

The image is a binary PGM (P5, 8-bit, or 16-bit big-endian when
``maxval > 255``) or anything Pillow opens (PNG in practice). Each pixel
becomes one value ``v`` in ``[0, 255]``: a PGM sample scaled by
``255 / maxval``; for a colour image, the mean of its channels. As in
``map_server``, ``trinary`` mode averages an alpha channel in with the
colours, while ``scale`` and ``raw`` leave alpha out of the mean.

Trinary rule (``map_server``): ``v`` becomes ``255 - v`` with
``negate``, then ``p = (255 - v) / 255``; ``p > occupied_thresh`` is
occupied, ``p < free_thresh`` is free, anything else is unknown. In
``scale`` mode ``map_server`` turns the band between the thresholds into
graded costs; a trinary grid has no grades, so that band is unknown here
too (and never traversable). In ``raw`` mode ``map_server`` copies ``v``
as the occupancy value itself (0..100 a percentage, anything above 100 is
"unknown", as 255 is -1 in an ``int8`` message); here ``p = v / 100``
goes through the same two thresholds and ``v > 100`` is unknown.

:func:`write_map` writes what ``map_saver`` writes: an 8-bit PGM with 254
for free, 0 for occupied and 205 for unknown, and a YAML with
``negate: 0``, ``occupied_thresh: 0.65``, ``free_thresh: 0.196`` (205 gives
``p = 50/255 = 0.19608``, just above 0.196, hence unknown). Both files are
written atomically, the image first, so that a YAML never names a missing
or partial image.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> from tsm_kg.model.grid import OccupancyGrid, FREE, OCCUPIED, UNKNOWN
>>> grid = OccupancyGrid(np.array([[FREE, OCCUPIED], [UNKNOWN, FREE]], dtype=np.int8), 0.05, (1.0, -2.0))
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> write_map(grid, folder / "map.yaml")
>>> back = load_map(folder / "map.yaml")
>>> back.state.tolist(), back.resolution, back.origin
([[0, 1], [-1, 0]], 0.05, (1.0, -2.0))
>>> (folder / "map.pgm").read_bytes()
b'P5\\n2 2\\n255\\n\\xfe\\x00\\xcd\\xfe'
"""

from __future__ import annotations

import math
import os
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import MapError
from tsm_kg.io.atomic import atomic_write
from tsm_kg.io.files import MAX_COORDINATE, open_regular, read_yaml, shown
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

#: The keys every map YAML must have (``mode`` is optional).
REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
MODES = ("trinary", "scale", "raw")

#: Pixel values and thresholds that ``map_saver`` writes.
SAVE_FREE = 254
SAVE_OCCUPIED = 0
SAVE_UNKNOWN = 205
SAVE_OCCUPIED_THRESH = 0.65
SAVE_FREE_THRESH = 0.196

#: Most cells a map image may declare (checked before decoding): 100 million, a square of 10,000 cells
#: a side, 500 m at 5 cm. Past it, a MapError naming the file and the size (docs/limits.md).
MAX_CELLS = 100_000_000
#: Resolutions (metres per cell) outside this range are errors: the cell arithmetic stays finite.
MIN_RESOLUTION = 1e-6
MAX_RESOLUTION = 1e3
#: The most bytes a PGM header (magic, comments, sizes) may take.
_PGM_HEADER_BYTES = 64 << 10
#: The image formats Pillow may open for a map (PGM has its own reader).
_PILLOW_FORMATS = ("PNG", "BMP", "GIF", "TIFF", "JPEG")


# --------------------------------------------------------------------------- loading


def load_map(yaml_path: str | os.PathLike[str]) -> OccupancyGrid:
    """Load a ROS ``map_server`` map (YAML + PGM/PNG) as a trinary :class:`OccupancyGrid`.

    Parameters
    ----------
    yaml_path : path-like
        The map's YAML file; its ``image`` is resolved relative to it.

    Returns
    -------
    OccupancyGrid
        ``state`` of shape (height, width), row 0 the top of the image;
        ``origin`` the ``(x, y)`` of ``origin``; ``source`` the YAML path.

    Raises
    ------
    MapError
        The YAML is missing or unreadable, a key is missing or has a bad
        value (the message names the file and the key), ``origin`` has a
        non-zero yaw, or the image is missing, unreadable, not a supported
        kind, larger than :data:`MAX_CELLS`, or holds samples above its
        ``maxval``.
    """
    path = Path(yaml_path)
    meta = _read_yaml(path)
    resolution = _positive(path, meta, "resolution")
    if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise MapError(f"{path}: resolution: {resolution!r} m is outside [{MIN_RESOLUTION:g}, {MAX_RESOLUTION:g}] m")
    origin = _origin(path, meta)
    negate = _negate(path, meta)
    occ_th = _probability(path, meta, "occupied_thresh")
    free_th = _probability(path, meta, "free_thresh")
    if free_th > occ_th:
        raise MapError(f"{path}: free_thresh {free_th} is above occupied_thresh {occ_th}")
    mode = meta.get("mode", "trinary")
    if mode not in MODES:
        raise MapError(f"{path}: mode: expected one of {', '.join(MODES)}, got {shown(mode)}")
    image = meta["image"]
    if not isinstance(image, str) or not image or "\x00" in image:
        raise MapError(f"{path}: image: expected a file name, got {shown(image)}")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    counts, full = _read_image(image_path, path, mode)
    state = classify(counts, full=full, negate=negate, occupied_thresh=occ_th, free_thresh=free_th, mode=mode)
    extent = max(abs(origin[0]), abs(origin[1])) + max(state.shape) * resolution
    if extent > MAX_COORDINATE:
        raise MapError(f"{path}: the map reaches {extent:.3g} m from 0, beyond the limit of {MAX_COORDINATE:g} m")
    return OccupancyGrid(state, resolution, origin, str(path))


def classify(
    counts: np.ndarray,
    *,
    full: int = 255,
    negate: bool = False,
    occupied_thresh: float = SAVE_OCCUPIED_THRESH,
    free_thresh: float = SAVE_FREE_THRESH,
    mode: str = "trinary",
) -> np.ndarray:
    """Apply ``map_server``'s rule to integer samples ``0..full``; return an int8 state array.

    A sample ``s`` stands for the pixel value ``v = 255 * s / full`` (``full``
    is a PGM's ``maxval``, 65535 for a 16-bit PNG, or ``255 * k`` for the
    sum of ``k`` channels). The rule is decided in exact rational
    arithmetic, with each threshold taken as the decimal the YAML wrote
    (``0.196`` is 196/1000, not the nearest double): a value exactly on a
    threshold is never occupied or free, whatever the scaling, so a
    ``map_saver`` unknown (205 of 255, p = 0.19608) stays unknown at any
    ``maxval``.

    Examples
    --------
    >>> classify(np.array([254, 205, 0, 80])).tolist()
    [0, -1, 1, 1]
    >>> classify(np.array([254, 0]), negate=True).tolist()
    [1, 0]
    >>> classify(np.array([804, 803]), full=1000).tolist()  # p = 0.196 exactly: unknown; 0.197: unknown
    [-1, -1]
    >>> classify(np.array([805]), full=1000).tolist()  # p = 0.195: free
    [0]
    """
    values = np.asarray(counts)
    if values.size and values.dtype.kind == "f":
        if not np.array_equal(values, np.floor(values)):
            raise ValueError("classify takes integer samples 0..full")
        values = values.astype(np.int64)
    if values.size and (int(values.min()) < 0 or int(values.max()) > full):
        raise ValueError(f"samples must lie in 0..{full}")
    return _state_table(full, bool(negate), _decimal(occupied_thresh), _decimal(free_thresh), mode)[values]


def _decimal(value: float) -> Fraction:
    """The decimal a float was written as (its shortest repr), exactly."""
    return Fraction(repr(float(value)))


def _state_table(full: int, negate: bool, occ: Fraction, free: Fraction, mode: str) -> np.ndarray:
    """State of every sample 0..full (map_server's trinary rule, exactly; see :func:`classify`)."""
    s = np.arange(full + 1, dtype=np.int64)
    # p is linear in s: p = alpha + beta * s, with rational alpha and beta.
    if mode == "raw":
        # raw: the value itself is the occupancy percentage; v > 100 is unknown.
        alpha, beta = (Fraction(255, 100), Fraction(-255, 100 * full)) if negate else (Fraction(0), Fraction(255, 100 * full))
        v_over_100 = _above(s, alpha, beta, Fraction(1))
    else:
        alpha, beta = (Fraction(0), Fraction(1, full)) if negate else (Fraction(1), Fraction(-1, full))
        v_over_100 = np.zeros(s.shape, dtype=bool)
    occupied = _above(s, alpha, beta, occ) & ~v_over_100
    free_mask = _below(s, alpha, beta, free) & ~occupied & ~v_over_100
    table = np.full(full + 1, UNKNOWN, dtype=np.int8)
    table[occupied] = OCCUPIED
    table[free_mask] = FREE
    return table


def _above(s: np.ndarray, alpha: Fraction, beta: Fraction, c: Fraction) -> np.ndarray:
    """``alpha + beta * s > c`` for integer ``s``, exactly."""
    k = (c - alpha) / beta  # beta != 0
    if beta > 0:
        return s > math.floor(k)
    return s < math.ceil(k)


def _below(s: np.ndarray, alpha: Fraction, beta: Fraction, c: Fraction) -> np.ndarray:
    """``alpha + beta * s < c`` for integer ``s``, exactly."""
    k = (c - alpha) / beta
    if beta > 0:
        return s < math.ceil(k)
    return s > math.floor(k)


def _read_yaml(path: Path) -> dict[str, Any]:
    meta = read_yaml(path, "map YAML", error=MapError, missing="cannot read map YAML: no such file")
    if not isinstance(meta, dict):
        raise MapError(f"{path}: expected a mapping of map_server keys, got {type(meta).__name__}")
    for key in REQUIRED_KEYS:
        if key not in meta:
            raise MapError(f"{path}: missing key {shown(key)}")
    return meta


def _number(path: Path, meta: dict[str, Any], key: str, value: Any = None) -> float:
    value = meta[key] if value is None else value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapError(f"{path}: {key}: expected a finite number, got {shown(value)}")
    if abs(value) > MAX_COORDINATE:
        raise MapError(f"{path}: {key}: {value!r} is beyond the limit of {MAX_COORDINATE:g}")
    return float(value)


def _positive(path: Path, meta: dict[str, Any], key: str) -> float:
    value = _number(path, meta, key)
    if value <= 0:
        raise MapError(f"{path}: {key}: expected a number > 0, got {value!r}")
    return value


def _probability(path: Path, meta: dict[str, Any], key: str) -> float:
    value = _number(path, meta, key)
    if not 0.0 <= value <= 1.0:
        raise MapError(f"{path}: {key}: expected a number in [0, 1], got {value!r}")
    return value


def _origin(path: Path, meta: dict[str, Any]) -> tuple[float, float]:
    origin = meta["origin"]
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise MapError(f"{path}: origin: expected [x, y, yaw], got {_short(origin)}")
    x, y, yaw = (_number(path, meta, "origin", v) for v in origin)
    if yaw != 0.0:
        raise MapError(f"{path}: origin: yaw {yaw!r} is not supported (only 0: rotate the map image instead)")
    return (x, y)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _negate(path: Path, meta: dict[str, Any]) -> bool:
    value = meta["negate"]
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    raise MapError(f"{path}: negate: expected 0 or 1, got {_short(value)}")


def _read_image(image_path: Path, yaml_path: Path, mode: str) -> tuple[np.ndarray, int]:
    """The image's samples (integers, shape (H, W)) and the sample that means white."""
    if not os.path.lexists(image_path):
        raise MapError(f"{yaml_path}: image: cannot read {image_path}: no such file")
    with open_regular(image_path, "map image", MapError) as handle:
        try:
            head = handle.read(2)
            handle.seek(0)
        except OSError as exc:
            raise MapError(f"{yaml_path}: image: cannot read {image_path}: {exc.strerror or exc}") from None
        if head == b"P5":
            return _read_pgm_file(handle, str(image_path))
        if head in (b"P1", b"P2", b"P3", b"P4", b"P6"):
            raise MapError(f"{yaml_path}: image: {image_path} is a {head.decode()} netpbm file; only P5 is supported")
        return _read_pillow(handle, image_path, yaml_path, mode)


def _check_cells(name: str, width: int, height: int) -> None:
    if width * height > MAX_CELLS:
        raise MapError(f"{name}: image of {width}x{height} = {width * height:,} cells is larger than the limit of "
                       f"{MAX_CELLS:,} cells (docs/limits.md)")


def _pgm_header(data: bytes, name: str) -> tuple[int, int, int, int]:
    """Width, height, maxval and the offset of the first sample of a P5 header in ``data``."""
    fields: list[int] = []
    pos = 2
    while len(fields) < 3:
        # Header tokens are separated by whitespace; '#' starts a comment to end of line.
        while pos < len(data) and (data[pos : pos + 1].isspace() or data[pos : pos + 1] == b"#"):
            if data[pos : pos + 1] == b"#":
                end = data.find(b"\n", pos)
                pos = len(data) if end < 0 else end + 1
            else:
                pos += 1
        start = pos
        while pos < len(data) and pos - start < 12 and data[pos : pos + 1].isdigit():
            pos += 1
        if start == pos or (pos < len(data) and data[pos : pos + 1].isdigit()):
            raise MapError(f"{name}: malformed PGM header (expected width, height and maxval)")
        fields.append(int(data[start:pos]))
    width, height, maxval = fields
    if pos >= len(data) or not data[pos : pos + 1].isspace():
        raise MapError(f"{name}: malformed PGM header (no whitespace after maxval)")
    pos += 1  # exactly one whitespace byte separates the header from the samples
    if width <= 0 or height <= 0:
        raise MapError(f"{name}: PGM size {width}x{height} is empty")
    if not 0 < maxval < 65536:
        raise MapError(f"{name}: PGM maxval {maxval} is not in 1..65535")
    return width, height, maxval, pos


def _pgm_samples(data: bytes | memoryview, pos: int, width: int, height: int, maxval: int, name: str) -> np.ndarray:
    dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
    need = width * height * dtype.itemsize
    if len(data) - pos < need:
        raise MapError(f"{name}: PGM data is truncated ({len(data) - pos} of {need} bytes for {width}x{height})")
    samples = np.frombuffer(data, dtype=dtype, count=width * height, offset=pos).reshape(height, width)
    if maxval not in (255, 65535):
        above = samples > maxval
        if above.any():
            r, c = np.argwhere(above)[0]
            raise MapError(f"{name}: {int(above.sum()):,} PGM sample(s) above maxval {maxval} "
                           f"(first at row {r}, col {c}: {int(samples[r, c])})")
    return samples.astype(np.uint16 if maxval > 255 else np.uint8)


def read_pgm(data: bytes, name: str = "image") -> tuple[np.ndarray, int]:
    """Decode a binary PGM (P5): its samples (shape (H, W)) and ``maxval``.

    ``maxval`` up to 255 is one byte a sample, up to 65535 two bytes,
    big-endian (the netpbm rule). A sample above ``maxval`` is an error, and
    so is an image of more than :data:`MAX_CELLS` cells.

    Examples
    --------
    >>> samples, maxval = read_pgm(b"P5 2 1 65535\\n" + bytes([0xFF, 0xFF, 0x00, 0x00]))
    >>> samples.tolist(), maxval
    ([[65535, 0]], 65535)
    >>> read_pgm(b"P5\\n# a comment\\n1 1\\n255\\n\\xcd")[0].tolist()
    [[205]]
    >>> read_pgm(b"P5 2 1 100\\n\\x64\\xcd")
    Traceback (most recent call last):
    ...
    tsm_kg.errors.MapError: image: 1 PGM sample(s) above maxval 100 (first at row 0, col 1: 205)
    """
    width, height, maxval, pos = _pgm_header(data, name)
    _check_cells(name, width, height)
    return _pgm_samples(data, pos, width, height, maxval, name), maxval


def _read_pgm_file(handle: Any, name: str) -> tuple[np.ndarray, int]:
    """Read a P5 file: the header first, then exactly the samples it declares (no more)."""
    try:
        head = handle.read(_PGM_HEADER_BYTES)
        width, height, maxval, pos = _pgm_header(head, name)
        _check_cells(name, width, height)
        need = width * height * (2 if maxval > 255 else 1)
        handle.seek(pos)
        data = handle.read(need)
    except OSError as exc:
        raise MapError(f"{name}: cannot read: {exc.strerror or exc}") from None
    return _pgm_samples(data, 0, width, height, maxval, name), maxval


def _read_pillow(handle: Any, image_path: Path, yaml_path: Path, mode: str) -> tuple[np.ndarray, int]:
    import warnings

    from PIL import Image, UnidentifiedImageError

    where = f"{yaml_path}: image: cannot decode {image_path}"
    try:
        with warnings.catch_warnings():
            # Every Pillow warning (a truncated chunk, a bad EXIF block) is an error here, never a
            # line on the user's terminal. Its decompression-bomb warning is left out: the size
            # check below, before any decoding, is ours and names our limit.
            warnings.simplefilter("error")
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(handle, formats=_PILLOW_FORMATS) as img:
                width, height = img.size
                _check_cells(str(image_path), width, height)
                img.load()
                return _pillow_samples(img, mode, str(image_path))
    except Image.DecompressionBombError:
        # Pillow refuses twice its MAX_IMAGE_PIXELS at open, before our check sees the size
        raise MapError(f"{image_path}: image declares more than {2 * (Image.MAX_IMAGE_PIXELS or 0):,} pixels, "
                       f"larger than the limit of {MAX_CELLS:,} cells (docs/limits.md)") from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, EOFError, Warning) as exc:
        raise MapError(f"{where}: {' '.join(str(exc).split()) or type(exc).__name__}") from None
    except MemoryError:
        raise MapError(f"{where}: out of memory while decoding") from None


def _pillow_samples(img: Any, mode: str, name: str) -> tuple[np.ndarray, int]:
    """Integer samples of a Pillow image and the sample of white, channels summed as ``map_server`` averages them."""
    if img.mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    elif img.mode == "PA":
        img = img.convert("RGBA")
    elif img.mode == "1":
        img = img.convert("L")
    if img.mode in ("I;16", "I;16B", "I;16L", "I"):
        # 16-bit greyscale PNG: Pillow gives integers 0..65535.
        arr = np.asarray(img)
        if arr.size and (int(arr.min()) < 0 or int(arr.max()) > 65535):
            raise MapError(f"{name}: 32-bit integer image with values outside 0..65535 is not a map image")
        return arr.astype(np.uint16), 65535
    if img.mode not in ("L", "LA", "La", "RGB", "RGBA", "RGBa"):
        raise MapError(f"{name}: image mode {img.mode} is not a map image (greyscale, RGB(A) or palette)")
    arr = np.asarray(img)
    if arr.ndim == 2:
        return arr, 255
    has_alpha = img.mode in ("LA", "La", "RGBA", "RGBa")
    # map_server: trinary mode averages every channel (alpha included, "to
    # preserve existing behaviour"); scale and raw average the colours only.
    channels = arr.shape[2] if (mode == "trinary" or not has_alpha) else arr.shape[2] - 1
    return arr[:, :, :channels].sum(axis=2, dtype=np.uint16), 255 * channels


# --------------------------------------------------------------------------- writing


def write_map(grid: OccupancyGrid, yaml_path: str | os.PathLike[str], image_name: str | None = None) -> None:
    """Write ``grid`` as a ``map_saver``-style map: an 8-bit PGM and its YAML, atomically.

    Parameters
    ----------
    grid : OccupancyGrid
        The grid; ``state`` values must be FREE, OCCUPIED or UNKNOWN.
    yaml_path : path-like
        The YAML to write; the image goes beside it.
    image_name : str, optional
        The image's file name, relative to the YAML's folder (default: the
        YAML's stem + ``.pgm``). It must end in ``.pgm``.

    Raises
    ------
    MapError
        ``image_name`` does not end in ``.pgm`` or the grid holds values
        other than FREE, OCCUPIED and UNKNOWN.
    """
    path = Path(yaml_path)
    name = image_name if image_name is not None else path.with_suffix(".pgm").name
    if not name.lower().endswith(".pgm"):
        raise MapError(f"{path}: image name {name!r} must end in .pgm (write_map writes PGM)")
    state = np.asarray(grid.state)
    if state.ndim != 2 or state.size == 0:
        raise MapError(f"{path}: grid state must be a non-empty 2-D array, got shape {state.shape}")
    bad = ~np.isin(state, (FREE, OCCUPIED, UNKNOWN))
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise MapError(f"{path}: grid cell ({r}, {c}) has value {int(state[r, c])}, not FREE, OCCUPIED or UNKNOWN")
    pixels = np.full(state.shape, SAVE_UNKNOWN, dtype=np.uint8)
    pixels[state == FREE] = SAVE_FREE
    pixels[state == OCCUPIED] = SAVE_OCCUPIED
    header = f"P5\n{state.shape[1]} {state.shape[0]}\n255\n".encode("ascii")
    atomic_write(path.parent / name, header + pixels.tobytes())
    atomic_write(path, map_yaml_text(name, grid.resolution, grid.origin))


def map_yaml_text(image: str, resolution: float, origin: tuple[float, float]) -> str:
    """The YAML text of a ``map_saver`` map.

    Examples
    --------
    >>> print(map_yaml_text("map.pgm", 0.05, (0.0, -1.5)), end="")
    image: map.pgm
    mode: trinary
    resolution: 0.05
    origin: [0.0, -1.5, 0.0]
    negate: 0
    occupied_thresh: 0.65
    free_thresh: 0.196
    """
    import yaml

    # yaml.safe_dump quotes names that YAML would read as something else.
    image_text = yaml.safe_dump(image, default_style=None).strip().removesuffix("...").strip()
    return (
        f"image: {image_text}\n"
        "mode: trinary\n"
        f"resolution: {float(resolution)!r}\n"
        f"origin: [{float(origin[0])!r}, {float(origin[1])!r}, 0.0]\n"
        "negate: 0\n"
        f"occupied_thresh: {SAVE_OCCUPIED_THRESH}\n"
        f"free_thresh: {SAVE_FREE_THRESH}\n"
    )
