"""A simple detection-noise model (bench use only): ``scannet-labels`` with misses, confusions and sloppy masks.

Importing this module registers the detector backend ``noisy-scannet-labels``. It takes the
ScanNet annotations as ``scannet-labels`` does and, per frame and per detection (seeded by the
sequence, the frame and the instance, so runs repeat):

* ``drop``: the detection is missed;
* ``relabel``: it comes out as another label of the sequence (a confusion), with a low score
  (0.3-0.6) and its true label second at what is left of 1;
* ``erode``: its mask loses a one-pixel rim (a sloppy outline, the box shrinks with it);
* otherwise its score is drawn from 0.6-1.0 (a real detector is rarely sure).

It runs in the build's own process only (``jobs=1``: a spawned worker would not have imported this
module). The perception engineer's noise model (issue 10) is meant to replace it; until it lands, the
living-map figures "with noisy detections" use this one, and say so.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from typing import Any

import numpy as np

from tsm_kg.perception.detection import FrameDetections
from tsm_kg.perception.detectors.base import register
from tsm_kg.perception.detectors.scannet_labels import ScanNetLabelDetector

STRUCTURE = {"wall", "floor", "ceiling"}


@register("noisy-scannet-labels")
class NoisyLabels:
    """``scannet-labels`` through the noise above."""

    name = "noisy-scannet-labels"

    def __init__(self, drop: float = 0.15, relabel: float = 0.05, erode: float = 0.3, seed: int = 0) -> None:
        self.inner = ScanNetLabelDetector()
        self.drop, self.relabel, self.erode, self.seed = float(drop), float(relabel), float(erode), int(seed)
        self.sequence = ""
        self.names: list[str] = []

    def prepare(self, sequence: Any) -> None:
        self.inner.prepare(sequence)
        self.sequence = str(getattr(sequence, "path", ""))
        self.names = sorted({v for v in (self.inner.label_names or {}).values() if v not in STRUCTURE})

    def _rng(self, frame_index: int, instance: int | None) -> np.random.Generator:
        key = f"{self.seed}|{self.sequence}|{frame_index}|{instance}".encode()
        return np.random.default_rng(int.from_bytes(hashlib.sha256(key).digest()[:8], "little"))

    def detect(self, frame: Any) -> FrameDetections:
        import cv2

        out = []
        for d in self.inner.detect(frame).detections:
            if d.label in STRUCTURE:
                out.append(d)
                continue
            rng = self._rng(frame.index, d.instance)
            r = rng.random()
            if r < self.drop:
                continue
            if r < self.drop + self.relabel and len(self.names) > 1:
                wrong = str(rng.choice([n for n in self.names if n != d.label]))
                score = float(rng.uniform(0.3, 0.6))
                labels = ((wrong, score), (d.label, round(1.0 - score, 6)))
            else:
                labels = ((d.label, float(rng.uniform(0.6, 1.0))),)
            mask = d.mask
            if mask is not None and rng.random() < self.erode:
                eroded = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
                if eroded.any():
                    mask = eroded
            if mask is not None:
                ys, xs = np.nonzero(mask)
                box = (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
            else:
                box = d.box
            out.append(replace(d, box=box, labels=labels, mask=mask))
        return FrameDetections(frame.index, tuple(out))
