"""RGB-D sequences in ScanNet's export layout (FORMATS.md section 4): read and write.

A sequence folder holds, per frame ``<i>`` (an integer, any padding),
``color/<i>.jpg``, ``depth/<i>.png`` (uint16 millimetres, 0 = no depth) and
``pose/<i>.txt`` (4x4 camera-to-world), plus ``intrinsic/intrinsic_color.txt``
and ``intrinsic/intrinsic_depth.txt`` and the optional ``label-filt/``,
``instance-filt/``, ``labels.tsv``, ``timestamps.txt`` and ``align.txt``.

:class:`ScanNetSequence` streams :class:`~tsm_kg.perception.geometry.Frame`
objects one at a time, so memory stays flat however long the video. What
the data set itself gets wrong is skipped and counted in
:attr:`ScanNetSequence.stats`, never raised: frames whose pose holds
``-inf``/``nan`` (ScanNet has them), colour or depth files that are missing
or cannot be decoded (one warning per sequence names the first such file).
What the *user* gets wrong -- no such folder, no intrinsics, a pose or
intrinsic file that is not 16 numbers, a colour or depth image whose size
contradicts its intrinsics (:func:`check_size`) -- raises
:class:`~tsm_kg.errors.SequenceError` naming the file.

Images are decoded with OpenCV, imported on first use.

Examples
--------
>>> import tempfile, numpy as np
>>> from tsm_kg.model.frame import intrinsics
>>> tmp = tempfile.mkdtemp()
>>> K = intrinsics(50.0, 50.0, 31.5, 23.5)
>>> with ScanNetWriter(tmp, K, K) as w:
...     w.write(0, np.zeros((48, 64, 3), np.uint8), np.full((48, 64), 1.5), np.eye(4))
...     w.write(1, np.zeros((48, 64, 3), np.uint8), np.full((48, 64), 1.5), np.full((4, 4), -np.inf))
>>> seq = ScanNetSequence(tmp)
>>> [(f.index, float(f.depth[0, 0])) for f in seq]
[(0, 1.5)]
>>> seq.stats.as_dict()["no_pose"]
1
"""

from __future__ import annotations

import math
import os
import re
import warnings
from collections import deque
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from tsm_kg.errors import SequenceError
from tsm_kg.io.files import MAX_COORDINATE, read_text, shown
from tsm_kg.io.files import read_bytes as read_file_bytes
from tsm_kg.io.images import DEPTH_SCALE, cv2_module, decode_color, decode_depth, decode_ids, read_bytes, resize_nearest
from tsm_kg.model.frame import Frame

__all__ = [
    "SequenceStats",
    "SequenceWarning",
    "ScanNetSequence",
    "ScanNetWriter",
    "write_scannet_frame",
    "read_matrix4",
    "read_labels_tsv",
    "read_timestamps",
    "check_size",
    "implied_size",
    "DEPTH_SCALE",
]


_COLOR_EXT = (".jpg", ".jpeg", ".png")
_INT_STEM = re.compile(r"\d+\Z")


class SequenceWarning(UserWarning):
    """A sequence has frames that were skipped (corrupt or missing images)."""


@dataclass
class SequenceStats:
    """Counters of one pass over a sequence (reset when a new pass starts).

    Attributes
    ----------
    seen : int
        Frame indices visited.
    frames : int
        Frames read (and yielded, once the pass is done).
    no_pose : int
        Skipped: the pose holds ``-inf``/``nan`` or its file is missing.
    corrupt : int
        Skipped: a colour or depth file exists but cannot be decoded.
    missing_color, missing_depth : int
        Skipped: the colour or depth file is absent.
    bad_labels : int
        Frames kept without labels/instances because the ``label-filt`` or
        ``instance-filt`` image was missing or undecodable.
    """

    seen: int = 0
    frames: int = 0
    no_pose: int = 0
    corrupt: int = 0
    missing_color: int = 0
    missing_depth: int = 0
    bad_labels: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counters as a plain dict (for ``report.json``)."""
        return asdict(self)


# --------------------------------------------------------------------------- text files


#: The most bytes of a 4x4 matrix file (16 numbers; ScanNet's scene .txt with its axisAlignment line is ~1 KB).
_MATRIX_BYTES = 1 << 20


def _numbers(path: Path, text: str) -> list[float]:
    tokens = text.split()
    try:
        return [float(tok) for tok in tokens]
    except ValueError:
        bad = next(tok for tok in tokens if not _is_float(tok))
        raise SequenceError(f"{path}: expected whitespace-separated numbers, got {shown(bad)}") from None


def _is_float(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def read_matrix4(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a 4x4 row-major matrix (pose, intrinsic or ``align.txt`` file).

    ScanNet's ``axisAlignment = m00 m01 ...`` line (from ``<scene>.txt``) is
    accepted too. Non-finite entries are returned as they are; the caller
    decides what ``-inf`` means.

    Raises
    ------
    SequenceError
        If the file is missing or does not hold exactly 16 numbers.
    """
    path = Path(path)
    data = read_file_bytes(path, "matrix file", limit=_MATRIX_BYTES, error=SequenceError, missing="file not found")
    text = data.decode("utf-8", errors="replace")
    for line in text.splitlines():
        if "=" in line and line.split("=", 1)[0].strip() == "axisAlignment":
            text = line.split("=", 1)[1]
            break
    values = _numbers(path, text)
    if len(values) != 16:
        raise SequenceError(f"{path}: expected 16 numbers of a 4x4 matrix, found {len(values)}")
    M = np.array(values, dtype=np.float64).reshape(4, 4)
    big = np.isfinite(M) & (np.abs(M) > MAX_COORDINATE)
    if big.any():
        # finite but absurd: products of such entries overflow in every later stage
        r, c = np.argwhere(big)[0]
        raise SequenceError(f"{path}: row {r}, column {c}: {float(M[r, c])!r} is beyond the limit of {MAX_COORDINATE:g}")
    return M


#: Largest relative difference between an image's size and the size its intrinsics imply.
SIZE_TOLERANCE = 0.2


def implied_size(K: np.ndarray) -> tuple[float, float]:
    """The image size ``(W, H)`` a pinhole matrix implies: twice its principal point (pixel centres at integers).

    >>> implied_size(np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]]))
    (640.0, 480.0)
    """
    return 2.0 * float(K[0, 2]) + 1.0, 2.0 * float(K[1, 2]) + 1.0


def check_size(image_path: Path, size: tuple[int, int], K: np.ndarray, intrinsics_path: Path) -> None:
    """Raise if an image's size contradicts its intrinsics (principal point off the middle by more than 20%).

    A depth image at another resolution than its intrinsics describe cannot
    be mapped to colour: every pixel would be lifted along the wrong ray
    (a depth image of half the size lands all of its points in one corner
    of the colour image). Real principal points sit within a few percent of
    the image centre, so :data:`SIZE_TOLERANCE` leaves room for them.

    Raises
    ------
    SequenceError
        Naming the image, its size, the intrinsics file and the size it implies.
    """
    W, H = size
    iw, ih = implied_size(K)
    if not all(1 - SIZE_TOLERANCE <= actual / implied <= 1 + SIZE_TOLERANCE
               for actual, implied in ((W, iw), (H, ih))):  # fmt: skip
        raise SequenceError(
            f"{image_path}: image is {W}x{H} but {intrinsics_path} puts the principal point at "
            f"({K[0, 2]:g}, {K[1, 2]:g}), which implies about {iw:.0f}x{ih:.0f}: the intrinsics are for another "
            f"resolution (scale them, or resize the images)"
        )


def _read_intrinsics(path: Path) -> np.ndarray:
    M = read_matrix4(path)
    K = M[:3, :3].copy()
    if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise SequenceError(f"{path}: focal lengths must be positive and finite, got fx={K[0, 0]} fy={K[1, 1]}")
    K[2] = (0.0, 0.0, 1.0)
    return K


def read_labels_tsv(path: str | os.PathLike[str]) -> dict[int, str]:
    """Label id -> category name from a ``labels.tsv``.

    Only the ``id`` and ``category`` columns are required; ScanNet's
    ``scannetv2-labels.combined.tsv`` (with ``raw_category``, ``nyu40id`` and
    more) reads as it is. Blank lines are ignored.

    Raises
    ------
    SequenceError
        If a required column is missing or an id is not an integer.
    """
    path = Path(path)
    lines = read_text(path, "labels.tsv", error=SequenceError, missing="file not found").splitlines()
    if not lines:
        raise SequenceError(f"{path}: empty file, expected a header with 'id' and 'category'")
    header = [h.strip() for h in lines[0].split("\t")]
    missing = [c for c in ("id", "category") if c not in header]
    if missing:
        raise SequenceError(f"{path}: missing column(s) {', '.join(missing)} in header {shown(header)}")
    i_id, i_cat = header.index("id"), header.index("category")
    names: dict[int, str] = {}
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split("\t")
        if len(cells) <= max(i_id, i_cat):
            raise SequenceError(f"{path}: line {n} has {len(cells)} columns, header has {len(header)}")
        try:
            label_id = int(cells[i_id])
        except ValueError:
            raise SequenceError(f"{path}: line {n}: id {shown(cells[i_id])} is not an integer") from None
        names[label_id] = cells[i_cat].strip()
    return names


def read_timestamps(path: str | os.PathLike[str]) -> list[float]:
    """One float per line (FORMATS section 3), blank lines ignored."""
    path = Path(path)
    lines = read_text(path, "timestamps file", error=SequenceError, missing="file not found").splitlines()
    out = []
    for n, line in enumerate(lines, start=1):
        if line.strip():
            try:
                out.append(float(line))
            except ValueError:
                raise SequenceError(f"{path}: line {n}: {shown(line.strip())} is not a number") from None
    return out


# --------------------------------------------------------------------------- reader


def _indexed(folder: Path, suffixes: tuple[str, ...]) -> dict[int, Path]:
    """Files of ``folder`` named ``<integer><suffix>``, by integer."""
    out: dict[int, Path] = {}
    if not folder.is_dir():
        return out
    with os.scandir(folder) as entries:
        for entry in entries:
            stem, dot, ext = entry.name.rpartition(".")
            if dot and ("." + ext.lower()) in suffixes and _INT_STEM.match(stem):
                out.setdefault(int(stem), Path(entry.path))
    return out


class ScanNetSequence:
    """A ScanNet-layout sequence folder, read as a stream of frames.

    Parameters
    ----------
    path : path-like
        The ``<scene>/`` folder.
    fps : float
        Frame rate for timestamps when there is no ``timestamps.txt``
        (frame ``i`` at ``i / fps``).
    depth_scale : float
        Depth PNG units per metre (1000 for ScanNet's millimetres).
    load_labels : bool
        Read ``label-filt``/``instance-filt`` when present.
    lazy_labels : bool
        Leave them out of the frames; :meth:`label_images` reads them on
        demand (what the per-room pipeline does, so that only the frames KGE
        keeps pay for decoding them).
    prefetch : int
        Frames to read ahead on one background thread (0: read in the
        caller's thread). Decoding releases the GIL, so the next frames
        decode while the caller works on this one; at most ``prefetch``
        frames wait, so memory stays flat. While a pass runs, ``stats`` may
        already count those frames; after it, the counts are exact.

    Attributes
    ----------
    color_intrinsics, depth_intrinsics : ndarray, shape (3, 3)
    label_names : dict[int, str]
        ``labels.tsv`` (empty without it).
    align : ndarray, shape (4, 4), or None
        ``align.txt``: sequence frame to map frame (``seq2map``).
    indices : list[int]
        Frame indices in numeric order (the union of colour and depth files).
    stats : SequenceStats
        Counters of the current (or last) pass; a new iteration resets them.

    Raises
    ------
    SequenceError
        If the folder, its intrinsics or ``color/`` is missing, or a text
        file is malformed.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        fps: float = 30.0,
        depth_scale: float = DEPTH_SCALE,
        load_labels: bool = True,
        prefetch: int = 2,
        lazy_labels: bool = False,
    ) -> None:
        self.path = Path(path)
        self.lazy_labels = bool(lazy_labels)
        self.prefetch = max(0, int(prefetch))
        if not self.path.is_dir():
            raise SequenceError(f"{self.path}: sequence folder not found")
        if not fps > 0:
            raise SequenceError(f"{self.path}: fps must be positive, got {fps}")
        self.fps = float(fps)
        self.depth_scale = float(depth_scale)
        intr = self.path / "intrinsic"
        self._intrinsic_files = (intr / "intrinsic_color.txt", intr / "intrinsic_depth.txt")
        self.color_intrinsics = _read_intrinsics(intr / "intrinsic_color.txt")
        self.depth_intrinsics = _read_intrinsics(intr / "intrinsic_depth.txt")
        self._checked: set[tuple[str, tuple[int, int]]] = set()
        if not (self.path / "color").is_dir():
            raise SequenceError(f"{self.path / 'color'}: colour folder not found")
        self._color = _indexed(self.path / "color", _COLOR_EXT)
        self._depth = _indexed(self.path / "depth", (".png",))
        self._poses = _indexed(self.path / "pose", (".txt",))
        self.indices: list[int] = sorted(set(self._color) | set(self._depth))
        self._labels = _indexed(self.path / "label-filt", (".png",)) if load_labels else {}
        self._instances = _indexed(self.path / "instance-filt", (".png",)) if load_labels else {}
        self._has_labels = load_labels and (self.path / "label-filt").is_dir()
        self._has_instances = load_labels and (self.path / "instance-filt").is_dir()
        tsv = self.path / "labels.tsv"
        self.label_names: dict[int, str] = read_labels_tsv(tsv) if tsv.is_file() else {}
        align = self.path / "align.txt"
        self.align: np.ndarray | None = None
        if align.is_file():
            self.align = read_matrix4(align)
            if not np.all(np.isfinite(self.align)):
                raise SequenceError(f"{align}: align matrix has non-finite entries")
        ts = self.path / "timestamps.txt"
        self._timestamps: list[float] | None = None
        if ts.is_file():
            self._timestamps = read_timestamps(ts)
            if len(self._timestamps) < len(self.indices):
                raise SequenceError(
                    f"{ts}: {len(self._timestamps)} timestamps for {len(self.indices)} frames"
                )
        self.stats = SequenceStats()
        self._warned = False

    def __len__(self) -> int:
        """Number of frame indices (before any frame is skipped)."""
        return len(self.indices)

    def __repr__(self) -> str:
        return f"ScanNetSequence({str(self.path)!r}, {len(self)} frames)"

    def timestamp(self, rank: int, index: int) -> float:
        """Timestamp of the ``rank``-th frame (numeric order), whose index is ``index``."""
        if self._timestamps is not None:
            return self._timestamps[rank]
        return index / self.fps

    def pose(self, index: int) -> np.ndarray | None:
        """Camera-to-world pose of frame ``index``; None if missing or not finite."""
        path = self._poses.get(index)
        if path is None:
            return None
        M = read_matrix4(path)
        return M if np.all(np.isfinite(M)) else None

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()

    def frames(self) -> Iterator[Frame]:
        """Yield the frames in numeric order, skipping and counting the unusable ones."""
        self.stats = SequenceStats()
        self._warned = False
        if self.prefetch == 0:
            for rank, index in enumerate(self.indices):
                frame = self._load(rank, index)
                if frame is not None:
                    yield frame
            return
        from concurrent.futures import ThreadPoolExecutor

        # One worker keeps the loads (and the counters they update) in frame order.
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="scannet-read") as pool:
            todo = iter(enumerate(self.indices))
            pending: deque = deque()

            def submit() -> None:
                item = next(todo, None)
                if item is not None:
                    pending.append(pool.submit(self._load, *item))

            for _ in range(self.prefetch):
                submit()
            try:
                while pending:
                    frame = pending.popleft().result()
                    submit()
                    if frame is not None:
                        yield frame
            finally:
                for future in pending:
                    future.cancel()

    def _skip(self, counter: str, index: int, what: str) -> None:
        setattr(self.stats, counter, getattr(self.stats, counter) + 1)
        if counter in ("corrupt", "missing_color", "missing_depth") and not self._warned:
            self._warned = True
            warnings.warn(
                f"{self.path}: frame {index}: {what}; such frames are skipped and counted "
                f"(no further warnings for this sequence)",
                SequenceWarning,
                stacklevel=2,
            )

    def _load(self, rank: int, index: int) -> Frame | None:
        self.stats.seen += 1
        pose = self.pose(index)
        if pose is None:
            self._skip("no_pose", index, "no finite pose")
            return None
        cpath = self._color.get(index)
        data = read_bytes(cpath) if cpath is not None else None
        if data is None:
            self._skip("missing_color", index, "colour image missing")
            return None
        color = decode_color(data, cpath.suffix)
        if color is None:
            self._skip("corrupt", index, f"colour image {cpath.name} cannot be decoded")
            return None
        dpath = self._depth.get(index)
        data = read_bytes(dpath) if dpath is not None else None
        if data is None:
            self._skip("missing_depth", index, "depth image missing")
            return None
        depth = decode_depth(data, self.depth_scale)
        if depth is None:
            self._skip("corrupt", index, f"depth image {dpath.name} cannot be decoded as uint16 PNG")
            return None
        size = (color.shape[1], color.shape[0])
        self._check("color", cpath, size)
        self._check("depth", dpath, (depth.shape[1], depth.shape[0]))
        if self.lazy_labels:
            labels = instances = None
        else:
            labels, instances = self.label_images(index, size)
        self.stats.frames += 1
        return Frame(
            index=index,
            timestamp=self.timestamp(rank, index),
            color=color,
            depth=depth,
            cam2world=pose,
            color_intrinsics=self.color_intrinsics,
            depth_intrinsics=self.depth_intrinsics,
            labels=labels,
            instances=instances,
        )

    def _check(self, kind: str, path: Path, size: tuple[int, int]) -> None:
        """Check an image's size against its intrinsics once per size seen (:func:`check_size`)."""
        if (kind, size) in self._checked:
            return
        K, intr = (self.color_intrinsics, self._intrinsic_files[0]) if kind == "color" else \
            (self.depth_intrinsics, self._intrinsic_files[1])  # fmt: skip
        check_size(path, size, K, intr)
        self._checked.add((kind, size))

    def label_images(self, index: int, size: tuple[int, int]) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Frame ``index``'s ``label-filt`` and ``instance-filt`` images at colour ``size`` (None where absent).

        With ``lazy_labels`` the reader leaves them out of its frames, and a
        detector that needs them (``scannet-labels``) reads them here, only
        for the frames it is given: KGE drops most frames before detection,
        so most label images are never decoded.
        """
        return (self._ids(self._labels, self._has_labels, index, size),
                self._ids(self._instances, self._has_instances, index, size))  # fmt: skip

    def label_path(self, index: int) -> Path | None:
        """The ``label-filt`` file of frame ``index``, None if there is none."""
        return self._labels.get(index)

    def _ids(self, files: Mapping[int, Path], present: bool, index: int, size: tuple[int, int]) -> np.ndarray | None:
        if not present:
            return None
        path = files.get(index)
        data = read_bytes(path) if path is not None else None
        ids = decode_ids(data) if data is not None else None
        if ids is None:
            self.stats.bad_labels += 1
            return None
        return resize_nearest(ids, size)


# --------------------------------------------------------------------------- writer


def _matrix_text(M: np.ndarray) -> str:
    rows = np.asarray(M, dtype=np.float64).reshape(4, 4)
    return "\n".join(" ".join(_num(x) for x in row) for row in rows) + "\n"


def _num(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "-inf" if x < 0 else "inf"
    return repr(float(x))


def _intrinsic4(K: np.ndarray) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = np.asarray(K, dtype=np.float64)
    return M


def _write(path: Path, data: bytes) -> None:
    with open(path, "wb") as handle:
        handle.write(data)


def _encode(ext: str, img: np.ndarray, params: list[int] | None = None) -> bytes:
    ok, buf = cv2_module().imencode(ext, img, params or [])
    if not ok:  # pragma: no cover - OpenCV refuses only unsupported dtypes
        raise ValueError(f"OpenCV could not encode a {img.dtype} {img.shape} image as {ext}")
    return buf.tobytes()


def write_scannet_frame(
    out_dir: str | os.PathLike[str],
    index: int,
    color: np.ndarray,
    depth: np.ndarray | None,
    cam2world: np.ndarray,
    *,
    labels: np.ndarray | None = None,
    instances: np.ndarray | None = None,
    depth_scale: float = DEPTH_SCALE,
    jpeg_quality: int = 95,
) -> None:
    """Write the files of frame ``index`` into a ScanNet-layout folder.

    ``color`` is (H, W, 3) uint8 RGB; ``depth`` (h, w) float metres
    (stored as uint16 units of ``1 / depth_scale``, 0 = none; None writes no
    depth file); ``cam2world`` may hold ``-inf`` to mark a frame without pose.
    Files are written plainly: wrap a whole sequence in
    :func:`tsm_kg.io.atomic.atomic_dir` to make it atomic.
    """
    cv2 = cv2_module()
    root = Path(out_dir)
    for sub in ("color", "depth", "pose"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    color = np.asarray(color)
    if color.dtype != np.uint8 or color.ndim != 3 or color.shape[2] != 3:
        raise ValueError(f"color must be (H, W, 3) uint8, got {color.dtype} {color.shape}")
    _write(
        root / "color" / f"{index}.jpg",
        _encode(".jpg", cv2.cvtColor(color, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)]),
    )
    if depth is not None:
        d = np.nan_to_num(np.asarray(depth, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
        units = np.clip(np.rint(d * depth_scale), 0, 65535).astype(np.uint16)
        _write(root / "depth" / f"{index}.png", _encode(".png", units))
    (root / "pose" / f"{index}.txt").write_text(_matrix_text(cam2world), encoding="utf-8")
    for name, ids in (("label-filt", labels), ("instance-filt", instances)):
        if ids is not None:
            (root / name).mkdir(exist_ok=True)
            _write(root / name / f"{index}.png", _encode(".png", np.asarray(ids).astype(np.uint16)))


class ScanNetWriter:
    """Write a ScanNet-layout sequence frame by frame; the sequence-wide files on :meth:`close`.

    Parameters
    ----------
    out_dir : path-like
        The sequence folder (created).
    color_intrinsics, depth_intrinsics : ndarray, shape (3, 3)
    label_names : mapping of int to str, optional
        Written as ``labels.tsv`` (columns ``id``, ``raw_category``, ``category``).
    align : ndarray, shape (4, 4), optional
        Written as ``align.txt`` (sequence frame to map frame).

    Use as a context manager, or call :meth:`close`; ``timestamps.txt`` is
    written when every frame was given a timestamp.
    """

    def __init__(
        self,
        out_dir: str | os.PathLike[str],
        color_intrinsics: np.ndarray,
        depth_intrinsics: np.ndarray,
        *,
        label_names: Mapping[int, str] | None = None,
        align: np.ndarray | None = None,
        depth_scale: float = DEPTH_SCALE,
        jpeg_quality: int = 95,
    ) -> None:
        self.root = Path(out_dir)
        (self.root / "intrinsic").mkdir(parents=True, exist_ok=True)
        (self.root / "intrinsic" / "intrinsic_color.txt").write_text(_matrix_text(_intrinsic4(color_intrinsics)))
        (self.root / "intrinsic" / "intrinsic_depth.txt").write_text(_matrix_text(_intrinsic4(depth_intrinsics)))
        self.label_names = dict(label_names or {})
        self.align = None if align is None else np.asarray(align, dtype=np.float64)
        self.depth_scale = depth_scale
        self.jpeg_quality = jpeg_quality
        self._timestamps: dict[int, float | None] = {}

    def write(
        self,
        index: int,
        color: np.ndarray,
        depth: np.ndarray | None,
        cam2world: np.ndarray,
        *,
        labels: np.ndarray | None = None,
        instances: np.ndarray | None = None,
        timestamp: float | None = None,
    ) -> None:
        """Write frame ``index`` (see :func:`write_scannet_frame`)."""
        write_scannet_frame(
            self.root, index, color, depth, cam2world,
            labels=labels, instances=instances,
            depth_scale=self.depth_scale, jpeg_quality=self.jpeg_quality,
        )
        self._timestamps[int(index)] = timestamp

    def close(self) -> None:
        """Write ``labels.tsv``, ``align.txt`` and ``timestamps.txt``."""
        if self.label_names:
            rows = ["id\traw_category\tcategory"]
            rows += [f"{i}\t{name}\t{name}" for i, name in sorted(self.label_names.items())]
            (self.root / "labels.tsv").write_text("\n".join(rows) + "\n", encoding="utf-8")
        if self.align is not None:
            (self.root / "align.txt").write_text(_matrix_text(self.align), encoding="utf-8")
        stamps = [self._timestamps[i] for i in sorted(self._timestamps)]
        if stamps and all(t is not None for t in stamps):
            (self.root / "timestamps.txt").write_text("".join(f"{t!r}\n" for t in stamps), encoding="utf-8")

    def __enter__(self) -> ScanNetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        if exc[0] is None:
            self.close()
