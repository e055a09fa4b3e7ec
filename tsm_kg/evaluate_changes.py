"""An updated build against the truth of what changed: precision and recall per status (docs/living.md).

The truth is a ``changes.json`` (:mod:`tsm_kg.sim.changes` writes one): every
piece of either visit with its ``status`` (``stayed``, ``moved``, ``added``,
``removed``) and its ``before`` / ``after`` room and centre. Sightings at or
after ``since`` (the file's ``offset``: when the second visit began) belong
to the second visit. Each built object gets

- a **predicted status**: ``new`` when first seen at or after ``since``,
  else ``absent`` or ``moved`` as its status says, else ``kept``;
- an **identity**: an object seen before ``since`` is matched by the place
  it had then (its last sighting before ``since``) with the truth's
  ``before`` centres, a new one by its place now with the ``after``
  centres; one to one per label within ``radius``
  (:func:`tsm_kg.evaluate.match_objects`).

A prediction is right when its identity's true status is its own
(kept-stayed, moved-moved, new-added, absent-removed) and, for the first
three, the object now lies within ``radius`` of the true ``after`` centre.
Per status, precision = right / predicted and recall = right / true (every
truth piece of that status, also those the first build never found).
``recreated`` counts the new objects whose identity is a piece that stayed:
nodes made again for objects that never moved.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject, Sighting
>>> cup = SceneObject("c1", "cup", (4.0, 1.0, 0.8), status="moved",
...                   sightings=(Sighting(0.0, "r1", (1.0, 1.0, 0.8)), Sighting(100.0, "r1", (4.0, 1.0, 0.8))))
>>> built = TSM(TopoMap({"r1": Room("r1", "kitchen_1", (1.0, 1.0), SceneGraph((cup,)))}, {}))
>>> truth = {"offset": 100.0, "objects": [{"id": "cup_1", "label": "cup", "status": "moved",
...          "before": {"room": "r1", "center": [1.0, 1.0, 0.8]}, "after": {"room": "r1", "center": [4.1, 1.0, 0.8]}}]}
>>> s = evaluate_changes(built, truth)
>>> s["per_status"]["moved"]["precision"], s["per_status"]["moved"]["recall"], s["recreated"]
(1.0, 1.0, 0)
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tsm_kg.errors import FormatError
from tsm_kg.evaluate import match_objects
from tsm_kg.model import TSM, ObjectStatus

__all__ = ["evaluate_changes", "read_changes", "summary_lines", "STATUS_OF"]

#: Predicted status -> the true status it stands for.
STATUS_OF = {"kept": "stayed", "moved": "moved", "new": "added", "absent": "removed"}


def read_changes(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check a ``changes.json``; :class:`FormatError` names the file and the field."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FormatError(f"{p}: no such changes file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(f"{p}: not a JSON file: {exc}") from None
    return check_changes(data, str(p))


def check_changes(data: Any, source: str = "changes.json") -> dict[str, Any]:
    """``data`` if it has the shape of a ``changes.json``, else a :class:`FormatError` naming the field."""
    if not isinstance(data, dict) or not isinstance(data.get("objects"), list):
        raise FormatError(f"{source}: expected an object with an 'objects' list")
    offset = data.get("offset")
    if isinstance(offset, bool) or not isinstance(offset, (int, float)):
        raise FormatError(f"{source}: 'offset' (when the second visit began, seconds) is not a number")
    for i, o in enumerate(data["objects"]):
        where = f"{source}: objects[{i}]"
        if not isinstance(o, dict) or not isinstance(o.get("id"), str) or not isinstance(o.get("label"), str):
            raise FormatError(f"{where}: needs an 'id' and a 'label'")
        if o.get("status") not in STATUS_OF.values():
            raise FormatError(f"{where}: status {o.get('status')!r} is not one of {sorted(STATUS_OF.values())}")
        for side in ("before", "after"):
            place = o.get(side)
            needed = not ((side == "before" and o["status"] == "added") or (side == "after" and o["status"] == "removed"))
            if place is None and not needed:
                continue
            c = place.get("center") if isinstance(place, dict) else None
            if not (isinstance(c, list) and len(c) == 3 and all(isinstance(v, (int, float)) for v in c)):
                raise FormatError(f"{where}.{side}: needs a 'room' and a 'center' [x, y, z]")
    return data


def _ratio(n: int, d: int) -> float | None:
    return round(n / d, 6) if d else None


def evaluate_changes(tsm: TSM, truth: Mapping[str, Any], *, radius: float = 0.5, since: float | None = None
                     ) -> dict[str, Any]:
    """Score the change detection of an updated ``tsm`` against a ``changes.json`` (see the module notes)."""
    import math

    truth = check_changes(dict(truth))
    since = float(truth["offset"]) if since is None else since
    predicted: dict[str, str] = {}
    before_pos: list[tuple[str, str, tuple]] = []
    now_pos: list[tuple[str, str, tuple]] = []
    position: dict[str, tuple] = {}
    for room in tsm.rooms.values():
        for o in room.scene_graph.objects:
            position[o.id] = o.position
            first = o.first_seen if o.timed else None
            if first is not None and first >= since:
                predicted[o.id] = "new"
                now_pos.append((o.id, o.label, o.position))
                continue
            predicted[o.id] = ("absent" if o.status is ObjectStatus.ABSENT else
                               "moved" if o.status is ObjectStatus.MOVED else "kept")
            earlier = [s.position for s in o.sightings if s.time < since]
            before_pos.append((o.id, o.label, earlier[-1] if earlier else o.position))
    pieces = {t["id"]: t for t in truth["objects"]}
    identity = match_objects(before_pos, [(t["id"], t["label"], tuple(t["before"]["center"]))
                                          for t in pieces.values() if t.get("before")], radius)
    identity.update(match_objects(now_pos, [(t["id"], t["label"], tuple(t["after"]["center"]))
                                            for t in pieces.values() if t.get("after")], radius))
    per: dict[str, dict[str, Any]] = {}
    confusion: dict[str, dict[str, int]] = {s: {} for s in STATUS_OF}
    for status, true_status in STATUS_OF.items():
        mine = [oid for oid, s in predicted.items() if s == status]
        right = 0
        for oid in mine:
            t = pieces.get(identity.get(oid, ""))
            got = "unmatched" if t is None else t["status"]
            confusion[status][got] = confusion[status].get(got, 0) + 1
            if t is None or t["status"] != true_status:
                continue
            if status != "absent" and math.dist(position[oid], t["after"]["center"]) > radius:
                continue
            right += 1
        n_true = sum(1 for t in pieces.values() if t["status"] == true_status)
        per[status] = {"predicted": len(mine), "true": n_true, "right": right,
                       "precision": _ratio(right, len(mine)), "recall": _ratio(right, n_true)}
    recreated = sorted(oid for oid, s in predicted.items() if s == "new"
                       and pieces.get(identity.get(oid, ""), {}).get("status") == "stayed")
    # of those, the pieces the map already held a node for: a node made again; the others are pieces the
    # first build never found, seen now for the first time
    known = {identity[oid] for oid, s in predicted.items() if s != "new" and oid in identity}
    again = [oid for oid in recreated if identity.get(oid) in known]
    return {"since": since, "radius": radius, "per_status": per, "confusion": confusion,
            "recreated": len(recreated), "recreated_objects": recreated,
            "made_again": len(again), "made_again_objects": again}


def summary_lines(s: Mapping[str, Any]) -> list[str]:
    """One line per status, and the count of nodes made again for objects that stayed."""
    def f(x: float | None) -> str:
        return "n/a" if x is None else f"{x:.3f}"

    lines = []
    for status, r in s["per_status"].items():
        lines.append(f"changes {status}: precision {f(r['precision'])} recall {f(r['recall'])} "
                     f"({r['right']} right of {r['predicted']} predicted, {r['true']} true)")
    lines.append(f"changes: {s['recreated']} new node(s) for objects that stayed, {s.get('made_again', 0)} of them "
                 f"made again beside a node the map had (the others: pieces the first build never found)")
    return lines
