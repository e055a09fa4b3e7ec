"""``onnx``: a detector exported to ONNX, run on onnxruntime (CPU).

``detector: {name: onnx, model: model.onnx, classes: names.txt, layout: torchvision|yolo, ...}``

Output layouts
    ``torchvision``: outputs ``boxes`` (N, 4) ``x0, y0, x1, y1``, ``labels``
    (N,) class ids, ``scores`` (N,), optionally ``masks`` (N, 1, h, w)
    probabilities and ``probs`` (N, C) class distributions (for top-k
    labels); found by name, else by position in that order. Class 0 is the
    background (``label_offset`` 1): line ``k`` of ``classes`` names class
    ``k`` counted from 1, as torchvision's and torch-rcnn's class files do.

    ``yolo``: the YOLOv8 head ``[1, 4 + nc, N]`` (or ``[1, N, 4 + nc]``):
    box centre, width and height, then the ``nc`` class scores of each
    candidate. Candidates under ``score_threshold`` are dropped, the rest go
    through class-wise NMS (``iou_threshold``; a box suppresses only boxes
    of its own class), at most ``max_detections`` remain. Line ``k`` of
    ``classes`` (from 0) names class ``k``; an ultralytics export's own
    ``names`` metadata serves when no classes file is given.

Input
    The model's first input, rank 4 ``[1, 3, H, W]`` or rank 3 ``[3, H, W]``.
    Pixels are scaled by ``1 / 255``, then normalised ``(x - mean) / std``
    per channel in ``channels`` order (``rgb`` or ``bgr``). The image is
    resized by ``resize``: ``letterbox`` (keep the aspect, pad with grey 114
    to the input size, centred, as YOLO trains), ``stretch`` (to the input
    size), ``shorter`` (shorter side to ``min_size``, longer at most
    ``max_size``, torchvision's rule) or ``none``. Boxes and masks are
    mapped back to colour pixels.

Where each setting comes from: the config first, then the model's metadata
(``tsm_kg.<key>`` entries, which :func:`export_torch_rcnn` writes, or an
ultralytics export's ``imgsz`` and ``names``), then the layout's default:
``yolo`` letterboxes to the input's fixed size (``imgsz``, else 640) with
mean 0 and std 1; ``torchvision`` feeds the image as it is (a fixed input
size is stretched to), mean 0, std 1 (torchvision's exports normalise
inside the graph).

A model file that onnxruntime cannot load, an input of another rank, a
layout other than these two, or outputs of the wrong shape are a
:class:`~tsm_kg.errors.ModelError` naming the file.

Examples
--------
>>> boxes = np.array([[0, 0, 10, 10], [1, 0, 11, 10], [20, 20, 30, 30]], float)
>>> nms(boxes, np.array([0.9, 0.8, 0.7]), 0.5).tolist()
[0, 2]
>>> nms(boxes, np.array([0.9, 0.8, 0.7]), 0.5, classes=np.array([0, 1, 0])).tolist()
[0, 1, 2]
"""

from __future__ import annotations

import ast
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence
from typing import Any

import numpy as np

from tsm_kg.errors import ModelError
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.detectors.base import register

__all__ = ["OnnxDetector", "nms", "export_torch_rcnn", "match_outputs", "LAYOUTS", "RESIZES"]

LAYOUTS = ("torchvision", "yolo")
RESIZES = ("letterbox", "stretch", "shorter", "none")
_META = "tsm_kg."
_PAD = 114  # YOLO's letterbox grey


def nms(boxes: np.ndarray, scores: np.ndarray, iou: float, classes: np.ndarray | None = None) -> np.ndarray:
    """Greedy non-maximum suppression: indices kept, best score first.

    A box is dropped when its IoU with a kept, better box exceeds ``iou``;
    with ``classes``, only boxes of the same class suppress each other.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    order = np.argsort(-scores, kind="stable")
    area = np.clip(boxes[:, 2] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 1], 0, None)
    alive = np.ones(len(boxes), bool)
    keep = []
    for i in order:
        if not alive[i]:
            continue
        keep.append(int(i))
        iw = np.clip(np.minimum(boxes[i, 2], boxes[:, 2]) - np.maximum(boxes[i, 0], boxes[:, 0]), 0, None)
        ih = np.clip(np.minimum(boxes[i, 3], boxes[:, 3]) - np.maximum(boxes[i, 1], boxes[:, 1]), 0, None)
        inter = iw * ih
        overlap = inter / np.maximum(area[i] + area - inter, 1e-12)
        hit = overlap > iou
        if classes is not None:
            hit &= classes == classes[i]
        alive &= ~hit
    return np.asarray(keep, dtype=np.int64)


@dataclass(frozen=True)
class _Resize:
    """How a colour image became the model's input: ``input = (colour * scale) + pad``, per axis."""

    size: tuple[int, int]  # the input's (W, H)
    scale: tuple[float, float]
    pad: tuple[float, float]

    def to_colour(self, boxes: np.ndarray, colour_size: tuple[int, int]) -> np.ndarray:
        out = np.asarray(boxes, dtype=np.float64).reshape(-1, 4).copy()
        out[:, [0, 2]] = (out[:, [0, 2]] - self.pad[0]) / self.scale[0]
        out[:, [1, 3]] = (out[:, [1, 3]] - self.pad[1]) / self.scale[1]
        W, H = colour_size
        out[:, [0, 2]] = out[:, [0, 2]].clip(0, W)
        out[:, [1, 3]] = out[:, [1, 3]].clip(0, H)
        return out


def _parse_meta(value: str) -> Any:
    try:
        return json.loads(value)
    except json.JSONDecodeError:
        try:
            return ast.literal_eval(value)  # ultralytics writes Python literals ({0: 'person', ...})
        except (ValueError, SyntaxError):
            return value


def _read_names(path: str | os.PathLike[str]) -> list[str]:
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ModelError(f"class names file {p} cannot be read: {exc.strerror or exc}") from None
    while lines and not lines[-1].strip():
        lines.pop()
    names = [ln.strip() for ln in lines]
    if not names or any(not n for n in names):
        raise ModelError(f"class names file {p} must list one non-empty class name a line")
    return names


@register("onnx")
class OnnxDetector:
    """A detector in an ONNX file behind the :class:`~tsm_kg.perception.detectors.base.Detector` interface.

    Parameters
    ----------
    model : path
        The ``.onnx`` file.
    classes : path, optional
        Class names, one a line (see the module docstring for the numbering);
        optional where the model's metadata names its classes.
    layout : {"torchvision", "yolo"}, optional
        The output layout; default the model's ``tsm_kg.layout`` metadata, or
        ``yolo`` for an ultralytics export.
    resize : {"letterbox", "stretch", "shorter", "none"}, optional
    input_size : [W, H], optional
        The size to resize to where the model's input size is not fixed.
    min_size, max_size : int, optional
        For ``resize: shorter``.
    mean, std : three floats, optional
        Per-channel normalisation after scaling to [0, 1].
    channels : {"rgb", "bgr"}
    score_threshold, iou_threshold : float
        YOLO's candidate threshold and NMS overlap (ultralytics' defaults 0.25, 0.7);
        for ``torchvision`` only the score threshold applies (the graph has its own NMS).
    max_detections : int
    mask_threshold : float
        A mask probability at or above it is the object's.
    top_k : int
        Labels kept per detection, its own first.
    threads : int, optional
        onnxruntime intra-op threads.
    """

    name = "onnx"

    def __init__(
        self,
        model: str | os.PathLike[str],
        classes: str | os.PathLike[str] | None = None,
        layout: str | None = None,
        resize: str | None = None,
        input_size: list[int] | None = None,
        min_size: int | None = None,
        max_size: int | None = None,
        mean: list[float] | None = None,
        std: list[float] | None = None,
        channels: str = "rgb",
        score_threshold: float = 0.25,
        iou_threshold: float = 0.7,
        max_detections: int = 300,
        mask_threshold: float = 0.5,
        top_k: int = 5,
        threads: int | None = None,
    ) -> None:
        import onnxruntime as ort

        self.path = Path(model)
        options = ort.SessionOptions()
        if threads:
            options.intra_op_num_threads = int(threads)
        try:
            self.session = ort.InferenceSession(str(self.path), sess_options=options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # noqa: BLE001 - onnxruntime raises its own kinds, none of them shared
            raise ModelError(f"ONNX model {self.path} cannot be loaded: {' '.join(str(exc).split())}") from None
        meta = {k: _parse_meta(v) for k, v in self.session.get_modelmeta().custom_metadata_map.items()}
        ours = {k[len(_META):]: v for k, v in meta.items() if k.startswith(_META)}
        ultralytics = "imgsz" in meta and "names" in meta
        self.layout = layout or ours.get("layout") or ("yolo" if ultralytics else None)
        if self.layout not in LAYOUTS:
            raise ModelError(f"ONNX model {self.path}: unknown output layout {self.layout!r}; give layout: "
                             f"{' or '.join(LAYOUTS)}")  # fmt: skip
        inp = self.session.get_inputs()[0]
        self.input_name = inp.name
        self.rank = len(inp.shape)
        if self.rank not in (3, 4):
            raise ModelError(f"ONNX model {self.path}: input {inp.name!r} has rank {self.rank} (shape {inp.shape}); "
                             f"expected [1, 3, H, W] or [3, H, W]")  # fmt: skip
        chw = inp.shape[-3:]
        if isinstance(chw[0], int) and chw[0] != 3:
            raise ModelError(f"ONNX model {self.path}: input {inp.name!r} has {chw[0]} channels, expected 3")
        fixed = (chw[2], chw[1]) if all(isinstance(v, int) and v > 0 for v in chw[1:]) else None
        if fixed is None and input_size is None and "input_size" in ours:
            input_size = ours["input_size"]
        if fixed is None and input_size is None and ultralytics:
            imgsz = meta["imgsz"]
            input_size = [imgsz[1], imgsz[0]] if isinstance(imgsz, (list, tuple)) else [imgsz, imgsz]
        self.input_size = fixed or (tuple(int(v) for v in input_size) if input_size is not None else None)
        if self.layout == "yolo" and self.input_size is None:
            self.input_size = (640, 640)
        default_resize = ("letterbox" if self.layout == "yolo" else "stretch") if self.input_size else "none"
        self.resize = resize or ours.get("resize") or default_resize
        if self.resize not in RESIZES:
            raise ModelError(f"ONNX model {self.path}: resize {self.resize!r} is not one of {', '.join(RESIZES)}")
        if self.resize in ("letterbox", "stretch") and self.input_size is None:
            raise ModelError(f"ONNX model {self.path}: resize {self.resize!r} needs a fixed input size; give input_size")
        self.min_size = int(min_size or ours.get("min_size") or 800)
        self.max_size = int(max_size or ours.get("max_size") or 1333)
        self.mean = np.asarray(mean if mean is not None else ours.get("mean", [0.0, 0.0, 0.0]), np.float32)
        self.std = np.asarray(std if std is not None else ours.get("std", [1.0, 1.0, 1.0]), np.float32)
        if self.mean.shape != (3,) or self.std.shape != (3,) or not np.all(self.std > 0):
            raise ModelError(f"ONNX model {self.path}: mean and std must be three numbers, std positive")
        if channels not in ("rgb", "bgr"):
            raise ModelError(f"ONNX model {self.path}: channels must be 'rgb' or 'bgr', got {channels!r}")
        self.channels = channels
        self.score_threshold = float(score_threshold)
        self.iou_threshold = float(iou_threshold)
        self.max_detections = int(max_detections)
        self.mask_threshold = float(mask_threshold)
        self.top_k = int(top_k)
        self.label_offset = 1 if self.layout == "torchvision" else 0
        if classes is not None:
            self.class_names = _read_names(classes)
        elif isinstance(ours.get("classes"), list):
            self.class_names = [str(n) for n in ours["classes"]]
        elif ultralytics and isinstance(meta["names"], dict):
            names = meta["names"]
            self.class_names = [str(names[k]) for k in sorted(names)]
        else:
            raise ModelError(f"ONNX model {self.path} names no classes in its metadata; give classes: names.txt")
        self._outputs = [o.name for o in self.session.get_outputs()]

    # ------------------------------------------------------------------ input

    def preprocess(self, color: np.ndarray) -> tuple[np.ndarray, _Resize]:
        """The model input for an (H, W, 3) uint8 RGB image, and how it was resized."""
        from tsm_kg.io.images import cv2_module

        cv2 = cv2_module()
        H, W = color.shape[:2]
        img = color.astype(np.float32) / np.float32(255.0)
        if self.resize == "shorter":
            s = self.min_size / min(H, W)
            if max(H, W) * s > self.max_size:
                s = self.max_size / max(H, W)
            size = (int(math.floor(W * s)), int(math.floor(H * s)))
            scale, pad = (s, s), (0.0, 0.0)
        elif self.resize == "stretch":
            size = self.input_size
            scale, pad = (size[0] / W, size[1] / H), (0.0, 0.0)
        elif self.resize == "letterbox":
            size = self.input_size
            s = min(size[0] / W, size[1] / H)
            inner = (int(round(W * s)), int(round(H * s)))
            pad = ((size[0] - inner[0]) / 2.0, (size[1] - inner[1]) / 2.0)
            scale = (inner[0] / W, inner[1] / H)
        else:
            size, scale, pad = (W, H), (1.0, 1.0), (0.0, 0.0)
        if self.resize == "letterbox":
            canvas = np.full((size[1], size[0], 3), _PAD / 255.0, np.float32)
            inner_img = img if inner == (W, H) else cv2.resize(img, inner, interpolation=cv2.INTER_LINEAR)
            left, top = int(round(pad[0] - 0.1)), int(round(pad[1] - 0.1))  # ultralytics' rounding of the border
            canvas[top : top + inner[1], left : left + inner[0]] = inner_img
            img, pad = canvas, (float(left), float(top))
        elif size != (W, H):
            img = cv2.resize(img, size, interpolation=cv2.INTER_LINEAR)
        if self.channels == "bgr":
            img = img[:, :, ::-1]
        img = (img - self.mean) / self.std
        x = np.ascontiguousarray(img.transpose(2, 0, 1), dtype=np.float32)
        return (x[None] if self.rank == 4 else x), _Resize(size, scale, pad)

    # ------------------------------------------------------------------ output

    def _name(self, class_id: int) -> str:
        k = int(class_id) - self.label_offset
        if 0 <= k < len(self.class_names):
            return self.class_names[k]
        return f"class_{int(class_id)}"

    def detect(self, frame: Any) -> FrameDetections:
        """Detections of one frame, boxes (and masks) in colour pixels."""
        x, how = self.preprocess(frame.color)
        try:
            outputs = self.session.run(None, {self.input_name: x})
        except Exception as exc:  # noqa: BLE001
            raise ModelError(f"ONNX model {self.path} failed on frame {frame.index}: {' '.join(str(exc).split())}") from None
        H, W = frame.color.shape[:2]
        if self.layout == "yolo":
            dets = self._yolo(outputs, how, (W, H))
        else:
            dets = self._torchvision(outputs, how, (W, H))
        return FrameDetections(frame.index, tuple(dets))

    def _yolo(self, outputs: list[np.ndarray], how: _Resize, size: tuple[int, int]) -> list[Detection]:
        out = np.asarray(outputs[0])
        nc = len(self.class_names)
        if out.ndim == 3 and out.shape[0] == 1:
            out = out[0]
        if out.ndim != 2 or 4 + nc not in out.shape:
            raise ModelError(f"ONNX model {self.path}: YOLO output of shape {list(np.shape(outputs[0]))} is not "
                             f"[1, 4 + {nc}, N] for {nc} classes")  # fmt: skip
        pred = out.T if out.shape[0] == 4 + nc and (out.shape[1] != 4 + nc or out.shape[0] < out.shape[1]) else out
        cx, cy, w, h = pred[:, 0], pred[:, 1], pred[:, 2], pred[:, 3]
        scores = pred[:, 4:]
        best = scores.argmax(axis=1)
        conf = scores[np.arange(len(pred)), best]
        ok = conf >= self.score_threshold
        boxes = np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], axis=1)[ok]
        conf, best, scores = conf[ok], best[ok], scores[ok]
        keep = nms(boxes, conf, self.iou_threshold, classes=best)[: self.max_detections]
        boxes = how.to_colour(boxes[keep], size)
        dets = []
        for box, c, row in zip(boxes, best[keep], scores[keep]):
            if not (box[2] > box[0] and box[3] > box[1]):
                continue
            ranked = [int(c)] + [k for k in np.argsort(-row, kind="stable").tolist() if k != c]
            labels = tuple((self._name(k), float(row[k])) for k in ranked[: self.top_k])
            dets.append(Detection(tuple(float(v) for v in box), labels))
        return dets

    def _torchvision(self, outputs: list[np.ndarray], how: _Resize, size: tuple[int, int]) -> list[Detection]:
        named = dict(zip(self._outputs, outputs))
        lowered = [n.lower() for n in self._outputs]
        by_name = any(k in n for n in lowered for k in ("boxes", "labels", "scores"))

        def pick(key: str, position: int) -> np.ndarray | None:
            # torchvision's exports name their outputs; an unnamed graph gives them in this order
            for n, value in zip(lowered, outputs):
                if key in n:
                    return np.asarray(value)
            return np.asarray(outputs[position]) if not by_name and position < len(outputs) else None

        boxes, labels, scores = pick("boxes", 0), pick("labels", 1), pick("scores", 2)
        if boxes is None or labels is None or scores is None:
            raise ModelError(f"ONNX model {self.path}: outputs {self._outputs} lack boxes, labels or scores")
        masks, probs = pick("masks", 3), named.get("probs")
        n = len(scores.reshape(-1))
        if boxes.reshape(-1, 4).shape[0] != n or labels.reshape(-1).shape[0] != n:
            raise ModelError(f"ONNX model {self.path}: boxes {list(boxes.shape)}, labels {list(labels.shape)} and "
                             f"scores {list(scores.shape)} do not describe the same N detections")  # fmt: skip
        boxes, labels, scores = boxes.reshape(-1, 4), labels.reshape(-1).astype(np.int64), scores.reshape(-1)
        colour_boxes = how.to_colour(boxes, size)
        W, H = size
        dets = []
        for k in np.argsort(-scores, kind="stable")[: self.max_detections]:
            if scores[k] < self.score_threshold:
                continue
            box = colour_boxes[k]
            if not (box[2] > box[0] and box[3] > box[1]):
                continue
            c = int(labels[k])
            if probs is not None:
                row = np.asarray(probs[k], dtype=np.float64)
                ranked = [c] + [j for j in np.argsort(-row, kind="stable").tolist() if j not in (c, 0)]
                pairs = tuple((self._name(j), float(row[j])) for j in ranked[: self.top_k])
            else:
                pairs = ((self._name(c), float(scores[k])),)
            mask = None
            if masks is not None:
                mask = self._mask(np.asarray(masks[k]).reshape(masks.shape[-2:]), how, (W, H))
            dets.append(Detection(tuple(float(v) for v in box), pairs, mask))
        return dets

    def _mask(self, prob: np.ndarray, how: _Resize, size: tuple[int, int]) -> np.ndarray:
        """A mask at input resolution back at colour resolution, sampled at pixel centres."""
        W, H = size
        u = (np.arange(W) + 0.5) * how.scale[0] + how.pad[0]
        v = (np.arange(H) + 0.5) * how.scale[1] + how.pad[1]
        # a mask smaller than the input (a model's own mask resolution) is stretched over it
        sx, sy = prob.shape[1] / how.size[0], prob.shape[0] / how.size[1]
        cols = np.clip(np.floor(u * sx).astype(int), 0, prob.shape[1] - 1)
        rows = np.clip(np.floor(v * sy).astype(int), 0, prob.shape[0] - 1)
        return prob[rows[:, None], cols[None, :]] >= self.mask_threshold


# --------------------------------------------------------------------------- export of torch-rcnn


def export_torch_rcnn(
    weights: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    *,
    classes: str | os.PathLike[str] | None = None,
    example_size: tuple[int, int] = (640, 480),
    opset: int = 17,
) -> Path:
    """Export a ``torch-rcnn`` weights file (:mod:`.torchvision_model`) to ONNX in the torchvision layout.

    The graph takes one normalised image ``[3, H, W]`` (height and width
    free) and returns ``boxes``, ``labels``, ``scores`` and ``probs`` (the
    class distribution of each detection, for top-k labels). Its metadata
    holds what :class:`OnnxDetector` needs to prepare images as
    ``torch-rcnn`` does (``resize: shorter`` with the model's ``min_size``,
    ``max_size``, ``mean`` and ``std``) and, with ``classes``, the class names.

    The model's two NMS steps become ONNX ``NonMaxSuppression`` nodes (the
    class-wise one by offsetting each class's boxes apart, which is the same
    suppression). ``example_size`` (W, H) is the image traced; its feature
    map must hold at least ``rpn_pre_nms`` anchors (the default's does for
    the default config), as that count is fixed when traced.

    Raises
    ------
    ModelError
        The weights cannot be read, or the exported graph disagrees with
        the torch model on the example image by more than 1e-4.
    """
    import warnings

    import torch

    from tsm_kg.io.atomic import atomic_write
    from tsm_kg.perception.detectors import torchvision_model as rcnn

    model = rcnn.load_detector(weights)
    cfg = model.config
    names = rcnn.read_class_names(classes) if classes is not None else None
    W, H = example_size
    fh, fw = math.ceil(H / model.stride), math.ceil(W / model.stride)
    anchors = fh * fw * len(cfg["anchor_sizes"]) * len(cfg["aspect_ratios"])
    if anchors < cfg["rpn_pre_nms"]:
        raise ModelError(f"example size {W}x{H} gives {anchors} anchors, fewer than rpn_pre_nms {cfg['rpn_pre_nms']} "
                         f"of {weights}: trace a larger image")  # fmt: skip
    graph = _ExportedRcnn.make(model)
    x = torch.from_numpy(np.random.default_rng(0).standard_normal((3, H, W)).astype(np.float32))
    import io

    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the tracer's notes on data-dependent shapes, which NMS has by nature
        torch.onnx.export(graph, (x,), buf, dynamo=False, opset_version=opset, input_names=["image"],
                          output_names=["boxes", "labels", "scores", "probs"],
                          dynamic_axes={"image": {1: "height", 2: "width"}, "boxes": {0: "n"}, "labels": {0: "n"},
                                        "scores": {0: "n"}, "probs": {0: "n"}})  # fmt: skip
    import onnx

    proto = onnx.load_from_string(buf.getvalue())
    meta = {"layout": "torchvision", "resize": "shorter", "min_size": cfg["min_size"], "max_size": cfg["max_size"],
            "mean": list(cfg["mean"]), "std": list(cfg["std"]), "source": "torch-rcnn"}  # fmt: skip
    if names is not None:
        meta["classes"] = names
    for key, value in meta.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = _META + key, json.dumps(value)
    data = proto.SerializeToString()
    _check_export(model, data, x, Path(weights))
    out = Path(out_path)
    atomic_write(out, data)
    return out


def match_outputs(want: Sequence[np.ndarray], got: Sequence[np.ndarray], tol: float = 1e-4) -> np.ndarray | None:
    """Row ``k`` of ``got`` (boxes, labels, ..., probs) matching row ``k`` of ``want`` (boxes, labels, probs), or None.

    Detections whose scores differ by rounding (an untrained model gives many
    such) may come out in either order from the two runtimes; each wanted
    detection is paired with an unused one of the same label whose box and
    class distribution are within ``tol``, and the answer is the pairing.
    """
    boxes, labels, probs = (np.asarray(v) for v in want)
    g_boxes, g_labels, g_probs = np.asarray(got[0]), np.asarray(got[1]), np.asarray(got[-1])
    if g_boxes.shape != boxes.shape or g_probs.shape != probs.shape:
        return None
    used = np.zeros(len(g_boxes), bool)
    order = np.empty(len(boxes), np.int64)
    for i in range(len(boxes)):
        close = (~used) & (g_labels == labels[i])
        close &= np.abs(g_boxes - boxes[i]).max(axis=1, initial=0) <= tol
        close &= np.abs(g_probs - probs[i]).max(axis=1, initial=0) <= tol
        hits = np.flatnonzero(close)
        if hits.size == 0:
            return None
        order[i] = hits[0]
        used[hits[0]] = True
    return order


def _check_export(model: Any, data: bytes, x: Any, weights: Path) -> None:
    import onnxruntime as ort
    import torch

    with torch.inference_mode():
        want = [t.numpy() for t in model(x)]
    got = ort.InferenceSession(data, providers=["CPUExecutionProvider"]).run(None, {"image": x.numpy()})
    if match_outputs(want, got) is None:
        raise ModelError(f"the ONNX export of {weights} disagrees with the torch model on the example image "
                         f"(torch {len(want[0])} detections, onnxruntime {len(got[0])})")


class _ExportedRcnn:
    """The torch-rcnn forward pass rewritten in operations the ONNX exporter can trace."""

    @staticmethod
    def make(model: Any):
        import torch

        from tsm_kg.boxes import nms
        from tsm_kg.perception.detectors import torchvision_model as rcnn

        class Nms(torch.autograd.Function):
            """Greedy NMS that exports as ONNX NonMaxSuppression (same rule: suppress IoU > threshold)."""

            @staticmethod
            def forward(ctx, boxes, scores, iou):  # noqa: ARG004 - torch's signature
                return nms(boxes, scores, iou)

            @staticmethod
            def symbolic(g, boxes, scores, iou):
                zero = g.op("Constant", value_t=torch.tensor([0]))
                b = g.op("Unsqueeze", boxes, zero)
                s = g.op("Unsqueeze", g.op("Unsqueeze", scores, zero), zero)
                limit = g.op("Constant", value_t=torch.tensor([1 << 30], dtype=torch.int64))
                threshold = g.op("Constant", value_t=torch.tensor([iou], dtype=torch.float32))
                selected = g.op("NonMaxSuppression", b, s, limit, threshold)
                return g.op("Gather", selected, g.op("Constant", value_t=torch.tensor(2)), axis_i=1)

        class Exported(torch.nn.Module):
            def __init__(self, m) -> None:
                super().__init__()
                self.m = m

            def forward(self, image):
                m, cfg = self.m, self.m.config
                H, W = image.shape[-2:]
                feat = m.backbone(image[None])
                fh, fw = feat.shape[-2:]
                t = torch.relu(m.rpn_conv(feat))
                objectness = m.rpn_cls(t).permute(0, 2, 3, 1).reshape(-1)
                deltas = m.rpn_box(t).permute(0, 2, 3, 1).reshape(-1, 4)
                anchors = m.anchors(fh, fw)
                top = torch.topk(objectness, min(cfg["rpn_pre_nms"], objectness.numel())).indices
                props = rcnn._clip(rcnn.decode(deltas[top], anchors[top]), W, H)
                scores = objectness[top]
                big = ((props[:, 2] - props[:, 0]) >= cfg["min_box"]) & ((props[:, 3] - props[:, 1]) >= cfg["min_box"])
                props, scores = props[big], scores[big]
                props = props[Nms.apply(props, scores, float(cfg["rpn_nms_iou"]))[: cfg["rpn_post_nms"]]]
                pooled = rcnn.roi_align(feat, props, cfg["roi_size"], 1.0 / m.stride, cfg["sampling_ratio"])
                x = torch.relu(m.fc7(torch.relu(m.fc6(pooled.flatten(1)))))
                probs = torch.softmax(m.cls_score(x), dim=1)
                box_deltas = m.bbox_pred(x).reshape(-1, cfg["num_classes"], 4)
                best, cls = probs[:, 1:].max(dim=1)
                cls = cls + 1
                own = box_deltas.gather(1, cls.reshape(-1, 1, 1).expand(-1, 1, 4)).reshape(-1, 4)
                boxes = rcnn._clip(rcnn.decode(own, props, rcnn._HEAD_WEIGHTS), W, H)
                ok = (best >= cfg["score_threshold"]) & ((boxes[:, 2] - boxes[:, 0]) >= cfg["min_box"])
                ok = ok & ((boxes[:, 3] - boxes[:, 1]) >= cfg["min_box"])
                boxes, cls, probs, best = boxes[ok], cls[ok], probs[ok], best[ok]
                # class-wise NMS as one NMS: each class's boxes moved past every box of the classes below it
                span = torch.cat([boxes.reshape(-1), boxes.new_zeros(1)]).max() + 1.0
                offset = cls.to(boxes.dtype)[:, None] * span
                keep = Nms.apply(boxes + offset, best, float(cfg["box_nms_iou"]))[: cfg["max_detections"]]
                return boxes[keep], cls[keep], best[keep], probs[keep]

        return Exported(model).eval()
