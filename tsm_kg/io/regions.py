"""Region images: the ground truth of a room segmentation, as a PNG of the map's size.

Two kinds are read (:func:`read_regions`):

* **closed doorways** (as in the room-segmentation benchmark of Bormann et
  al., ICRA 2016): a black-and-white image in which every doorway of the
  map is closed with a black line; each 4-connected white area is one room.
  :func:`closing_lines` gives the lines' cells, so the true doors are known.
* **colours**: each distinct colour (or grey level, or 16-bit value) other
  than black and white is one room; black and white are no room.

:func:`write_regions` writes the colour kind (distinct colours, never black
or white), atomically. Pixel row 0 is the top of the map, as in the map
image (FORMATS.md 1).

Examples
--------
>>> import numpy as np, tempfile, os
>>> labels = np.array([[0, 1, 1], [2, 2, 0]], dtype=np.int32)
>>> path = os.path.join(tempfile.mkdtemp(), "regions.png")
>>> write_regions(path, labels)
>>> kind, back = read_regions(path)
>>> kind, back.tolist()
('colours', [[0, 1, 1], [2, 2, 0]])
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from tsm_kg.errors import FormatError
from tsm_kg.io.atomic import atomic_write

__all__ = ["read_regions", "write_regions", "closing_lines"]


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            img.load()
            if img.mode in ("I", "I;16", "I;16B", "I;16L"):
                return np.asarray(img, dtype=np.int64)
            rgb = np.asarray(img.convert("RGB"), dtype=np.int64)
    except FileNotFoundError:
        raise FormatError(f"{path}: no such region image") from None
    except (OSError, UnidentifiedImageError, ValueError) as exc:
        raise FormatError(f"{path}: not a readable region image: {exc}") from None
    return (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]


def read_regions(path: str | os.PathLike[str]) -> tuple[str, np.ndarray]:
    """Read a region image: ``(kind, labels)``, kind ``"closed"`` or ``"colours"``, labels int32 (H, W).

    Rooms are numbered 1..n in scan order of their first pixel; 0 is no room.
    """
    from scipy import ndimage

    p = Path(path)
    px = _pixels(p)
    if px.ndim != 2 or px.size == 0:
        raise FormatError(f"{p}: a region image must be a non-empty 2-D image")
    white = 0xFFFFFF if px.max() > 0xFFFF else int(px.max())
    values = np.unique(px)
    if white > 0 and values.size <= 2 and set(values.tolist()) <= {0, white}:
        labels, _ = ndimage.label(px == white, structure=ndimage.generate_binary_structure(2, 1))
        return "closed", _scan_order(labels.astype(np.int32))
    room = (px != 0) & (px != 0xFFFFFF)
    if not room.any():
        raise FormatError(f"{p}: the region image holds no room (every pixel is black or white)")
    _, inverse = np.unique(np.where(room, px, -1), return_inverse=True)
    # The -1 of "no room" sorts first and becomes 0, when there is any.
    labels = inverse.reshape(px.shape).astype(np.int32) + (0 if (~room).any() else 1)
    return "colours", _scan_order(labels)


def closing_lines(path: str | os.PathLike[str]) -> np.ndarray:
    """The black pixels of a closed-doorways image (the walls and the doorway lines), as a mask."""
    return _pixels(Path(path)) == 0


def _scan_order(labels: np.ndarray) -> np.ndarray:
    flat = labels.ravel()
    uniq, first = np.unique(flat, return_index=True)
    order = [int(u) for _, u in sorted(zip(first.tolist(), uniq.tolist())) if u != 0]
    lut = np.zeros(int(labels.max()) + 1, dtype=np.int32)
    for new, old in enumerate(order, start=1):
        lut[old] = new
    return lut[labels]


def _colour(k: int) -> tuple[int, int, int]:
    # Well-spread hues from the golden angle; never black or white.
    import colorsys

    h = (k * 0.618033988749895) % 1.0
    s = 0.55 + 0.4 * ((k * 7) % 5) / 4
    v = 0.55 + 0.4 * ((k * 3) % 4) / 3
    r, g, b = (int(round(c * 255)) for c in colorsys.hsv_to_rgb(h, s, v))
    return (r, g, b)


def write_regions(path: str | os.PathLike[str], labels: np.ndarray) -> None:
    """Write ``labels`` (0 = no room) as a colour region image, one distinct colour per room."""
    from PIL import Image

    labels = np.asarray(labels)
    if labels.ndim != 2 or labels.min(initial=0) < 0:
        raise FormatError(f"{path}: labels must be a 2-D array of non-negative ints")
    n = int(labels.max(initial=0))
    palette = np.zeros((n + 1, 3), dtype=np.uint8)
    seen: set[tuple[int, int, int]] = {(0, 0, 0), (255, 255, 255)}
    k = 1
    for i in range(1, n + 1):
        c = _colour(k)
        while c in seen:
            k += 1
            c = _colour(k)
        seen.add(c)
        palette[i] = c
        k += 1
    buf = io.BytesIO()
    Image.fromarray(palette[labels], mode="RGB").save(buf, format="PNG")
    atomic_write(path, buf.getvalue())
