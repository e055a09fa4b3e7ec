"""The object layer: scene objects, the relations between them, one scene graph per room.

Examples
--------
>>> cup = SceneObject("cup_1", "cup", (1.0, 2.0, 0.8))
>>> table = SceneObject("table_1", "table", (1.0, 2.0, 0.4))
>>> SceneGraph((cup, table), (Relation("cup_1", "on", "table_1", 0.9),)).object("cup_1").label
'cup'
>>> Relation("cup_1", "whatever!!", "table_1")
Traceback (most recent call last):
...
tsm_kg.errors.FormatError: relation cup_1 'whatever!!' table_1: predicate is not a lower-case name (letters, digits, '_', single spaces)

An object of a map that lives (FORMATS.md 10) also carries when it was seen,
where, and what the latest recording found:

>>> seen = (Sighting(100.0, "room_1", (1.0, 2.0, 0.8)), Sighting(200.0, "room_2", (5.0, 1.0, 0.8)))
>>> cup = SceneObject("cup_1", "cup", (5.0, 1.0, 0.8), status="moved", sightings=seen)
>>> cup.status, cup.first_seen, cup.last_seen, cup.timed
(<ObjectStatus.MOVED: 'moved'>, 100.0, 200.0, True)
>>> SceneObject("cup_2", "cup", (0.0, 0.0, 0.0), first_seen=5.0, last_seen=4.0)
Traceback (most recent call last):
...
tsm_kg.errors.FormatError: object cup_2 first_seen 5.0 is later than last_seen 4.0
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass
from enum import StrEnum

from tsm_kg.errors import FormatError, UnknownNodeError
from tsm_kg.model._common import Point3, check_finite, check_id, check_point

#: Relation predicates are lower-case names; Visual Genome's may hold single spaces ("in front of").
PREDICATE_PATTERN = re.compile(r"[a-z][a-z0-9_]*( [a-z0-9_]+)*\Z")


#: The latest time a map accepts, seconds since 1970 (the end of year 9999: RDF writes it as an xsd:dateTime).
MAX_TIME = 253402300799.0


def check_time(value: object, what: str) -> float:
    """``value`` as a float of seconds since 1970 in ``[0, MAX_TIME]``, else a :class:`FormatError` naming ``what``.

    >>> check_time(3, "t")
    3.0
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
            or not 0.0 <= value <= MAX_TIME:
        raise FormatError(f"{what} {value!r} is not a time in seconds since 1970 (0 to {MAX_TIME:.0f})")
    return float(value)


class ObjectStatus(StrEnum):
    """What the latest recording found of an object (FORMATS.md 10)."""

    PRESENT = "present"  #: seen where the map had it, or never looked for since it was first seen
    MOVED = "moved"  #: seen somewhere else than where the map had it (same room or another)
    ABSENT = "absent"  #: its place was seen in the latest recording, and it was not there


@dataclass(frozen=True, slots=True)
class Sighting:
    """One recording's view of an object: when (seconds since 1970), in which room, where (its position then)."""

    time: float
    room: str
    position: Point3

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", check_time(self.time, "sighting time"))
        check_id(self.room, "sighting room")
        object.__setattr__(self, "position", check_point(self.position, 3, f"sighting at {self.time!r} position"))


def _check_score(value: object, what: str) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise FormatError(f"{what} score {value!r} is not a number in [0, 1]")


@dataclass(frozen=True, slots=True)
class SceneObject:
    """One object of a room's scene graph.

    ``position`` is the mean and ``sigma`` the standard deviations of the
    object's 3-D Gaussian (paper eq. 20); ``labels`` are the top-k
    ``(label, score)`` pairs, best first, and ``label`` is the best of them;
    ``points`` is the number of depth points that support the object.

    The time fields belong to a map that was updated from a later recording
    (FORMATS.md 10, ``tsm-kg update``); a map straight from a build leaves
    them unset. ``sightings`` are the object's history, oldest first: one
    :class:`Sighting` per recording that saw it. ``first_seen`` and
    ``last_seen`` default to the first and last sighting's times, and bound
    them when given; ``status`` is what the latest recording found. An object
    is *timed* when it has a ``first_seen``; then it also has a
    ``last_seen``, and the other way round.
    """

    id: str
    label: str
    position: Point3
    sigma: Point3 = (0.0, 0.0, 0.0)
    labels: tuple[tuple[str, float], ...] = ()
    points: int = 0
    first_seen: float | None = None
    last_seen: float | None = None
    status: ObjectStatus = ObjectStatus.PRESENT
    sightings: tuple[Sighting, ...] = ()

    def __post_init__(self) -> None:
        check_id(self.id, "object id")
        if not isinstance(self.label, str) or not self.label:
            raise FormatError(f"object {self.id} label {self.label!r} is not a non-empty string")
        object.__setattr__(self, "position", check_point(self.position, 3, f"object {self.id} position"))
        object.__setattr__(self, "sigma", check_point(self.sigma, 3, f"object {self.id} sigma"))
        if any(s < 0 for s in self.sigma):
            raise FormatError(f"object {self.id} sigma {self.sigma!r} has a negative deviation")
        labels = []
        for pair in self.labels:
            if len(pair) != 2 or not isinstance(pair[0], str):
                raise FormatError(f"object {self.id} labels entry {pair!r} is not a (label, score) pair")
            check_finite((pair[1],), f"object {self.id} label {pair[0]!r} score")
            labels.append((pair[0], float(pair[1])))
        object.__setattr__(self, "labels", tuple(labels))
        if isinstance(self.points, bool) or not isinstance(self.points, int) or self.points < 0:
            raise FormatError(f"object {self.id} points {self.points!r} is not a whole number >= 0")
        self._check_time_fields()

    def _check_time_fields(self) -> None:
        try:
            status = ObjectStatus(self.status)
        except ValueError:
            raise FormatError(f"object {self.id} status {self.status!r} is not one of "
                              f"{', '.join(s.value for s in ObjectStatus)}") from None
        object.__setattr__(self, "status", status)
        sightings = tuple(self.sightings)
        for s in sightings:
            if not isinstance(s, Sighting):
                raise FormatError(f"object {self.id} sighting {s!r} is not a Sighting")
        for a, b in zip(sightings, sightings[1:]):
            if b.time < a.time:
                raise FormatError(f"object {self.id} sightings are not in time order ({a.time!r} before {b.time!r})")
        object.__setattr__(self, "sightings", sightings)
        first, last = self.first_seen, self.last_seen
        if sightings:
            first = sightings[0].time if first is None else first
            last = sightings[-1].time if last is None else last
        if (first is None) != (last is None):
            raise FormatError(f"object {self.id} has only one of first_seen and last_seen")
        if first is None:
            if status is not ObjectStatus.PRESENT:
                raise FormatError(f"object {self.id} status {status.value!r} needs first_seen and last_seen")
            return
        first = check_time(first, f"object {self.id} first_seen")
        last = check_time(last, f"object {self.id} last_seen")
        if first > last:
            raise FormatError(f"object {self.id} first_seen {first!r} is later than last_seen {last!r}")
        if sightings and not (first <= sightings[0].time and sightings[-1].time <= last):
            raise FormatError(f"object {self.id} sightings from {sightings[0].time!r} to {sightings[-1].time!r} "
                              f"lie outside first_seen {first!r} .. last_seen {last!r}")
        object.__setattr__(self, "first_seen", first)
        object.__setattr__(self, "last_seen", last)

    @property
    def timed(self) -> bool:
        """Whether the object carries the time fields of a map that lives (FORMATS.md 10)."""
        return self.first_seen is not None


@dataclass(frozen=True, slots=True)
class Relation:
    """A directed relation ``subject predicate object`` between two objects of one room.

    ``predicate`` is a lower-case name (``on``, ``next_to``, Visual Genome's
    ``in front of``); ``score`` its confidence in [0, 1].
    """

    subject: str
    predicate: str
    object: str
    score: float = 1.0

    def __post_init__(self) -> None:
        check_id(self.subject, "relation subject")
        check_id(self.object, "relation object")
        if not isinstance(self.predicate, str) or not PREDICATE_PATTERN.match(self.predicate):
            raise FormatError(f"relation {self.subject} {self.predicate!r} {self.object}: predicate is not a "
                              f"lower-case name (letters, digits, '_', single spaces)")
        _check_score(self.score, f"relation {self.subject} {self.predicate} {self.object}")


@dataclass(frozen=True, slots=True)
class SceneGraph:
    """The objects of one room and the relations among them."""

    objects: tuple[SceneObject, ...] = ()
    relations: tuple[Relation, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "objects", tuple(self.objects))
        object.__setattr__(self, "relations", tuple(self.relations))
        ids = [o.id for o in self.objects]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise FormatError(f"scene graph has duplicate object ids {dup}")
        known = set(ids)
        for r in self.relations:
            for end in (r.subject, r.object):
                if end not in known:
                    raise FormatError(f"relation {r.subject} {r.predicate} {r.object} names unknown object {end!r}")

    def object(self, object_id: str) -> SceneObject:
        """Return the object with id ``object_id``; raise :class:`UnknownNodeError` if absent."""
        for o in self.objects:
            if o.id == object_id:
                return o
        raise UnknownNodeError(f"no object {object_id!r} in this scene graph")


EMPTY_SCENE_GRAPH = SceneGraph()
