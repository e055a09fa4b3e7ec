"""Image decoding shared by the sequence readers (ScanNet, TUM, imported bags).

OpenCV is imported on first use. Every decoder returns ``None`` for bytes it
cannot decode, so a reader can skip and count a corrupt frame instead of
failing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["DEPTH_SCALE", "cv2_module", "read_bytes", "jpeg_complete", "decode", "decode_color", "decode_depth",
           "decode_ids", "resize_nearest"]

#: ScanNet's depth PNGs hold millimetres.
DEPTH_SCALE = 1000.0

def cv2_module():
    """OpenCV, imported on first use (the question path never loads it)."""
    import cv2

    return cv2


def read_bytes(path: Path) -> bytes | None:
    """The file's bytes, None if it does not exist."""
    try:
        with open(path, "rb") as handle:
            return handle.read()
    except FileNotFoundError:
        return None


def jpeg_complete(data: bytes) -> bool:
    """Whether JPEG bytes start with SOI and end with EOI."""
    # libjpeg decodes a truncated file into a half-grey image with only a
    # stderr message, so check the markers: SOI first, EOI last (0xFF 0xD9
    # cannot occur in entropy-coded data, where 0xFF is always stuffed).
    return data[:2] == b"\xff\xd8" and data.rstrip(b"\x00")[-2:] == b"\xff\xd9"


def decode(data: bytes, flags: int) -> np.ndarray | None:
    """cv2.imdecode, None where OpenCV cannot decode."""
    cv2 = cv2_module()
    try:
        img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)
    except cv2.error:
        return None
    return img


def decode_color(data: bytes, suffix: str = ".jpg") -> np.ndarray | None:
    """(H, W, 3) uint8 RGB from encoded colour bytes, None if corrupt."""
    cv2 = cv2_module()
    if suffix.lower() in (".jpg", ".jpeg") and not jpeg_complete(data):
        return None
    img = decode(data, cv2.IMREAD_COLOR)
    if img is None or img.ndim != 3 or img.shape[2] != 3:
        return None
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def decode_depth(data: bytes, scale: float = DEPTH_SCALE) -> np.ndarray | None:
    """(h, w) float32 metres from a uint16 depth PNG, None if corrupt or not 16-bit single channel."""
    img = decode(data, cv2_module().IMREAD_UNCHANGED)
    if img is None or img.ndim != 2 or img.dtype != np.uint16:
        return None
    return img.astype(np.float32) / np.float32(scale)


def decode_ids(data: bytes) -> np.ndarray | None:
    """(H, W) uint16 ids from an 8- or 16-bit single-channel PNG, None if corrupt."""
    img = decode(data, cv2_module().IMREAD_UNCHANGED)
    if img is None or img.ndim != 2 or img.dtype not in (np.uint8, np.uint16):
        return None
    return img.astype(np.uint16, copy=False)


def resize_nearest(ids: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``ids`` resampled nearest-neighbour to ``size`` = (W, H), sampled at pixel centres."""
    W, H = size
    if ids.shape == (H, W):
        return ids
    cv2 = cv2_module()
    # INTER_NEAREST_EXACT samples at pixel centres; plain INTER_NEAREST is off by half a pixel.
    return cv2.resize(ids, (W, H), interpolation=cv2.INTER_NEAREST_EXACT)
