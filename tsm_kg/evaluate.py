"""A built TSM against ground truth: objects, relations, doors, edges, routes, room labels, video split.

The paper could not measure its scene graphs ("no quantitative
evaluation"); with the simulator's ``truth.json`` (or any truth in the same
JSON form, docs/evaluate.md) this module does. Every figure is a plain
count or ratio, worked out as follows.

1. **Nodes.** A built room stands for the true room whose rectangles
   (``rects``) hold its position, else the true room nearest to it. A built
   door stands for the true door nearest to its position, one to one
   (greedy by distance) within ``door_tolerance`` (1.0 m).
2. **Objects.** Built and true objects are matched one to one, per label,
   by the Hungarian assignment (:func:`scipy.optimize.linear_sum_assignment`)
   of least total centre distance among pairs whose 3-D centres lie within
   ``radius`` (0.5 m); pairs farther apart never match (they cost more than
   every feasible pair together, so the assignment first maximises the
   number of matches). Precision = matched / built objects, recall =
   matched / true objects. A built object that matches nothing although a
   true object of its label lies within ``radius`` is a **duplicate**
   (that true object already has its match). Only rooms whose positions are
   in the map frame are compared: a room in its sequence's own frame
   (``"frame": "sequence"``) is compared after mapping its objects by the
   truth's ``rooms.<id>.align`` (4x4, sequence to map) where given, and is
   otherwise left out (its objects and the true objects of its true room
   are counted under ``objects.skipped``). Per built room (``objects.per_room``,
   the table ``tsm-kg evaluate`` prints): objects **found** (matched to a true
   object of the room's true room), **missed** (true objects of that room
   that nothing matched), **extra** (matched nothing, not a duplicate),
   **duplicates**, **wrong room** (matched to a true object of another
   room: seen through a door and filed under the wrong room) and
   **filed elsewhere** (true objects of this room matched in another built
   room), each with the labels; the room's precision is found over built,
   and :func:`room_precision` the same over all compared rooms.
3. **Relations.** A built relation ``s p o`` is right when the true
   objects matched to ``s`` and ``o`` have the true relation ``p``.
   Precision and recall per predicate, over the predicates the truth
   annotates (its ``predicates`` list, else those its relations use);
   relations of other predicates are counted, not scored.
4. **Doors.** A matched door's rooms are right when the true rooms of its
   two built rooms are the true door's two rooms.
5. **Edges.** Built edges ``(source, target, behaviour, room)`` are mapped
   through the node matching and compared as sets with the true edges:
   precision, recall, and the behaviour accuracy of edges whose ends match
   a true edge. Distance error against a true ``distance`` where the truth
   gives one; the truth of the simulator gives none, so each built distance
   is also divided by the straight line between the edge's own two nodes (a
   path is never shorter: ``ratio >= 1`` up to the grid's quantisation).
6. **Routes.** For every true route the built map's shortest route between
   the matched rooms; exact when its node sequence, mapped, is the true
   one (and, separately, when its text is the true text).
7. **Room labels.** The category of each built room's label against its
   true room's (``bedroom_2`` and ``bedroom_1`` agree: numbering depends
   on the order of ids).
8. **Split.** With the build's ``report.json`` ``frame_ranges`` per room and
   the truth's ``frame_rooms`` (the true room of every frame of the
   exploration video, ``null`` for none), the share of frames with a true
   room that were assigned to a built room standing for it.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject
>>> built = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 1.0), SceneGraph((
...     SceneObject("cup_7", "cup", (1.2, 1.0, 0.9)),)))}, {}))
>>> truth = {"rooms": {"r1": {"label": "kitchen_1", "position": [1.0, 1.0]}},
...          "objects": [{"id": "cup_1", "label": "cup", "room": "r1", "center": [1.0, 1.0, 0.9]}]}
>>> s = evaluate(built, truth)
>>> s["objects"]["matched"], s["objects"]["precision"], s["objects"]["recall"]
(1, 1.0, 1.0)
"""

from __future__ import annotations

import math
import os
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import FormatError, NoRouteError, TsmError, UnknownNodeError
from tsm_kg.io.truth import check_frame_rooms, check_report, read_truth
from tsm_kg.model import TSM, CoordinateFrame, category_of
from tsm_kg.topology.matching import match_points

__all__ = ["evaluate", "evaluate_dir", "match_objects", "summary_lines", "per_room_lines", "room_precision"]


def _ratio(n: float, d: float) -> float | None:
    return round(n / d, 6) if d else None


# --------------------------------------------------------------------------- node matching


def _in_rects(p: Sequence[float], rects: Sequence[Sequence[float]]) -> bool:
    return any(r[0] <= p[0] <= r[2] and r[1] <= p[1] <= r[3] for r in rects)


def _room_map(tsm: TSM, truth: Mapping[str, Any]) -> dict[str, str]:
    """Built room -> true room (rectangles first, else nearest position)."""
    rooms = truth["rooms"]
    out = {}
    for rid, room in tsm.rooms.items():
        inside = [t for t, tr in rooms.items() if _in_rects(room.position, tr.get("rects", ()))]
        if inside:
            out[rid] = inside[0]
        elif rooms:
            out[rid] = min(rooms, key=lambda t: math.dist(room.position, rooms[t]["position"]))
    return out


def _door_map(tsm: TSM, truth: Mapping[str, Any], tolerance: float) -> dict[str, str]:
    """Built door -> true door, one to one by least total distance within ``tolerance`` (as the segmentation scorer)."""
    doors = truth.get("doors", {})
    built, true = list(tsm.doors), list(doors)
    pairs = match_points([tsm.doors[d].position for d in built], [doors[t]["position"] for t in true], tolerance)
    return {built[i]: true[j] for i, j, _ in pairs}


# --------------------------------------------------------------------------- objects


def match_objects(
    built: Sequence[tuple[str, str, Sequence[float]]],
    true: Sequence[tuple[str, str, Sequence[float]]],
    radius: float = 0.5,
) -> dict[str, str]:
    """One-to-one matching of ``(id, label, centre)`` lists: same label, centres within ``radius``.

    Per label, the Hungarian assignment of least total distance among the
    pairs within ``radius`` that first maximises the number of pairs.

    >>> match_objects([("a", "cup", (0, 0, 0)), ("b", "cup", (1, 0, 0))],
    ...               [("x", "cup", (0.9, 0, 0)), ("y", "cup", (0.3, 0, 0))])
    {'a': 'y', 'b': 'x'}
    """
    from scipy.optimize import linear_sum_assignment

    by_label: dict[str, tuple[list, list]] = defaultdict(lambda: ([], []))
    for item in built:
        by_label[item[1]][0].append(item)
    for item in true:
        by_label[item[1]][1].append(item)
    out: dict[str, str] = {}
    for label in sorted(by_label):
        bs, ts = by_label[label]
        if not bs or not ts:
            continue
        d = np.array([[math.dist(b[2], t[2]) for t in ts] for b in bs])
        big = radius * (len(bs) + len(ts) + 1) + 1.0
        cost = np.where(d <= radius, d, big)
        rows, cols = linear_sum_assignment(cost)
        for i, j in zip(rows, cols):
            if d[i, j] <= radius:
                out[bs[i][0]] = ts[j][0]
    return dict(sorted(out.items()))


def _to_map(align: Sequence[Sequence[float]], p: Sequence[float]) -> tuple[float, float, float]:
    m = np.asarray(align, dtype=float)
    v = m @ np.array([p[0], p[1], p[2], 1.0])
    return (float(v[0]), float(v[1]), float(v[2]))


# --------------------------------------------------------------------------- the evaluation


def evaluate(
    tsm: TSM,
    truth: Mapping[str, Any],
    *,
    report: Mapping[str, Any] | None = None,
    radius: float = 0.5,
    door_tolerance: float = 1.0,
) -> dict[str, Any]:
    """Score ``tsm`` against ``truth`` (module docstring); return a JSON-ready dict.

    Parameters
    ----------
    tsm : TSM
        The built map.
    truth : mapping
        The truth JSON (docs/evaluate.md): ``rooms`` is required; ``doors``,
        ``edges``, ``routes``, ``objects``, ``relations``, ``predicates`` and
        ``frame_rooms`` are scored when present.
    report : mapping, optional
        The build's ``report.json``, for the split (``rooms.<id>.frame_ranges``).
    radius : float
        Largest centre distance, metres, for an object match.
    door_tolerance : float
        Largest door-midpoint distance, metres, for a door match.

    Returns
    -------
    dict
        ``rooms``, ``labels``, ``objects``, ``relations``, ``doors``,
        ``edges``, ``routes`` and ``split`` (``None`` where the truth or the
        report lacks what it needs); ratios are ``None`` where their
        denominator is 0.
    """
    room_map = _room_map(tsm, truth)
    door_map = _door_map(tsm, truth, door_tolerance)
    node_map = {**room_map, **door_map}
    out: dict[str, Any] = {}

    true_rooms = truth["rooms"]
    hit = set(room_map.values())
    out["rooms"] = {
        "built": len(tsm.rooms), "true": len(true_rooms), "true_rooms_found": len(hit),
        "map": dict(sorted(room_map.items())),
    }
    right = [rid for rid, t in room_map.items() if tsm.rooms[rid].category == category_of(true_rooms[t]["label"])]
    auto = [rid for rid, r in tsm.rooms.items() if r.label_confidence is not None]
    out["labels"] = {
        "rooms": len(room_map), "right": len(right), "accuracy": _ratio(len(right), len(room_map)),
        "automatic": len(auto), "automatic_right": len(set(auto) & set(right)),
        "wrong": {rid: [tsm.rooms[rid].label, true_rooms[t]["label"]] for rid, t in sorted(room_map.items()) if rid not in right},
    }
    out["objects"], obj_map = _objects(tsm, truth, room_map, radius)
    out["relations"] = _relations(tsm, truth, obj_map, {o for rid in _compared(tsm, truth) for o in _ids(tsm, rid)})
    out["doors"] = _doors(tsm, truth, room_map, door_map)
    out["edges"] = _edges(tsm, truth, node_map) if "edges" in truth else None
    out["routes"] = _routes(tsm, truth, room_map, node_map) if "routes" in truth else None
    out["split"] = _split(truth, report, room_map) if report is not None and "frame_rooms" in truth else None
    return out


def _ids(tsm: TSM, rid: str) -> list[str]:
    return [o.id for o in tsm.rooms[rid].scene_graph.objects]


def _compared(tsm: TSM, truth: Mapping[str, Any]) -> list[str]:
    rooms = truth["rooms"]
    return [rid for rid, r in tsm.rooms.items() if r.frame != CoordinateFrame.SEQUENCE or "align" in rooms.get(rid, {})]


def _objects(tsm: TSM, truth: Mapping[str, Any], room_map: Mapping[str, str], radius: float) -> tuple[dict[str, Any], dict[str, str]]:
    true_objects = truth.get("objects", [])
    compared = set(_compared(tsm, truth))
    skipped_rooms = sorted(set(tsm.rooms) - compared)
    # True rooms that only skipped built rooms stand for are left out on the truth side too.
    true_kept = {room_map[r] for r in compared if r in room_map}
    true_skipped = {room_map[r] for r in skipped_rooms if r in room_map} - true_kept
    built = []
    for rid in sorted(compared):
        room = tsm.rooms[rid]
        align = truth["rooms"].get(rid, {}).get("align") if room.frame == CoordinateFrame.SEQUENCE else None
        for o in room.scene_graph.objects:
            built.append((o.id, o.label, _to_map(align, o.position) if align else tuple(o.position)))
    true = [(t["id"], t["label"], tuple(t["center"])) for t in true_objects if t.get("room") not in true_skipped]
    m = match_objects(built, true, radius)
    unmatched = [b for b in built if b[0] not in m]
    dup = [b[0] for b in unmatched if any(t[1] == b[1] and math.dist(t[2], b[2]) <= radius for t in true)]
    errors = [math.dist(b[2], t[2]) for b in built for t in true if m.get(b[0]) == t[0]]
    matched_true = set(m.values())
    per_label: dict[str, dict[str, int]] = {}
    for lbl in sorted({b[1] for b in built} | {t[1] for t in true}):
        per_label[lbl] = {
            "built": sum(b[1] == lbl for b in built), "true": sum(t[1] == lbl for t in true),
            "matched": sum(b[1] == lbl and b[0] in m for b in built),
        }
    res = {
        "built": len(built), "true": len(true), "matched": len(m),
        "precision": _ratio(len(m), len(built)), "recall": _ratio(len(m), len(true)),
        "duplicates": len(dup), "duplicate_ids": dup,
        "missed": sorted(t[0] for t in true if t[0] not in matched_true),
        "false": sorted(b[0] for b in unmatched if b[0] not in dup),
        "mean_centre_error": round(sum(errors) / len(errors), 6) if errors else None,
        "median_centre_error": round(float(np.median(errors)), 6) if errors else None,
        "per_label": per_label,
        "per_room": _per_room(tsm, truth, room_map, sorted(compared), built, true, m, set(dup)),
        "skipped": {"rooms": skipped_rooms,
                    "built_objects": sum(len(tsm.rooms[r].scene_graph.objects) for r in skipped_rooms),
                    "true_objects": sum(1 for t in true_objects if t.get("room") in true_skipped)},
        "map": m,
    }
    return res, m


def _per_room(tsm: TSM, truth: Mapping[str, Any], room_map: Mapping[str, str], compared: Sequence[str],
              built: Sequence[tuple], true: Sequence[tuple], m: Mapping[str, str], dup: set[str]) -> dict[str, Any]:
    """Per built room: what it found, missed, has extra or twice, and what it holds of other rooms."""
    true_room = {t["id"]: t.get("room") for t in truth.get("objects", [])}
    label = {t[0]: t[1] for t in true}
    where = {b[0]: rid for rid in compared for b in built if b[0] in _ids(tsm, rid)}
    found_in = {tid: where[bid] for bid, tid in m.items()}
    out: dict[str, Any] = {}
    for rid in compared:
        t_room = room_map.get(rid)
        mine = [b for b in built if where.get(b[0]) == rid]
        found = [b for b in mine if b[0] in m and true_room.get(m[b[0]]) == t_room]
        wrong = [[b[1], true_room.get(m[b[0]])] for b in mine if b[0] in m and true_room.get(m[b[0]]) != t_room]
        extra = sorted(b[1] for b in mine if b[0] not in m and b[0] not in dup)
        twice = sorted(b[1] for b in mine if b[0] in dup)
        own = [t for t in true if true_room.get(t[0]) == t_room]
        missed = sorted(label[t[0]] for t in own if t[0] not in found_in)
        elsewhere = sorted([label[t[0]], found_in[t[0]]] for t in own if t[0] in found_in and found_in[t[0]] != rid)
        out[rid] = {
            "true_room": t_room, "built": len(mine), "true": len(own), "found": len(found),
            "missed": missed, "extra": extra, "duplicates": twice, "wrong_room": sorted(wrong),
            "found_elsewhere": elsewhere,
            "precision": _ratio(len(found), len(mine)), "recall": _ratio(len(found), len(own)),
        }
    return out


def room_precision(per_room: Mapping[str, Any]) -> float | None:
    """Objects in the right room over all built objects of the compared rooms (the per-room object precision)."""
    return _ratio(sum(r["found"] for r in per_room.values()), sum(r["built"] for r in per_room.values()))


def _relations(tsm: TSM, truth: Mapping[str, Any], obj_map: Mapping[str, str], compared: set[str]) -> dict[str, Any]:
    true_rel = {(r["subject"], r["predicate"], r["object"]) for r in truth.get("relations", [])}
    predicates = list(truth.get("predicates") or sorted({p for _, p, _ in true_rel}))
    built_rel = {(r.subject, r.predicate, r.object) for room in tsm.rooms.values() for r in room.scene_graph.relations
                 if r.subject in compared and r.object in compared}
    mapped = {(obj_map.get(s), p, obj_map.get(o)) for s, p, o in built_rel}
    per: dict[str, Any] = {}
    for p in predicates:
        b = [r for r in built_rel if r[1] == p]
        ok = [r for r in b if (obj_map.get(r[0]), p, obj_map.get(r[2])) in true_rel]
        t = [r for r in true_rel if r[1] == p]
        found = [r for r in t if r in mapped]
        per[p] = {"built": len(b), "true": len(t), "right": len(ok), "found": len(found),
                  "precision": _ratio(len(ok), len(b)), "recall": _ratio(len(found), len(t))}
    other = Counter(p for _, p, _ in built_rel if p not in predicates)
    return {"per_predicate": per, "unscored": dict(sorted(other.items()))}


def _doors(tsm: TSM, truth: Mapping[str, Any], room_map: Mapping[str, str], door_map: Mapping[str, str]) -> dict[str, Any]:
    true_doors = truth.get("doors", {})
    right, wrong = [], {}
    for did, tid in sorted(door_map.items()):
        built_rooms = sorted(room_map.get(r, "?") for r in tsm.doors[did].rooms)
        if built_rooms == sorted(true_doors[tid]["rooms"]):
            right.append(did)
        else:
            wrong[did] = {"true_door": tid, "rooms": built_rooms, "true_rooms": sorted(true_doors[tid]["rooms"])}
    return {
        "built": len(tsm.doors), "true": len(true_doors), "matched": len(door_map),
        "precision": _ratio(len(door_map), len(tsm.doors)), "recall": _ratio(len(door_map), len(true_doors)),
        "rooms_right": len(right), "rooms_accuracy": _ratio(len(right), len(door_map)), "wrong": wrong,
        "map": dict(sorted(door_map.items())),
    }


def _edges(tsm: TSM, truth: Mapping[str, Any], node_map: Mapping[str, str]) -> dict[str, Any]:
    true_edges = {(e["source"], e["target"], e["behavior"], e["room"]): e for e in truth["edges"]}
    by_ends = {(s, t): b for s, t, b, _ in true_edges}
    right, ends_right, behaviour_right = 0, 0, 0
    found: set[tuple] = set()
    errors, ratios = [], []
    for e in tsm.edges:
        key = (node_map.get(e.source), node_map.get(e.target), e.behavior.value, node_map.get(e.room))
        if (key[0], key[1]) in by_ends:
            ends_right += 1
            behaviour_right += by_ends[(key[0], key[1])] == key[2]
        if key in true_edges:
            right += 1
            found.add(key)
            if "distance" in true_edges[key]:
                errors.append(abs(e.distance - float(true_edges[key]["distance"])))
        straight = math.dist(tsm.topo.node(e.source).position, tsm.topo.node(e.target).position)
        if straight > 0:
            ratios.append(e.distance / straight)
    n = len(tsm.edges)
    return {
        "built": n, "true": len(true_edges), "right": right,
        "precision": _ratio(right, n), "recall": _ratio(len(found), len(true_edges)),
        "behaviour_accuracy": _ratio(behaviour_right, ends_right),
        "distance_mae": round(sum(errors) / len(errors), 6) if errors else None,
        "distance_to_straight_line": {
            "edges": len(ratios),
            "min": round(min(ratios), 6) if ratios else None,
            "mean": round(sum(ratios) / len(ratios), 6) if ratios else None,
            "max": round(max(ratios), 6) if ratios else None,
        },
    }


def _routes(tsm: TSM, truth: Mapping[str, Any], room_map: Mapping[str, str], node_map: Mapping[str, str]) -> dict[str, Any]:
    from tsm_kg.topology.routes import route

    inverse: dict[str, str] = {}
    for rid in sorted(room_map):
        inverse.setdefault(room_map[rid], rid)
    exact, text_exact, wrong = 0, 0, []
    for r in truth["routes"]:
        s, t = inverse.get(r["source"]), inverse.get(r["target"])
        try:
            if s is None or t is None:
                raise UnknownNodeError(f"no built room stands for {r['source'] if s is None else r['target']}")
            got = route(tsm, s, t)
        except (NoRouteError, UnknownNodeError) as exc:
            wrong.append({"source": r["source"], "target": r["target"], "error": str(exc)})
            continue
        nodes = [node_map.get(n, n) for n in got.nodes]
        if nodes == list(r["nodes"]):
            exact += 1
        else:
            wrong.append({"source": r["source"], "target": r["target"], "nodes": nodes, "true_nodes": list(r["nodes"])})
        text_exact += got.text == r.get("text")
    n = len(truth["routes"])
    return {"true": n, "exact": exact, "exactness": _ratio(exact, n), "text_exact": text_exact, "wrong": wrong}


def _split(truth: Mapping[str, Any], report: Mapping[str, Any], room_map: Mapping[str, str]) -> dict[str, Any]:
    frame_rooms = truth["frame_rooms"]
    assigned: dict[int, str] = {}
    for rid, info in (report.get("rooms") or {}).items():
        for first, last in (info or {}).get("frame_ranges", []):
            for i in range(int(first), int(last) + 1):
                assigned[i] = rid
    scored = [i for i, t in enumerate(frame_rooms) if t is not None]
    right = sum(1 for i in scored if i in assigned and room_map.get(assigned[i]) == frame_rooms[i])
    unassigned = sum(1 for i in scored if i not in assigned)
    return {"frames": len(frame_rooms), "scored": len(scored), "right": right, "unassigned": unassigned,
            "accuracy": _ratio(right, len(scored))}


# --------------------------------------------------------------------------- files and text


def evaluate_dir(
    out: str | os.PathLike[str],
    truth_path: str | os.PathLike[str],
    *,
    frames: str | os.PathLike[str] | None = None,
    **kwargs: Any,
) -> dict[str, Any]:
    """Evaluate a build folder (``tsm.json``, optional ``report.json``) or a ``tsm.json`` against a truth file.

    ``frames`` names a JSON file whose ``frame_rooms`` (the true room of
    every frame of the exploration video, such as the simulator's
    ``exploration_truth.json``) replaces the truth's own; ``kwargs`` go to
    :func:`evaluate`.
    """
    from tsm_kg.io.files import read_json
    from tsm_kg.io.tsmfile import read_tsm, tsm_file

    tsm = read_tsm(out)
    report_path = tsm_file(out).parent / "report.json"
    report = None
    if os.path.lexists(report_path):
        report = check_report(read_json(report_path, "build report"), str(report_path))
    truth = read_truth(truth_path)
    if frames is not None:
        p = Path(frames)
        extra = read_json(p, "frames file")
        if not isinstance(extra, dict) or not isinstance(extra.get("frame_rooms"), list):
            raise FormatError(f"{p}: expected a JSON object with a 'frame_rooms' list (the true room of every frame)")
        truth = {**truth, "frame_rooms": check_frame_rooms(extra["frame_rooms"], str(p))}
    try:
        return evaluate(tsm, truth, report=report, **kwargs)
    except (KeyError, TypeError, IndexError, ValueError) as exc:
        if isinstance(exc, TsmError):
            raise
        raise FormatError(f"{truth_path}: truth file lacks or mistypes a field: {exc!r} (docs/evaluate.md)") from None


def _f(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3f}"


def per_room_lines(per_room: Mapping[str, Any]) -> list[str]:
    """The per-room object table: found, missed, extra, duplicates and wrong room, with the labels."""
    if not per_room:
        return []
    lines = [f"objects per room (in the right room: precision {_f(room_precision(per_room))}):",
             f"  {'room':<9} {'true':<9} {'built':>5} {'found':>5} {'missed':>6} {'extra':>5} {'dup':>3} {'wrong':>5}"
             f"  {'P':>5} {'R':>5}  labels"]
    for rid, r in per_room.items():
        detail = []
        for key, name in (("missed", "missed"), ("extra", "extra"), ("duplicates", "twice")):
            if r[key]:
                detail.append(f"{name}: {', '.join(r[key])}")
        if r["wrong_room"]:
            detail.append("wrong room: " + ", ".join(f"{lab} (of {room})" for lab, room in r["wrong_room"]))
        if r["found_elsewhere"]:
            detail.append("filed elsewhere: " + ", ".join(f"{lab} (in {room})" for lab, room in r["found_elsewhere"]))
        lines.append(f"  {rid:<9} {str(r['true_room']):<9} {r['built']:>5} {r['found']:>5} {len(r['missed']):>6} "
                     f"{len(r['extra']):>5} {len(r['duplicates']):>3} {len(r['wrong_room']):>5}  {_f(r['precision']):>5} "
                     f"{_f(r['recall']):>5}  {'; '.join(detail)}")
    return lines


def summary_lines(s: Mapping[str, Any]) -> list[str]:
    """The human summary of an evaluation, one line per figure group."""
    o, d, lab = s["objects"], s["doors"], s["labels"]
    lines = [
        f"rooms: {s['rooms']['built']} built for {s['rooms']['true']} true ({s['rooms']['true_rooms_found']} found)",
        f"room labels: {lab['right']}/{lab['rooms']} right ({_f(lab['accuracy'])}), {lab['automatic']} automatic",
        f"objects: precision {_f(o['precision'])} recall {_f(o['recall'])} ({o['matched']} matched of {o['built']} built,"
        f" {o['true']} true), duplicates {o['duplicates']}, centre error mean {_f(o['mean_centre_error'])} m,"
        f" median {_f(o['median_centre_error'])} m",
    ]
    if o["skipped"]["rooms"]:
        lines.append(f"  not compared (sequence frame, no align): {', '.join(o['skipped']['rooms'])}")
    lines.extend(per_room_lines(o["per_room"]))
    for p, r in s["relations"]["per_predicate"].items():
        lines.append(f"relation {p}: precision {_f(r['precision'])} recall {_f(r['recall'])} ({r['right']}/{r['built']} built right, {r['found']}/{r['true']} true found)")
    lines.append(f"doors: {d['matched']}/{d['true']} matched, rooms right {d['rooms_right']}/{d['matched']}")
    if s["edges"] is not None:
        e = s["edges"]
        lines.append(f"edges: precision {_f(e['precision'])} recall {_f(e['recall'])}, behaviour accuracy {_f(e['behaviour_accuracy'])},"
                     f" distance / straight line {_f(e['distance_to_straight_line']['min'])}..{_f(e['distance_to_straight_line']['max'])}"
                     + (f", distance MAE {_f(e['distance_mae'])} m" if e["distance_mae"] is not None else ""))
    if s["routes"] is not None:
        r = s["routes"]
        lines.append(f"routes: {r['exact']}/{r['true']} exact, {r['text_exact']} with the exact text")
    if s["split"] is not None:
        sp = s["split"]
        lines.append(f"split: {sp['right']}/{sp['scored']} frames right ({_f(sp['accuracy'])}), {sp['unassigned']} unassigned")
    return lines
