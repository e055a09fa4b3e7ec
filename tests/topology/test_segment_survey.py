"""The survey's methods (morphological, distance transform, Voronoi) and the boundary doors of a label image."""

from __future__ import annotations

import numpy as np
import pytest

from tsm_kg.sim.floorplans import rasterise_plan, two_room_plan
from tsm_kg.topology.segment import segment
from tsm_kg.topology.segment_survey import boundary_doors, renumber


@pytest.mark.parametrize("method", ["morphological", "distance", "voronoi", "neck", "passage"])
def test_every_method_splits_two_rooms_at_their_door(method):
    grid, truth, _ = rasterise_plan(two_room_plan(), resolution=0.1)
    # The morphological method keeps the first part that erodes to within
    # the area limits: both rooms as one (12.5 m^2 at 0.4 m), unless the
    # upper limit is below that until the 0.9 m door closes.
    seg = segment(grid, method=method, max_room_area=10.0)
    assert seg.n_rooms == 2
    # Each true room lies (almost) wholly in one region, a different one each.
    owners = [np.bincount(seg.labels[truth == k]).argmax() for k in (1, 2)]
    assert sorted(owners) == [1, 2]
    assert [o.regions for o in seg.openings] == [(1, 2)]
    (o,) = seg.openings
    assert 3.8 <= (o.a[0] + o.b[0]) / 2 <= 4.2


def test_boundary_doors_by_hand():
    labels = np.array([
        [1, 1, 0, 2, 2],
        [1, 1, 2, 2, 2],
        [1, 1, 2, 2, 2],
        [1, 1, 0, 2, 2],
    ])
    (door,) = boundary_doors(labels, labels > 0)
    a, b, rooms, width = door
    assert rooms == (1, 2) and width == 2.0
    assert sorted([a, b]) == [(0.5, 1.5), (2.5, 1.5)]


def test_renumber_in_scan_order():
    assert renumber(np.array([[0, 7, 7], [3, 0, 9]])).tolist() == [[0, 1, 1], [2, 0, 3]]
