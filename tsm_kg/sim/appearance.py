"""How a rendered frame looks: appearance styles, camera blur and sensor noise.

The ray caster (:mod:`tsm_kg.sim.render`) says what each pixel sees; this
module turns that into colour. A perception pipeline that works only on one
look of one house is not done, so the simulator films the same geometry in
several styles:

``checker``
    the original look: label colour, a fixed light, a world-space checker
    (0.5 m tiles on the floor, 0.25 m on walls, 0.08 m on furniture) and a
    five times finer, fainter one.
``flat``
    label colour and the fixed light only: no texture at all. Sharp frames
    then have little Laplacian energy (edges between surfaces only), the
    hard case for blur detection.
``textured``
    procedural materials: wooden floor boards (staggered planks, a tone per
    board, grain, dark joints), tiled walls (0.25 m tiles, grout lines, a tone
    per tile), woven fabric on furniture (a 6 mm weave and 4 cm blotches),
    a faintly mottled ceiling.
``photo``
    the textured materials under a camera-like light: a ceiling lamp in the
    middle of the room (inverse-square falloff) besides the fixed light,
    vignetting, a per-room exposure gain (:func:`room_exposure`, 0.6-1.4)
    and sensor noise added *after* any blur (Gaussian, ``noise`` grey levels
    per channel), as a real sensor adds it.

Textures are band-limited to the pixel footprint: each pattern fades out
when its period shrinks below about two pixels at the depth it is seen
(``depth / fx`` metres per pixel), as a lens and a pixel would average it.
Without that, a one-ray-per-pixel caster aliases fine patterns into noise,
and a low-resolution frame would look busier than a high-resolution one.

Blur. :func:`motion_blur` smears along a line of ``length`` pixels at any
angle; :func:`defocus_blur` convolves with a disk of ``radius`` pixels.

Examples
--------
>>> import numpy as np
>>> img = np.zeros((9, 9, 3), np.uint8); img[4, 4] = 255
>>> int(motion_blur(img, 5, 0.0)[4].max(axis=1).astype(bool).sum())   # the point smeared over 5 columns
5
>>> 0.6 <= room_exposure("room_3", 0) <= 1.4
True
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["STYLES", "Look", "shade", "sensor", "room_exposure", "motion_blur", "defocus_blur", "palette"]

#: The appearance styles, in the order the benches report them.
STYLES = ("checker", "flat", "textured", "photo")

_LIGHT = np.array([0.35, 0.25, 0.9]) / np.linalg.norm([0.35, 0.25, 0.9])


def palette(label: str) -> np.ndarray:
    """A distinct, stable RGB colour (0-1) for a label."""
    fixed = {"wall": (0.86, 0.84, 0.78), "floor": (0.58, 0.42, 0.28), "ceiling": (0.93, 0.93, 0.93),
             "person": (0.45, 0.33, 0.30), "dog": (0.55, 0.45, 0.30)}  # fmt: skip
    if label in fixed:
        return np.array(fixed[label])
    h = int(hashlib.sha256(label.encode()).hexdigest()[:8], 16)
    hue = (h % 360) / 360.0
    sat = 0.45 + 0.3 * ((h >> 9) % 100) / 100.0
    val = 0.55 + 0.3 * ((h >> 17) % 100) / 100.0
    import colorsys

    return np.array(colorsys.hsv_to_rgb(hue, sat, val))


def room_exposure(room_id: str, seed: int = 0) -> float:
    """The ``photo`` style's exposure gain of a room: a stable draw in [0.6, 1.4] from its id and ``seed``."""
    h = int(hashlib.sha256(f"{room_id}/{seed}".encode()).hexdigest()[:8], 16)
    return 0.6 + 0.8 * (h % 10_000) / 9_999


def _hash01(*ints: np.ndarray) -> np.ndarray:
    """A deterministic pseudo-random value in [0, 1) per integer lattice point (a 32-bit integer mix)."""
    h = np.uint32(2166136261)
    with np.errstate(over="ignore"):
        for k, a in enumerate(ints):
            h = (h ^ (np.asarray(a).astype(np.int64).astype(np.uint32) * np.uint32(0x9E3779B1 + 2 * k))) * np.uint32(16777619)
            h ^= h >> np.uint32(15)
            h *= np.uint32(0x85EBCA6B)
            h ^= h >> np.uint32(13)
    return (h & np.uint32(0xFFFFFF)).astype(np.float32) / np.float32(0x1000000)


def _fade(period: float, footprint: np.ndarray) -> np.ndarray:
    """Amplitude left of a pattern of ``period`` metres seen with ``footprint`` metres per pixel."""
    return np.exp(-((2.0 * footprint / period) ** 2)).astype(np.float32)


def _face_coords(points: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two in-face coordinates per pixel: the axes along which the face's normal is (near) zero."""
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    nz = np.abs(normals[..., 2]) > 0.5  # floor, ceiling, tops: x and y
    nx = np.abs(normals[..., 0]) > 0.5  # faces across x: y and z
    u = np.where(nz, x, np.where(nx, y, x))
    v = np.where(nz, y, z)
    return u.astype(np.float32), v.astype(np.float32)


def _textures(labels: np.ndarray, points: np.ndarray, normals: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """The ``textured`` materials as a brightness factor per pixel (1 = the plain colour)."""
    u, v = _face_coords(points, normals)
    out = np.ones(labels.shape, np.float32)
    floor, wall, ceiling = labels == 2, labels == 1, labels == 3
    furniture = labels > 3
    # floor boards: 0.18 m wide planks along x, 1.2 m long, ends staggered per row
    row = np.floor(points[..., 1] / 0.18)
    along = points[..., 0] + 0.4 * _hash01(row)
    board = np.floor(along / 1.2)
    tone = _hash01(row, board) - 0.5
    grain = np.sin(2 * np.pi * (points[..., 1] * 55.0 + 0.9 * np.sin(along * 2.3 + 6.0 * _hash01(board, row))))
    joint = (np.abs(points[..., 1] / 0.18 - np.round(points[..., 1] / 0.18)) * 0.18 < 0.003) | \
            (np.abs(along / 1.2 - np.round(along / 1.2)) * 1.2 < 0.003)  # fmt: skip
    wood = 1.0 + 0.16 * tone + 0.05 * grain * _fade(1 / 55.0, footprint) - 0.35 * joint * _fade(0.03, footprint)
    out = np.where(floor, wood, out)
    # wall tiles: 0.25 m, 5 mm grout, a tone per tile
    tu, tv = np.floor(u / 0.25), np.floor(v / 0.25)
    gu = np.abs(u / 0.25 - np.round(u / 0.25)) * 0.25 < 0.0025
    gv = np.abs(v / 0.25 - np.round(v / 0.25)) * 0.25 < 0.0025
    tiles = 1.0 + 0.08 * (_hash01(tu, tv, 7) - 0.5) - 0.25 * (gu | gv) * _fade(0.03, footprint)
    out = np.where(wall, tiles, out)
    # ceiling: faint 10 cm mottle
    mottle = _hash01(np.floor(u / 0.1), np.floor(v / 0.1), 3) - 0.5
    out = np.where(ceiling, 1.0 + 0.04 * mottle * _fade(0.1, footprint), out)
    # fabric: a 6 mm weave and 4 cm blotches
    weave = np.sin(2 * np.pi * u / 0.006) * np.sin(2 * np.pi * v / 0.006)
    blotch = _hash01(np.floor(u / 0.04), np.floor(v / 0.04), 11) - 0.5
    fabric = 1.0 + 0.12 * weave * _fade(0.006, footprint) + 0.10 * blotch * _fade(0.04, footprint)
    out = np.where(furniture, fabric, out)
    return out.astype(np.float32)


def _checker(labels: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    structure = labels <= 3
    inv_cell = np.where(labels == 2, np.float32(2.0), np.where(structure, np.float32(4.0), np.float32(12.5)))
    in_face = np.abs(normals) < 0.5
    scaled = points * inv_cell[..., None] + np.float32(1e-4)
    parity = np.where(in_face, np.floor(scaled).astype(np.int32), 0).sum(axis=-1) & 1
    fine = np.where(in_face, np.floor(5 * scaled).astype(np.int32), 0).sum(axis=-1) & 1
    amp = np.where(structure, np.float32(0.07), np.float32(0.12))
    return 1.0 + amp * (1 - 2 * parity).astype(np.float32) + np.float32(0.035) * (1 - 2 * fine).astype(np.float32)


def shade(
    label_names: dict[int, str],
    labels: np.ndarray,
    depth: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    *,
    style: str = "checker",
    fx: float = 1.0,
    lamp: tuple[float, float, float] | None = None,
    exposure: float = 1.0,
) -> np.ndarray:
    """(H, W, 3) float32 RGB in [0, 1+] of one cast: colour by label, light, the style's texture.

    ``fx`` (pixels) gives the pixel footprint ``depth / fx`` for band-limiting;
    ``lamp`` is the ``photo`` style's ceiling lamp (map frame) and ``exposure``
    its gain. Pixels that hit nothing are black.
    """
    if style not in STYLES:
        raise ValueError(f"appearance style must be one of {', '.join(STYLES)}, got {style!r}")
    table = np.zeros((max(label_names) + 2, 3), np.float32)
    for label_id, name in label_names.items():
        table[label_id] = palette(name)
    base = table[np.minimum(labels, len(table) - 1)]
    light = np.float32(0.62) + np.float32(0.38) * np.clip(normals @ _LIGHT.astype(np.float32), 0.0, 1.0)
    footprint = np.maximum(depth, 1e-3).astype(np.float32) / np.float32(max(fx, 1e-6))
    if style == "checker":
        factor = light * _checker(labels, points, normals)
    elif style == "flat":
        factor = light
    else:
        factor = light * _textures(labels, points, normals, footprint)
    if style == "photo":
        ambient = np.float32(0.55) * light
        if lamp is not None:
            to_lamp = np.asarray(lamp, np.float32) - points
            dist = np.linalg.norm(to_lamp, axis=-1) + np.float32(1e-6)
            cos = np.clip(np.sum(normals * to_lamp, axis=-1) / dist, 0.0, 1.0)
            ambient = ambient + np.float32(1.6) * cos / (1.0 + (dist / 1.8) ** 2)
        H, W = labels.shape
        yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
        r2 = ((xx - (W - 1) / 2) / (W / 2)) ** 2 + ((yy - (H - 1) / 2) / (H / 2)) ** 2
        vignette = 1.0 - 0.18 * r2
        factor = factor / light * ambient * vignette * np.float32(exposure)
    rgb = base * factor[..., None]
    rgb[depth == 0] = 0
    return rgb.astype(np.float32)


def sensor(rgb: np.ndarray, rng: np.random.Generator | None = None, noise: float = 0.0) -> np.ndarray:
    """uint8 RGB from a float image in [0, 1]: plus Gaussian sensor noise of ``noise`` grey levels, rounded."""
    img = np.asarray(rgb, np.float32) * np.float32(255.0)
    if noise > 0:
        img = img + rng.normal(0.0, noise, img.shape).astype(np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def motion_blur(img: np.ndarray, length: int, angle: float) -> np.ndarray:
    """Smear ``img`` along a line of ``length`` pixels at ``angle`` radians (0: horizontal)."""
    import cv2

    length = max(1, int(length))
    size = length | 1
    k = np.zeros((size, size), np.float32)
    c = (size - 1) / 2
    for t in np.linspace(-(length - 1) / 2, (length - 1) / 2, 4 * length):
        x, y = c + t * math.cos(angle), c - t * math.sin(angle)
        k[int(round(y)), int(round(x))] = 1.0
    k /= k.sum()
    return cv2.filter2D(img, -1, k, borderType=cv2.BORDER_REFLECT)


def defocus_blur(img: np.ndarray, radius: float) -> np.ndarray:
    """Convolve ``img`` with a uniform disk of ``radius`` pixels (an out-of-focus lens)."""
    import cv2

    r = max(0.5, float(radius))
    n = int(math.ceil(r))
    yy, xx = np.mgrid[-n : n + 1, -n : n + 1]
    k = (xx**2 + yy**2 <= r * r + 1e-9).astype(np.float32)
    k /= k.sum()
    return cv2.filter2D(img, -1, k, borderType=cv2.BORDER_REFLECT)


@dataclass(frozen=True)
class Look:
    """How a camera films: the appearance style, how blurred frames are blurred, sensor noise.

    Attributes
    ----------
    style : str
        One of :data:`STYLES`.
    blur : (int, int) or None
        Motion-blur lengths in pixels, drawn uniformly from this inclusive
        range for each blurred frame; None: ``max(5, W // 25)`` (one length
        per resolution, the original setting).
    defocus : float
        Share of the blurred frames that are defocused instead, with a disk of
        radius ``length / 3`` (the same draw of ``length``).
    noise : float or None
        Sensor noise, grey levels (standard deviation per channel); None:
        2.5 for ``photo``, else 0.
    """

    style: str = "checker"
    blur: tuple[int, int] | None = None
    defocus: float = 0.0
    noise: float | None = None

    def __post_init__(self) -> None:
        if self.style not in STYLES:
            raise ValueError(f"appearance style must be one of {', '.join(STYLES)}, got {self.style!r}")
        if self.blur is not None and not 1 <= self.blur[0] <= self.blur[1]:
            raise ValueError(f"blur lengths must satisfy 1 <= low <= high, got {self.blur}")
        if not 0.0 <= self.defocus <= 1.0:
            raise ValueError(f"defocus share must lie in [0, 1], got {self.defocus}")

    @property
    def sensor_noise(self) -> float:
        return (2.5 if self.style == "photo" else 0.0) if self.noise is None else float(self.noise)

    def blur_frame(self, rgb: np.ndarray, width: int, rng: np.random.Generator) -> tuple[np.ndarray, list]:
        """Blur one (float) frame; returns the image and ``[kind, pixels]`` (``"motion"`` length or ``"defocus"`` radius)."""
        lo, hi = self.blur if self.blur is not None else (max(5, width // 25), max(5, width // 25))
        length = int(rng.integers(lo, hi + 1))
        if rng.uniform() < self.defocus:
            radius = length / 3
            return defocus_blur(rgb, radius), ["defocus", round(radius, 3)]
        return motion_blur(rgb, length, float(rng.uniform(0.0, math.pi))), ["motion", length]
