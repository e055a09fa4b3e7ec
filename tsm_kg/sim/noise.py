"""A detection-noise model: what a real detector would have given instead of the simulator's exact masks.

The renderer writes exact ``label-filt``/``instance-filt`` images; with
``detector: scannet-labels`` they act as a perfect detector. A real one
misses objects, confuses classes, draws masks too small or too large,
splits an object in two, fires on nothing, gives instance ids that mean
nothing from one frame to the next, and sees the people and pets that walk
through. :func:`add_detection_noise` copies a ScanNet-layout sequence with
noisy label and instance images, one noise kind at a time or all together
(:class:`DetectionNoise`), so that the perception pipeline can be measured
on what a real detector gives.

Noise kinds and their default rates (per furniture instance and frame
unless said otherwise; the draws are independent and seeded):

``missed`` (0.15)
    the instance vanishes from both images (label and instance 0);
``relabel`` (0.10)
    its label becomes a confusable class (:data:`CONFUSABLE`: a chair an
    armchair or a stool, a table a desk or a coffee table, ...);
``morph`` (0.10)
    its mask is eroded or dilated by 1-4 pixels (dilation paints over
    whatever lies around it);
``split`` (0.05)
    its mask is cut in two across its longer side; one half gets a new id;
``spurious`` (2-4 per frame)
    blobs (ellipses of 3-12% of the image width) with a label drawn from
    the sequence's furniture classes, painted anywhere;
``permute`` (every frame)
    the frame's instance ids are replaced by random distinct ids in
    1..65535, so an id never names the same object twice;
``walker`` (one crossing per sequence)
    a person (1.7 m by 0.45 m) walks across the view at 1.5-2.5 m for a third
    of the frames, with a dog at her feet; both are painted into colour,
    depth, label and instance images wherever they stand in front of the
    scene, labelled ``person`` and ``dog``.

Structure (wall, floor, ceiling: label ids 1-3 of the simulator) is left
as it is. ``labels.tsv`` gains the names the noise can give. Colour and
depth files the noise does not touch are hard links to the source's (a
copy where links are not possible). ``noise.json`` records the model and
what it did, per kind.

Examples
--------
>>> DetectionNoise.only("split").split, DetectionNoise.only("split").missed
(0.05, 0.0)
>>> DetectionNoise.none().active()
()
"""

from __future__ import annotations

import json
import os
import shutil
from collections import Counter
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from tsm_kg.io.atomic import atomic_dir

__all__ = ["DetectionNoise", "CONFUSABLE", "NOISE_KINDS", "add_detection_noise", "noisy_exploration"]

#: The noise kinds, in the order the benches report them.
NOISE_KINDS = ("missed", "relabel", "morph", "split", "spurious", "permute", "walker")

#: Classes a detector confuses a class with (written for the simulator's furniture labels).
CONFUSABLE: dict[str, tuple[str, ...]] = {
    "chair": ("armchair", "stool"), "armchair": ("chair", "sofa"), "sofa": ("armchair", "bench"),
    "bench": ("sofa", "table"), "table": ("desk", "coffee_table"), "coffee_table": ("table",), "desk": ("table",),
    "cabinet": ("kitchen_cabinet", "dresser"), "kitchen_cabinet": ("cabinet", "counter"),
    "dresser": ("cabinet", "nightstand"), "nightstand": ("dresser", "cabinet"), "wardrobe": ("cabinet", "dresser"),
    "bookshelf": ("shelf", "cabinet"), "shelf": ("bookshelf",), "tv": ("monitor",), "tv_stand": ("cabinet", "table"),
    "laptop": ("book", "monitor"), "book": ("laptop",), "cup": ("bowl", "vase"), "bowl": ("cup",),
    "vase": ("cup", "plant"), "plant": ("vase", "lamp"), "lamp": ("plant",), "pillow": ("cushion",),
    "bed": ("sofa",), "refrigerator": ("wardrobe", "oven"), "oven": ("microwave", "cabinet"),
    "microwave": ("oven",), "sink": ("counter",), "counter": ("kitchen_cabinet", "table"), "trash_can": ("bin",),
}  # fmt: skip

_STRUCTURE = (1, 2, 3)


@dataclass(frozen=True)
class DetectionNoise:
    """Rates of each noise kind (see the module notes); :meth:`only` and :meth:`none` make one-kind models."""

    missed: float = 0.15
    relabel: float = 0.10
    morph: float = 0.10
    split: float = 0.05
    spurious: tuple[int, int] = (2, 4)
    permute: bool = True
    walker: bool = True

    def __post_init__(self) -> None:
        for name in ("missed", "relabel", "morph", "split"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"noise rate {name} must lie in [0, 1], got {getattr(self, name)}")
        if self.missed + self.relabel + self.morph + self.split > 1.0:
            raise ValueError("noise rates missed + relabel + morph + split must not exceed 1")
        if not 0 <= self.spurious[0] <= self.spurious[1]:
            raise ValueError(f"spurious blobs per frame must be a range 0 <= low <= high, got {self.spurious}")

    @classmethod
    def none(cls) -> DetectionNoise:
        """No noise at all (the exact masks, copied)."""
        return cls(0.0, 0.0, 0.0, 0.0, (0, 0), False, False)

    @classmethod
    def only(cls, kind: str) -> DetectionNoise:
        """One noise kind at its default rate, the others off."""
        if kind not in NOISE_KINDS:
            raise ValueError(f"noise kind must be one of {', '.join(NOISE_KINDS)}, got {kind!r}")
        full, off = cls(), cls.none()
        name = "permute" if kind == "permute" else kind
        return replace(off, **{name: getattr(full, name)})

    def active(self) -> tuple[str, ...]:
        """The kinds this model applies."""
        on = {"missed": self.missed > 0, "relabel": self.relabel > 0, "morph": self.morph > 0, "split": self.split > 0,
              "spurious": self.spurious[1] > 0, "permute": self.permute, "walker": self.walker}  # fmt: skip
        return tuple(k for k in NOISE_KINDS if on[k])


def _link_or_copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _morph(mask: np.ndarray, radius: int, grow: bool) -> np.ndarray:
    import cv2

    kernel = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
    op = cv2.dilate if grow else cv2.erode
    return op(mask.astype(np.uint8), kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)


def _ellipse(shape: tuple[int, int], cx: float, cy: float, rx: float, ry: float) -> np.ndarray:
    H, W = shape
    yy, xx = np.mgrid[0:H, 0:W]
    return ((xx - cx) / max(rx, 0.5)) ** 2 + ((yy - cy) / max(ry, 0.5)) ** 2 <= 1.0


def _walker_masks(shape: tuple[int, int], fx: float, t: float, depth_m: float) -> dict[str, np.ndarray]:
    """The person's and the dog's silhouettes at crossing phase ``t`` (0..1), ``depth_m`` from the camera."""
    H, W = shape
    width = 0.45 * fx / depth_m
    height = 1.7 * fx / depth_m
    cx = -width + t * (W + 2 * width)
    bottom = H - 1 + 0.3 * fx / depth_m  # the feet sit a little below the frame's bottom edge
    yy, xx = np.mgrid[0:H, 0:W]
    body = (np.abs(xx - cx) <= width / 2) & (yy >= bottom - height) & (yy <= bottom)
    head = _ellipse(shape, cx, bottom - height - 0.12 * fx / depth_m, 0.11 * fx / depth_m, 0.13 * fx / depth_m)
    dog_w, dog_h = 0.6 * fx / depth_m, 0.45 * fx / depth_m
    dx = cx + width / 2 + dog_w / 2 + 0.1 * fx / depth_m
    dog = (np.abs(xx - dx) <= dog_w / 2) & (yy >= bottom - dog_h) & (yy <= bottom)
    return {"person": body | head, "dog": dog}


def add_detection_noise(
    src: str | os.PathLike[str],
    out: str | os.PathLike[str],
    noise: DetectionNoise | None = None,
    *,
    seed: int = 0,
) -> dict:
    """Copy the ScanNet-layout sequence ``src`` to ``out`` with noisy label and instance images.

    ``out`` is written atomically (replaced when done). Returns the record
    written to ``out/noise.json``: the model and, per kind, how many times
    it struck.
    """
    import cv2

    from tsm_kg.io.images import decode_depth, decode_ids
    from tsm_kg.io.scannet import DEPTH_SCALE, read_labels_tsv, read_matrix4
    from tsm_kg.sim.appearance import palette

    noise = noise or DetectionNoise()
    src = Path(src)
    names = read_labels_tsv(src / "labels.tsv")
    by_name = {v: k for k, v in names.items()}
    extra = sorted({c for lab in names.values() for c in CONFUSABLE.get(lab, ())} | {"person", "dog"})
    for label in extra:
        if label not in by_name:
            by_name[label] = max(by_name.values(), default=0) + 1
    furniture_labels = sorted(k for k, v in names.items() if k not in _STRUCTURE)
    rng = np.random.default_rng(seed)
    frames = sorted(int(p.stem) for p in (src / "label-filt").glob("*.png"))
    Kc = read_matrix4(src / "intrinsic" / "intrinsic_color.txt")[:3, :3]
    n = len(frames)
    walk = (n // 3, n // 3 + max(3, n // 3)) if noise.walker and n else None
    walk_depth = float(rng.uniform(1.5, 2.5))
    struck: Counter = Counter()
    with atomic_dir(out) as tmp:
        for sub in ("intrinsic", "pose"):
            for f in sorted((src / sub).glob("*")):
                _link_or_copy(f, tmp / sub / f.name)
        for name in ("align.txt", "timestamps.txt", "render_truth.json"):
            if (src / name).is_file():
                _link_or_copy(src / name, tmp / name)
        rows = ["id\traw_category\tcategory"] + [f"{i}\t{nm}\t{nm}" for nm, i in sorted(by_name.items(), key=lambda kv: kv[1])]
        (tmp / "labels.tsv").write_text("\n".join(rows) + "\n", encoding="utf-8")
        for sub in ("label-filt", "instance-filt"):
            (tmp / sub).mkdir()
        for rank, i in enumerate(frames):
            labels = decode_ids((src / "label-filt" / f"{i}.png").read_bytes())
            inst = decode_ids((src / "instance-filt" / f"{i}.png").read_bytes())
            labels, inst = labels.copy(), inst.astype(np.int64)
            H, W = labels.shape
            next_id = int(inst.max()) + 1
            for k in np.unique(inst):
                mask = inst == k
                lab = int(np.bincount(labels[mask]).argmax()) if mask.any() else 0
                if k == 0 or lab in _STRUCTURE or lab == 0:
                    continue
                u = rng.uniform()
                if u < noise.missed:
                    labels[mask], inst[mask] = 0, 0
                    struck["missed"] += 1
                elif u < noise.missed + noise.relabel:
                    choices = CONFUSABLE.get(names.get(lab, ""), ())
                    if choices:
                        labels[mask] = by_name[choices[int(rng.integers(len(choices)))]]
                        struck["relabel"] += 1
                elif u < noise.missed + noise.relabel + noise.morph:
                    radius, grow = int(rng.integers(1, 5)), bool(rng.uniform() < 0.5)
                    new = _morph(mask, radius, grow)
                    if grow:
                        labels[new], inst[new] = lab, k
                    else:
                        gone = mask & ~new
                        labels[gone], inst[gone] = 0, 0
                    struck["morph"] += 1
                elif u < noise.missed + noise.relabel + noise.morph + noise.split:
                    rows_, cols_ = np.nonzero(mask)
                    if len(rows_) >= 2:
                        if cols_.max() - cols_.min() >= rows_.max() - rows_.min():
                            half = cols_ >= (cols_.min() + cols_.max()) / 2
                        else:
                            half = rows_ >= (rows_.min() + rows_.max()) / 2
                        inst[rows_[half], cols_[half]] = next_id
                        next_id += 1
                        struck["split"] += 1
            lo, hi = noise.spurious
            for _ in range(int(rng.integers(lo, hi + 1)) if hi > 0 and furniture_labels else 0):
                rx = rng.uniform(0.015, 0.06) * W
                blob = _ellipse((H, W), rng.uniform(0, W), rng.uniform(0, H), rx, rx * rng.uniform(0.5, 1.5))
                if blob.any():
                    labels[blob] = furniture_labels[int(rng.integers(len(furniture_labels)))]
                    inst[blob] = next_id
                    next_id += 1
                    struck["spurious"] += 1
            color_src, depth_src = src / "color" / f"{i}.jpg", src / "depth" / f"{i}.png"
            if walk is not None and walk[0] <= rank < walk[1]:
                depth = decode_depth(depth_src.read_bytes(), DEPTH_SCALE)
                color = cv2.cvtColor(cv2.imread(str(color_src)), cv2.COLOR_BGR2RGB)
                d_col = cv2.resize(depth, (W, H), interpolation=cv2.INTER_NEAREST)
                phase = (rank - walk[0]) / max(1, walk[1] - walk[0] - 1)
                for who, sil in _walker_masks((H, W), float(Kc[0, 0]), phase, walk_depth).items():
                    front = sil & ((d_col == 0) | (d_col > walk_depth))
                    if not front.any():
                        continue
                    labels[front], inst[front] = by_name[who], next_id
                    next_id += 1
                    shade = 0.85 + 0.15 * rng.uniform(size=(int(front.sum()), 1))
                    color[front] = np.clip(palette(who) * 255 * shade, 0, 255).astype(np.uint8)
                    small = cv2.resize(front.astype(np.uint8), (depth.shape[1], depth.shape[0]),
                                       interpolation=cv2.INTER_NEAREST).astype(bool)  # fmt: skip
                    depth[small] = walk_depth
                    struck["walker"] += 1
                (tmp / "color").mkdir(exist_ok=True)
                (tmp / "depth").mkdir(exist_ok=True)
                cv2.imwrite(str(tmp / "color" / f"{i}.jpg"), cv2.cvtColor(color, cv2.COLOR_RGB2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, 95])  # fmt: skip
                cv2.imwrite(str(tmp / "depth" / f"{i}.png"), np.clip(np.rint(depth * DEPTH_SCALE), 0, 65535).astype(np.uint16))
            else:
                _link_or_copy(color_src, tmp / "color" / f"{i}.jpg")
                if depth_src.is_file():
                    _link_or_copy(depth_src, tmp / "depth" / f"{i}.png")
            if noise.permute:
                ids = np.unique(inst[inst > 0])
                if len(ids):
                    new_ids = rng.choice(np.arange(1, 65536), size=len(ids), replace=False)
                    nz = inst > 0
                    inst[nz] = new_ids[np.searchsorted(ids, inst[nz])]
                struck["permute"] += 1
            cv2.imwrite(str(tmp / "label-filt" / f"{i}.png"), labels.astype(np.uint16))
            cv2.imwrite(str(tmp / "instance-filt" / f"{i}.png"), np.clip(inst, 0, 65535).astype(np.uint16))
        for f in sorted((src / "color").glob("*.jpg")):
            if int(f.stem) not in set(frames):
                _link_or_copy(f, tmp / "color" / f.name)
        record = {"source": str(src), "seed": seed, "model": asdict(noise), "active": list(noise.active()),
                  "frames": n, "struck": dict(sorted(struck.items())),
                  "walker": None if walk is None else {"frames": [frames[walk[0]], frames[min(walk[1], n) - 1]],
                                                       "depth": round(walk_depth, 3)}}  # fmt: skip
        (tmp / "noise.json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    return record


def noisy_exploration(src: str | os.PathLike[str], out: str | os.PathLike[str], noise: DetectionNoise | None = None,
                      *, seed: int = 0) -> dict:  # fmt: skip
    """:func:`add_detection_noise` on an exploration folder's ``video/``; its log and truth are linked as they are."""
    src, out = Path(src), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("trajectory.csv", "exploration_truth.json"):
        if (src / name).is_file():
            target = out / name
            if target.exists():
                target.unlink()
            _link_or_copy(src / name, target)
    return add_detection_noise(src / "video", out / "video", noise, seed=seed)
