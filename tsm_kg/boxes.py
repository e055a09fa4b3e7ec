"""Axis-aligned 2-D box operations shared by every detector and scorer: IoU and greedy NMS.

Boxes are ``(x0, y0, x1, y1)`` rows. Each function takes NumPy arrays (or
anything :func:`numpy.asarray` reads) or torch tensors and answers in the
same kind, so SDR (numpy), the Factorizable Network and the R-CNN backend
(torch) and the SGG scorer share one implementation. torch is imported
only when a tensor comes in.

Examples
--------
>>> import numpy as np
>>> box_iou(np.array([[0, 0, 2, 2]]), np.array([[1, 0, 3, 2], [5, 5, 6, 6]])).round(3).tolist()
[[0.333, 0.0]]
>>> nms(np.array([[0, 0, 10, 10], [1, 1, 11, 11], [20, 20, 30, 30]]), np.array([0.9, 0.8, 0.7]), 0.5).tolist()
[0, 2]
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["box_iou", "nms"]


def _torch_of(x: Any) -> Any:
    """The torch module when ``x`` is a tensor, else None (torch is not imported for arrays)."""
    if type(x).__module__.split(".")[0] == "torch":
        import torch

        return torch
    return None


def box_iou(a: Any, b: Any) -> Any:
    """Intersection over union of every box of ``a`` (N, 4) with every box of ``b`` (M, 4): shape (N, M).

    Widths and heights below 0 count as 0; a pair whose union is empty has IoU 0.

    >>> import torch
    >>> box_iou(torch.tensor([[0.0, 0, 2, 2]]), torch.tensor([[1.0, 0, 3, 2], [5.0, 5, 6, 6]]))
    tensor([[0.3333, 0.0000]])
    """
    xp = _torch_of(a)
    if xp is None:
        xp = np
        a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    iw = (xp.minimum(a[:, None, 2], b[None, :, 2]) - xp.maximum(a[:, None, 0], b[None, :, 0])).clip(min=0)
    ih = (xp.minimum(a[:, None, 3], b[None, :, 3]) - xp.maximum(a[:, None, 1], b[None, :, 1])).clip(min=0)
    inter = iw * ih
    area_a = (a[:, 2] - a[:, 0]).clip(min=0) * (a[:, 3] - a[:, 1]).clip(min=0)
    area_b = (b[:, 2] - b[:, 0]).clip(min=0) * (b[:, 3] - b[:, 1]).clip(min=0)
    return inter / (area_a[:, None] + area_b[None, :] - inter).clip(min=1e-9)


def nms(boxes: Any, scores: Any, iou_threshold: float = 0.5) -> Any:
    """Greedy non-maximum suppression: indices of the boxes kept, best score first.

    A box is deleted when its IoU with a better-scored kept box exceeds
    ``iou_threshold``; of equal scores the earlier box goes first. Returns an
    int64 array for arrays, a ``torch.long`` tensor for tensors.

    >>> import torch
    >>> nms(torch.tensor([[0.0, 0, 10, 10], [1, 1, 10, 10], [20, 20, 30, 30]]), torch.tensor([0.9, 0.8, 0.7]), 0.5)
    tensor([0, 2])
    """
    torch = _torch_of(boxes)
    if torch is None:
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        order = np.argsort(-np.asarray(scores, dtype=np.float64).ravel(), kind="stable")
        overlap = box_iou(boxes[order], boxes[order])
    else:
        order = torch.argsort(scores, descending=True, stable=True)
        overlap = box_iou(boxes[order], boxes[order]).detach().cpu().numpy()
    over = overlap > iou_threshold
    alive = np.ones(len(order), dtype=bool)
    keep: list[int] = []
    for r in range(len(order)):
        if alive[r]:
            keep.append(r)
            alive &= ~over[r]
    if torch is None:
        return order[np.asarray(keep, dtype=np.int64)]
    return order[torch.tensor(keep, dtype=torch.long)]
