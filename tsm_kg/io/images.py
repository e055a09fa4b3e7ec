"""Image decoding shared by the sequence readers (ScanNet, TUM, imported bags).

OpenCV is imported on first use. Every decoder returns ``None`` for bytes it
cannot decode, so a reader can skip and count a corrupt frame instead of
failing.
"""

from __future__ import annotations

import os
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


#: Most pixels a frame may declare (checked in the file's header before decoding): 64 Mpixels, 8K
#: video is 33. A frame past it decodes as None, skipped and counted as a corrupt frame.
MAX_FRAME_PIXELS = 64_000_000


def read_bytes(path: Path) -> bytes | None:
    """The file's bytes, None if it does not exist; a FIFO, a device or a file above 256 MiB is an error."""
    from tsm_kg.errors import SequenceError
    from tsm_kg.io.files import MAX_IMAGE_BYTES
    from tsm_kg.io.files import read_bytes as read_file

    if not os.path.lexists(path):
        return None
    return read_file(path, "image", limit=MAX_IMAGE_BYTES, error=SequenceError)


def declared_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) a PNG or JPEG declares in its header, None for other or broken data.

    >>> import struct
    >>> declared_size(b"\\x89PNG\\r\\n\\x1a\\n" + struct.pack(">I4sII", 13, b"IHDR", 12000, 9000))
    (12000, 9000)
    """
    if data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR" and len(data) >= 24:
        return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    if data[:2] == b"\xff\xd8":
        pos = 2
        while pos + 9 <= len(data) and pos < (1 << 20):
            if data[pos] != 0xFF:
                return None
            marker = data[pos + 1]
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
                pos += 2
                continue
            length = int.from_bytes(data[pos + 2:pos + 4], "big")
            if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):  # a start-of-frame segment
                return int.from_bytes(data[pos + 7:pos + 9], "big"), int.from_bytes(data[pos + 5:pos + 7], "big")
            pos += 2 + length
    return None


def jpeg_complete(data: bytes) -> bool:
    """Whether JPEG bytes start with SOI and end with EOI."""
    # libjpeg decodes a truncated file into a half-grey image with only a
    # stderr message, so check the markers: SOI first, EOI last (0xFF 0xD9
    # cannot occur in entropy-coded data, where 0xFF is always stuffed).
    return data[:2] == b"\xff\xd8" and data.rstrip(b"\x00")[-2:] == b"\xff\xd9"


def decode(data: bytes, flags: int) -> np.ndarray | None:
    """cv2.imdecode, None where OpenCV cannot decode or the image declares more than :data:`MAX_FRAME_PIXELS`."""
    size = declared_size(data)
    if size is not None and size[0] * size[1] > MAX_FRAME_PIXELS:
        return None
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
