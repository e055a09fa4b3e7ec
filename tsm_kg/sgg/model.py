"""Factorizable Network (F-Net) in plain torch: paper III-B, eqs. 1-9 (Li et al., ECCV 2018).

The model turns one image into a scene graph in six steps, the six of the
paper's summary:

1. **Object proposals.** A small convolutional backbone gives one feature map
   of stride ``2 ** len(channels)``; a region proposal network (RPN) over it
   scores anchors and regresses boxes (:meth:`FNet.propose`). Boxes may
   instead come from elsewhere (ground truth for PredCls/SGCls, another
   detector backend).
2. **Fully connected graph.** Every ordered pair ``(i, j)``, ``i != j``, is a
   candidate relation; its region is the union box of the two objects.
3. **Bottom-up clustering into subgraphs** (:func:`cluster_subgraphs`). Union
   boxes are visited best first (the product of the two objects' scores); a
   box starts a subgraph and every unvisited union box overlapping it by
   ``subgraph_iou`` or more joins it. A subgraph's region is the box
   enclosing its members. All relations of a subgraph share one feature map,
   so ``N (N - 1)`` relations are described by far fewer subgraphs.
4. **ROI pooling** (:func:`roi_align`, bilinear sampling with
   ``grid_sample``): each object box becomes a vector ``o_i`` (pooled to
   ``obj_pool x obj_pool`` then a fully connected layer), each subgraph box a
   2-D map ``S_k`` of ``sub_dim`` channels and ``sub_pool x sub_pool`` cells
   (a 1x1 convolution of the pooled backbone features).
5. **Spatial-weighted Message Passing** (SMP, :meth:`FNet.smp`, eqs. 1-6),
   ``smp_iterations`` times: subgraph -> object by attention over the
   average-pooled maps (eqs. 1-3), object -> subgraph by attention computed
   at every map cell (eqs. 4-6).
6. **Spatial-sensitive Relation Inference** (SRI, :meth:`FNet.sri`, eqs.
   7-9): each object's vector becomes a 1x1 convolution kernel applied to its
   subgraph's map (eq. 8); the subject's response, the map and the object's
   response are concatenated and a fully connected layer gives the predicate
   logits (eq. 9). Objects are classified from their refined vectors.

Class 0 of both classifiers is "background": no object / no relation.

Files
-----
A checkpoint is one ``torch.save`` file holding plain dicts and tensors::

    {"format": "tsm-kg-fnet", "version": 1, "config": {...FNetConfig fields...},
     "vocab": {"objects": [...], "predicates": [...]}, "state_dict": {...},
     "train": {"step": int, "optimizer": {...}}}   # "train" only in training checkpoints

It is read with ``torch.load(..., weights_only=True)``: loading runs no code.

Examples
--------
>>> import torch
>>> torch.manual_seed(0) and None
>>> cfg = FNetConfig.tiny(num_objects=3, num_predicates=2)
>>> model = FNet(cfg)
>>> image = torch.rand(3, 64, 64)
>>> boxes = torch.tensor([[4.0, 4, 20, 20], [24, 8, 40, 30], [10, 40, 60, 60]])
>>> out = model.relate(model.features(image), boxes)
>>> out.object_logits.shape, out.pairs.shape, out.predicate_logits.shape
(torch.Size([3, 4]), torch.Size([6, 2]), torch.Size([6, 3]))
>>> int(out.subgraph_of_pair.max()) + 1 <= 6
True
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

from tsm_kg.boxes import box_iou, nms
from tsm_kg.errors import ModelError

__all__ = [
    "FORMAT",
    "FNetConfig",
    "FNet",
    "RelateOutput",
    "roi_align",
    "union_boxes",
    "cluster_subgraphs",
    "save_checkpoint",
    "load_checkpoint",
]

FORMAT = "tsm-kg-fnet"
_BBOX_CLIP = math.log(1000.0 / 16)


@dataclass(frozen=True)
class FNetConfig:
    """Sizes and settings of :class:`FNet`.

    ``num_objects`` and ``num_predicates`` count the real classes; the
    classifiers have one more output each (class 0, background).
    :meth:`tiny` trains on a CPU in seconds; :meth:`full` is sized like
    F-Net's VGG-16 model for a GPU.
    """

    num_objects: int
    num_predicates: int
    channels: tuple[int, ...] = (16, 32)
    obj_pool: int = 4
    sub_pool: int = 5
    sampling_ratio: int = 2
    obj_dim: int = 64
    sub_dim: int = 32
    sri_channels: int = 8
    smp_iterations: int = 1
    subgraph_iou: float = 0.5
    anchor_sizes: tuple[float, ...] = (8.0, 16.0, 32.0)
    aspect_ratios: tuple[float, ...] = (0.5, 1.0, 2.0)
    rpn_pre_nms: int = 300
    rpn_post_nms: int = 20
    rpn_nms_iou: float = 0.7
    max_objects: int = 20
    object_nms_iou: float = 0.5
    min_size: int = 64
    max_size: int = 128
    mean: tuple[float, float, float] = (0.485, 0.456, 0.406)
    std: tuple[float, float, float] = (0.229, 0.224, 0.225)

    def __post_init__(self) -> None:
        if self.num_objects < 1 or self.num_predicates < 1:
            raise ModelError(f"F-Net needs at least one object and one predicate class, got "
                             f"num_objects={self.num_objects}, num_predicates={self.num_predicates}")  # fmt: skip
        if not self.channels:
            raise ModelError("F-Net config channels must list at least one backbone stage")

    @classmethod
    def tiny(cls, num_objects: int, num_predicates: int, **changes: Any) -> FNetConfig:
        """A model of a few ten thousand weights for 64-pixel images (tests, CPU)."""
        return cls(num_objects, num_predicates, **changes)

    @classmethod
    def full(cls, num_objects: int = 150, num_predicates: int = 50, **changes: Any) -> FNetConfig:
        """Sizes close to F-Net's (VGG-like stride-16 backbone, 7x7 maps, 512-d objects, 2 SMP rounds)."""
        base = dict(channels=(64, 128, 256, 512), obj_pool=7, sub_pool=7, obj_dim=512, sub_dim=256,
                    sri_channels=32, smp_iterations=2, anchor_sizes=(32.0, 64.0, 128.0, 256.0, 512.0),
                    rpn_pre_nms=6000, rpn_post_nms=64, max_objects=64, min_size=592, max_size=1000)  # fmt: skip
        base.update(changes)
        return cls(num_objects, num_predicates, **base)

    def as_dict(self) -> dict[str, Any]:
        """Plain ``dict`` (tuples as lists) for a checkpoint."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FNetConfig:
        """Inverse of :meth:`as_dict`; raises :class:`ModelError` on unknown keys."""
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ModelError(f"F-Net config has unknown keys {sorted(unknown)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})


# --------------------------------------------------------------------------- box helpers


def union_boxes(boxes: torch.Tensor, pairs: torch.Tensor) -> torch.Tensor:
    """The smallest box holding both boxes of each pair ``(i, j)`` (step 2's edge regions)."""
    a, b = boxes[pairs[:, 0]], boxes[pairs[:, 1]]
    return torch.cat([torch.minimum(a[:, :2], b[:, :2]), torch.maximum(a[:, 2:], b[:, 2:])], dim=1)


def cluster_subgraphs(unions: torch.Tensor, scores: torch.Tensor, iou: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Step 3: bottom-up clustering of relations into subgraphs by union-box overlap.

    Parameters
    ----------
    unions : Tensor (P, 4)
        Union box of each candidate relation.
    scores : Tensor (P,)
        Visiting order, best first (ties keep the input order).
    iou : float
        A union box joins the subgraph of a seed it overlaps by at least this.

    Returns
    -------
    assign : Tensor (P,) long
        Subgraph of each relation, numbered in seed order.
    regions : Tensor (K, 4)
        Each subgraph's region: the box enclosing its members' union boxes.

    Examples
    --------
    >>> u = torch.tensor([[0.0, 0, 10, 10], [50, 50, 60, 60], [0, 0, 10, 11]])
    >>> assign, regions = cluster_subgraphs(u, torch.ones(3), 0.7)
    >>> assign.tolist(), regions.tolist()
    ([0, 1, 0], [[0.0, 0.0, 10.0, 11.0], [50.0, 50.0, 60.0, 60.0]])
    """
    P = len(unions)
    assign = torch.full((P,), -1, dtype=torch.long)
    if P == 0:
        return assign, unions.new_zeros((0, 4))
    order = torch.argsort(scores, descending=True, stable=True)
    overlap = box_iou(unions, unions)
    regions = []
    for seed in order.tolist():
        if assign[seed] >= 0:
            continue
        members = (assign < 0) & (overlap[seed] >= iou)
        members[seed] = True
        assign[members] = len(regions)
        m = unions[members]
        regions.append(torch.cat([m[:, :2].min(0).values, m[:, 2:].max(0).values]))
    return assign, torch.stack(regions)


def roi_align(features: torch.Tensor, rois: torch.Tensor, size: int, scale: float, sampling_ratio: int = 2) -> torch.Tensor:
    """ROI Align in plain torch: (R, C, size, size) features of ``rois`` (R, 4) in image pixels.

    ``features`` is (1, C, H, W) at ``scale`` feature cells per image pixel.
    Each output bin averages ``sampling_ratio ** 2`` bilinear samples
    (``grid_sample``) at regularly spaced points inside it; samples outside
    the map read 0.

    >>> f = torch.arange(16.0).reshape(1, 1, 4, 4)
    >>> roi_align(f, torch.tensor([[0.0, 0, 4, 4]]), 2, 1.0, 1).flatten().tolist()
    [2.5, 4.5, 10.5, 12.5]
    """
    _, C, H, W = features.shape
    R = len(rois)
    if R == 0:
        return features.new_zeros((0, C, size, size))
    n = size * sampling_ratio
    t = (torch.arange(n, dtype=features.dtype, device=features.device) + 0.5) / n
    x0, y0, x1, y1 = (rois[:, k] * scale for k in range(4))
    xs = x0[:, None] + (x1 - x0)[:, None] * t  # (R, n) in feature cells
    ys = y0[:, None] + (y1 - y0)[:, None] * t
    # align_corners=False: normalised -1..1 spans the cell edges, so cell c's centre is x = c + 0.5.
    gx = (2 * xs / W - 1)[:, None, :].expand(R, n, n)
    gy = (2 * ys / H - 1)[:, :, None].expand(R, n, n)
    grid = torch.stack([gx, gy], dim=-1).reshape(1, R * n, n, 2)
    out = F.grid_sample(features, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    out = out.reshape(C, R, n, n).permute(1, 0, 2, 3)
    return F.avg_pool2d(out, sampling_ratio) if sampling_ratio > 1 else out


def _encode(boxes: torch.Tensor, anchors: torch.Tensor) -> torch.Tensor:
    wa, ha = anchors[:, 2] - anchors[:, 0], anchors[:, 3] - anchors[:, 1]
    w, h = (boxes[:, 2] - boxes[:, 0]).clamp(min=1e-3), (boxes[:, 3] - boxes[:, 1]).clamp(min=1e-3)
    dx = (boxes[:, 0] + 0.5 * w - anchors[:, 0] - 0.5 * wa) / wa
    dy = (boxes[:, 1] + 0.5 * h - anchors[:, 1] - 0.5 * ha) / ha
    return torch.stack([dx, dy, torch.log(w / wa), torch.log(h / ha)], dim=1)


def _decode(deltas: torch.Tensor, anchors: torch.Tensor) -> torch.Tensor:
    wa, ha = anchors[:, 2] - anchors[:, 0], anchors[:, 3] - anchors[:, 1]
    x = anchors[:, 0] + 0.5 * wa + deltas[:, 0] * wa
    y = anchors[:, 1] + 0.5 * ha + deltas[:, 1] * ha
    w = wa * torch.exp(deltas[:, 2].clamp(max=_BBOX_CLIP))
    h = ha * torch.exp(deltas[:, 3].clamp(max=_BBOX_CLIP))
    return torch.stack([x - 0.5 * w, y - 0.5 * h, x + 0.5 * w, y + 0.5 * h], dim=1)


def _masked_softmax(logits: torch.Tensor, mask: torch.Tensor, dim: int) -> torch.Tensor:
    """Softmax over ``dim`` among the ``mask``-ed entries; all-masked slices give zeros."""
    logits = logits.masked_fill(~mask, float("-inf"))
    top = logits.amax(dim=dim, keepdim=True).clamp(min=-1e30)  # -inf rows would give nan
    e = torch.exp(logits - top) * mask
    return e / e.sum(dim=dim, keepdim=True).clamp(min=1e-12)


# --------------------------------------------------------------------------- the model


@dataclass
class RelateOutput:
    """What :meth:`FNet.relate` computes for one image.

    Attributes
    ----------
    object_logits : Tensor (N, num_objects + 1)
    pairs : Tensor (P, 2) long
        ``(subject, object)`` indices of every ordered pair, ``i != j``.
    predicate_logits : Tensor (P, num_predicates + 1)
    subgraph_of_pair : Tensor (P,) long
    subgraph_boxes : Tensor (K, 4)
    """

    object_logits: torch.Tensor
    pairs: torch.Tensor
    predicate_logits: torch.Tensor
    subgraph_of_pair: torch.Tensor
    subgraph_boxes: torch.Tensor
    extra: dict[str, Any] = field(default_factory=dict)


class FNet(nn.Module):
    """Factorizable Network; see the module docstring for the six steps."""

    def __init__(self, config: FNetConfig) -> None:
        super().__init__()
        self.config = config
        c = config
        layers: list[nn.Module] = []
        c_in = 3
        for width in c.channels:
            layers += [nn.Conv2d(c_in, width, 3, 2, 1), nn.ReLU(), nn.Conv2d(width, width, 3, 1, 1), nn.ReLU()]
            c_in = width
        self.backbone = nn.Sequential(*layers)
        self.stride = 2 ** len(c.channels)
        n_anchors = len(c.anchor_sizes) * len(c.aspect_ratios)
        self.rpn_conv = nn.Conv2d(c_in, c_in, 3, 1, 1)
        self.rpn_cls = nn.Conv2d(c_in, n_anchors, 1)
        self.rpn_box = nn.Conv2d(c_in, 4 * n_anchors, 1)
        # step 4: object vectors and subgraph maps
        self.obj_fc = nn.Linear(c_in * c.obj_pool * c.obj_pool, c.obj_dim)
        self.sub_conv = nn.Conv2d(c_in, c.sub_dim, 1)
        # step 5: SMP, one set of layers per iteration
        self.fc_att_s = nn.ModuleList(nn.Linear(c.sub_dim, c.obj_dim) for _ in range(c.smp_iterations))  # eq. 2
        self.fc_s2o = nn.ModuleList(nn.Linear(c.sub_dim, c.obj_dim) for _ in range(c.smp_iterations))  # eq. 3
        self.fc_att_o = nn.ModuleList(nn.Linear(c.obj_dim, c.sub_dim) for _ in range(c.smp_iterations))  # eq. 5
        self.conv_o2s = nn.ModuleList(nn.Conv2d(c.obj_dim, c.sub_dim, 1) for _ in range(c.smp_iterations))  # eq. 6
        # step 6: classifiers and SRI
        self.obj_cls = nn.Linear(c.obj_dim, c.num_objects + 1)
        self.fc_kernel = nn.Linear(c.obj_dim, c.sri_channels * c.sub_dim)  # eq. 8
        self.fc_p = nn.Linear((2 * c.sri_channels + c.sub_dim) * c.sub_pool * c.sub_pool, c.num_predicates + 1)  # eq. 9

    # -- input ---------------------------------------------------------------

    def prepare_image(self, image: Any) -> tuple[torch.Tensor, float]:
        """An RGB uint8 array (H, W, 3) -> normalised (3, h, w) tensor and the factor image px -> input px."""
        import numpy as np

        arr = np.ascontiguousarray(np.asarray(image)[..., :3])
        x = torch.from_numpy(arr.copy()).permute(2, 0, 1).float() / 255.0
        H, W = arr.shape[:2]
        scale = self.config.min_size / min(H, W)
        if max(H, W) * scale > self.config.max_size:
            scale = self.config.max_size / max(H, W)
        if abs(scale - 1.0) > 1e-6:
            size = (max(1, round(H * scale)), max(1, round(W * scale)))
            x = F.interpolate(x[None], size=size, mode="bilinear", align_corners=False)[0]
        mean = torch.tensor(self.config.mean).reshape(3, 1, 1)
        std = torch.tensor(self.config.std).reshape(3, 1, 1)
        return (x - mean) / std, scale

    def features(self, image: torch.Tensor) -> torch.Tensor:
        """Backbone feature map (1, C, H / stride, W / stride) of a normalised (3, H, W) image."""
        return self.backbone(image[None])

    # -- step 1: RPN ---------------------------------------------------------

    def anchors(self, fh: int, fw: int, device: Any = None) -> torch.Tensor:
        """Anchors (fh * fw * A, 4) in input pixels, cell-major."""
        base = []
        for size in self.config.anchor_sizes:
            for ratio in self.config.aspect_ratios:
                h, w = size * math.sqrt(ratio), size / math.sqrt(ratio)
                base.append([-w / 2, -h / 2, w / 2, h / 2])
        cy, cx = torch.meshgrid((torch.arange(fh, device=device) + 0.5) * self.stride,
                                (torch.arange(fw, device=device) + 0.5) * self.stride, indexing="ij")  # fmt: skip
        centres = torch.stack([cx, cy, cx, cy], dim=-1).reshape(-1, 1, 4).float()
        return (centres + torch.tensor(base, device=device)[None]).reshape(-1, 4)

    def _rpn(self, feat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        t = torch.relu(self.rpn_conv(feat))
        logits = self.rpn_cls(t).permute(0, 2, 3, 1).reshape(-1)
        deltas = self.rpn_box(t).permute(0, 2, 3, 1).reshape(-1, 4)
        return logits, deltas, self.anchors(feat.shape[-2], feat.shape[-1], feat.device)

    def propose(self, feat: torch.Tensor, size: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Step 1: proposals (M, 4) in input pixels and their objectness probabilities, best first."""
        c = self.config
        h, w = size
        logits, deltas, anchors = self._rpn(feat)
        top = torch.topk(logits, min(c.rpn_pre_nms, len(logits))).indices
        boxes = _decode(deltas[top], anchors[top])
        boxes = torch.stack([boxes[:, 0].clamp(0, w), boxes[:, 1].clamp(0, h),
                             boxes[:, 2].clamp(0, w), boxes[:, 3].clamp(0, h)], dim=1)  # fmt: skip
        scores = torch.sigmoid(logits[top])
        ok = ((boxes[:, 2] - boxes[:, 0]) >= 1) & ((boxes[:, 3] - boxes[:, 1]) >= 1)
        boxes, scores = boxes[ok], scores[ok]
        keep = nms(boxes, scores, c.rpn_nms_iou)[: c.rpn_post_nms]
        return boxes[keep], scores[keep]

    def rpn_loss(self, feat: torch.Tensor, gt_boxes: torch.Tensor, samples: int = 64) -> torch.Tensor:
        """Faster R-CNN's RPN loss: objectness BCE over sampled anchors + smooth L1 on positives' deltas.

        Anchors with IoU >= 0.7 to a ground-truth box, and each box's best
        anchor, are positive; IoU < 0.3 negative; at most half the sample positive.
        """
        logits, deltas, anchors = self._rpn(feat)
        if len(gt_boxes) == 0:
            return logits.new_zeros(())
        overlap = box_iou(anchors, gt_boxes)
        best, which = overlap.max(dim=1)
        label = torch.full_like(best, -1.0)
        label[best < 0.3] = 0.0
        label[best >= 0.7] = 1.0
        label[overlap.argmax(dim=0)] = 1.0
        pos = torch.nonzero(label == 1).reshape(-1)
        neg = torch.nonzero(label == 0).reshape(-1)
        pos = pos[torch.randperm(len(pos), device=pos.device)[: samples // 2]]
        neg = neg[torch.randperm(len(neg), device=neg.device)[: samples - len(pos)]]
        idx = torch.cat([pos, neg])
        cls_loss = F.binary_cross_entropy_with_logits(logits[idx], label[idx])
        target = _encode(gt_boxes[which[pos]], anchors[pos])
        box_loss = F.smooth_l1_loss(deltas[pos], target, beta=1.0 / 9, reduction="sum") / max(1, len(idx))
        return cls_loss + box_loss

    # -- steps 2-6 -----------------------------------------------------------

    def relate(self, feat: torch.Tensor, boxes: torch.Tensor, box_scores: torch.Tensor | None = None) -> RelateOutput:
        """Steps 2-6 for objects ``boxes`` (N, 4, input pixels): object and predicate logits.

        ``box_scores`` (N,) order the clustering of step 3 (default: all equal).
        """
        c = self.config
        N = len(boxes)
        dev = boxes.device
        ii, jj = torch.meshgrid(torch.arange(N, device=dev), torch.arange(N, device=dev), indexing="ij")
        off = ii != jj
        pairs = torch.stack([ii[off], jj[off]], dim=1)  # step 2: the fully connected graph
        scores = torch.ones(N, device=dev) if box_scores is None else box_scores
        unions = union_boxes(boxes, pairs)
        assign, regions = cluster_subgraphs(unions, scores[pairs[:, 0]] * scores[pairs[:, 1]], c.subgraph_iou)
        K = len(regions)
        # step 4: ROI pooling
        pooled = roi_align(feat, boxes, c.obj_pool, 1.0 / self.stride, c.sampling_ratio)
        o = torch.relu(self.obj_fc(pooled.flatten(1)))
        S = self.sub_conv(roi_align(feat, regions, c.sub_pool, 1.0 / self.stride, c.sampling_ratio))
        # membership: object i takes part in a relation of subgraph k (as subject or object)
        member = torch.zeros((N, K), dtype=torch.bool, device=dev)
        if len(pairs):
            member[pairs[:, 0], assign] = True
            member[pairs[:, 1], assign] = True
        for t in range(c.smp_iterations):
            o, S = self.smp(t, o, S, member)
        obj_logits = self.obj_cls(o)
        pred_logits = self.sri(o, S, pairs, assign)
        return RelateOutput(obj_logits, pairs, pred_logits, assign, regions)

    def smp(self, t: int, o: torch.Tensor, S: torch.Tensor, member: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One round of Spatial-weighted Message Passing (eqs. 1-6); both updates read the old features.

        Parameters
        ----------
        o : Tensor (N, obj_dim)
        S : Tensor (K, sub_dim, s, s)
        member : Tensor (N, K) bool
            ``member[i, k]``: object ``i`` is connected to subgraph ``k``
            (``S_k in 𝕊_i`` and ``o_i in 𝕆_k``).
        """
        # subgraph -> object, eqs. 1-3
        s_vec = S.mean(dim=(2, 3))  # 2-D average pooling: s_k
        att = o @ self.fc_att_s[t](torch.relu(s_vec)).T  # o_i . FC_att_s(ReLU(s_k)), (N, K)
        p = _masked_softmax(att, member, dim=1)  # eq. 2
        s_tilde = p @ s_vec  # eq. 1
        o_hat = o + self.fc_s2o[t](torch.relu(s_tilde))  # eq. 3
        # object -> subgraph, eqs. 4-6: attention at every cell (x, y) of S_k
        key = self.fc_att_o[t](torch.relu(o))  # FC_att_o(ReLU(o_i)), (N, sub_dim)
        att_map = torch.einsum("nc,kcxy->knxy", key, S)
        P = _masked_softmax(att_map, member.T[:, :, None, None], dim=1)  # eq. 5
        O_tilde = torch.einsum("knxy,nd->kdxy", P, o)  # eq. 4
        S_hat = S + self.conv_o2s[t](torch.relu(O_tilde))  # eq. 6
        return o_hat, S_hat

    def sri(self, o: torch.Tensor, S: torch.Tensor, pairs: torch.Tensor, assign: torch.Tensor) -> torch.Tensor:
        """Spatial-sensitive Relation Inference (eqs. 7-9): predicate logits (P, num_predicates + 1)."""
        c = self.config
        if len(pairs) == 0:
            return o.new_zeros((0, c.num_predicates + 1))
        kernels = self.fc_kernel(torch.relu(o)).reshape(-1, c.sri_channels, c.sub_dim)
        maps = torch.relu(S)[assign]  # ReLU(S_k) of each relation's subgraph
        s_i = torch.einsum("prc,pcxy->prxy", kernels[pairs[:, 0]], maps)  # eq. 8, subject as 1x1 kernel
        s_j = torch.einsum("prc,pcxy->prxy", kernels[pairs[:, 1]], maps)  # eq. 8, object as 1x1 kernel
        fused = torch.cat([s_i, S[assign], s_j], dim=1)  # [S_k^(i); S_k; S_k^(j)]
        return self.fc_p(torch.relu(fused.flatten(1)))  # eq. 9


# --------------------------------------------------------------------------- checkpoints


def save_checkpoint(path: str | os.PathLike[str], model: FNet, vocab: dict[str, list[str]],
                    train: dict[str, Any] | None = None) -> None:  # fmt: skip
    """Write ``model`` (config + vocabulary + weights, and ``train`` state if given) atomically."""
    from tsm_kg.io.atomic import atomic_open

    c = model.config
    if len(vocab["objects"]) != c.num_objects or len(vocab["predicates"]) != c.num_predicates:
        raise ModelError(f"vocabulary of {len(vocab['objects'])} objects / {len(vocab['predicates'])} predicates "
                         f"does not fit a model of {c.num_objects} / {c.num_predicates}")  # fmt: skip
    doc: dict[str, Any] = {
        "format": FORMAT, "version": 1, "config": c.as_dict(),
        "vocab": {"objects": list(vocab["objects"]), "predicates": list(vocab["predicates"])},
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
    }  # fmt: skip
    if train is not None:
        doc["train"] = train
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as handle:
        torch.save(doc, handle)


def load_checkpoint(path: str | os.PathLike[str]) -> tuple[FNet, dict[str, list[str]], dict[str, Any] | None]:
    """Read a checkpoint: ``(model in eval mode, vocab, train state or None)``.

    Raises
    ------
    ModelError
        Naming the file, when it is missing, not a torch file, not of this
        format, or its tensors do not fit its config.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"F-Net checkpoint {path} does not exist")
    try:
        doc = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many kinds for a bad file
        raise ModelError(f"F-Net checkpoint {path} cannot be read as a torch file: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ModelError(f"F-Net checkpoint {path} is not a {FORMAT!r} file")
    for key in ("config", "vocab", "state_dict"):
        if not isinstance(doc.get(key), dict):
            raise ModelError(f"F-Net checkpoint {path} lacks {key!r}")
    try:
        config = FNetConfig.from_dict(doc["config"])
    except (TypeError, ModelError) as exc:
        raise ModelError(f"F-Net checkpoint {path} has a bad config: {exc}") from None
    vocab = doc["vocab"]
    if (not isinstance(vocab.get("objects"), list) or not isinstance(vocab.get("predicates"), list)
            or len(vocab["objects"]) != config.num_objects or len(vocab["predicates"]) != config.num_predicates):
        raise ModelError(f"F-Net checkpoint {path} has a vocabulary that does not fit its config")  # fmt: skip
    model = FNet(config)
    try:
        model.load_state_dict(doc["state_dict"], strict=True)
    except RuntimeError as exc:
        first = " ".join(str(exc).strip().splitlines()[:3])
        raise ModelError(f"F-Net checkpoint {path} does not fit its config: {first}") from None
    return model.eval(), {"objects": list(vocab["objects"]), "predicates": list(vocab["predicates"])}, doc.get("train")
