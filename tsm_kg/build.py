"""``tsm-kg build``: a build configuration in, a TSM out (FORMATS.md sections 5 and 6), end to end.

Stages, each timed in ``report.json``'s ``stages``:

``config``
    read the configuration (:mod:`tsm_kg.io.config`) and check its
    ``perception:`` keys and its detector name;
``topology``
    build the topological map from the annotation and its ROS map
    (:func:`tsm_kg.topology.build.build_topomap`);
``split`` (exploration mode only)
    split the exploration video into per-room frame ranges with the doors'
    point groups and the log (:func:`tsm_kg.perception.split.split_video`,
    ``D_threshold`` from eq. 29 with the annotation's door point spacing);
``perception``
    each room's scene graph from its sequence or its slices of the video
    (:func:`tsm_kg.perception.pipeline.build_room_graph`), rooms in parallel
    over a process pool (``jobs``, default: the machine's cores);
``rooms``
    every object moves to the room whose free-space region (walls and door
    segments, as door-to-room inference floods them) holds it, joining the
    node it is the same as there; objects in no region (seen through a
    window) are dropped and counted (:func:`tsm_kg.perception.rooms.assign_objects`;
    rooms in their recording's own frame are not tested);
``labels``
    rooms that came without a name (empty or ``room_<n>``, as the automatic
    topology gives them) get a category label from their objects
    (:func:`tsm_kg.perception.roomlabel.label_rooms`); a label given in the
    annotation always wins;
``write``
    ``tsm.json``, ``tsm.ttl``, ``report.json`` and ``appearance.json`` (what
    ``tsm-kg update`` compares objects by: :mod:`tsm_kg.perception.update`)
    into a fresh folder that
    replaces ``OUT`` only when everything is written
    (:func:`tsm_kg.io.atomic.atomic_dir`): a build that fails or is killed
    leaves an earlier ``OUT`` as it was.

Object positions are in the map frame when a room's sequence has
``align.txt`` or comes from the exploration video (its poses are in the map
frame), and the room's ``frame`` says ``"map"``; otherwise they stay in the
sequence's own frame and the room says ``"sequence"``.

Safety net: when ABIR rejects more than half of a room's frames, the build
says so in one warning line naming the room and the figures
(:attr:`BuildResult.warnings`; ``tsm-kg build`` prints it to stderr) and in
``report.json`` (the room's ``abir_warning`` and the top-level ``warnings``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import ConfigError
from tsm_kg.io.scannet import ScanNetSequence
from tsm_kg.model import CoordinateFrame, TSM, Room, TopoMap

__all__ = ["BuildResult", "build", "RoomJob", "LabelTable"]

#: The files that mark a folder as a build (FORMATS.md 6): only such a folder is replaced without ``force``.
BUILD_FILES = ("tsm.json", "tsm.ttl", "report.json")

#: The per-room counters FORMATS.md 6 requires, in report order.
REPORT_KEYS = ("frames", "no_pose", "blurry", "keyframes", "anchor_frames", "garbage_frames", "detections_kept",
               "detections_rejected", "objects_before_merge", "objects")  # fmt: skip


@dataclass
class BuildResult:
    """What :func:`build` made: the TSM, the report and the files written."""

    out_dir: Path
    tsm: TSM
    report: dict[str, Any]
    files: dict[str, Path] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def format(self) -> str:
        """The summary ``tsm-kg build`` prints."""
        t = self.tsm
        lines = [f"built TSM {t.name!r}: {len(t.rooms)} rooms, {len(t.doors)} doors, {len(t.edges)} edges"]
        rooms = self.report["rooms"]
        for rid, room in t.rooms.items():
            r = rooms.get(rid)
            conf = "" if room.label_confidence is None else f" (auto, confidence {room.label_confidence:.2f})"
            if r is None:
                lines.append(f"  {rid:<8} {room.label}{conf}: no sequence")
                continue
            extra = ""
            if "frame_ranges" in r:
                extra = "  frames " + ", ".join(f"{a}-{b}" for a, b in r["frame_ranges"])
            lines.append(f"  {rid:<8} {room.label}{conf}: {r['frames']} frames, {r['keyframes']} keyframes, "
                         f"{r['objects']} objects, {len(room.scene_graph.relations)} relations, "
                         f"positions in the {room.frame} frame{extra}")
        stages = ", ".join(f"{k} {v:.1f} s" for k, v in self.report["stages"].items())
        lines.append(f"stages: {stages}")
        lines.extend(f"note: {n}" for n in self.notes)
        lines.append("wrote: " + ", ".join(str(p) for p in self.files.values()))
        return "\n".join(lines)


@dataclass(frozen=True)
class RoomJob:
    """One room's perception work, sent to a worker process.

    ``frames`` restricts the sequence to those frame indices (a slice of
    the exploration video), ``None`` takes it whole; ``in_map`` marks poses
    that are already in the map frame.
    """

    room_id: str
    sequence: str
    frames: tuple[int, ...] | None
    fps: float
    in_map: bool
    detector: str
    detector_options: dict[str, Any]
    perception: dict[str, Any]
    word_similarity: Callable[[str, str], float] | None = None
    progress: bool = False


def build(
    config_path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    jobs: int | None = None,
    quiet: bool = False,
    word_similarity: Callable[[str, str], float] | None = None,
    door_frames: str = "side",
    force: bool = False,
) -> BuildResult:
    """Build the TSM a configuration describes and write ``tsm.json``, ``tsm.ttl``, ``report.json`` to ``out_dir``.

    Parameters
    ----------
    config_path : path-like
        The build configuration (FORMATS.md 5).
    out_dir : path-like
        The output folder; replaced as a whole, and only when the build succeeds.
    jobs : int, optional
        Rooms processed at once (worker processes); default ``os.cpu_count()``.
        1 runs everything in this process.
    quiet : bool
        No progress bars.
    word_similarity : callable, optional
        ``(label_a, label_b) -> similarity`` in place of the sentence-model
        word vectors of eq. 22 (a module-level function, so that it reaches
        the workers); by default the offline model.
    door_frames : {"side", "drop"}
        Exploration mode: whether frames inside a door zone stay with the
        room of their side of the door line or are left out.
    force : bool
        Replace ``out_dir`` even if it is a regular file or a folder that
        holds none of :data:`BUILD_FILES`.

    Returns
    -------
    BuildResult

    Raises
    ------
    ConfigError
        The configuration is invalid, names a room the topology lacks, or a
        detector that does not exist.
    OutputError
        ``out_dir`` cannot be written (checked before any work) or must not
        be replaced without ``force``.
    TsmError
        Any input error of the stages (annotation, map, sequence, log); the
        earlier ``out_dir`` is left untouched.
    """
    from tsm_kg.io import config as config_io
    from tsm_kg.io.atomic import check_output

    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ConfigError(f"jobs must be a whole number >= 1, got {jobs!r}")
    stages: dict[str, float] = {}
    notes: list[str] = []
    out = Path(out_dir)
    check_output(out, "folder", force=force, ours=BUILD_FILES)  # before the work, not after it
    progress = not quiet

    t0 = time.perf_counter()
    cfg = config_io.read(config_path)
    _check_perception(cfg)
    _check_detector(cfg)
    stages["config"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    from tsm_kg.io import annotation as annotation_io
    from tsm_kg.io.rosmap import load_map
    from tsm_kg.topology.build import build_topomap

    topo_tsm = build_topomap(cfg.topology, robot_radius=cfg.robot_radius, progress=progress, out_dir=out,
                             name=cfg.name)  # fmt: skip
    annotation = annotation_io.read(cfg.topology)
    grid = load_map(annotation_io.map_path(cfg.topology, annotation))
    stages["topology"] = time.perf_counter() - t0

    split_info: dict[str, Any] | None = None
    room_jobs: list[RoomJob] = []
    common = dict(detector=cfg.detector.name, detector_options=dict(cfg.detector.options),
                  perception=_perception_mapping(cfg))  # fmt: skip
    ranges: dict[str, list[tuple[int, int]]] = {}
    if cfg.rooms is not None:
        for room_id, folder in cfg.rooms.items():
            if room_id not in topo_tsm.rooms:
                raise ConfigError(f"{cfg.source}: key 'rooms.{room_id}': the topology {cfg.topology} has no room "
                                  f"{room_id!r} (rooms: {', '.join(topo_tsm.rooms)})")
            room_jobs.append(RoomJob(room_id, str(folder), None, 30.0, False, **common))
    else:
        t0 = time.perf_counter()
        split = _split(cfg, topo_tsm.topo, annotation.door_point_spacing, door_frames)
        ranges = split.ranges
        split_info = {
            "d_threshold": round(split.threshold, 6),
            "door_frames": {"policy": split.policy, "count": len(split.door_frames)},
            "crossings": [{"t": round(c.t, 4), "door": c.door, "from": c.source, "to": c.target}
                          for c in split.crossings],
            "unassigned_frames": sum(1 for _, r in split.frame_rooms if r is None),
        }
        if split.unexplained:
            notes.append(f"{len(split.unexplained)} room change(s) in the exploration log pass no door "
                         f"(the log may be too sparse for D_threshold {split.threshold:.3f} m)")
        for room_id in topo_tsm.rooms:
            frames = tuple(split.frames_of(room_id))
            if frames:
                room_jobs.append(RoomJob(room_id, str(cfg.exploration.video), frames, cfg.exploration.fps, True,
                                         **common))  # fmt: skip
        stages["split"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    used: dict[str, Any] = {}
    results = _run_jobs(room_jobs, jobs, progress, word_similarity, used=used)
    stages["perception"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    results = _assign_rooms(results, grid, annotation, str(cfg.topology))
    stages["rooms"] = time.perf_counter() - t0

    warnings_: list[str] = []
    rooms: dict[str, Room] = {}
    report_rooms: dict[str, Any] = {}
    thumbnails: dict[str, Any] = {}
    appearances: dict[str, Any] = {}
    from tsm_kg.perception.update import appearances_of

    for room_id, room in topo_tsm.rooms.items():
        if room_id not in results:
            rooms[room_id] = room
            if cfg.mode == config_io.MODE_ROOMS:
                notes.append(f"room {room_id} has no sequence in the configuration: its scene graph is empty")
            else:
                notes.append(f"the exploration video gives room {room_id} no frames: its scene graph is empty")
            continue
        res = results[room_id]
        graph, rep = res.graph, res.report
        thumbnails.update({oid: res.nodes.nodes[key].thumbnail for key, oid in res.ids.items()
                           if getattr(res.nodes.nodes[key], "thumbnail", None) is not None})  # fmt: skip
        appearances.update(appearances_of(res.nodes, res.ids))  # after _assign_rooms: the final ids
        rooms[room_id] = Room(room.id, room.label, room.position, graph, rep.frame, room.label_confidence)
        entry = room_entry(res)
        if cfg.exploration is not None:
            entry["frame_ranges"] = [[a, b] for a, b in ranges.get(room_id, [])]
        if res.recording_time is not None:
            entry["time"] = list(res.recording_time)
        warning = abir_warning(room_id, res)
        if warning is not None:
            entry["abir_warning"] = warning
            warnings_.append(warning)
        report_rooms[room_id] = entry
    tsm = TSM(TopoMap(rooms, dict(topo_tsm.topo.doors), topo_tsm.topo.edges), topo_tsm.name, topo_tsm.map)

    t0 = time.perf_counter()
    tsm = _label_rooms(tsm, grid, notes)
    stages["labels"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    report: dict[str, Any] = {"rooms": report_rooms, "stages": {}}
    if split_info is not None:
        report["split"] = split_info
    report["objects_outside"] = sum(e.get("objects_outside", 0) for e in report_rooms.values())
    report["warnings"] = warnings_
    table = used.get("word_similarity")
    files = _write(tsm, report, stages, out, t0, grid=grid, thumbnails=thumbnails, appearances=appearances,
                   labels=table.table if isinstance(table, LabelTable) else None, force=force)
    return BuildResult(out, tsm, report, files, notes, warnings_)


# --------------------------------------------------------------------------- stages


def _perception_mapping(cfg: Any) -> dict[str, Any]:
    """The config's ``perception:`` mapping with a relative ``prior`` resolved against the config's folder."""
    mapping = dict(cfg.perception)
    prior = mapping.get("prior")
    if isinstance(prior, str) and prior and not Path(prior).is_absolute():
        mapping["prior"] = str(Path(cfg.source).parent / prior)
    return mapping


def _check_perception(cfg: Any) -> None:
    from tsm_kg.perception.pipeline import PerceptionParams

    try:
        PerceptionParams.from_mapping(_perception_mapping(cfg))
    except ConfigError as exc:
        raise ConfigError(f"{cfg.source}: key 'perception': {exc}") from None


def _check_detector(cfg: Any) -> None:
    from tsm_kg.perception.detectors import known_detectors

    if cfg.detector.name not in known_detectors():
        raise ConfigError(f"{cfg.source}: key 'detector': unknown detector {cfg.detector.name!r}; "
                          f"known detectors: {', '.join(known_detectors())}")


def _split(cfg: Any, topo: TopoMap, spacing: float, door_frames: str):
    from tsm_kg.io import explog
    from tsm_kg.perception.split import d_threshold, split_video

    ex = cfg.exploration
    video = ScanNetSequence(ex.video, fps=ex.fps, prefetch=0)
    frames = [(index, video.timestamp(rank, index)) for rank, index in enumerate(video.indices)]
    log = explog.read(ex.log)
    threshold = d_threshold(ex.robot_speed, ex.log_interval, spacing)
    return split_video(topo, log, frames, threshold=threshold, door_frames=door_frames)


class LabelTable:
    """Word similarities of eq. 22 looked up in a table computed once, the sentence model for other pairs.

    The build embeds every label its detector can give (for ``scannet-labels``,
    every ``labels.tsv`` name) in the main process, once, and sends the
    table to the workers, so that no worker loads the model for them.
    """

    def __init__(self, table: dict[tuple[str, str], float]) -> None:
        self.table = table

    def __call__(self, a: str, b: str) -> float:
        if a == b:
            return 1.0
        key = (a, b) if a < b else (b, a)
        value = self.table.get(key)
        if value is None:
            from tsm_kg.perception.global_graph import word_vector_similarity

            value = self.table[key] = word_vector_similarity()(a, b)
        return value


def _known_labels(room_jobs: Sequence[RoomJob]) -> list[str]:
    """The labels the detector can give, where the inputs say so.

    ``labels.tsv`` of each sequence for ``scannet-labels``; the ``classes``
    file of a detector that takes one (``torch-rcnn``).
    """
    from tsm_kg.io.scannet import read_labels_tsv

    labels: set[str] = set()
    for path in {job.sequence for job in room_jobs if job.detector == "scannet-labels"}:
        tsv = Path(path) / "labels.tsv"
        if tsv.is_file():
            labels.update(read_labels_tsv(tsv).values())
    for classes in {str(job.detector_options["classes"]) for job in room_jobs if "classes" in job.detector_options}:
        # a learned detector's class-names file: one name a line (as torch-rcnn reads it)
        try:
            labels.update(n.strip() for n in Path(classes).read_text(encoding="utf-8").splitlines() if n.strip())
        except OSError:
            pass  # the detector itself reports an unreadable file, naming it
    return sorted(labels)


def _label_table(labels: Sequence[str], ignore: frozenset[str]) -> LabelTable:
    """Similarities of every pair of ``labels`` (less the ignored ones), the labels embedded in one batch."""
    from tsm_kg.perception import global_graph

    names = [x for x in labels if x not in ignore]
    sim: Callable[[str, str], float] = global_graph.word_vector_similarity()
    from tsm_kg import textmodel

    model = textmodel.sentence_model
    if names:
        # the same similarity as the pipeline's default (WordVectorSimilarity), fed from one encode call
        texts = [x.replace("_", " ") for x in names]
        vectors = dict(zip(texts, np.asarray(model().encode(texts, convert_to_numpy=True), dtype=np.float64)))
        sim = global_graph.WordVectorSimilarity(encode=lambda xs: np.stack([vectors[x] for x in xs]))
    return LabelTable({(a, b) if a < b else (b, a): float(sim(a, b)) for i, a in enumerate(names) for b in names[i + 1:]})


def _run_jobs(room_jobs: Sequence[RoomJob], jobs: int | None, progress: bool,
              word_similarity: Callable[[str, str], float] | None,
              worker: Callable[[RoomJob], Any] | None = None, used: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run the perception of every room, in worker processes when ``jobs`` > 1.

    ``worker`` (a picklable callable of a :class:`RoomJob`, default one room's
    scene graph and counters) is what runs per room: ``tsm-kg update`` runs
    its own. ``used``, when given, receives the word similarity the rooms
    were built with (``"word_similarity"``), so that it can be kept.
    """
    worker = worker or _room_job
    from dataclasses import replace

    from tqdm import tqdm

    from tsm_kg.perception.pipeline import PerceptionParams

    n = min(jobs or os.cpu_count() or 1, max(1, len(room_jobs)))
    labels = _known_labels(room_jobs) if word_similarity is None else []

    def similarity() -> Callable[[str, str], float] | None:
        if word_similarity is not None or not labels:
            return word_similarity
        ignore = PerceptionParams.from_mapping(room_jobs[0].perception).ignore_set() if room_jobs else frozenset()
        return _label_table(labels, ignore)

    results: dict[str, Any] = {}
    if n == 1:
        sim = similarity()
        if used is not None:
            used["word_similarity"] = sim
        with tqdm(total=len(room_jobs), desc="perception", unit="room", disable=not progress) as bar:
            for job in room_jobs:
                results[job.room_id] = worker(replace(job, progress=progress, word_similarity=sim))
                bar.update(1)
        return results
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # spawn, not fork: a forked worker inherits the locks of OpenCV's and torch's thread pools
    # from a parent that has used them, and hangs on its first parallel call (seen when build
    # runs in a process that has decoded images or run a model before). Workers import the
    # pipeline once each; jobs and the word-similarity table travel pickled either way.
    context = multiprocessing.get_context("spawn")
    # When a build is stopped (SIGTERM, kill -9) the resource tracker frees the pool's semaphores
    # and says so with a UserWarning on stderr, after our own line; it takes its -W options from
    # sys.warnoptions when it starts, so this keeps that noise off the user's terminal.
    quiet_tracker = "ignore:resource_tracker:UserWarning"
    if quiet_tracker not in sys.warnoptions:
        sys.warnoptions.append(quiet_tracker)
    with ProcessPoolExecutor(max_workers=n, mp_context=context, initializer=_worker_init,
                             initargs=(os.getpid(),)) as pool:
        # start the workers before this stage's progress bar exists
        pool.submit(os.getpid).result()
        sim = similarity()
        if used is not None:
            used["word_similarity"] = sim
        futures = {pool.submit(worker, replace(job, word_similarity=sim)): job.room_id for job in room_jobs}
        with tqdm(total=len(room_jobs), desc="perception", unit="room", disable=not progress) as bar:
            try:
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    bar.update(1)
            except BaseException:
                # an error, Ctrl-C or SIGTERM: stop the rooms still running now, not after they finish
                for future in futures:
                    future.cancel()
                _stop_workers(pool)
                raise
    return results


def _stop_workers(pool: Any) -> None:
    terminate = getattr(pool, "terminate_workers", None)  # Python 3.14
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            process.terminate()
        except (OSError, ValueError, AttributeError):
            pass


def _die_with_parent(parent: int | None) -> None:
    """Have the kernel kill this worker when its parent dies (``kill -9`` of a build included), on Linux."""
    import signal

    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # not Linux: workers end when their pipe to the parent closes
        return
    if parent is not None and os.getppid() != parent:
        os._exit(1)  # the parent was gone before the signal was armed


def _worker_init(parent: int | None = None) -> None:
    """A worker that dies with its parent; one thread for the numeric libraries (the workers already use the cores)."""
    _die_with_parent(parent)
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    os.environ.setdefault("TOKENIZERS_PARALLELISM", "false")
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:  # pragma: no cover - OpenCV is a dependency of perception
        pass


def _room_job(job: RoomJob) -> Any:
    """Worker: one room's :class:`~tsm_kg.perception.pipeline.RoomResult` (runs in a worker process)."""
    from tsm_kg.perception.detectors import get_detector
    from tsm_kg.perception.pipeline import PerceptionParams, build_room_graph

    params = PerceptionParams.from_mapping(job.perception)
    detector = get_detector(job.detector, **job.detector_options)
    sequence = _open_sequence(job)
    res = build_room_graph(sequence, params, detector, progress=job.progress, room_id=job.room_id,
                           word_similarity=job.word_similarity)  # fmt: skip
    res.recording_time = recording_time(sequence)
    return res


def _assign_rooms(results: dict[str, Any], grid: Any, annotation: Any, source: str) -> dict[str, Any]:
    """Move each object to the room whose free-space region holds it (:mod:`tsm_kg.perception.rooms`)."""
    from tsm_kg.perception.rooms import RoomRegions, assign_objects

    if not any(r.report.frame == CoordinateFrame.MAP for r in results.values()):
        return results
    return assign_objects(results, RoomRegions.from_annotation(grid, annotation, source))


def room_entry(res: Any) -> dict[str, Any]:
    """A room's ``report.json`` entry: FORMATS.md 6's counters first, then what else the room reports."""
    rep = res.report.as_dict()
    entry = {k: rep[k] for k in REPORT_KEYS}
    entry.update({k: v for k, v in rep.items() if k not in entry})
    entry["abir_kept"] = res.report.abir_kept
    entry["kge_kept"] = res.report.kge_kept
    entry["sdr_kept"] = res.report.detections_kept
    entry.update(res.regions)
    return entry


#: ABIR rejecting more than this share of a room's frames prints a warning.
ABIR_WARNING_SHARE = 0.5


def abir_warning(room_id: str, res: Any) -> str | None:
    """The warning line when ABIR dropped more than half of a room's frames (None otherwise)."""
    rep = res.report
    judged = rep.blurry + rep.abir_kept
    if not judged or rep.blurry <= ABIR_WARNING_SHARE * judged:
        return None
    mode = rep.abir.get("mode", "?")
    other = "paper" if mode == "adaptive" else "adaptive"
    return (f"room {room_id}: ABIR ({mode}) rejected {rep.blurry} of {judged} frames as blurry "
            f"({100 * rep.blurry / judged:.0f}%); if they are sharp, set perception: {{abir_mode: {other}}} "
            f"or {{use_abir: false}} in the build configuration")


def recording_time(sequence: ScanNetSequence) -> list[float] | None:
    """``[first, last]`` timestamp of a sequence's frames (seconds), ``None`` for a sequence without frames."""
    if not sequence.indices:
        return None
    last = len(sequence.indices) - 1
    return [float(sequence.timestamp(0, sequence.indices[0])), float(sequence.timestamp(last, sequence.indices[last]))]


def _open_sequence(job: RoomJob) -> ScanNetSequence:
    if job.frames is None:
        return ScanNetSequence(job.sequence, fps=job.fps, lazy_labels=True)
    return _VideoSlice(job.sequence, job.frames, fps=job.fps, in_map=job.in_map)


class _VideoSlice(ScanNetSequence):
    """The frames of a ScanNet-layout video whose indices are in ``keep``, timed as in the whole video.

    ``in_map``: the video's poses are in the map frame, so without an
    ``align.txt`` the alignment is the identity (positions in the map frame).
    """

    def __init__(self, path: str, keep: Sequence[int], *, fps: float, in_map: bool) -> None:
        super().__init__(path, fps=fps, lazy_labels=True)
        self._rank = {index: rank for rank, index in enumerate(self.indices)}
        wanted = set(keep)
        self.indices = [i for i in self.indices if i in wanted]
        if in_map and self.align is None:
            self.align = np.eye(4)

    def timestamp(self, rank: int, index: int) -> float:
        # ranks count the slice's frames; timestamps.txt counts the whole video's
        return super().timestamp(self._rank[index], index)


def _label_rooms(tsm: TSM, grid: Any, notes: list[str]) -> TSM:
    """Auto-label the rooms the annotation left unnamed (G2's :mod:`tsm_kg.perception.roomlabel`)."""
    try:
        from tsm_kg.perception.roomlabel import is_placeholder, label_rooms
    except ImportError:
        notes.append("room auto-labelling is not available (tsm_kg.perception.roomlabel missing): "
                     "unnamed rooms keep their ids as labels")
        return tsm
    if not any(is_placeholder(r.label) for r in tsm.rooms.values()):
        return tsm
    labelled = label_rooms(tsm, grid=grid)
    for rid, room in labelled.rooms.items():
        old = tsm.rooms[rid]
        if room.label != old.label:
            notes.append(f"room {rid} labelled {room.label} from its objects "
                         f"(confidence {room.label_confidence:.2f})")
    return labelled


def _write(tsm: TSM, report: dict[str, Any], stages: dict[str, float], out: Path, t0: float, *,
           grid: Any = None, thumbnails: dict[str, Any] | None = None, appearances: dict[str, Any] | None = None,
           labels: dict[tuple[str, str], float] | None = None, force: bool = False) -> dict[str, Path]:
    from tsm_kg.io import tsmjson
    from tsm_kg.io.atomic import atomic_dir
    from tsm_kg.io.rdf.emit import serialize
    from tsm_kg.viz.html import write_html
    from tsm_kg.viz.pictures import write_pictures, write_thumbnails

    with atomic_dir(out, force=force, ours=BUILD_FILES) as tmp:
        (tmp / "tsm.json").write_text(tsmjson.dumps(tsm), encoding="utf-8")
        (tmp / "tsm.ttl").write_bytes(serialize(tsm, "ttl"))
        if appearances:
            from tsm_kg.perception.update import APPEARANCE_FILE, appearances_to_json

            (tmp / APPEARANCE_FILE).write_text(appearances_to_json(appearances, labels), encoding="utf-8")
        # The pictures go into the same temporary folder, so they appear with the TSM or not at all.
        if thumbnails:
            write_thumbnails(thumbnails, tmp)
        write_pictures(tsm, grid, tmp)
        write_html(tsm, tmp, report=report)
        stages["write"] = time.perf_counter() - t0
        report["stages"] = {k: round(v, 3) for k, v in stages.items()}
        (tmp / "report.json").write_text(json.dumps(report, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    return {name: out / name for name in ("tsm.json", "tsm.ttl", "report.json", "map.png", "index.html")}
