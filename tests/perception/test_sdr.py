"""SDR: the ignore list, NMS per class, relation voting, relations filtered by the prior (eqs. 18-19)."""

from __future__ import annotations

import math

import pytest

from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.prior import PredicateStats, RelationPrior, pixel_distance
from tsm_kg.perception.sdr import DEFAULT_IGNORE, filter_detections, prior_filter, vote_relations


def det(box, label, score=1.0):
    return Detection(tuple(float(x) for x in box), ((label, score),))

# --------------------------------------------------------------------------- object filter


def test_default_ignore_covers_the_paper_classes():
    for name in ("floor", "wall", "ceiling", "road", "sky", "building", "person", "people", "dog", "cat"):
        assert name in DEFAULT_IGNORE


def test_filter_detections_reasons_and_reindexed_relations():
    dets = FrameDetections(
        3,
        (
            det((0, 0, 10, 10), "cup", 0.9),  # kept -> 0
            det((0, 0, 50, 50), "Wall", 0.99),  # ignored (case-insensitive)
            det((1, 1, 11, 11), "cup", 0.8),  # NMS against detection 0
            det((30, 0, 40, 10), "table", 0.2),  # low score
            det((60, 0, 61, 30), "pen", 0.9),  # too small (1 px wide)
            det((60, 20, 90, 50), "table", 0.6),  # kept -> 1
        ),
        ((0, "on", 5, 0.7), (2, "on", 5, 0.6), (5, "under", 0, 0.4)),
    )
    kept, rejected = filter_detections(dets, score_threshold=0.25, min_box_size=2)
    assert [d.label for d in kept.detections] == ["cup", "table"]
    assert kept.relations == ((0, "on", 1, 0.7), (1, "under", 0, 0.4))
    assert dict(rejected) == {"ignored_label": 1, "nms": 1, "low_score": 1, "too_small": 1}


def test_filter_nms_is_per_class_unless_agnostic():
    dets = FrameDetections(0, (det((0, 0, 10, 10), "cup", 0.9), det((0, 0, 10, 10), "mug", 0.8)))
    assert len(filter_detections(dets)[0].detections) == 2
    kept, rejected = filter_detections(dets, class_agnostic_nms=True)
    assert [d.label for d in kept.detections] == ["cup"] and rejected["nms"] == 1


def test_filter_custom_ignore_list():
    dets = FrameDetections(0, (det((0, 0, 5, 5), "floor"), det((9, 9, 15, 15), "plant")))
    kept, rejected = filter_detections(dets, ignore=["plant"])
    assert [d.label for d in kept.detections] == ["floor"] and dict(rejected) == {"ignored_label": 1}


# --------------------------------------------------------------------------- voting


def test_vote_keeps_the_most_frequent_relation():
    votes = [("a", "on", "b", 0.9), ("a", "on", "b", 0.7), ("a", "near", "b", 1.0), ("b", "under", "a", 0.5)]
    assert vote_relations(votes) == [("a", "on", "b", pytest.approx(0.8)), ("b", "under", "a", 0.5)]


def test_vote_ties_are_all_kept():
    votes = [("a", "on", "b", 1.0), ("a", "near", "b", 0.5), ("a", "near", "b", 0.5), ("a", "on", "b", 0.5)]
    assert vote_relations(votes) == [("a", "near", "b", 0.5), ("a", "on", "b", 0.75)]


def test_vote_is_per_ordered_pair():
    assert vote_relations([(1, "next_to", 2, 1.0), (2, "next_to", 1, 1.0)]) == [
        (1, "next_to", 2, 1.0),
        (2, "next_to", 1, 1.0),
    ]
    assert vote_relations([]) == []

# --------------------------------------------------------------------------- prior_filter, eqs. 18-19


def test_probability_eq18_by_hand_and_threshold():
    prior = RelationPrior({("cup", "table"): {"on": PredicateStats(0.8, 0.3, 0.1), "near": PredicateStats(0.2, 0.5, 0.2)}})
    # d = mu: Pr = Pr_dict = 0.8
    assert prior.probability("cup", "on", "table", 0.3) == pytest.approx(0.8)
    # d = mu + 2 sigma: 0.8 * exp(-2) = 0.108268
    assert prior.probability("cup", "on", "table", 0.5) == pytest.approx(0.108268, abs=1e-6)
    # d = mu + sigma / 2: 0.8 * exp(-1/8) = 0.705997
    assert prior.probability("Cup", "on", "Table", 0.35) == pytest.approx(0.705997, abs=1e-6)
    assert prior.probability("cup", "under", "table", 0.3) == 0.0  # known pair, unseen predicate
    assert prior.probability("table", "on", "cup", 0.3) is None  # unknown (ordered) pair

    # Boxes whose d_pixel is exactly 0.35: cup centre (5, y) over a concentric-in-x table.
    table = (0.0, 0.0, 10.0, 20.0)
    # centre distance over diag(union) = 0.35 with union = table (diag sqrt(500))
    dy = 0.35 * math.sqrt(500)
    cup = (4.0, 10.0 - dy - 0.5, 6.0, 10.0 - dy + 0.5)
    assert pixel_distance(cup, table) == pytest.approx(0.35)
    fd = FrameDetections(0, (det(cup, "cup"), det(table, "table")), ((0, "on", 1, 0.3), (0, "Near", 1, 0.9)))
    kept, rejected = prior_filter(fd, prior, 0.5)
    assert kept == [(0, "on", 1, pytest.approx(0.705997, abs=1e-6))] and rejected == 1
    kept, rejected = prior_filter(fd, prior, 0.75)
    assert kept == [] and rejected == 2


def test_prior_filter_unknown_pairs():
    prior = RelationPrior({("cup", "table"): {"on": PredicateStats(0.8, 0.3, 0.1)}})
    fd = FrameDetections(0, (det((0, 0, 2, 2), "robot"), det((3, 0, 5, 2), "box")), ((0, "next to", 1, 0.4),))
    assert prior_filter(fd, prior) == ([(0, "next_to", 1, 0.4)], 0)
    assert prior_filter(fd, prior, unknown_pairs="reject") == ([], 1)
    with pytest.raises(ValueError, match="unknown_pairs must be"):
        prior_filter(fd, prior, unknown_pairs="maybe")
