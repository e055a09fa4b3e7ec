"""The one box-ops module: IoU and greedy NMS on arrays and on tensors, by hand and against each other."""

from __future__ import annotations

import numpy as np
import pytest

from tsm_kg.boxes import box_iou, nms


def test_iou_by_hand():
    # 10x10 boxes shifted by 5: intersection 50, union 150.
    assert box_iou([[0, 0, 10, 10]], [[5, 0, 15, 10]])[0, 0] == pytest.approx(1 / 3)
    assert box_iou([[0, 0, 10, 10]], [[0, 0, 10, 10]])[0, 0] == 1.0
    assert box_iou([[0, 0, 1, 1]], [[1, 0, 2, 1]])[0, 0] == 0.0


def test_nms_keeps_best_and_disjoint():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [20, 0, 30, 10], [21, 0, 31, 10]], float)
    scores = np.array([0.5, 0.9, 0.4, 0.3])
    # box 1 (0.9) suppresses box 0 (IoU 81/119 = 0.68); box 2 suppresses box 3 (IoU 0.82).
    assert nms(boxes, scores, 0.5).tolist() == [1, 2]
    # With a threshold above both overlaps nothing is suppressed.
    assert nms(boxes, scores, 0.9).tolist() == [1, 0, 2, 3]


def test_nms_tie_keeps_earlier_box():
    boxes = np.array([[0, 0, 10, 10], [0, 0, 10, 10]], float)
    assert nms(boxes, np.array([0.7, 0.7]), 0.5).tolist() == [0]


def test_nms_empty():
    assert nms(np.zeros((0, 4)), np.zeros(0)).tolist() == []


def test_negative_sizes_count_as_empty():
    assert box_iou([[5, 5, 0, 0]], [[0, 0, 5, 5]])[0, 0] == 0.0


def test_tensors_give_the_same_answers_as_arrays():
    torch = pytest.importorskip("torch")
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 50, (40, 2))
    boxes = np.concatenate([xy, xy + rng.uniform(5, 20, (40, 2))], axis=1)
    scores = rng.uniform(0, 1, 40)
    kept = nms(torch.tensor(boxes), torch.tensor(scores), 0.4)
    assert kept.dtype == torch.long and kept.tolist() == nms(boxes, scores, 0.4).tolist()
    assert 0 < len(kept) < 40
    np.testing.assert_allclose(box_iou(torch.tensor(boxes), torch.tensor(boxes)).numpy(), box_iou(boxes, boxes))
    assert nms(torch.zeros((0, 4)), torch.zeros(0), 0.5).tolist() == []
