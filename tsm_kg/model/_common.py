"""Shared pieces of the model: id and coordinate checks, and a read-only mapping.

Imports only :mod:`tsm_kg.errors`.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Iterable, Iterator, Mapping
from typing import Any, TypeVar

from tsm_kg.errors import FormatError

Point2 = tuple[float, float]
Point3 = tuple[float, float, float]

ID_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")

K = TypeVar("K")
V = TypeVar("V")


def check_id(value: object, what: str = "id") -> str:
    """Return ``value`` if it is a valid node/object id, else raise :class:`FormatError`.

    >>> check_id("room_1")
    'room_1'
    """
    if not isinstance(value, str) or not ID_PATTERN.match(value):
        raise FormatError(f"{what} {value!r} is not a valid id (expected [A-Za-z][A-Za-z0-9_]*)")
    return value


def check_finite(values: tuple[float, ...], what: str) -> None:
    """Raise :class:`FormatError` naming ``what`` if a coordinate is not a finite number."""
    for v in values:
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise FormatError(f"{what} {values!r} has a non-finite or non-numeric coordinate")


def check_point(value: Any, n: int, what: str) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` finite floats, else a :class:`FormatError` naming ``what``."""
    try:
        point = tuple(value)
    except TypeError:
        raise FormatError(f"{what} {value!r} is not a list of {n} numbers") from None
    if len(point) != n:
        raise FormatError(f"{what} {value!r} has {len(point)} coordinates, expected {n}")
    check_finite(point, what)
    return tuple(float(v) for v in point)


class FrozenMap(Mapping[K, V]):
    """A read-only mapping that keeps insertion order, pickles, and compares like a dict.

    The model's mapping fields (``TopoMap.rooms``, ``TopoMap.doors``,
    ``Door.points``) hold one, so no caller can change a map past the checks
    of ``__post_init__``. Unlike :class:`types.MappingProxyType` it survives
    ``pickle`` (the build sends scene graphs between processes).

    >>> m = FrozenMap({"a": 1})
    >>> m["a"], dict(m) == {"a": 1}, m == {"a": 1}
    (1, True, True)
    >>> m["b"] = 2
    Traceback (most recent call last):
    ...
    TypeError: 'FrozenMap' object does not support item assignment
    """

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[K, V] | Iterable[tuple[K, V]] = ()) -> None:
        object.__setattr__(self, "_data", dict(data))

    def __getitem__(self, key: K) -> V:
        return self._data[key]

    def __iter__(self) -> Iterator[K]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __contains__(self, key: object) -> bool:
        return key in self._data

    def __eq__(self, other: object) -> bool:
        if isinstance(other, FrozenMap):
            return self._data == other._data
        if isinstance(other, Mapping):
            return self._data == dict(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(tuple(self._data.items()))

    def __repr__(self) -> str:
        return f"FrozenMap({self._data!r})"

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("FrozenMap is read-only")

    def __reduce__(self) -> tuple[Any, ...]:
        return (FrozenMap, (self._data,))


def freeze(value: Mapping[K, V] | None) -> FrozenMap[K, V]:
    """A :class:`FrozenMap` of ``value`` (the same object if it already is one)."""
    if isinstance(value, FrozenMap):
        return value
    return FrozenMap(value or {})
