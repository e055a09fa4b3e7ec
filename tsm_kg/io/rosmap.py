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
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import MapError
from tsm_kg.io.atomic import atomic_write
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
        non-zero yaw, or the image is missing, unreadable or not a
        supported kind.
    """
    path = Path(yaml_path)
    meta = _read_yaml(path)
    resolution = _positive(path, meta, "resolution")
    origin = _origin(path, meta)
    negate = _negate(path, meta)
    occ_th = _probability(path, meta, "occupied_thresh")
    free_th = _probability(path, meta, "free_thresh")
    if free_th > occ_th:
        raise MapError(f"{path}: free_thresh {free_th} is above occupied_thresh {occ_th}")
    mode = meta.get("mode", "trinary")
    if mode not in MODES:
        raise MapError(f"{path}: mode: expected one of {', '.join(MODES)}, got {mode!r}")
    image = meta["image"]
    if not isinstance(image, str) or not image:
        raise MapError(f"{path}: image: expected a file name, got {image!r}")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    value = _read_image(image_path, path, mode)
    state = classify(value, negate=negate, occupied_thresh=occ_th, free_thresh=free_th, mode=mode)
    return OccupancyGrid(state, resolution, origin, str(path))


def classify(
    value: np.ndarray,
    *,
    negate: bool = False,
    occupied_thresh: float = SAVE_OCCUPIED_THRESH,
    free_thresh: float = SAVE_FREE_THRESH,
    mode: str = "trinary",
) -> np.ndarray:
    """Apply ``map_server``'s rule to pixel values ``v`` in [0, 255]; return an int8 state array.

    Examples
    --------
    >>> classify(np.array([254.0, 205.0, 0.0, 80.0])).tolist()
    [0, -1, 1, 1]
    >>> classify(np.array([254.0, 0.0]), negate=True).tolist()
    [1, 0]
    """
    v = np.asarray(value, dtype=np.float64)
    if negate:
        v = 255.0 - v
    if mode == "raw":
        p = v / 100.0
        unknown = v > 100.0
    else:
        p = (255.0 - v) / 255.0
        unknown = np.zeros(v.shape, dtype=bool)
    state = np.full(v.shape, UNKNOWN, dtype=np.int8)
    # Occupied is tested first, as map_server does, so it wins if the thresholds meet.
    occupied = (p > occupied_thresh) & ~unknown
    free = (p < free_thresh) & ~occupied & ~unknown
    state[occupied] = OCCUPIED
    state[free] = FREE
    return state


def _read_yaml(path: Path) -> dict[str, Any]:
    import yaml

    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{path}: cannot read map YAML: {exc}") from None
    try:
        meta = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MapError(f"{path}: not valid YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(meta, dict):
        raise MapError(f"{path}: expected a mapping of map_server keys, got {type(meta).__name__}")
    for key in REQUIRED_KEYS:
        if key not in meta:
            raise MapError(f"{path}: missing key {key!r}")
    return meta


def _number(path: Path, meta: dict[str, Any], key: str, value: Any = None) -> float:
    value = meta[key] if value is None else value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapError(f"{path}: {key}: expected a finite number, got {value!r}")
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
        raise MapError(f"{path}: origin: expected [x, y, yaw], got {origin!r}")
    x, y, yaw = (_number(path, meta, "origin", v) for v in origin)
    if yaw != 0.0:
        raise MapError(f"{path}: origin: yaw {yaw!r} is not supported (only 0: rotate the map image instead)")
    return (x, y)


def _negate(path: Path, meta: dict[str, Any]) -> bool:
    value = meta["negate"]
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    raise MapError(f"{path}: negate: expected 0 or 1, got {value!r}")


def _read_image(image_path: Path, yaml_path: Path, mode: str) -> np.ndarray:
    """Return the image's per-pixel values in [0, 255] as float64, shape (H, W)."""
    try:
        data = image_path.read_bytes()
    except OSError as exc:
        raise MapError(f"{yaml_path}: image: cannot read {image_path}: {exc.strerror or exc}") from None
    if data[:2] == b"P5":
        return read_pgm(data, str(image_path))
    if data[:2] in (b"P1", b"P2", b"P3", b"P4", b"P6"):
        raise MapError(f"{yaml_path}: image: {image_path} is a {data[:2].decode()} netpbm file; only P5 is supported")
    return _read_pillow(data, image_path, yaml_path, mode)


def read_pgm(data: bytes, name: str = "image") -> np.ndarray:
    """Decode a binary PGM (P5) into values in [0, 255] (float64, shape (H, W)).

    ``maxval`` up to 255 is one byte a sample, up to 65535 two bytes,
    big-endian (the netpbm rule); samples are scaled by ``255 / maxval``.

    Examples
    --------
    >>> read_pgm(b"P5 2 1 65535\\n" + bytes([0xFF, 0xFF, 0x00, 0x00])).tolist()
    [[255.0, 0.0]]
    >>> read_pgm(b"P5\\n# a comment\\n1 1\\n255\\n\\xcd").tolist()
    [[205.0]]
    """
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
        while pos < len(data) and data[pos : pos + 1].isdigit():
            pos += 1
        if start == pos:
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
    dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
    need = width * height * dtype.itemsize
    if len(data) - pos < need:
        raise MapError(f"{name}: PGM data is truncated ({len(data) - pos} of {need} bytes for {width}x{height})")
    samples = np.frombuffer(data, dtype=dtype, count=width * height, offset=pos).reshape(height, width)
    values = samples.astype(np.float64)
    if maxval != 255:
        values *= 255.0 / maxval
    return values


def _read_pillow(data: bytes, image_path: Path, yaml_path: Path, mode: str) -> np.ndarray:
    import io

    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(data)) as img:
            img.load()
            return _pillow_values(img, mode)
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise MapError(f"{yaml_path}: image: cannot decode {image_path}: {exc}") from None


def _pillow_values(img: Any, mode: str) -> np.ndarray:
    """Per-pixel values in [0, 255] of a Pillow image, averaging channels as ``map_server`` does."""
    if img.mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    elif img.mode == "1":
        img = img.convert("L")
    if img.mode in ("I;16", "I;16B", "I;16L", "I"):
        # 16-bit greyscale PNG: Pillow gives integers 0..65535.
        return np.asarray(img, dtype=np.float64) * (255.0 / 65535.0)
    if img.mode == "F":
        raise MapError("floating-point images are not map images")
    arr = np.asarray(img, dtype=np.float64)
    if arr.ndim == 2:
        return arr
    has_alpha = img.mode in ("LA", "RGBA", "PA", "La", "RGBa")
    # map_server: trinary mode averages every channel (alpha included, "to
    # preserve existing behaviour"); scale and raw average the colours only.
    channels = arr.shape[2] if (mode == "trinary" or not has_alpha) else arr.shape[2] - 1
    return arr[:, :, :channels].mean(axis=2)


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
