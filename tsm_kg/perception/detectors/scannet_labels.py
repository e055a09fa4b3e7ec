"""``scannet-labels``: ScanNet's 2-D annotations as detections (FORMATS.md section 5).

Each instance id of a frame's ``instance-filt`` image becomes one detection:
its pixels are the mask, their bounding box the box, the most frequent
``label-filt`` id under the mask names the label (through ``labels.tsv``),
and the score is 1.0. It feeds everything after detection with ScanNet's
own annotations, so the rest of the pipeline can be checked on real data
without a trained detector.

A frame with label ids but no instance image falls back to the connected
components of each label id; a frame with neither gives no detections.

Examples
--------
>>> import numpy as np
>>> from types import SimpleNamespace
>>> inst = np.zeros((4, 6), np.uint16); inst[1:3, 2:5] = 7
>>> lab = np.where(inst == 7, 5, 0).astype(np.uint16)
>>> frame = SimpleNamespace(index=0, instances=inst, labels=lab)
>>> d = ScanNetLabelDetector(label_names={5: "chair"}, stride=1).detect(frame).detections[0]
>>> d.box, d.labels, d.instance, int(d.mask.sum())
((2.0, 1.0, 5.0, 3.0), (('chair', 1.0),), 7, 6)
"""

from __future__ import annotations

import warnings
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import SequenceError
from tsm_kg.io.scannet import SequenceWarning
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.detectors.base import register

__all__ = ["ScanNetLabelDetector"]


@register("scannet-labels")
class ScanNetLabelDetector:
    """Detections from ``instance-filt`` + ``label-filt`` (score 1.0).

    Parameters
    ----------
    label_names : mapping of int to str, optional
        Label id -> category (``labels.tsv``). When omitted, :meth:`prepare`
        takes ``sequence.label_names``. An id that the names do not hold is
        not an object name: its detections are dropped, counted as
        ``"unknown_label"`` and warned about once per sequence (a
        :class:`~tsm_kg.io.scannet.SequenceWarning` naming the label file).
        Without any names (no ``labels.tsv``, no ``label-filt/``, a bare
        frame) ids read ``label_<id>``.
    min_pixels : int
        Instances with fewer pixels are dropped (annotation fragments).
    stride : int
        Instances are looked for on every ``stride``-th pixel and then
        delineated exactly; an instance no grid pixel hits is not found
        (1 finds every instance, at ``stride**2`` times the search cost).
    """

    name = "scannet-labels"

    def __init__(self, label_names: Mapping[int, str] | None = None, min_pixels: int = 1, stride: int = 4) -> None:
        self.label_names: dict[int, str] | None = None if label_names is None else dict(label_names)
        self._own_names = label_names is not None
        self.min_pixels = int(min_pixels)
        if int(stride) < 1:
            raise ValueError(f"scannet-labels stride must be >= 1, got {stride}")
        self.stride = int(stride)
        self._sequence: Any = None
        self._warned = False
        #: Label ids met that ``labels.tsv`` does not name, with how many detections each cost.
        self.unknown_ids: Counter = Counter()

    def prepare(self, sequence: Any) -> None:
        """Take the label names of ``sequence`` (its ``labels.tsv``) unless names were given.

        A sequence that reads label images on demand (``lazy_labels``) is kept,
        and :meth:`detect` decodes a frame's label and instance images only
        when it is asked for that frame.

        Raises
        ------
        SequenceError
            The sequence has ``label-filt/`` but no ``labels.tsv`` and no
            names were given: its ids could not be named, and walls and
            floors could not be told from furniture.
        """
        self._sequence = sequence if callable(getattr(sequence, "label_images", None)) else None
        self._warned = False
        if self._own_names:
            return
        names = getattr(sequence, "label_names", None)
        self.label_names = dict(names) if names else None
        root = getattr(sequence, "path", None)
        if not names and root is not None and (Path(root) / "label-filt").is_dir():
            raise SequenceError(f"{Path(root) / 'labels.tsv'}: not found; detector scannet-labels needs it to name "
                                f"the label ids of {Path(root) / 'label-filt'} (FORMATS.md 4)")

    def _name(self, label_id: int) -> str | None:
        if self.label_names is None:
            return f"label_{label_id}"
        return self.label_names.get(label_id)

    def _unknown(self, frame: Any, label_id: int) -> None:
        self.unknown_ids[label_id] += 1
        if self._warned:
            return
        self._warned = True
        where = None
        if self._sequence is not None and callable(getattr(self._sequence, "label_path", None)):
            where = self._sequence.label_path(frame.index)
        where = where or f"frame {frame.index}"
        warnings.warn(f"{where}: label id {label_id} is not in labels.tsv; detections of unnamed ids are dropped "
                      f"and counted as 'unknown_label' (no further warnings for this sequence)",
                      SequenceWarning, stacklevel=3)  # fmt: skip

    def detect(self, frame: Any) -> FrameDetections:
        """One detection per instance of ``frame`` (see the module docstring)."""
        instances = getattr(frame, "instances", None)
        labels = getattr(frame, "labels", None)
        if instances is None and labels is None and self._sequence is not None:
            labels, instances = self._sequence.label_images(frame.index, frame.color_size)
        if instances is None and labels is None:
            return FrameDetections(frame.index, ())
        if instances is None:
            instances = _components_per_label(labels)
        instances = np.asarray(instances)
        labels = None if labels is None else np.asarray(labels)
        unknown = 0
        H, W = instances.shape
        s = self.stride
        # A pass over every s-th pixel finds the ids and rough boxes (a full-resolution pass costs
        # s**2 times more on 1296x968 frames); each box, grown by s, is then searched at full
        # resolution, so the masks and boxes are exact. Only instances that no grid pixel hits
        # (narrower than s pixels, or scattered specks) are missed.
        small = instances[::s, ::s]
        out: list[Detection] = []
        for inst_id in np.flatnonzero(np.bincount(small.reshape(-1))):
            if inst_id == 0:
                continue
            hit = small == inst_id
            rows, cols = np.flatnonzero(hit.any(axis=1)), np.flatnonzero(hit.any(axis=0))
            y0, y1 = max(0, (int(rows[0]) - 1) * s + 1), min(H, (int(rows[-1]) + 1) * s)
            x0, x1 = max(0, (int(cols[0]) - 1) * s + 1), min(W, (int(cols[-1]) + 1) * s)
            crop = instances[y0:y1, x0:x1] == inst_id
            rows, cols = np.flatnonzero(crop.any(axis=1)), np.flatnonzero(crop.any(axis=0))
            crop = crop[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
            y0, x0 = y0 + int(rows[0]), x0 + int(cols[0])
            y1, x1 = y0 + crop.shape[0], x0 + crop.shape[1]
            if int(crop.sum()) < self.min_pixels:
                continue
            if labels is not None:
                # the majority label of a large instance is read from every s-th pixel of it
                k = 1 if crop.size <= 65536 else s
                ids = labels[y0:y1:k, x0:x1:k][crop[::k, ::k]]
                counts = np.bincount(ids) if ids.size else np.zeros(1, np.int64)
                if counts.size > 1:
                    counts[0] = 0  # label 0 is "none": any real label under the mask wins
                label_id = int(counts.argmax())
                if label_id == 0:
                    continue  # an instance with no label is unannotated clutter
                name = self._name(label_id)
                if name is None:
                    unknown += 1
                    self._unknown(frame, label_id)
                    continue
            else:
                name = "object"
            mask = np.zeros((H, W), dtype=bool)
            mask[y0:y1, x0:x1] = crop
            out.append(Detection((float(x0), float(y0), float(x1), float(y1)), ((name, 1.0),), mask, int(inst_id)))
        return FrameDetections(frame.index, tuple(out), rejected={"unknown_label": unknown} if unknown else {})


def _components_per_label(labels: np.ndarray) -> np.ndarray:
    """Instance ids from the connected components of each non-zero label id."""
    from scipy import ndimage

    labels = np.asarray(labels)
    out = np.zeros(labels.shape, dtype=np.uint16)
    next_id = 0
    for label_id in np.unique(labels):
        if label_id == 0:
            continue
        comp, n = ndimage.label(labels == label_id)
        out[comp > 0] = comp[comp > 0] + next_id
        next_id += n
    return out
