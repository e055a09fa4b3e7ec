"""Floor plans with true regions: drawing, rotation, noise seeds, the scoring set."""

from __future__ import annotations

import numpy as np
import pytest

from tsm_kg.errors import FormatError
from tsm_kg.model.grid import FREE
from tsm_kg.sim.floorplans import Noise, case_named, furnish, rasterise_plan, rotated, segmentation_set, two_room_plan


def test_two_rooms_drawn_with_their_truth():
    grid, truth, doors = rasterise_plan(two_room_plan(), resolution=0.1)
    assert sorted(np.unique(truth).tolist()) == [0, 1, 2]
    # Without noise every free cell is in a room, and no wall cell is.
    assert ((grid.state == FREE) == (truth > 0)).all()
    (door,) = doors
    assert door.rooms == (1, 2) and door.midpoint == (4.0, 1.45)


def test_rotation_keeps_rooms_and_moves_doors():
    plan = rotated(two_room_plan(), 90)
    grid, truth, doors = rasterise_plan(plan, resolution=0.1)
    assert sorted(np.unique(truth).tolist()) == [0, 1, 2]
    (door,) = doors
    assert door.a[1] == pytest.approx(door.b[1])     # the wall now runs along x


def test_noise_is_seeded():
    plan = two_room_plan()
    g1, _, _ = rasterise_plan(plan, resolution=0.05, noise=Noise(), seed=3)
    g2, _, _ = rasterise_plan(plan, resolution=0.05, noise=Noise(), seed=3)
    g3, _, _ = rasterise_plan(plan, resolution=0.05, noise=Noise(), seed=4)
    assert np.array_equal(g1.state, g2.state) and not np.array_equal(g1.state, g3.state)


def test_furniture_is_occupied_and_no_room_floor():
    plan = furnish(two_room_plan(), 1, per_room=(1, 1))
    assert len(plan.furniture) == 2
    grid, truth, _ = rasterise_plan(plan, resolution=0.05)
    plain, plain_truth, _ = rasterise_plan(two_room_plan(), resolution=0.05)
    assert (truth > 0).sum() < (plain_truth > 0).sum()


def test_the_scoring_set():
    cases = segmentation_set()
    names = [c.name for c in cases]
    assert len(names) == len(set(names)) >= 16
    for part in (segmentation_set(False), segmentation_set(True)):
        assert any(c.furnished for c in part) and any(c.noise is not None for c in part)
    assert all(c.held_back for c in segmentation_set(True))
    assert case_named("pentagon").plan.name == "pentagon"
    with pytest.raises(FormatError, match="unknown floor plan 'nope'; known: corridor_office"):
        case_named("nope")
