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
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass

from tsm_kg.errors import FormatError, UnknownNodeError
from tsm_kg.model._common import Point3, check_finite, check_id, check_point

#: Relation predicates are lower-case names; Visual Genome's may hold single spaces ("in front of").
PREDICATE_PATTERN = re.compile(r"[a-z][a-z0-9_]*( [a-z0-9_]+)*\Z")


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
    """

    id: str
    label: str
    position: Point3
    sigma: Point3 = (0.0, 0.0, 0.0)
    labels: tuple[tuple[str, float], ...] = ()
    points: int = 0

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
