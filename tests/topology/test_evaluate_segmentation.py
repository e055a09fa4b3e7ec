"""Bormann recall/precision, pooled figures and room F1 on tiny label images, computed by hand."""

from __future__ import annotations

import numpy as np
import pytest

from tsm_kg.topology.evaluate_segmentation import evaluate_segmentation


def test_bormann_figures_by_hand():
    truth = np.array([[1, 1, 1, 1, 2, 2]])
    pred = np.array([[1, 1, 2, 2, 2, 2]])
    s = evaluate_segmentation(pred, [], truth, [], resolution=0.1)
    # True room 1 (4 cells): best overlap 2 -> 0.5; room 2 (2 cells): 2 -> 1.0.
    assert s.bormann_recall == pytest.approx(0.75)
    # Segment 1 (2 cells): 2 -> 1.0; segment 2 (4 cells): best 2 -> 0.5.
    assert s.bormann_precision == pytest.approx(0.75)
    # Pooled over cells: precision (2 + 2) / 6, recall (2 + 2) / 6.
    assert s.area_precision == pytest.approx(4 / 6) and s.area_recall == pytest.approx(4 / 6)
    # IoU 2/4 and 2/4: both pairs match at the inclusive 0.5 threshold.
    assert (s.rooms_matched, s.room_f1) == (2, 1.0)


def test_merging_two_rooms_keeps_recall_and_costs_precision():
    truth = np.array([[1, 1, 2, 2, 2, 2]])
    pred = np.ones((1, 6), dtype=int)
    s = evaluate_segmentation(pred, [], truth, [], resolution=0.1)
    assert s.bormann_recall == 1.0
    assert s.bormann_precision == pytest.approx(4 / 6)
    assert (s.rooms_matched, s.room_precision, s.room_recall) == (1, 1.0, 0.5)
    assert s.room_f1 == pytest.approx(2 / 3)


def test_cells_outside_true_rooms_do_not_count_against_a_segment():
    truth = np.array([[1, 1, 0, 0]])
    pred = np.array([[1, 1, 1, 1]])
    s = evaluate_segmentation(pred, [], truth, [], resolution=0.1)
    assert (s.bormann_precision, s.area_precision) == (1.0, 1.0)
