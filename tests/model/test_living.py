"""The time fields of a scene object (FORMATS.md 10): defaults, derivation from sightings, and every check."""

from __future__ import annotations

import pickle

import pytest

from tsm_kg.errors import FormatError
from tsm_kg.model import ObjectStatus, SceneObject, Sighting


def test_old_style_construction_is_untimed_and_present():
    cup = SceneObject("cup_1", "cup", (1.0, 2.0, 0.8), (0.1, 0.1, 0.1), (("cup", 0.9),), 12)
    assert (cup.first_seen, cup.last_seen, cup.status, cup.sightings, cup.timed) == (
        None, None, ObjectStatus.PRESENT, (), False)


def test_times_come_from_the_sightings_and_status_from_a_string():
    seen = [Sighting(10, "room_1", (1, 2, 3)), Sighting(20.5, "room_2", (4, 5, 6))]
    cup = SceneObject("cup_1", "cup", (4, 5, 6), status="moved", sightings=seen)
    assert cup.first_seen == 10.0 and cup.last_seen == 20.5
    assert cup.status is ObjectStatus.MOVED
    assert cup.sightings == (Sighting(10.0, "room_1", (1.0, 2.0, 3.0)), Sighting(20.5, "room_2", (4.0, 5.0, 6.0)))
    assert isinstance(cup.sightings, tuple) and isinstance(cup.sightings[0].time, float)
    assert pickle.loads(pickle.dumps(cup)) == cup


def test_explicit_times_may_bound_the_sightings():
    cup = SceneObject("cup_1", "cup", (0, 0, 0), first_seen=5.0, last_seen=30.0,
                      sightings=(Sighting(10.0, "room_1", (0, 0, 0)),))
    assert (cup.first_seen, cup.last_seen) == (5.0, 30.0)
    absent = SceneObject("cup_2", "cup", (0, 0, 0), first_seen=1.0, last_seen=1.0, status=ObjectStatus.ABSENT)
    assert absent.timed and absent.sightings == ()


@pytest.mark.parametrize("kwargs, match", [
    (dict(first_seen=5.0), "only one of first_seen and last_seen"),
    (dict(last_seen=5.0), "only one of first_seen and last_seen"),
    (dict(first_seen=6.0, last_seen=5.0), "first_seen 6.0 is later than last_seen 5.0"),
    (dict(first_seen=-1.0, last_seen=5.0), "first_seen -1.0 is not a time"),
    (dict(first_seen=1.0, last_seen=float("nan")), "last_seen nan is not a time"),
    (dict(first_seen=1.0, last_seen=1e13), "last_seen 10000000000000.0 is not a time"),
    (dict(first_seen=True, last_seen=2.0), "first_seen True is not a time"),
    (dict(status="gone"), "status 'gone' is not one of present, moved, absent"),
    (dict(status="absent"), "status 'absent' needs first_seen and last_seen"),
    (dict(sightings=(Sighting(2.0, "r", (0, 0, 0)), Sighting(1.0, "r", (0, 0, 0)))), "not in time order"),
    (dict(sightings=((1.0, "r", (0, 0, 0)),)), "is not a Sighting"),
    (dict(first_seen=3.0, last_seen=4.0, sightings=(Sighting(1.0, "r", (0, 0, 0)),)), "lie outside first_seen 3.0"),
])
def test_time_field_errors_name_the_object_and_value(kwargs, match):
    with pytest.raises(FormatError, match=match):
        SceneObject("cup_9", "cup", (0, 0, 0), **kwargs)


@pytest.mark.parametrize("args, match", [
    ((-5.0, "room_1", (0, 0, 0)), "sighting time -5.0"),
    ((1.0, "room 1", (0, 0, 0)), "sighting room 'room 1' is not a valid id"),
    ((1.0, "room_1", (0, 0)), "sighting at 1.0 position .* has 2 coordinates"),
    ((1.0, "room_1", (0, 0, float("inf"))), "non-finite"),
])
def test_sighting_errors(args, match):
    with pytest.raises(FormatError, match=match):
        Sighting(*args)
