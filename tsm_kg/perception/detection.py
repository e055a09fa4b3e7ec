"""What a detector gives for one frame: detections with boxes, optional masks and top-k labels.

Plain records, shared by every backend (:mod:`tsm_kg.perception.detectors`),
SDR and the local scene graph; they import nothing of the pipeline.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Box", "Detection", "FrameDetections"]

Box = tuple[float, float, float, float]


@dataclass(frozen=True, eq=False)
class Detection:
    """One detected object in one frame.

    Attributes
    ----------
    box : tuple of 4 floats
        ``(x0, y0, x1, y1)`` in colour pixels; ``x1, y1`` are exclusive, so a
        box covering exactly pixel column 3 is ``(3, ., 4, .)``.
    labels : tuple of (str, float)
        The top-k ``(label, score)`` pairs, best first; never empty.
    mask : ndarray, shape (H, W), bool, or None
        The object's pixels at colour resolution, where the backend knows them.
    instance : int or None
        An id the backend keeps for the same physical object across frames
        (ScanNet's ``instance-filt`` id); ``None`` for learned detectors. The
        pipeline never merges on it: it is ground truth for evaluation.
    """

    box: Box
    labels: tuple[tuple[str, float], ...]
    mask: np.ndarray | None = None
    instance: int | None = None

    def __post_init__(self) -> None:
        if not self.labels:
            raise ValueError(f"detection at box {self.box} has no labels")
        x0, y0, x1, y1 = self.box
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"detection box {self.box} is empty (expected x0 < x1 and y0 < y1)")

    @property
    def label(self) -> str:
        """The best label."""
        return self.labels[0][0]

    @property
    def score(self) -> float:
        """The score of the best label."""
        return float(self.labels[0][1])


@dataclass(frozen=True, eq=False)
class FrameDetections:
    """The detections of one frame and the relations a backend predicts among them.

    ``relations`` holds ``(i, predicate, j, score)``: detection ``i`` (subject)
    stands in ``predicate`` to detection ``j`` (object), indices into
    ``detections``. Backends without a relation head leave it empty.
    ``rejected`` counts, by reason, what the backend itself dropped (for
    ``report.json``'s ``detections_rejected``; ``scannet-labels`` drops label
    ids that ``labels.tsv`` does not name as ``"unknown_label"``).
    """

    frame_index: int
    detections: tuple[Detection, ...]
    relations: tuple[tuple[int, str, int, float], ...] = ()
    rejected: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.detections)
        for i, predicate, j, _score in self.relations:
            if not (0 <= i < n and 0 <= j < n) or i == j:
                raise ValueError(
                    f"frame {self.frame_index} relation ({i}, {predicate!r}, {j}) does not join two of its {n} detections"
                )
