"""The main job on the embedded demo house: what ``make demo`` (``tsm-kg demo``) runs.

Steps, each printed as it finishes:

1. generate the demo house's inputs (cached): ROS map, topology annotation
   with doors' rooms left to inference, ground truth, one rendered sequence
   per room and one exploration video with its log (:mod:`tsm_kg.sim`);
2. build its TSM with :func:`build_demo`: the topological map
   from the map and annotation, the exploration video split by room at the
   doors, the perception pipeline (ABIR, KGE, ``scannet-labels`` detections,
   SDR, local and global scene graphs) per room; ``tsm.json``, ``tsm.ttl``,
   ``report.json``, ``map.png``, ``scene_graphs/`` and ``index.html`` go to
   the output folder, atomically;
3. evaluate the build against the ground truth (:mod:`tsm_kg.evaluate`);
4. print routes with their text and answer a handful of questions;
5. with ``update=True`` (``tsm-kg demo --update``): render the house a day
   later with its seeded changes (:func:`tsm_kg.sim.changes.demo_second_visit`:
   5 pieces moved, 2 of them to another room, 3 removed, 3 added), update the
   build with it (:func:`tsm_kg.living.update`, in place), score the changes
   found against the truth (:mod:`tsm_kg.evaluate_changes`) and answer the
   change questions.

"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tsm_kg.model import TSM

if TYPE_CHECKING:  # pragma: no cover
    from tsm_kg.build import BuildResult

#: Routes the demo prints: the paper's example first.
DEMO_ROUTES = (("room_3", "room_8"), ("room_1", "room_6"), ("room_5", "room_2"))

#: Questions the demo answers.
DEMO_QUESTIONS = (
    "how do I get to bedroom 2 from living_room_1",
    "what is on the table",
    "where is the tv",
    "which rooms have a bed",
    "how many chairs are in dining_room_1",
    "describe the kitchen",
)


#: Change questions the demo answers after ``--update``: one of each kind the grammar knows (docs/questions.md).
DEMO_CHANGE_QUESTIONS = (
    "what changed in the dining room",
    "what is new in bedroom_1",
    "what's gone from living room 2",
    "where did you last see the tv",
    "when did you last see the vase",
    "has the chair moved",
    "what moved since yesterday",
)


@dataclass
class DemoResult:
    """What the demo did, for printing."""

    out_dir: Path
    inputs: Path
    tsm: TSM
    files: dict[str, Path] = field(default_factory=dict)
    routes: list[tuple[str, str, object]] = field(default_factory=list)
    answers: list[object] = field(default_factory=list)
    truth_checks: dict[str, str] = field(default_factory=dict)
    evaluation: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: after ``--update``: what the update printed, the change scores and the change questions' answers
    update: list[str] = field(default_factory=list)
    change_scores: list[str] = field(default_factory=list)
    change_answers: list[object] = field(default_factory=list)

    def format(self) -> str:
        """The human-readable report ``tsm-kg demo`` prints."""
        t = self.tsm
        lines = [f"demo house inputs: {self.inputs}", "", f"Topological map {t.name!r}: "
                 f"{len(t.rooms)} rooms, {len(t.doors)} doors, {len(t.edges)} edges"]
        for room in t.rooms.values():
            doors = ", ".join(d.id for d in t.topo.doors_of(room.id))
            lines.append(f"  {room.id:<8} {room.label:<15} at ({room.position[0]:.2f}, {room.position[1]:.2f})"
                         f"  doors: {doors}  objects: {len(room.scene_graph.objects)}")
        for door in t.doors.values():
            lines.append(f"  {door.id:<8} joins {door.rooms[0]} and {door.rooms[1]}, "
                         f"{len(door.points)} points in its group")
        counts: dict[str, int] = {}
        for e in t.edges:
            counts[e.behavior.value] = counts.get(e.behavior.value, 0) + 1
        lines.append("  edges by behaviour: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
        lines.append("")
        lines.append("Checks against the ground truth:")
        lines.extend(f"  {k}: {v}" for k, v in self.truth_checks.items())
        lines.extend(f"  {line}" for line in self.evaluation)
        if self.notes:
            lines.append("")
            lines.append("Build notes:")
            lines.extend(f"  {n}" for n in self.notes)
        lines.append("")
        lines.append("Routes:")
        for a, b, r in self.routes:
            lines.append(f"  {a} -> {b}: {', '.join(r.nodes)}  ({r.distance:.2f} m)")
            lines.append(f"      \"{r.text}\"")
        lines.append("")
        lines.append("Questions:")
        for ans in self.answers:
            lines.append(f"  Q: {ans.question}")
            lines.append(f"  A: {ans.answer}")
        if self.update:
            lines.append("")
            lines.append("A day later (the second visit, updated in place):")
            lines.extend(f"  {line}" for line in self.update)
            lines.append("Change detection against the truth of the second visit:")
            lines.extend(f"  {line}" for line in self.change_scores)
            lines.append("Change questions:")
            for ans in self.change_answers:
                lines.append(f"  Q: {ans.question}")
                lines.append(f"  A: {ans.answer}")
        lines.append("")
        lines.append("Wrote:")
        lines.extend(f"  {k}: {v}" for k, v in self.files.items())
        return "\n".join(lines)


def build_demo(
    out_dir: str | os.PathLike[str],
    *,
    mode: str = "exploration",
    cache: str | os.PathLike[str] | None = None,
    jobs: int | None = None,
    quiet: bool = False,
    **options: Any,
) -> "BuildResult":
    """Build the demo house from its generated inputs (cached): what ``make demo`` builds.

    ``mode`` is ``"exploration"`` (one video split by its log), ``"rooms"``
    (one sequence per room) or ``"auto"`` (the exploration video on a
    topology segmented from the map with no annotation, rooms labelled from
    their objects); the inputs and configs come from
    :func:`tsm_kg.sim.explore.write_demo_configs`. Other keywords go to :func:`tsm_kg.build.build`.
    """
    from tsm_kg.build import build
    from tsm_kg.errors import ConfigError
    from tsm_kg.sim.explore import write_demo_configs

    configs = write_demo_configs(cache, progress=not quiet, auto=mode == "auto")
    if mode not in configs:
        raise ConfigError(f"demo build mode must be one of {', '.join(sorted(configs))}, not {mode!r}")
    return build(configs[mode], out_dir, jobs=jobs, quiet=quiet, **options)


def run_demo(out_dir: str | os.PathLike[str] = "demo-out", *, cache: str | os.PathLike[str] | None = None,
             progress: bool = True, mode: str = "exploration", jobs: int | None = None,
             force: bool = False, update: bool = False) -> DemoResult:
    """Build, evaluate and question the demo house; the build folder is ``out_dir``.

    ``mode`` is that of :func:`build_demo`: ``"exploration"``
    (one video split by its log), ``"rooms"`` (one sequence per room) or
    ``"auto"`` (no annotation at all: automatic topology, rooms labelled
    from their objects). ``force`` is that of :func:`tsm_kg.build.build`; the
    output is checked before the inputs are generated. ``update`` goes on
    with the second visit (step 5 above; ``"exploration"`` or ``"rooms"``
    mode only: the automatic topology is not the second visit's).
    """
    from tsm_kg.api import KnowledgeMap
    from tsm_kg.build import BUILD_FILES
    from tsm_kg.evaluate import evaluate_dir, summary_lines
    from tsm_kg.io.atomic import check_output
    from tsm_kg.sim import demo as sim_demo
    from tsm_kg.sim.write import FILES
    from tsm_kg.topology.routes import route

    out = Path(out_dir).resolve()
    if update and mode == "auto":
        from tsm_kg.errors import ConfigError

        raise ConfigError("demo --update needs --mode exploration or rooms: the second visit is recorded on the "
                          "annotated topology, which --mode auto does not use")
    check_output(out, "folder", force=force, ours=BUILD_FILES)
    root = Path(cache) if cache is not None else sim_demo.default_cache()
    built = build_demo(out, mode=mode, cache=root, jobs=jobs, quiet=not progress, force=force)
    inputs = sim_demo.demo_dir(root)
    tsm = built.tsm
    result = DemoResult(out_dir=out, inputs=inputs, tsm=tsm)
    truth_path = inputs / FILES["truth"]
    result.truth_checks = _check_truth(tsm, json.loads(truth_path.read_text(encoding="utf-8")))
    frames = root / "demo_house_explore" / "exploration_truth.json"
    scores = evaluate_dir(out, truth_path, frames=frames if mode != "rooms" and frames.is_file() else None)
    result.evaluation = summary_lines(scores)
    result.files = {name: out / name for name in ("tsm.json", "tsm.ttl", "report.json", "map.png", "index.html")}
    result.files["scene graphs"] = out / "scene_graphs"
    result.notes = list(built.notes)

    for a, b in DEMO_ROUTES:
        result.routes.append((a, b, route(tsm.topo, a, b)))
    km = KnowledgeMap(tsm, source=out / "tsm.json")
    result.answers = [km.ask(q) for q in DEMO_QUESTIONS]
    if update:
        _second_visit(result, root, mode, jobs, progress)
    return result


def _second_visit(result: DemoResult, root: Path, mode: str, jobs: int | None, progress: bool) -> None:
    """Step 5: the second visit rendered (cached), the build updated in place, scored and questioned."""
    from tsm_kg.api import KnowledgeMap
    from tsm_kg.evaluate_changes import evaluate_changes, read_changes, summary_lines
    from tsm_kg.living import update
    from tsm_kg.sim.changes import demo_second_visit

    visit = demo_second_visit(root, progress=progress)
    run = update(result.out_dir, visit[mode], jobs=jobs, quiet=not progress)
    result.tsm = run.tsm
    result.update = run.format().splitlines()[:-1]  # the folder is listed under "Wrote"
    result.change_scores = summary_lines(evaluate_changes(run.tsm, read_changes(visit["changes"])))
    result.notes.extend(run.notes)
    km = KnowledgeMap(run.tsm, source=result.out_dir / "tsm.json")
    result.change_answers = [km.ask(q) for q in DEMO_CHANGE_QUESTIONS]


def _check_truth(tsm: TSM, truth: dict) -> dict[str, str]:
    """Compare door-to-room links and routes with the generator's ground truth."""
    from tsm_kg.topology.routes import route

    checks: dict[str, str] = {}
    links = truth.get("doors", {})
    if isinstance(links, list):
        links = {d["id"]: d for d in links}
    good = sum(1 for did, d in links.items()
               if did in tsm.doors and set(tsm.doors[did].rooms) == set(d["rooms"]))
    checks["door-to-room links inferred"] = f"{good}/{len(links)} match"
    routes = truth.get("routes", [])
    exact = sum(1 for r in routes if list(route(tsm.topo, r["nodes"][0], r["nodes"][-1]).nodes) == list(r["nodes"]))
    checks["routes"] = f"{exact}/{len(routes)} exact"
    return checks
