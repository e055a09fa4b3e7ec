"""``tsm-kg update``: a build and a new recording in, the updated build out (FORMATS.md 10).

:func:`update` runs these stages, each timed in ``report.json``'s ``stages``:

``read``
    the build folder OUT: ``tsm.json``, ``appearance.json`` (what the
    pipeline knew of each object beyond the TSM; without it objects are
    compared by label and place alone) and ``report.json`` (the time of the
    recording each room was built from, for objects that carry no time yet);
``config``
    the new recording's build configuration (FORMATS.md 5);
``topology``
    the configuration's topology against the build's: the same rooms (ids,
    labels, positions) and doors (ids, jambs, rooms), or an
    :class:`~tsm_kg.errors.UpdateError` naming the first difference, unless
    ``topology=True``, which takes the new topological map whole (edges
    included) and keeps each object in its room by id;
``split`` (exploration video only)
    the video split by room with the doors' point groups, as ``tsm-kg build``;
``perception``
    the pipeline on the new recording only, room by room (workers as in the
    build), each frame also put through the depth visibility test of every
    object's place (:func:`tsm_kg.perception.update.observe`);
``associate``
    kept / moved / new / absent (:func:`tsm_kg.perception.update.associate`);
    the recording's time per room is its first frame's timestamp, or ``time``;
``write``
    ``tsm.json``, ``tsm.ttl``, ``report.json``, ``appearance.json``, the
    pictures and the page, into a fresh folder that replaces NEW (default
    OUT) only when everything is written (:func:`tsm_kg.io.atomic.atomic_dir`).

Nothing is built that the build already has: the topology's edges, the
rooms' labels and the rooms the recording does not cover are kept as they
are.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

from tsm_kg.errors import ConfigError, FormatError, UpdateError
from tsm_kg.model import TSM, CoordinateFrame, TopoMap

__all__ = ["UpdateRun", "update", "same_topology"]


@dataclass
class UpdateRun:
    """What :func:`update` did: the new build folder, its TSM, every object's outcome, and the report."""

    out_dir: Path
    tsm: TSM
    changes: list[Any]
    counts: dict[str, int]
    report: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    files: dict[str, Path] = field(default_factory=dict)

    def format(self) -> str:
        """The summary ``tsm-kg update`` prints."""
        c = self.counts
        lines = [f"updated TSM {self.tsm.name!r} from {len(self.report['rooms'])} recorded room(s): "
                 f"{c['kept']} kept, {c['moved']} moved, {c['new']} new, {c['absent']} absent, "
                 f"{c['not_seen']} not looked at"]
        for ch in self.changes:
            if ch.kind == "moved":
                lines.append(f"  moved   {ch.object} ({ch.label}) {ch.from_room} -> {ch.to_room}, "
                             f"{math.dist(ch.from_position, ch.to_position):.2f} m")
            elif ch.kind == "new":
                lines.append(f"  new     {ch.object} ({ch.label}) in {ch.to_room}")
            elif ch.kind == "absent":
                lines.append(f"  absent  {ch.object} ({ch.label}) from {ch.from_room}")
        stages = ", ".join(f"{k} {v:.1f} s" for k, v in self.report["stages"].items())
        lines.append(f"stages: {stages}")
        lines.extend(f"note: {n}" for n in self.notes)
        lines.append("wrote: " + ", ".join(str(p) for p in self.files.values()))
        return "\n".join(lines)


# --------------------------------------------------------------------------- the topology check


def same_topology(old: TopoMap, new: TopoMap, *, tolerance: float = 0.05) -> list[str]:
    """The differences between two topological maps' rooms and doors (empty when they agree).

    Rooms agree in ids, labels and positions, doors in ids, jambs and rooms
    (positions within ``tolerance`` metres); edges are not compared (their
    lengths follow from the occupancy grid, which may have moved a little).

    >>> from tsm_kg.model import Room
    >>> a = TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 1.0))}, {})
    >>> same_topology(a, TopoMap({"room_1": Room("room_1", "kitchen_1", (1.5, 1.0))}, {}))
    ['room room_1 moved from (1.00, 1.00) to (1.50, 1.00)']
    """
    out = []
    for kind, a, b in (("room", old.rooms, new.rooms), ("door", old.doors, new.doors)):
        for rid in sorted(set(a) - set(b)):
            out.append(f"{kind} {rid} is gone")
        for rid in sorted(set(b) - set(a)):
            out.append(f"{kind} {rid} is new")
    for rid in sorted(set(old.rooms) & set(new.rooms)):
        a, b = old.rooms[rid], new.rooms[rid]
        if a.label != b.label and b.label:
            out.append(f"room {rid} is now labelled {b.label!r}, not {a.label!r}")
        if math.dist(a.position, b.position) > tolerance:
            out.append(f"room {rid} moved from ({a.position[0]:.2f}, {a.position[1]:.2f}) to "
                       f"({b.position[0]:.2f}, {b.position[1]:.2f})")
    for did in sorted(set(old.doors) & set(new.doors)):
        a, b = old.doors[did], new.doors[did]
        if set(a.rooms) != set(b.rooms):
            out.append(f"door {did} now joins {' and '.join(b.rooms)}, not {' and '.join(a.rooms)}")
        if max(math.dist(a.a, b.a), math.dist(a.b, b.b)) > tolerance and \
                max(math.dist(a.a, b.b), math.dist(a.b, b.a)) > tolerance:
            out.append(f"door {did} jambs moved")
    return out


def _take_topology(old: TSM, cfg: Any, out: Path, target: Path, topology: bool, progress: bool, notes: list[str]
                   ) -> tuple[TSM, Any]:
    """The build's TSM on the configuration's topology (kept, or taken over with ``topology``), and the grid."""
    nodes, grid, map_yaml = _topology_nodes(Path(cfg.topology))
    differences = same_topology(old.topo, nodes)
    map_ref = Path(os.path.relpath(map_yaml.absolute(), target.absolute())).as_posix()
    if differences and not topology:
        raise UpdateError(f"{cfg.topology}: the topology differs from the build {out}'s: {'; '.join(differences[:3])}"
                          f"{' ...' if len(differences) > 3 else ''} (give --topology to take the new one)")
    if not differences:
        return replace(old, map=map_ref), grid
    from tsm_kg.topology.build import build_topomap

    fresh = build_topomap(cfg.topology, robot_radius=cfg.robot_radius, progress=progress, out_dir=target, name=old.name)
    gone = [rid for rid in old.rooms if rid not in fresh.rooms and old.rooms[rid].scene_graph.objects]
    if gone:
        raise UpdateError(f"{cfg.topology}: the new topology has no room {gone[0]!r}, which holds objects of {out}")
    rooms = {rid: replace(r, scene_graph=old.rooms[rid].scene_graph, frame=old.rooms[rid].frame)
             if rid in old.rooms else r for rid, r in fresh.rooms.items()}
    notes.append(f"took the new topology: {'; '.join(differences)}")
    return replace(old, topo=TopoMap(rooms, dict(fresh.doors), fresh.edges), map=map_ref), grid


def _topology_nodes(annotation_path: Path) -> tuple[TopoMap, Any, Path]:
    """The rooms and doors a topology annotation gives (no edges), its grid and its map YAML."""
    from tsm_kg.io import annotation as annotation_io
    from tsm_kg.io.rosmap import load_map
    from tsm_kg.model import Room
    from tsm_kg.topology.doors import close_doors, infer_rooms, make_door

    ann = annotation_io.read(annotation_path)
    map_yaml = annotation_io.map_path(annotation_path, ann)
    grid = load_map(map_yaml)
    regions = close_doors(grid, ann, str(annotation_path))
    door_rooms = infer_rooms(grid, ann, regions, str(annotation_path))
    rooms = {r.id: Room(r.id, r.label, (float(r.position[0]), float(r.position[1]))) for r in ann.rooms}
    doors = {d.id: make_door(d, door_rooms[d.id], ann.door_point_spacing) for d in ann.doors}
    return TopoMap(rooms, doors), grid, map_yaml


# --------------------------------------------------------------------------- reading the old build


def _read_build(out: Path, notes: list[str]) -> tuple[TSM, dict[str, Any], dict[tuple[str, str], float],
                                                    dict[str, float]]:
    from tsm_kg.io.tsmfile import read_tsm, tsm_file
    from tsm_kg.perception.update import APPEARANCE_FILE, appearances_from_json

    if not out.is_dir():
        raise UpdateError(f"{out}: not a build folder (tsm-kg update takes the folder tsm-kg build wrote)")
    tsm = read_tsm(out)
    path = out / APPEARANCE_FILE
    looks: dict[str, Any] = {}
    table: dict[tuple[str, str], float] = {}
    if path.is_file():
        looks, table = appearances_from_json(path.read_text(encoding="utf-8"), str(path))
    else:
        notes.append(f"{out} has no {APPEARANCE_FILE}: its objects are compared by label and place, not colour")
    old_time: dict[str, float] = {}
    report_path = out / "report.json"
    if report_path.is_file():
        try:
            report = json.loads(report_path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise FormatError(f"{report_path}: not a JSON report: {exc}") from None
        rooms = report.get("rooms", {}) if isinstance(report, dict) else {}
        for rid, entry in rooms.items() if isinstance(rooms, dict) else ():
            t = entry.get("time") if isinstance(entry, dict) else None
            if isinstance(t, list) and t and isinstance(t[0], (int, float)):
                old_time[rid] = float(t[0])
    undated = [rid for rid, r in tsm.rooms.items() if rid not in old_time and any(not o.timed for o in r.scene_graph.objects)]
    if undated:
        stamp = tsm_file(out).stat().st_mtime
        notes.append(f"{out}/report.json gives no recording time for {', '.join(undated)}: their objects are "
                     f"dated by the build's own time ({stamp:.0f})")
        old_time.update({rid: stamp for rid in undated})
    return tsm, looks, table, old_time


# --------------------------------------------------------------------------- the worker


def _observe_job(job: Any, targets: dict[str, Any]) -> Any:
    """Worker: one room of the new recording through the pipeline and the visibility test."""
    from tsm_kg.build import _open_sequence
    from tsm_kg.perception.detectors import get_detector
    from tsm_kg.perception.pipeline import PerceptionParams
    from tsm_kg.perception.update import observe

    params = PerceptionParams.from_mapping(job.perception)
    detector = get_detector(job.detector, **job.detector_options)
    return observe(_open_sequence(job), job.room_id, targets, params=params, detector=detector,
                   word_similarity=job.word_similarity, progress=job.progress)


# --------------------------------------------------------------------------- update


def update(
    out_dir: str | os.PathLike[str],
    config_path: str | os.PathLike[str],
    new_dir: str | os.PathLike[str] | None = None,
    *,
    at: float | None = None,
    topology: bool = False,
    jobs: int | None = None,
    quiet: bool = False,
    word_similarity: Any = None,
    door_frames: str = "side",
) -> UpdateRun:
    """Update the build in ``out_dir`` with the recording ``config_path`` describes; write to ``new_dir`` (default: ``out_dir``).

    Parameters
    ----------
    out_dir : path-like
        A build folder (``tsm-kg build`` or an earlier update).
    config_path : path-like
        The new recording's build configuration (FORMATS.md 5), on the same topology.
    new_dir : path-like, optional
        Where the updated build goes; ``out_dir`` itself by default, replaced atomically.
    at : float, optional
        The recording's time, seconds since 1970, for every room (default: each room's first frame's timestamp).
    topology : bool
        Accept a topology that differs from the build's and take it over.
    jobs, quiet, word_similarity, door_frames
        As for :func:`tsm_kg.build.build`.

    Raises
    ------
    UpdateError
        OUT is not a build, the topology changed (without ``topology``), a
        recorded room's positions are not in the map frame, or the recording
        is older than the build.
    TsmError
        Any input error of the configuration or the recording; the earlier
        folders are left untouched.
    """
    from tsm_kg.build import LabelTable, RoomJob, _check_detector, _check_perception, _perception_mapping, _run_jobs, \
        _split
    from tsm_kg.io import config as config_io
    from tsm_kg.perception.update import Appearance, PlaceEvidence, associate

    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ConfigError(f"jobs must be a whole number >= 1, got {jobs!r}")
    if at is not None:
        from tsm_kg.model.scene import check_time

        try:
            at = check_time(at, "--time")
        except FormatError as exc:
            raise UpdateError(str(exc)) from None
    stages: dict[str, float] = {}
    notes: list[str] = []
    out = Path(out_dir)
    target = Path(new_dir) if new_dir is not None else out
    progress = not quiet

    t0 = time.perf_counter()
    old, looks, stored_labels, old_time = _read_build(out, notes)
    stages["read"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cfg = config_io.read(config_path)
    _check_perception(cfg)
    _check_detector(cfg)
    stages["config"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    old, grid = _take_topology(old, cfg, out, target, topology, progress, notes)
    stages["topology"] = time.perf_counter() - t0

    common = dict(detector=cfg.detector.name, detector_options=dict(cfg.detector.options),
                  perception=_perception_mapping(cfg))
    room_jobs: list[RoomJob] = []
    ranges: dict[str, list[tuple[int, int]]] = {}
    if cfg.rooms is not None:
        for room_id, folder in cfg.rooms.items():
            if room_id not in old.rooms:
                raise ConfigError(f"{cfg.source}: key 'rooms.{room_id}': the build {out} has no room {room_id!r} "
                                  f"(rooms: {', '.join(old.rooms)})")
            room_jobs.append(RoomJob(room_id, str(folder), None, 30.0, False, **common))
    else:
        t0 = time.perf_counter()
        from tsm_kg.io import annotation as annotation_io

        split = _split(cfg, old.topo, annotation_io.read(cfg.topology).door_point_spacing, door_frames)
        ranges = split.ranges
        for room_id in old.rooms:
            frames = tuple(split.frames_of(room_id))
            if frames:
                room_jobs.append(RoomJob(room_id, str(cfg.exploration.video), frames, cfg.exploration.fps, True,
                                         **common))
        stages["split"] = time.perf_counter() - t0

    _check_times(old, room_jobs, at)

    t0 = time.perf_counter()
    by_id = {o.id: o for r in old.rooms.values() for o in r.scene_graph.objects}
    # the places to look for: every object of a room in the map frame (a sequence frame cannot be compared)
    targets = {o.id: looks.get(o.id) or Appearance.guess(o) for r in old.rooms.values()
               if r.frame is CoordinateFrame.MAP for o in r.scene_graph.objects}
    sim = word_similarity or _stored_similarity(room_jobs, by_id.values(), common["perception"], stored_labels)
    used: dict[str, Any] = {}
    recordings = _run_jobs(room_jobs, jobs, progress, sim, worker=partial(_observe_job, targets=targets), used=used)
    sim = used.get("word_similarity", sim)
    if isinstance(sim, LabelTable):
        # the old map's labels and pairs the runner's table (from the sequences' label files) may lack
        sim.table.update({k: v for k, v in stored_labels.items() if k not in sim.table})
    stages["perception"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    recordings = _refile(recordings, grid, cfg, at)
    stages["rooms"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    observations, relations, times, report_rooms = {}, {}, {}, {}
    evidence: dict[str, PlaceEvidence] = {oid: PlaceEvidence() for oid in targets}
    thumbnails: dict[str, Any] = {}
    for room_id in old.rooms:
        rec = recordings.get(room_id)
        if rec is None:
            continue
        if rec.start is None and at is None:
            notes.append(f"room {room_id}: the recording gives it no frames; it is left as it was")
            continue
        if rec.frame is not CoordinateFrame.MAP:
            raise UpdateError(f"room {room_id}: the new recording's positions are in its sequence's own frame "
                              f"(no align.txt), so they cannot be compared with the map")
        for oid, ev in rec.evidence.items():
            evidence[oid].add(ev)
        observations[room_id] = rec.observations
        relations[room_id] = rec.relations
        times[room_id] = at if at is not None else rec.start
        thumbnails.update({(room_id, key): img for key, img in rec.thumbnails.items()})
        entry = {k: rec.report[k] for k in _report_keys()}
        entry["frame"] = rec.frame.value
        entry["relations"] = len(rec.relations)
        if rec.result is not None and rec.result.regions:
            entry.update(rec.result.regions)  # what filing by room region did (tsm_kg.perception.rooms)
        entry["time"] = times[room_id]
        if ranges.get(room_id):
            entry["frame_ranges"] = [[a, b] for a, b in ranges[room_id]]
        report_rooms[room_id] = entry
    result = associate(old, looks, observations, evidence, times, relations=relations, old_time=old_time,
                       word_similarity=sim)
    stages["associate"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    new_thumbs = {c.object: thumbnails[c.to_room, c.observation] for c in result.changes
                  if c.observation is not None and (c.to_room, c.observation) in thumbnails}
    report: dict[str, Any] = {
        "rooms": report_rooms, "stages": {},
        "update": {"from": str(out), "counts": result.counts(), "changes": [c.to_json() for c in result.changes],
                   "not_seen": result.not_seen, "evidence": {k: v.to_json() for k, v in sorted(evidence.items())}},
    }
    table = sim.table if isinstance(sim, LabelTable) else stored_labels
    files = _write(old, result.tsm, report, stages, out, target, t0, grid=grid, thumbnails=new_thumbs,
                   appearances=result.appearances, labels=table)
    return UpdateRun(target, result.tsm, result.changes, result.counts(), report, notes, files)


def _refile(recordings: dict[str, Any], grid: Any, cfg: Any, at: float | None) -> dict[str, Any]:
    """Each room's objects filed under the room whose free-space region holds them, as the build files them.

    A camera in one room sees into the next through a doorway; the build moves such an object to the room
    holding it (:mod:`tsm_kg.perception.rooms`), so the update must too, or the object would meet the wrong
    room's nodes and be called new there (and its own place, unseen from its room, not looked at). A room
    that only receives objects (no recording of its own) is dated by the latest of the recordings.
    """
    from tsm_kg.build import _assign_rooms
    from tsm_kg.io import annotation as annotation_io
    from tsm_kg.perception.update import refiled

    mapped = {rid: rec for rid, rec in recordings.items()
              if rec.result is not None and rec.frame is CoordinateFrame.MAP and (rec.start is not None or at is not None)}
    if not mapped:
        return recordings
    assigned = _assign_rooms({rid: rec.result for rid, rec in mapped.items()}, grid,
                             annotation_io.read(cfg.topology), str(cfg.topology))
    starts = [rec.start for rec in mapped.values() if rec.start is not None]
    out = dict(recordings)
    for rid, res in assigned.items():
        if rid in mapped:
            out[rid] = refiled(mapped[rid], res)
        else:
            first = next(iter(mapped.values()))
            out[rid] = replace(refiled(first, res), evidence={}, start=max(starts) if starts else None,
                               report=res.report.as_dict())
    return out


def _write(old: TSM, tsm: TSM, report: dict[str, Any], stages: dict[str, float], out: Path, target: Path, t0: float,
           *, grid: Any, thumbnails: dict[str, Any], appearances: dict[str, Any],
           labels: dict[tuple[str, str], float]) -> dict[str, Path]:
    """The updated build folder, atomically: the map picture and the scene graphs of the rooms that changed redrawn."""
    from tsm_kg.changes import latest_changes
    from tsm_kg.io import tsmjson
    from tsm_kg.io.atomic import atomic_dir
    from tsm_kg.io.rdf.emit import serialize
    from tsm_kg.perception.update import APPEARANCE_FILE, appearances_to_json
    from tsm_kg.viz.html import write_html
    from tsm_kg.viz.mapplot import plot_topology
    from tsm_kg.viz.pictures import write_thumbnails
    from tsm_kg.viz.scenegraph import plot_scene_graph

    with atomic_dir(target) as tmp:
        (tmp / "tsm.json").write_text(tsmjson.dumps(tsm), encoding="utf-8")
        (tmp / "tsm.ttl").write_bytes(serialize(tsm, "ttl"))
        (tmp / APPEARANCE_FILE).write_text(appearances_to_json(appearances, labels), encoding="utf-8")
        if (out / "thumbnails").is_dir():
            shutil.copytree(out / "thumbnails", tmp / "thumbnails")
        if thumbnails:
            write_thumbnails(thumbnails, tmp)
        if grid is not None:
            plot_topology(tsm, grid, tmp / "map.png", title=tsm.name, objects=True, changes=latest_changes(tsm))
        (tmp / "scene_graphs").mkdir()
        for rid, room in tsm.rooms.items():
            picture = out / "scene_graphs" / f"{rid}.png"
            before = old.rooms.get(rid)
            # a room whose objects and relations are as they were keeps its picture
            if picture.is_file() and before is not None and _drawn(before) == _drawn(room):
                shutil.copyfile(picture, tmp / "scene_graphs" / f"{rid}.png")
            else:
                plot_scene_graph(room, tmp / "scene_graphs" / f"{rid}.png")
        write_html(tsm, tmp, report)
        stages["write"] = time.perf_counter() - t0
        report["stages"] = {k: round(v, 3) for k, v in stages.items()}
        (tmp / "report.json").write_text(json.dumps(report, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    return {name: target / name for name in ("tsm.json", "tsm.ttl", "report.json", APPEARANCE_FILE, "map.png",
                                             "index.html")}


def _drawn(room: Any) -> tuple[Any, ...]:
    """What a scene-graph picture shows of a room: its objects' ids and labels, their places, its relations.

    Places count to half a metre: the picture lays the objects out by their
    positions, and a kept object's few centimetres from one recording to the
    next do not move it on the page (a moved one goes at least its size).
    """
    sg = room.scene_graph
    return (room.label, tuple((o.id, o.label, tuple(round(2 * v) for v in o.position)) for o in sg.objects),
            tuple((r.subject, r.predicate, r.object) for r in sg.relations))


def _stored_similarity(room_jobs: list[Any], objects: Any, perception: dict[str, Any],
                       stored: dict[tuple[str, str], float]) -> Any:
    """The build's word similarities of eq. 22 when they cover every label in play, else ``None``.

    The build's table (``appearance.json``) spares loading the sentence
    model. A label it lacks (a detector class new to this recording) needs
    the model: then the job runner makes the table as the build does, while
    its workers start.
    """
    from tsm_kg.build import LabelTable, _known_labels
    from tsm_kg.perception.pipeline import PerceptionParams

    objects = list(objects)
    labels = set(_known_labels(room_jobs)) | {lab for o in objects for lab, _ in o.labels} | {o.label for o in objects}
    ignore = PerceptionParams.from_mapping(perception).ignore_set()
    names = sorted(x for x in labels if x not in ignore)
    pairs = {(a, b) for i, a in enumerate(names) for b in names[i + 1:]}
    return LabelTable(dict(stored)) if pairs <= set(stored) else None


def _check_times(old: TSM, room_jobs: list[Any], at: float | None) -> None:
    """Fail before any perception when the recording is older than the map's latest sighting."""
    from tsm_kg.build import _open_sequence, recording_time

    latest = max((s.time for r in old.rooms.values() for o in r.scene_graph.objects for s in o.sightings), default=None)
    if latest is None:
        return
    for job in room_jobs:
        span = [at] if at is not None else recording_time(_open_sequence(job))
        if span and span[0] is not None and span[0] < latest:
            raise UpdateError(f"room {job.room_id}: the recording's time {span[0]!r} is earlier than the map's latest "
                              f"sighting {latest!r}; give its time with --time")


def _report_keys() -> tuple[str, ...]:
    from tsm_kg.build import REPORT_KEYS

    return REPORT_KEYS
