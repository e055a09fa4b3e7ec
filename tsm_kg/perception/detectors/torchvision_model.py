"""``torch-rcnn``: a two-stage detector of the Faster R-CNN family in plain torch, loaded from files.

Why not torchvision. torchvision's wheels on PyPI are built against one
torch release each; beside this project's pinned ``torch==2.13.0`` (CPU)
``import torchvision`` fails (``operator torchvision::nms does not exist``),
and no torchvision build for that torch exists. So this module implements
the Faster R-CNN recipe itself, in plain torch, and loads its weights from
a file of its own documented format. Nothing is downloaded.

The model (:class:`TwoStageDetector`), as in Faster R-CNN:

1. a convolutional backbone: ``len(channels)`` stages, each a stride-2 3x3
   convolution and a 3x3 convolution with ReLUs, to one feature map of stride
   ``2 ** len(channels)``;
2. a region proposal network: a 3x3 convolution, then per feature cell and
   anchor (``anchor_sizes`` x ``aspect_ratios``) an objectness logit and four
   box deltas; the best ``rpn_pre_nms`` proposals go through NMS
   (``rpn_nms_iou``) and ``rpn_post_nms`` remain;
3. RoI Align (bilinear sampling, ``sampling_ratio`` points per bin and axis,
   written with ``grid_sample``) to ``roi_size x roi_size`` features;
4. a box head: two fully connected layers of ``head_dim``, then class logits
   (``num_classes`` with background at 0) and per-class box deltas
   (weights 10, 10, 5, 5);
5. each region becomes one detection: its most probable foreground class
   (kept when that probability reaches ``score_threshold``) with that
   class's box, and its top-k labels from the region's class distribution;
   NMS per class (``box_nms_iou``), at most ``max_detections`` boxes.

Box deltas follow R-CNN: ``x = xa + dx * wa``, ``w = wa * exp(dw)``.

Files
-----
weights : a ``torch.save`` file holding a dict
    ``{"format": "tsm-kg-rcnn", "version": 1, "config": {...}, "state_dict": {...}}``;
    ``config`` holds the keys of :data:`DEFAULT_CONFIG` (missing ones take
    the defaults) and ``state_dict`` the tensors of
    :class:`TwoStageDetector`. :func:`save_detector` writes one. It is read
    with ``torch.load(..., weights_only=True)``: no code runs on load.
class names : text, one class a line, UTF-8
    Line ``i`` (from 1) names class ``i``; class 0 is background and is not
    listed, so the file has ``num_classes - 1`` lines.

Examples
--------
>>> import torch, tempfile, os
>>> torch.manual_seed(0) and None
>>> model = TwoStageDetector({"num_classes": 3, "channels": [4, 8], "head_dim": 16})
>>> folder = tempfile.mkdtemp()
>>> save_detector(model, os.path.join(folder, "w.pt"))
>>> with open(os.path.join(folder, "classes.txt"), "w") as f:
...     _ = f.write("chair\\ntable\\n")
>>> det = TorchRcnnDetector(os.path.join(folder, "w.pt"), os.path.join(folder, "classes.txt"))
>>> det.class_names
['__background__', 'chair', 'table']
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.boxes import nms
from tsm_kg.errors import ModelError
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.detectors.base import register

__all__ = ["DEFAULT_CONFIG", "TwoStageDetector", "TorchRcnnDetector", "save_detector", "load_detector", "FORMAT"]

FORMAT = "tsm-kg-rcnn"

#: Model and inference settings; a weights file's ``config`` overrides them.
DEFAULT_CONFIG: dict[str, Any] = {
    "num_classes": 2,
    "channels": [32, 64, 128, 256],
    "anchor_sizes": [32, 64, 128, 256],
    "aspect_ratios": [0.5, 1.0, 2.0],
    "rpn_pre_nms": 600,
    "rpn_post_nms": 100,
    "rpn_nms_iou": 0.7,
    "roi_size": 7,
    "sampling_ratio": 2,
    "head_dim": 256,
    "score_threshold": 0.05,
    "box_nms_iou": 0.5,
    "max_detections": 100,
    "min_box": 1.0,
    "min_size": 480,
    "max_size": 800,
    "mean": [0.485, 0.456, 0.406],
    "std": [0.229, 0.224, 0.225],
}

_BBOX_CLIP = math.log(1000.0 / 16)
_HEAD_WEIGHTS = (10.0, 10.0, 5.0, 5.0)


def _torch():
    try:
        import torch
    except ImportError as exc:  # pragma: no cover - torch is a perception dependency
        raise ModelError(f"the torch-rcnn detector needs torch: {exc}") from exc
    return torch


def decode(deltas, anchors, weights=(1.0, 1.0, 1.0, 1.0)):
    """Boxes (N, 4) from R-CNN deltas (N, 4) relative to reference boxes (N, 4)."""
    torch = _torch()
    wa = anchors[:, 2] - anchors[:, 0]
    ha = anchors[:, 3] - anchors[:, 1]
    xa = anchors[:, 0] + 0.5 * wa
    ya = anchors[:, 1] + 0.5 * ha
    dx, dy, dw, dh = (deltas[:, k] / weights[k] for k in range(4))
    dw, dh = dw.clamp(max=_BBOX_CLIP), dh.clamp(max=_BBOX_CLIP)
    x, y = xa + dx * wa, ya + dy * ha
    w, h = wa * torch.exp(dw), ha * torch.exp(dh)
    return torch.stack([x - 0.5 * w, y - 0.5 * h, x + 0.5 * w, y + 0.5 * h], dim=1)


def roi_align(features, rois, size: int, scale: float, sampling_ratio: int):
    """RoI Align: (R, C, size, size) bilinear averages of ``features`` (1, C, H, W) over ``rois`` (R, 4) image px.

    Each of the ``size x size`` bins averages ``sampling_ratio**2`` bilinear
    samples at regularly spaced points, as in Mask R-CNN's RoI Align.
    """
    torch = _torch()
    F = torch.nn.functional
    _, C, H, W = features.shape
    R = rois.shape[0]
    if R == 0:
        return features.new_zeros((0, C, size, size))
    n = size * sampling_ratio
    steps = (torch.arange(n, dtype=features.dtype) + 0.5) / n  # sample positions in [0, 1] of the RoI
    x0, y0, x1, y1 = (rois[:, k] * scale for k in range(4))
    xs = x0[:, None] + (x1 - x0)[:, None] * steps[None]  # (R, n) feature-map x of the samples
    ys = y0[:, None] + (y1 - y0)[:, None] * steps[None]
    # grid_sample with align_corners=False puts pixel i's centre at (2i + 1) / W - 1, i.e. x = i + 0.5.
    gx = (2 * xs / W - 1)[:, None, :].expand(R, n, n)
    gy = (2 * ys / H - 1)[:, :, None].expand(R, n, n)
    grid = torch.stack([gx, gy], dim=-1).reshape(1, R * n, n, 2)
    sampled = F.grid_sample(features, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    sampled = sampled.reshape(C, R, n, n).permute(1, 0, 2, 3)
    return F.avg_pool2d(sampled, sampling_ratio)


def _module_class():
    torch = _torch()
    nn = torch.nn

    class _TwoStage(nn.Module):
        def __init__(self, config: dict[str, Any]) -> None:
            super().__init__()
            cfg = dict(DEFAULT_CONFIG)
            unknown = set(config) - set(DEFAULT_CONFIG)
            if unknown:
                raise ModelError(f"torch-rcnn config has unknown keys {sorted(unknown)}")
            cfg.update(config)
            self.config = cfg
            layers: list[nn.Module] = []
            c_in = 3
            for c in cfg["channels"]:
                layers += [nn.Conv2d(c_in, c, 3, 2, 1), nn.ReLU(), nn.Conv2d(c, c, 3, 1, 1), nn.ReLU()]
                c_in = c
            self.backbone = nn.Sequential(*layers)
            self.stride = 2 ** len(cfg["channels"])
            a = len(cfg["anchor_sizes"]) * len(cfg["aspect_ratios"])
            self.rpn_conv = nn.Conv2d(c_in, c_in, 3, 1, 1)
            self.rpn_cls = nn.Conv2d(c_in, a, 1)
            self.rpn_box = nn.Conv2d(c_in, 4 * a, 1)
            s = cfg["roi_size"]
            self.fc6 = nn.Linear(c_in * s * s, cfg["head_dim"])
            self.fc7 = nn.Linear(cfg["head_dim"], cfg["head_dim"])
            self.cls_score = nn.Linear(cfg["head_dim"], cfg["num_classes"])
            self.bbox_pred = nn.Linear(cfg["head_dim"], 4 * cfg["num_classes"])

        def anchors(self, fh: int, fw: int):
            """Anchors (fh * fw * A, 4) in image pixels, cell-major, then size, then ratio."""
            base = []
            for size in self.config["anchor_sizes"]:
                for ratio in self.config["aspect_ratios"]:
                    h = size * math.sqrt(ratio)
                    w = size / math.sqrt(ratio)
                    base.append([-w / 2, -h / 2, w / 2, h / 2])
            base_t = torch.tensor(base, dtype=torch.float32)
            cy, cx = torch.meshgrid(
                (torch.arange(fh, dtype=torch.float32) + 0.5) * self.stride,
                (torch.arange(fw, dtype=torch.float32) + 0.5) * self.stride,
                indexing="ij",
            )
            centres = torch.stack([cx, cy, cx, cy], dim=-1).reshape(-1, 1, 4)
            return (centres + base_t[None]).reshape(-1, 4)

        def forward(self, image):
            """``image`` (3, H, W) normalised -> boxes (N, 4), class ids (N,), class probabilities (N, num_classes)."""
            cfg = self.config
            H, W = image.shape[-2:]
            feat = self.backbone(image[None])
            fh, fw = feat.shape[-2:]
            t = torch.relu(self.rpn_conv(feat))
            objectness = self.rpn_cls(t).permute(0, 2, 3, 1).reshape(-1)
            deltas = self.rpn_box(t).permute(0, 2, 3, 1).reshape(-1, 4)
            anchors = self.anchors(fh, fw)
            top = torch.topk(objectness, min(cfg["rpn_pre_nms"], objectness.numel())).indices
            props = _clip(decode(deltas[top], anchors[top]), W, H)
            scores = objectness[top]
            big = ((props[:, 2] - props[:, 0]) >= cfg["min_box"]) & ((props[:, 3] - props[:, 1]) >= cfg["min_box"])
            props, scores = props[big], scores[big]
            keep = nms(props, scores, cfg["rpn_nms_iou"])[: cfg["rpn_post_nms"]]
            props = props[keep]
            pooled = roi_align(feat, props, cfg["roi_size"], 1.0 / self.stride, cfg["sampling_ratio"])
            x = torch.relu(self.fc7(torch.relu(self.fc6(pooled.flatten(1)))))
            probs = torch.softmax(self.cls_score(x), dim=1)
            box_deltas = self.bbox_pred(x).reshape(-1, cfg["num_classes"], 4)
            # One detection per region: its most probable foreground class, that class's box, and the
            # region's class distribution (so the top-k labels are best first and agree with the box).
            fg = probs[:, 1:]
            best, cls = fg.max(dim=1)
            cls = cls + 1
            boxes = _clip(decode(box_deltas[torch.arange(len(cls)), cls], props, _HEAD_WEIGHTS), W, H)
            ok = (best >= cfg["score_threshold"]) & ((boxes[:, 2] - boxes[:, 0]) >= cfg["min_box"])
            ok &= (boxes[:, 3] - boxes[:, 1]) >= cfg["min_box"]
            boxes, cls, probs, best = boxes[ok], cls[ok], probs[ok], best[ok]
            keep = []
            for c in torch.unique(cls).tolist():
                idx = torch.nonzero(cls == c).reshape(-1)
                keep.append(idx[nms(boxes[idx], best[idx], cfg["box_nms_iou"])])
            if not keep:
                return torch.zeros((0, 4)), torch.zeros(0, dtype=torch.long), torch.zeros((0, cfg["num_classes"]))
            keep_t = torch.cat(keep)
            order = keep_t[torch.argsort(best[keep_t], descending=True, stable=True)][: cfg["max_detections"]]
            return boxes[order], cls[order], probs[order]

    return _TwoStage


def _clip(boxes, W: int, H: int):
    return _torch().stack(
        [boxes[:, 0].clamp(0, W), boxes[:, 1].clamp(0, H), boxes[:, 2].clamp(0, W), boxes[:, 3].clamp(0, H)], dim=1
    )


def TwoStageDetector(config: dict[str, Any] | None = None):  # noqa: N802 - a factory that reads like the class
    """A new :class:`torch.nn.Module` of the two-stage detector with ``config`` (see :data:`DEFAULT_CONFIG`)."""
    return _module_class()(dict(config or {}))


def save_detector(model: Any, path: str | os.PathLike[str]) -> None:
    """Write ``model``'s config and weights in the ``tsm-kg-rcnn`` format (atomically)."""
    torch = _torch()
    from tsm_kg.io.atomic import atomic_open

    doc = {"format": FORMAT, "version": 1, "config": dict(model.config), "state_dict": model.state_dict()}
    with atomic_open(path, "wb") as handle:
        torch.save(doc, handle)


def load_detector(path: str | os.PathLike[str]):
    """Read a ``tsm-kg-rcnn`` weights file into a model in eval mode.

    Raises
    ------
    ModelError
        If the file is missing, not a torch file, not of this format, or its
        tensors do not fit the model its config describes.
    """
    torch = _torch()
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"detector weights {path} do not exist")
    try:
        doc = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many kinds for a bad file
        raise ModelError(f"detector weights {path} cannot be read as a torch file: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ModelError(f"detector weights {path} are not a {FORMAT!r} file (see tsm_kg.perception.detectors.torchvision_model)")
    if not isinstance(doc.get("config"), dict) or not isinstance(doc.get("state_dict"), dict):
        raise ModelError(f"detector weights {path} lack 'config' or 'state_dict'")
    model = TwoStageDetector(doc["config"])
    try:
        model.load_state_dict(doc["state_dict"], strict=True)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()
        raise ModelError(f"detector weights {path} do not fit their config: {' '.join(first[:3])}") from None
    return model.eval()


def read_class_names(path: str | os.PathLike[str]) -> list[str]:
    """Class names, one a line (blank lines at the end ignored); raises :class:`ModelError` if missing or empty."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ModelError(f"class names file {path} cannot be read: {exc.strerror or exc}") from None
    while lines and not lines[-1].strip():
        lines.pop()
    names = [ln.strip() for ln in lines]
    if not names or any(not n for n in names):
        raise ModelError(f"class names file {path} must list one non-empty class name a line")
    return names


@register("torch-rcnn")
class TorchRcnnDetector:
    """The two-stage detector behind the :class:`~tsm_kg.perception.detectors.base.Detector` interface.

    Parameters
    ----------
    weights : path
        A ``tsm-kg-rcnn`` weights file.
    classes : path
        Class names, one a line, for classes 1..num_classes-1.
    top_k : int
        Labels kept per detection (its own class first, then the next most
        probable foreground classes of its region).
    threads : int, optional
        torch intra-op threads (default: leave torch's setting).
    """

    name = "torch-rcnn"

    def __init__(self, weights: str | os.PathLike[str], classes: str | os.PathLike[str], top_k: int = 5,
                 threads: int | None = None) -> None:  # fmt: skip
        torch = _torch()
        if threads:
            torch.set_num_threads(int(threads))
        self.model = load_detector(weights)
        names = read_class_names(classes)
        n = self.model.config["num_classes"]
        if len(names) != n - 1:
            raise ModelError(
                f"class names file {classes} lists {len(names)} classes but the weights {weights} have "
                f"{n - 1} (num_classes {n} counts the background)"
            )
        self.class_names = ["__background__", *names]
        self.top_k = int(top_k)

    def _input(self, color: np.ndarray):
        torch = _torch()
        cfg = self.model.config
        H, W = color.shape[:2]
        scale = cfg["min_size"] / min(H, W)
        if max(H, W) * scale > cfg["max_size"]:
            scale = cfg["max_size"] / max(H, W)
        x = torch.from_numpy(np.ascontiguousarray(color)).permute(2, 0, 1).float() / 255.0
        if abs(scale - 1.0) > 1e-6:
            x = torch.nn.functional.interpolate(x[None], scale_factor=scale, mode="bilinear", align_corners=False,
                                                recompute_scale_factor=False)[0]  # fmt: skip
        mean = torch.tensor(cfg["mean"]).reshape(3, 1, 1)
        std = torch.tensor(cfg["std"]).reshape(3, 1, 1)
        return (x - mean) / std, (W / x.shape[-1], H / x.shape[-2])

    def detect(self, frame: Any) -> FrameDetections:
        """Detections of one frame: boxes in colour pixels, top-k foreground labels best first, no masks."""
        torch = _torch()
        x, (sx, sy) = self._input(frame.color)
        with torch.inference_mode():
            boxes, cls, probs = self.model(x)
        out = []
        for box, c, pr in zip(boxes.tolist(), cls.tolist(), probs.numpy()):
            x0, y0, x1, y1 = box[0] * sx, box[1] * sy, box[2] * sx, box[3] * sy
            if not (x1 > x0 and y1 > y0):
                continue
            ranked = [c] + [k for k in np.argsort(-pr, kind="stable").tolist() if k not in (0, c)]
            labels = tuple((self.class_names[k], float(pr[k])) for k in ranked[: self.top_k])
            out.append(Detection((x0, y0, x1, y1), labels))
        return FrameDetections(frame.index, tuple(out))
