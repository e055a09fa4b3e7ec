"""The passage method on small floor plans: doors at any angle, wall-end jambs, branches, furniture, resolutions."""

from __future__ import annotations

import math

import pytest

from tsm_kg.io.truth import DoorRecord
from tsm_kg.model.grid import UNKNOWN
from tsm_kg.sim.floorplans import FloorPlan, PlanDoor, PlanRoom, rasterise_plan, rotated, two_room_plan
from tsm_kg.topology.evaluate_segmentation import evaluate_segmentation
from tsm_kg.topology.segment import segment


def rect(x0, y0, x1, y1):
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def score(plan: FloorPlan, resolution: float = 0.1, **overrides):
    grid, truth, doors = rasterise_plan(plan, resolution=resolution)
    seg = segment(grid, **overrides)
    found = [DoorRecord(o.a, o.b, o.regions) for o in seg.openings]
    return seg, evaluate_segmentation(seg.labels, found, truth, doors, resolution=resolution)


@pytest.mark.parametrize("resolution", [0.025, 0.05, 0.1])
def test_two_rooms_at_any_resolution(resolution):
    seg, s = score(two_room_plan(), resolution)
    assert (s.rooms_found, s.rooms_matched, s.doors_found, s.doors_matched) == (2, 2, 1, 1)
    (o,) = seg.openings
    # The true jambs are (4, 1.0) and (4, 1.9); found ones sit on the wall faces.
    assert math.dist(((o.a[0] + o.b[0]) / 2, (o.a[1] + o.b[1]) / 2), (4.0, 1.45)) < 0.1
    assert abs(o.width - 0.9) <= 2 * resolution


@pytest.mark.parametrize("degrees", [30, 57])
def test_a_door_in_a_slanted_wall(degrees):
    plan = rotated(two_room_plan(), degrees)
    seg, s = score(plan, 0.05)
    assert (s.rooms_found, s.rooms_matched, s.doors_found, s.doors_matched) == (2, 2, 1, 1)
    assert abs(seg.openings[0].width - 0.9) < 0.15
    assert s.mean_door_error < 0.1


def test_two_doors_sharing_a_partitions_end():
    plan = FloorPlan("pair", (
        PlanRoom("corr", rect(0, 3, 8, 5)), PlanRoom("a", rect(0, 5, 4, 9)), PlanRoom("b", rect(4, 5, 8, 9)),
    ), (PlanDoor((3.0, 5), (4.0, 5), ("corr", "a")), PlanDoor((4.0, 5), (5.0, 5), ("corr", "b"))))
    seg, s = score(plan, 0.05)
    assert (s.rooms_found, s.rooms_matched, s.doors_found, s.doors_matched) == (3, 3, 2, 2)
    assert s.door_rooms_correct == 2


def test_an_open_branch_is_cut_at_its_mouth_and_an_l_corridor_is_not():
    t = FloorPlan("t", (PlanRoom("main", rect(0, 0, 12, 2)), PlanRoom("branch", rect(5, 2, 7, 8))),
                  (PlanDoor((5, 2), (7, 2), ("main", "branch")),))
    seg, s = score(t, 0.05)
    assert (s.rooms_found, s.rooms_matched, s.doors_matched) == (2, 2, 1)
    ell = FloorPlan("l", (PlanRoom("l", ((0, 0), (10, 0), (10, 2), (2, 2), (2, 8), (0, 8))),), ())
    seg, s = score(ell, 0.05)
    assert (seg.n_rooms, len(seg.openings)) == (1, 0)


def test_furniture_standing_free_makes_no_door():
    room = FloorPlan("f", (PlanRoom("r", rect(0, 0, 6, 5)),), (),
                     furniture=(rect(2.0, 0.8, 3.5, 1.6), rect(4.0, 3.0, 5.2, 4.2)))
    seg, s = score(room, 0.05)
    assert (seg.n_rooms, len(seg.openings)) == (1, 0)


def test_wide_opening_and_the_width_limit():
    plan = FloorPlan("w", (PlanRoom("a", rect(0, 0, 6, 5)), PlanRoom("b", rect(6, 0, 12, 5))),
                     (PlanDoor((6, 1.4), (6, 3.6), ("a", "b")),))
    seg, s = score(plan, 0.05)
    assert (s.rooms_matched, s.doors_found, s.doors_matched) == (2, 1, 1)
    seg, s = score(plan, 0.05, max_door_width=2.0)
    assert (seg.n_rooms, len(seg.openings)) == (1, 0)


def test_rooms_are_never_joined_through_unknown_space():
    grid, truth, _ = rasterise_plan(two_room_plan(), resolution=0.05)
    state = grid.state.copy()
    # Wipe a stretch of the shared wall to unknown: the laser never saw it.
    r0, c0 = (int(v) for v in grid.world2cell(4.0, 2.6))
    state[r0 - 3 : r0 + 3, c0 - 2 : c0 + 3] = UNKNOWN
    seg = segment(type(grid)(state, grid.resolution, grid.origin))
    assert seg.n_rooms == 2 and len(seg.openings) == 1
    s = evaluate_segmentation(seg.labels, [], truth, [], resolution=grid.resolution)
    assert s.rooms_matched == 2 and s.mean_iou > 0.97
