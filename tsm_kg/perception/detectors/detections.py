"""``detections``: any detector's saved outputs as detections (FORMATS.md 9).

``detector: {name: detections, path: DIR}`` reads what a user's own
detector (YOLO, Mask R-CNN, Detectron2, Grounded-SAM, ...) wrote for each
colour frame ``<i>`` of the sequence, in one of three forms:

per-frame JSON, ``DIR/<i>.json``
    a list of ``{"label": str, "score": float, "bbox": [x, y, w, h],
    "segmentation": RLE or polygons (optional), "labels": {label: score}
    (optional top-k)}``;
one COCO results file, ``DIR/results.json``
    a list of the same entries for the whole sequence, each with
    ``"frame": <i>`` or COCO's ``"image_id"``, and ``"category"`` (a name)
    or ``"category_id"`` named by ``DIR/categories.json`` (COCO's
    ``[{"id", "name"}]`` list, a whole COCO data set with ``"categories"``,
    or a plain ``{"<id>": name}`` mapping);
instance images, ``DIR/<i>.png`` with ``DIR/<i>.json``
    uint16 (or uint8) instance ids at colour resolution, 0 none, and
    ``{"<id>": {"label": str, "score": float}}`` naming each id.

A frame without a file has no detections. Coordinates are colour pixels;
boxes are clipped to the image, and a box left empty by the clipping (a
detection wholly outside the frame) is dropped. Segmentations follow COCO:
RLE as ``{"size": [h, w], "counts": str or list}`` (decoded with
pycocotools), polygons as ``[[x0, y0, x1, y1, ...], ...]``. Where an entry
has a mask, its box is taken from the entry's ``bbox`` if it has one, else
from the mask.

When the build has several sequences (one per room), ``DIR/<name>/`` is
read for the sequence whose folder is called ``<name>``, if it exists;
otherwise every sequence reads ``DIR`` itself.

Labels are passed on as they are, whatever the relation prior knows.
Every malformed file is a :class:`~tsm_kg.errors.DetectionsError` naming
the file, the entry and the field.

Examples
--------
>>> import json, tempfile, pathlib, numpy as np
>>> from types import SimpleNamespace
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "3.json").write_text(json.dumps([{"label": "chair", "score": 0.8, "bbox": [2, 1, 3, 2],
...                                            "labels": {"chair": 0.8, "stool": 0.15}}]))
>>> det = DetectionsDetector(d)
>>> frame = SimpleNamespace(index=3, color=np.zeros((6, 8, 3), np.uint8))
>>> [(x.box, x.labels) for x in det.detect(frame).detections]
[((2.0, 1.0, 5.0, 3.0), (('chair', 0.8), ('stool', 0.15)))]
>>> det.detect(SimpleNamespace(index=4, color=frame.color)).detections
()
"""

from __future__ import annotations

import json
import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import DetectionsError
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.detectors.base import register

__all__ = ["DetectionsDetector", "RESULTS_FILE", "CATEGORIES_FILE"]

RESULTS_FILE = "results.json"
CATEGORIES_FILE = "categories.json"


def _load_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise DetectionsError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DetectionsError(f"{path}: not valid JSON ({exc})") from None


def _score(value: Any, where: str, field: str = "score") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and 0 <= value <= 1):
        raise DetectionsError(f"{where}: {field} {value!r} is not a number in [0, 1]")
    return float(value)


def _label(value: Any, where: str, field: str = "label") -> str:
    if not isinstance(value, str) or not value.strip():
        raise DetectionsError(f"{where}: {field} {value!r} is not a non-empty string")
    return value.strip()


def _labels(entry: dict[str, Any], label: str, score: float, where: str, top_k: int) -> tuple[tuple[str, float], ...]:
    """The entry's label first, then its other top-k labels best first."""
    extra = entry.get("labels")
    pairs = [(label, score)]
    if extra is not None:
        if not isinstance(extra, dict):
            raise DetectionsError(f"{where}: labels must map label names to scores, got {type(extra).__name__}")
        others = [(_label(k, where, "labels key"), _score(v, where, f"labels[{k!r}]")) for k, v in extra.items()]
        others.sort(key=lambda p: -p[1])
        pairs += [(k, v) for k, v in others if k != label]
    return tuple(pairs[: max(1, top_k)])


def _decode_segmentation(seg: Any, size: tuple[int, int], where: str) -> np.ndarray:
    """(H, W) bool mask of a COCO RLE or polygon list at colour resolution ``size`` = (W, H)."""
    with warnings.catch_warnings():
        # pycocotools 2.0.11 calls np.array(copy=False) on numpy 2 and warns on every mask
        warnings.simplefilter("ignore", DeprecationWarning)
        return _decode(seg, size, where)


def _decode(seg: Any, size: tuple[int, int], where: str) -> np.ndarray:
    from pycocotools import mask as coco_mask

    W, H = size
    if isinstance(seg, dict):
        if "size" not in seg or "counts" not in seg:
            raise DetectionsError(f"{where}: segmentation RLE needs 'size' and 'counts'")
        h, w = (int(v) for v in seg["size"])
        if (w, h) != (W, H):
            raise DetectionsError(f"{where}: segmentation size {[h, w]} (h, w) is not the colour image's {[H, W]}")
        counts = seg["counts"]
        try:
            if isinstance(counts, list):  # uncompressed RLE
                rle = coco_mask.frPyObjects({"size": [h, w], "counts": counts}, h, w)
            elif isinstance(counts, str):
                rle = {"size": [h, w], "counts": counts.encode("ascii")}
            else:
                raise DetectionsError(f"{where}: segmentation counts must be a string or a list of run lengths")
            return coco_mask.decode(rle).astype(bool)
        except (ValueError, TypeError, UnicodeEncodeError) as exc:
            raise DetectionsError(f"{where}: segmentation RLE cannot be decoded ({exc})") from None
    if isinstance(seg, list):
        polygons = seg if seg and isinstance(seg[0], list) else [seg]
        for p in polygons:
            if len(p) < 6 or len(p) % 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in p):
                raise DetectionsError(f"{where}: a segmentation polygon must list at least 3 x, y pairs of numbers")
        rles = coco_mask.frPyObjects([[float(v) for v in p] for p in polygons], H, W)
        return coco_mask.decode(coco_mask.merge(rles)).astype(bool)
    raise DetectionsError(f"{where}: segmentation must be an RLE object or a list of polygons")


def _mask_box(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return None
    return float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1)


def _clip(box: tuple[float, float, float, float], size: tuple[int, int]) -> tuple[float, float, float, float] | None:
    W, H = size
    x0, y0, x1, y1 = max(0.0, box[0]), max(0.0, box[1]), min(float(W), box[2]), min(float(H), box[3])
    return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None


def _bbox(value: Any, where: str) -> tuple[float, float, float, float]:
    ok = isinstance(value, (list, tuple)) and len(value) == 4
    ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if not ok:
        raise DetectionsError(f"{where}: bbox {value!r} is not [x, y, w, h] in pixels")
    x, y, w, h = (float(v) for v in value)
    if w < 0 or h < 0:
        raise DetectionsError(f"{where}: bbox {value!r} has a negative width or height")
    return x, y, x + w, y + h


def _detection(entry: Any, label: str, size: tuple[int, int], where: str, top_k: int) -> Detection | None:
    if not isinstance(entry, dict):
        raise DetectionsError(f"{where}: expected an object with label, score and bbox, got {type(entry).__name__}")
    if "score" not in entry:
        raise DetectionsError(f"{where}: missing field 'score'")
    score = _score(entry["score"], where)
    mask = None
    if entry.get("segmentation") is not None:
        mask = _decode_segmentation(entry["segmentation"], size, where)
    if entry.get("bbox") is not None:
        box = _bbox(entry["bbox"], where)
    elif mask is not None:
        box = _mask_box(mask)
        if box is None:
            return None  # an empty mask: nothing was detected
    else:
        raise DetectionsError(f"{where}: missing field 'bbox' (and no segmentation to take it from)")
    clipped = _clip(box, size)
    if clipped is None:
        return None
    return Detection(clipped, _labels(entry, label, score, where, top_k), mask)


def _categories(folder: Path) -> dict[int, str]:
    path = folder / CATEGORIES_FILE
    if not path.is_file():
        return {}
    data = _load_json(path)
    if isinstance(data, dict) and "categories" in data:
        data = data["categories"]
    out: dict[int, str] = {}
    if isinstance(data, dict):
        items = list(data.items())
    elif isinstance(data, list):
        items = []
        for n, c in enumerate(data):
            if not isinstance(c, dict) or "id" not in c or "name" not in c:
                raise DetectionsError(f"{path}: entry {n} is not an object with 'id' and 'name'")
            items.append((c["id"], c["name"]))
    else:
        raise DetectionsError(f"{path}: expected a list of {{id, name}} or a mapping of ids to names")
    for key, name in items:
        try:
            cid = int(key)
        except (TypeError, ValueError):
            raise DetectionsError(f"{path}: category id {key!r} is not an integer") from None
        out[cid] = _label(name, f"{path}: category {key}", "name")
    return out


@register("detections")
class DetectionsDetector:
    """Detections read from files a detector wrote (see the module docstring).

    Parameters
    ----------
    path : path-like
        The folder of detection files.
    top_k : int
        Labels kept per detection (its own label first).
    """

    name = "detections"

    def __init__(self, path: str | os.PathLike[str], top_k: int = 5) -> None:
        self.root = Path(path)
        if not self.root.is_dir():
            raise DetectionsError(f"{self.root}: detections folder not found")
        self.top_k = int(top_k)
        self._use(self.root)

    def _use(self, folder: Path) -> None:
        self.folder = folder
        self._results: dict[int, list[tuple[int, dict[str, Any]]]] | None = None
        self._names: dict[int, str] = {}
        if (folder / RESULTS_FILE).is_file():
            self._read_results(folder / RESULTS_FILE)

    def prepare(self, sequence: Any) -> None:
        """Read ``DIR/<sequence folder name>/`` when it exists (one sub-folder per room's sequence)."""
        name = Path(getattr(sequence, "path", "")).name
        sub = self.root / name if name else None
        self._use(sub if sub is not None and sub.is_dir() else self.root)

    def _read_results(self, path: Path) -> None:
        data = _load_json(path)
        if not isinstance(data, list):
            raise DetectionsError(f"{path}: expected a list of COCO-style results, got {type(data).__name__}")
        self._names = _categories(path.parent)
        by_frame: dict[int, list[tuple[int, dict[str, Any]]]] = {}
        for n, entry in enumerate(data):
            where = f"{path}: entry {n}"
            if not isinstance(entry, dict):
                raise DetectionsError(f"{where}: expected an object, got {type(entry).__name__}")
            frame = entry.get("frame", entry.get("image_id"))
            if isinstance(frame, bool) or not isinstance(frame, int):
                raise DetectionsError(f"{where}: needs an integer 'frame' (or 'image_id'), got {frame!r}")
            by_frame.setdefault(frame, []).append((n, entry))
        self._results = by_frame

    def _result_label(self, entry: dict[str, Any], where: str) -> str:
        if "category" in entry:
            return _label(entry["category"], where, "category")
        if "category_id" in entry:
            cid = entry["category_id"]
            if cid not in self._names:
                known = f"{self.folder / CATEGORIES_FILE} names {sorted(self._names)}" if self._names else \
                    f"there is no {self.folder / CATEGORIES_FILE}"  # fmt: skip
                raise DetectionsError(f"{where}: category_id {cid!r} has no name ({known})")
            return self._names[cid]
        return _label(entry.get("label"), where)

    def detect(self, frame: Any) -> FrameDetections:
        """The detections stored for ``frame.index`` (none when no file names it)."""
        H, W = frame.color.shape[:2]
        size = (W, H)
        out: list[Detection] = []
        if self._results is not None:
            path = self.folder / RESULTS_FILE
            for n, entry in self._results.get(int(frame.index), []):
                where = f"{path}: entry {n}"
                det = _detection(entry, self._result_label(entry, where), size, where, self.top_k)
                if det is not None:
                    out.append(det)
            return FrameDetections(frame.index, tuple(out))
        png = self.folder / f"{frame.index}.png"
        doc = self.folder / f"{frame.index}.json"
        if png.is_file():
            return FrameDetections(frame.index, tuple(self._instances(png, doc, size)))
        if not doc.is_file():
            return FrameDetections(frame.index, ())
        data = _load_json(doc)
        if not isinstance(data, list):
            raise DetectionsError(f"{doc}: expected a list of detections (or an id map beside {png.name}), "
                                  f"got {type(data).__name__}")  # fmt: skip
        for n, entry in enumerate(data):
            where = f"{doc}: entry {n}"
            label = _label(entry.get("label") if isinstance(entry, dict) else None, where)
            det = _detection(entry, label, size, where, self.top_k)
            if det is not None:
                out.append(det)
        return FrameDetections(frame.index, tuple(out))

    def _instances(self, png: Path, doc: Path, size: tuple[int, int]) -> list[Detection]:
        from tsm_kg.io.images import decode_ids, read_bytes

        data = read_bytes(png)
        ids = decode_ids(data) if data is not None else None
        if ids is None:
            raise DetectionsError(f"{png}: not an 8- or 16-bit single-channel PNG of instance ids")
        if (ids.shape[1], ids.shape[0]) != size:
            raise DetectionsError(f"{png}: instance image is {ids.shape[1]}x{ids.shape[0]}, the colour image "
                                  f"{size[0]}x{size[1]}")  # fmt: skip
        if not doc.is_file():
            raise DetectionsError(f"{doc}: missing: {png.name} needs a JSON naming its instance ids")
        names = _load_json(doc)
        if not isinstance(names, dict):
            raise DetectionsError(f"{doc}: expected {{\"<id>\": {{\"label\", \"score\"}}}} beside {png.name}")
        out = []
        for inst in np.unique(ids).tolist():
            if inst == 0:
                continue
            entry = names.get(str(inst))
            where = f"{doc}: id {inst}"
            if entry is None:
                raise DetectionsError(f"{where}: instance {inst} of {png.name} has no entry")
            if not isinstance(entry, dict):
                raise DetectionsError(f"{where}: expected an object with label and score")
            mask = ids == inst
            box = _mask_box(mask)
            label = _label(entry.get("label"), where)
            if "score" not in entry:
                raise DetectionsError(f"{where}: missing field 'score'")
            score = _score(entry["score"], where)
            out.append(Detection(box, _labels(entry, label, score, where, self.top_k), mask, None))
        return out
