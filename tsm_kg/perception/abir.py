"""Adaptive Blurry Image Rejection, ABIR (paper III-C-1, eqs. 10-14), and a scale-free variant.

Two modes judge each frame of a sequence, in stream order.

``paper`` (:class:`Abir`): eqs. 10-14 exactly as printed. Sharpness is the
variance of the Laplacian of the grey image (eqs. 10-11): a blurred image
has few strong second derivatives. A fixed threshold would also reject
frames that are merely low in texture (a bare wall), so ABIR compares each
frame with a threshold that follows the sequence: an exponential moving
average of the variances (eq. 12), bias-corrected (eq. 13), turned into
``t_blurry = g ln(1 + S'_t) + b`` (eq. 14). A frame whose variance falls
below ``t_blurry`` is rejected as blurry. Every frame's variance, rejected
or not, enters the average, as the paper describes ("over the Laplacian
variances, ABIR evaluates the EMA").

A note on eqs. 12-13 as printed: eq. 12 starts the average at ``S_1 = V_1``,
and eq. 13 then divides by ``1 - alpha^t``, the correction that fits an
average started at zero. Taken together they inflate the first averages
(``S'_1 = V_1 / (1 - alpha)``, ten times ``V_1`` for alpha 0.9), so the
threshold starts higher by up to ``g ln(1 / (1 - alpha))`` and relaxes over
the first few dozen frames. ``ema_start="first"`` (the default) does exactly
what the paper prints; ``ema_start="zero"`` starts from ``S_0 = 0``, for which
eq. 13 is the exact bias correction (``S'_1 = V_1``).

Why eq. 14 fails on other cameras: ``V`` is in grey levels squared and
``g``, ``b`` are absolute, so ``V = g ln(1 + V) + b`` has a fixed point (about
180 for g = 30, b = 25). A sequence whose sharp frames have a variance below
it loses nearly all of them, whatever its own spread: fine detail per pixel
falls as resolution rises, with smoother texture and with lower exposure.

``adaptive`` (:class:`AdaptiveAbir`, the default of the pipeline): a frame
is judged against the sequence's own recent sharp frames, on a measure that
does not scale with resolution, texture or exposure:

- the *sharpness ratio* ``s``: along each of four directions, the
  variance ``V_d`` of the second difference (eq. 11's derivative along that
  direction) over the mean square ``G_d`` of the first difference, as
  ``ln((V_d + 1) / (G_d + 1))``, and the least of the four
  (:func:`sharpness_ratio`). Contrast and the amount of texture scale
  ``V_d`` and ``G_d`` alike and cancel; blur of ``w`` pixels divides ``V_d``
  by about ``w^3`` but ``G_d`` by about ``w``, so ``s`` falls by about
  ``2 ln w``; motion blur smears one direction, which the least of the four
  catches;
- robust running statistics: the median ``m`` and the median absolute
  deviation (scaled by 1.4826, a standard deviation for normal data) of
  ``s`` over the last ``window`` frames judged sharp;
- a frame is blurry when ``s < m - max(k * MAD, floor)`` *and* it still
  has structure: ``ln(G + 1) >= median ln(G + 1) - gate`` and ``G >= 0.05``.
  A frame of a bare wall has almost no gradient at all, so nothing says it
  is blurred: it is kept (the low-texture case the paper worries about);
- the first ``warmup`` frames are kept while the statistics fill; after
  ``window`` rejections in a row the reference is relearnt from those
  frames (a new regime, such as another room's light, not blur: camera
  shake lasts a fraction of a second).

The figures behind the defaults (renders at 160x120 to 1296x968 in three
appearance styles, motion blur of 5-25 pixels and defocus) are in
``docs/perception.md``.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> sharp = rng.integers(0, 256, (60, 80), dtype=np.uint8)
>>> flat = np.full((60, 80), 128, np.uint8)
>>> abir = Abir()
>>> [abir.update(img).sharp for img in (sharp, sharp, flat)]
[True, True, False]
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["AbirParams", "AbirResult", "Abir", "AdaptiveAbirParams", "AdaptiveAbir", "make_abir", "laplacian_variance",
           "gradient_energy", "sharpness_ratio", "to_grey", "ABIR_MODES"]

#: ABIR modes: the scale-free default and the paper's eqs. 10-14.
ABIR_MODES = ("adaptive", "paper")


@dataclass(frozen=True)
class AbirParams:
    """Parameters of ABIR; the defaults are the paper's (section IV-C).

    Attributes
    ----------
    alpha : float
        EMA smoothing factor in ``[0, 1)`` (eq. 12).
    gain : float
        ``g`` of eq. 14.
    offset : float
        ``b`` of eq. 14.
    ema_start : {"first", "zero"}
        ``"first"``: ``S_1 = V_1`` as eq. 12 prints; ``"zero"``: ``S_0 = 0``
        (see the module notes).
    """

    alpha: float = 0.9
    gain: float = 30.0
    offset: float = 25.0
    ema_start: str = "first"

    def __post_init__(self) -> None:
        if not 0.0 <= self.alpha < 1.0:
            raise ValueError(f"ABIR alpha must lie in [0, 1), got {self.alpha}")
        if self.ema_start not in ("first", "zero"):
            raise ValueError(f"ABIR ema_start must be 'first' or 'zero', got {self.ema_start!r}")


@dataclass(frozen=True)
class AbirResult:
    """ABIR's verdict on one frame: its variance ``V_t``, the corrected mean ``S'_t`` and ``t_blurry``."""

    variance: float
    mean: float
    threshold: float
    sharp: bool


def to_grey(image: np.ndarray) -> np.ndarray:
    """(H, W) uint8 grey from an (H, W, 3) RGB or (H, W) grey image."""
    image = np.asarray(image)
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        import cv2

        return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    raise ValueError(f"expected an (H, W) or (H, W, 3) image, got shape {image.shape}")


def laplacian_variance(image: np.ndarray) -> float:
    """Variance of the Laplacian of the grey image (eqs. 10-11).

    ``L = d2I/dx2 + d2I/dy2`` with the 3x3 kernel ``[[0, 1, 0], [1, -4, 1],
    [0, 1, 0]]`` (OpenCV's ``Laplacian`` with ``ksize=1``; borders reflect),
    and ``V = mean(L^2) - mean(L)^2`` over all ``W * H`` pixels.

    >>> img = np.zeros((5, 5), np.uint8); img[2, 2] = 10
    >>> round(laplacian_variance(img), 6)   # L: -40 once, +10 four times: mean 0, mean of squares 2000 / 25
    80.0
    """
    import cv2

    grey = to_grey(image)
    if grey.dtype == np.uint8:
        # |L| <= 4 * 255, so 16-bit integers hold it exactly, and are the fastest path
        lap = cv2.Laplacian(grey, cv2.CV_16S, ksize=1)
    else:
        lap = cv2.Laplacian(grey.astype(np.float32), cv2.CV_32F, ksize=1)
    _, std = cv2.meanStdDev(lap)
    return float(std[0, 0]) ** 2


class Abir:
    """Stateful ABIR over one sequence: feed frames in order to :meth:`update`.

    Attributes
    ----------
    t : int
        Frames seen so far.
    ema : float
        The running ``S_t`` of eq. 12 (before bias correction).
    rejected : int
        Frames rejected as blurry so far.
    """

    def __init__(self, params: AbirParams | None = None) -> None:
        self.params = params or AbirParams()
        self.t = 0
        self.ema = 0.0
        self.rejected = 0

    def update_variance(self, variance: float) -> AbirResult:
        """Advance the average by one frame of Laplacian variance ``variance`` and judge it."""
        p = self.params
        self.t += 1
        if self.t == 1 and p.ema_start == "first":
            self.ema = variance  # eq. 12, t = 1
        else:
            self.ema = p.alpha * self.ema + (1.0 - p.alpha) * variance  # eq. 12, t > 1
        corrected = self.ema / (1.0 - p.alpha**self.t)  # eq. 13
        threshold = p.gain * math.log1p(corrected) + p.offset  # eq. 14
        sharp = variance >= threshold
        if not sharp:
            self.rejected += 1
        return AbirResult(variance, corrected, threshold, sharp)

    def update(self, image: np.ndarray) -> AbirResult:
        """Judge one image (RGB or grey): sharp unless its variance is below ``t_blurry``."""
        return self.update_variance(laplacian_variance(image))


def gradient_energy(image: np.ndarray) -> float:
    """``G``: the mean of ``gx^2 + gy^2`` with 3x3 Sobel derivatives divided by 8 (a ramp of slope 1 gives 1).

    >>> img = np.zeros((5, 6), np.uint8); img[:, 3:] = 8
    >>> round(gradient_energy(img), 6)   # a step of 8: gx = 4 on two of the six columns
    5.333333
    """
    import cv2

    grey = to_grey(image)
    src = grey if grey.dtype == np.uint8 else grey.astype(np.float32)
    depth = cv2.CV_16S if grey.dtype == np.uint8 else cv2.CV_32F
    total = 0.0
    for dx, dy in ((1, 0), (0, 1)):
        mean, std = cv2.meanStdDev(cv2.Sobel(src, depth, dx, dy, ksize=3))
        total += float(std[0, 0]) ** 2 + float(mean[0, 0]) ** 2
    return total / 64.0


#: ln(G + 1) below which a frame has no structure to judge: G = 0.05 grey levels squared, a frame without a single
#: edge (a blurred textured frame at 1296x968 still has G of 0.2-1, so the bar must sit well below that)
_NO_STRUCTURE = math.log(1.05)

_DIRECTIONS = {
    "0": (np.array([[1, -2, 1]], np.float32), np.array([[-1, 0, 1]], np.float32)),
    "90": (np.array([[1], [-2], [1]], np.float32), np.array([[-1], [0], [1]], np.float32)),
    "45": (np.array([[0, 0, 1], [0, -2, 0], [1, 0, 0]], np.float32), np.array([[0, 0, 1], [0, 0, 0], [-1, 0, 0]], np.float32)),
    "135": (np.array([[1, 0, 0], [0, -2, 0], [0, 0, 1]], np.float32), np.array([[-1, 0, 0], [0, 0, 0], [0, 0, 1]], np.float32)),
}


def sharpness_ratio(image: np.ndarray) -> tuple[float, float]:
    """``(s, ln(G + 1))`` of the adaptive mode (see the module notes).

    Along each of four directions (0, 45, 90 and 135 degrees) ``V_d`` is the
    variance of the second difference ``I(p - d) - 2 I(p) + I(p + d)`` and
    ``G_d`` the mean square of the central difference ``(I(p + d) - I(p - d)) / 2``;
    ``s = min_d ln((V_d + 1) / (G_d + 1))`` and ``G`` is the mean of the ``G_d``.
    Taking the least sharp direction catches motion blur, which smears one
    direction only, as well as defocus, which smears all.

    >>> img = np.zeros((8, 8), np.uint8); img[:, 4:] = 40          # a vertical edge: sharp across, flat along
    >>> s, log_g = sharpness_ratio(img)
    >>> round(s, 6), round(log_g, 4)   # along the edge nothing changes: ln(1 / 1); G = 3/4 of (2/8) 1600 / 4
    (0.0, 4.3307)
    """
    import cv2

    grey = to_grey(image)
    depth = cv2.CV_16S if grey.dtype == np.uint8 else cv2.CV_32F
    src = grey if grey.dtype == np.uint8 else grey.astype(np.float32)
    ratios, energies = [], []
    for second, first in _DIRECTIONS.values():
        _, v_std = cv2.meanStdDev(cv2.filter2D(src, depth, second, borderType=cv2.BORDER_REFLECT_101))
        g_mean, g_std = cv2.meanStdDev(cv2.filter2D(src, depth, first, borderType=cv2.BORDER_REFLECT_101))
        V = float(v_std[0, 0]) ** 2
        G = (float(g_std[0, 0]) ** 2 + float(g_mean[0, 0]) ** 2) / 4.0
        ratios.append(math.log((V + 1.0) / (G + 1.0)))
        energies.append(G)
    return min(ratios), math.log(sum(energies) / len(energies) + 1.0)


@dataclass(frozen=True)
class AdaptiveAbirParams:
    """Parameters of the adaptive mode (see the module notes).

    Attributes
    ----------
    window : int
        Frames judged sharp that the running median and MAD look back on.
    k : float
        MADs below the median that a frame's sharpness ratio must fall to be blurry.
    floor : float
        Least drop of the ratio (natural log) that counts as blur, whatever
        the MAD: 0.6, a factor of 1.8.
    gate : float
        A frame whose ``ln(G + 1)`` lies more than ``gate`` below the running
        median has too little structure to judge, and is kept.
    warmup : int
        Frames kept unjudged while the statistics fill.
    relearn : int or None
        Rejections in a row after which the reference restarts from them
        (default ``window``).
    """

    window: int = 31
    k: float = 3.0
    floor: float = 0.6
    gate: float = 4.0
    warmup: int = 5
    relearn: int | None = None

    def __post_init__(self) -> None:
        if self.window < 3 or self.warmup < 1:
            raise ValueError(f"ABIR window must be >= 3 and warmup >= 1, got {self.window} and {self.warmup}")
        if self.k < 0 or self.floor < 0 or self.gate < 0:
            raise ValueError(f"ABIR k, floor and gate must be >= 0, got {self.k}, {self.floor}, {self.gate}")


class AdaptiveAbir:
    """The scale-free ABIR over one sequence: feed frames in order to :meth:`update`.

    ``result.variance`` holds the frame's sharpness ratio ``s``, ``mean`` the
    running median and ``threshold`` the value ``s`` had to reach.

    >>> import cv2
    >>> rng = np.random.default_rng(1)
    >>> frames = [np.kron(rng.integers(0, 256, (12, 16)), np.ones((8, 8))).astype(np.uint8) for _ in range(12)]
    >>> frames[8] = cv2.blur(frames[8], (9, 9))
    >>> abir = AdaptiveAbir()
    >>> [i for i, f in enumerate(frames) if not abir.update(f).sharp]
    [8]
    """

    def __init__(self, params: AdaptiveAbirParams | None = None) -> None:
        self.params = params or AdaptiveAbirParams()
        self.t = 0
        self.rejected = 0
        self._s: deque[float] = deque(maxlen=self.params.window)
        self._g: deque[float] = deque(maxlen=self.params.window)
        self._run: list[tuple[float, float]] = []
        self.relearnt = 0

    def update_ratio(self, s: float, log_g: float) -> AbirResult:
        """Judge one frame from its sharpness ratio ``s`` and ``ln(G + 1)``."""
        p = self.params
        self.t += 1
        if len(self._s) < p.warmup:
            self._s.append(s)
            self._g.append(log_g)
            return AbirResult(s, s, -math.inf, True)
        hist = np.fromiter(self._s, float)
        med = float(np.median(hist))
        mad = 1.4826 * float(np.median(np.abs(hist - med)))
        threshold = med - max(p.k * mad, p.floor)
        # a frame with (almost) no gradient anywhere holds no evidence of blur: a bare wall stays
        structured = log_g >= max(float(np.median(np.fromiter(self._g, float))) - p.gate, _NO_STRUCTURE)
        sharp = s >= threshold or not structured
        if sharp:
            self._run.clear()
            self._s.append(s)
            self._g.append(log_g)
        else:
            self.rejected += 1
            self._run.append((s, log_g))
            if len(self._run) >= (p.relearn or p.window):
                self._s.clear()
                self._g.clear()
                for a, b in self._run[-p.window:]:
                    self._s.append(a)
                    self._g.append(b)
                self._run.clear()
                self.relearnt += 1
        return AbirResult(s, med, threshold, sharp)

    def update(self, image: np.ndarray) -> AbirResult:
        """Judge one image (RGB or grey)."""
        return self.update_ratio(*sharpness_ratio(image))


def make_abir(mode: str = "adaptive", paper: AbirParams | None = None,
              adaptive: AdaptiveAbirParams | None = None) -> Abir | AdaptiveAbir:  # fmt: skip
    """An ABIR of ``mode`` (one of :data:`ABIR_MODES`) with its parameters."""
    if mode == "paper":
        return Abir(paper)
    if mode == "adaptive":
        return AdaptiveAbir(adaptive)
    raise ValueError(f"ABIR mode must be one of {', '.join(ABIR_MODES)}, got {mode!r}")
