"""A simple detection-noise model for ScanNet-layout sequences (bench and test use only).

``noisy_copy`` writes a copy of a sequence whose ``label-filt`` / ``instance-filt`` masks (what the
``scannet-labels`` detector reads) are corrupted per frame and per object instance:

* ``drop``: the instance is missed in that frame (its pixels go to 0 in both masks);
* ``relabel``: the instance gets another label of the sequence's ``labels.tsv`` (a wrong class);
* ``erode``: its mask loses a one-pixel rim (a sloppy outline).

Room structure (wall, floor, ceiling) is left alone: the pipeline ignores it anyway. Colour, depth and
poses are hard links (or copies) of the original files. The perception engineer's own noise model
(issue 10) is meant to replace this one; until it lands, the living-map figures "with noisy
detections" use this one, and say so.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

STRUCTURE = {"wall", "floor", "ceiling"}


def _link_tree(src: Path, dst: Path) -> None:
    dst.mkdir(parents=True, exist_ok=True)
    for item in src.iterdir():
        target = dst / item.name
        if item.is_dir():
            _link_tree(item, target)
        else:
            try:
                os.link(item, target)
            except OSError:
                shutil.copy2(item, target)


def noisy_copy(src: str | os.PathLike[str], dst: str | os.PathLike[str], *, drop: float = 0.15,
               relabel: float = 0.05, erode: float = 0.3, seed: int = 0) -> Path:
    """Copy the sequence ``src`` to ``dst`` with noisy label and instance masks; return ``dst``."""
    import cv2

    from tsm_kg.io.scannet import read_labels_tsv

    src, dst = Path(src), Path(dst)
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    for item in src.iterdir():
        if item.name in ("label-filt", "instance-filt"):
            continue
        if item.is_dir():
            _link_tree(item, dst / item.name)
        else:
            shutil.copy2(item, dst / item.name)
    names = read_labels_tsv(src / "labels.tsv")
    furniture = sorted(k for k, v in names.items() if v not in STRUCTURE)
    rng = np.random.default_rng(seed)
    (dst / "label-filt").mkdir()
    (dst / "instance-filt").mkdir()
    kernel = np.ones((3, 3), np.uint8)
    for path in sorted((src / "instance-filt").glob("*.png"), key=lambda p: int(p.stem)):
        inst = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        lab = cv2.imread(str(src / "label-filt" / path.name), cv2.IMREAD_UNCHANGED)
        out_inst, out_lab = inst.copy(), lab.copy()
        for k in np.unique(inst):
            if k == 0:
                continue
            mask = inst == k
            label = int(np.bincount(lab[mask]).argmax())
            if names.get(label) in STRUCTURE:
                continue
            r = rng.random()
            if r < drop:
                out_inst[mask] = 0
                out_lab[mask] = 0
                continue
            if r < drop + relabel and len(furniture) > 1:
                out_lab[mask] = rng.choice([f for f in furniture if f != label])
            if rng.random() < erode:
                rim = mask & ~cv2.erode(mask.astype(np.uint8), kernel).astype(bool)
                out_inst[rim] = 0
                out_lab[rim] = 0
        cv2.imwrite(str(dst / "instance-filt" / path.name), out_inst)
        cv2.imwrite(str(dst / "label-filt" / path.name), out_lab)
    return dst
