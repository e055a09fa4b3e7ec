"""Benchmark of questions in plain words: tsm-ask's cold start and warm answer times on a large map.

1. Cold start: the wall time of a whole ``tsm-ask`` process answering a
   route question on the embedded demo house, against ``python -c pass`` in
   the same run (medians of ``--runs``). Aim: under 0.5 s.
2. Warm answers: a generated map of ``--rooms`` rooms (default 1,000) and
   ``--objects`` objects (default 100,000) is loaded once (store built,
   reasoning applied, first question answered); then each kind of question
   is asked ``--questions`` times with varying rooms and labels and the
   median and p90 per kind are printed. Aim: median under 5 ms for route and
   object questions.

3. The fallback (questions the grammar does not take, read by the phrase bank's vectors through
   onnxruntime): the cold start of a whole ``tsm-ask`` process answering one, against the grammar's
   route question and ``python -c pass`` in the same run (aim: within 2 s), and warm answers of varied
   fallback questions in one process against grammar questions (aim: median within 20 ms).

Run: ``.venv/bin/python bench/qa.py`` (about a minute or two on 2 cores;
``--rooms 200 --objects 20000`` for a quick look). Figures depend on the
machine's load: compare the ratios of one run, not runs of different days.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tsm_kg.model import TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, TopoMap  # noqa: E402

CATEGORIES = ("kitchen", "bedroom", "living_room", "dining_room", "corridor", "office", "bathroom", "storage")
LABELS = (
    "table", "chair", "sofa", "bed", "lamp", "tv", "cup", "book", "plant", "shelf", "desk", "nightstand",
    "wardrobe", "sink", "refrigerator", "oven", "microwave", "counter", "cabinet", "pillow", "laptop", "vase",
    "bowl", "plate", "armchair", "coffee_table", "tv_stand", "dresser", "trash_can", "bench", "rug", "mirror",
    "clock", "picture", "curtain", "toilet", "bathtub", "monitor", "keyboard", "box",
)
SUPPORTS = ("table", "desk", "shelf", "counter", "nightstand", "coffee_table", "tv_stand", "cabinet", "dresser")
SMALL = ("cup", "book", "lamp", "vase", "bowl", "plate", "laptop", "plant", "clock", "box", "tv", "monitor")


def _median_ms(samples: list[float]) -> float:
    return statistics.median(samples) * 1000


def _p90_ms(samples: list[float]) -> float:
    s = sorted(samples)
    return s[min(len(s) - 1, int(math.ceil(0.9 * len(s))) - 1)] * 1000


def _children_cpu() -> float:
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def calibration_ms() -> float:
    """Median time of a fixed pure-Python loop: about 1.5 ms on an idle core of this machine."""
    samples = []
    for _ in range(20):
        t = time.perf_counter()
        sum(range(100_000))
        samples.append(time.perf_counter() - t)
    return _median_ms(samples)


def cold_start(runs: int) -> None:
    python = sys.executable
    ask = Path(python).with_name("tsm-ask")
    cmd = [str(ask)] if ask.exists() else [python, "-c", "import sys; from tsm_kg.cli import ask_main; sys.exit(ask_main())"]
    cmd += ["--here", "living_room_1", "how do I get to bedroom 2"]
    env = dict(os.environ, TSM_KG_EMBEDDINGS="0")
    # As installed: byte code cached (pip compiles on install), so the first run may write it.
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    subprocess.run(cmd, check=True, capture_output=True, env=env)  # byte code and lark's grammar cache, once
    base, asks, base_cpu, asks_cpu = [], [], [], []
    out = ""
    for _ in range(runs):
        c = _children_cpu()
        t = time.perf_counter()
        subprocess.run([python, "-c", "pass"], check=True, env=env)
        base.append(time.perf_counter() - t)
        base_cpu.append(_children_cpu() - c)
        c = _children_cpu()
        t = time.perf_counter()
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout.strip()
        asks.append(time.perf_counter() - t)
        asks_cpu.append(_children_cpu() - c)
    print("1. cold start, route question on the demo house (wall time of the whole process;")
    print("   CPU = user + system time of the process, less sensitive to other load on the machine)")
    print(f"   answer: {out}")
    print(f"   python -c pass   median {_median_ms(base):7.1f} ms   p90 {_p90_ms(base):7.1f} ms   CPU {_median_ms(base_cpu):7.1f} ms")
    print(f"   tsm-ask          median {_median_ms(asks):7.1f} ms   p90 {_p90_ms(asks):7.1f} ms   CPU {_median_ms(asks_cpu):7.1f} ms")
    over = statistics.median(asks) - statistics.median(base)
    print(f"   tsm-ask over bare interpreter: {over * 1000:.1f} ms; ratio {statistics.median(asks) / statistics.median(base):.1f}x")
    print(f"   aim < 500 ms: {'met' if statistics.median(asks) < 0.5 else 'NOT met'}")


def _tsm_ask() -> list[str]:
    python = sys.executable
    ask = Path(python).with_name("tsm-ask")
    return [str(ask)] if ask.exists() else [python, "-c", "import sys; from tsm_kg.cli import ask_main; sys.exit(ask_main())"]


FALLBACK_QUESTIONS = (
    "any idea where my {} is", "{} in the hosue?", "hw many {}s r ther", "{}s, which rooms", "I'd love to know where the {} went",
)
FALLBACK_THINGS = ("mug", "lamp", "sofa", "plant", "book", "tv", "chair", "bed", "cup", "desk")


def fallback(runs: int, n_questions: int) -> None:
    env = dict(os.environ)
    env.pop("TSM_KG_EMBEDDINGS", None)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    grammar = _tsm_ask() + ["--here", "living_room_1", "how do I get to bedroom 2"]
    loose = _tsm_ask() + ["--json", "any idea where my mug is"]
    first = json.loads(subprocess.run(loose, check=True, capture_output=True, text=True, env=env).stdout)
    base, gram, fall = [], [], []
    for _ in range(runs):
        for cmd, into in (([sys.executable, "-c", "pass"], base), (grammar, gram), (loose, fall)):
            t = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=env)
            into.append(time.perf_counter() - t)
    print("\n3. the fallback (sentence model through onnxruntime)")
    print(f"   answer: [{first['intent']}] {first['answer'][:90]}")
    print(f"   python -c pass                 median {_median_ms(base):7.1f} ms")
    print(f"   tsm-ask, grammar (route)       median {_median_ms(gram):7.1f} ms")
    print(f"   tsm-ask, fallback, cold        median {_median_ms(fall):7.1f} ms   p90 {_p90_ms(fall):7.1f} ms"
          f"   ({statistics.median(fall) / statistics.median(gram):.1f}x the grammar's)")
    print(f"   aim: cold within 2000 ms: {'met' if statistics.median(fall) < 2.0 else 'NOT met'}")

    from tsm_kg.api import load
    from tsm_kg.resources import package_file

    os.environ.pop("TSM_KG_EMBEDDINGS", None)
    km = load(package_file("demo_tsm.json"))
    t = time.perf_counter()
    a = km.ask("any idea where my mug is")
    print(f"   in one process: first fallback question {1000 * (time.perf_counter() - t):.0f} ms (model loaded) [{a.intent}]")
    rng = random.Random(5)
    warm_fall, warm_gram = [], []
    for _ in range(n_questions):
        q = rng.choice(FALLBACK_QUESTIONS).format(rng.choice(FALLBACK_THINGS))
        t = time.perf_counter()
        got = km.ask(q)
        warm_fall.append(time.perf_counter() - t)
        t = time.perf_counter()
        km.ask(f"where is the {rng.choice(FALLBACK_THINGS)}")
        warm_gram.append(time.perf_counter() - t)
    print(f"   warm, grammar question         median {_median_ms(warm_gram):7.2f} ms   p90 {_p90_ms(warm_gram):7.2f} ms")
    print(f"   warm, fallback question        median {_median_ms(warm_fall):7.2f} ms   p90 {_p90_ms(warm_fall):7.2f} ms"
          f"   (last: [{got.intent}] {q!r})")
    print(f"   aim: warm within 20 ms: {'met' if _median_ms(warm_fall) < 20 else 'NOT met'}")
    os.environ["TSM_KG_EMBEDDINGS"] = "0"


def generate(n_rooms: int, n_objects: int, seed: int = 7) -> TSM:
    """A grid of rooms, doors between grid neighbours, objects spread evenly with on/next_to relations."""
    rng = random.Random(seed)
    cols = max(1, int(math.sqrt(n_rooms)))
    rows = math.ceil(n_rooms / cols)
    per_room = n_objects // n_rooms
    rooms: dict[str, Room] = {}
    counters: dict[str, int] = {}
    obj_n = 0
    cells: dict[tuple[int, int], str] = {}
    for i in range(n_rooms):
        r, c = divmod(i, cols)
        cat = CATEGORIES[rng.randrange(len(CATEGORIES))]
        counters[cat] = counters.get(cat, 0) + 1
        rid = f"room_{i + 1}"
        cells[(r, c)] = rid
        objects, relations, supports = [], [], []
        for k in range(per_room + (1 if i < n_objects % n_rooms else 0)):
            obj_n += 1
            label = SUPPORTS[k % len(SUPPORTS)] if k < 4 else LABELS[rng.randrange(len(LABELS))]
            oid = f"obj_{obj_n}"
            pos = (c * 10 + rng.uniform(1, 9), r * 10 + rng.uniform(1, 9), rng.uniform(0, 2))
            objects.append(SceneObject(oid, label, pos, (0.1, 0.1, 0.1), ((label, 1.0),), 100))
            if label in SUPPORTS:
                supports.append(oid)
            elif supports and label in SMALL:
                relations.append(Relation(oid, "on", supports[rng.randrange(len(supports))]))
            elif objects and len(objects) > 1:
                relations.append(Relation(oid, "next_to", objects[rng.randrange(len(objects) - 1)].id))
        rooms[rid] = Room(rid, f"{cat}_{counters[cat]}", (c * 10 + 5.0, r * 10 + 5.0), SceneGraph(tuple(objects), tuple(relations)))
    doors: dict[str, Door] = {}
    edges: list[Edge] = []
    room_doors: dict[str, list[str]] = {rid: [] for rid in rooms}
    for (r, c), rid in cells.items():
        for dr, dc in ((0, 1), (1, 0)):
            other = cells.get((r + dr, c + dc))
            if other is None:
                continue
            did = f"door_{len(doors) + 1}"
            x, y = c * 10 + 5 + dc * 5, r * 10 + 5 + dr * 5
            doors[did] = Door(did, (x, y), (x - dr * 0.5, y - dc * 0.5), (x + dr * 0.5, y + dc * 0.5), (rid, other), {})
            room_doors[rid].append(did)
            room_doors[other].append(did)
    for rid, ds in room_doors.items():
        rx, ry = rooms[rid].position
        for d in ds:
            dx, dy = doors[d].position
            dist = math.hypot(dx - rx, dy - ry)
            edges += [Edge(rid, d, Behavior.LR, dist, rid), Edge(d, rid, Behavior.ER, dist, rid)]
        for a in ds:
            for b in ds:
                if a != b:
                    (ax, ay), (bx, by) = doors[a].position, doors[b].position
                    edges.append(Edge(a, b, Behavior.CR, math.hypot(ax - bx, ay - by), rid))
    return TSM(TopoMap(rooms, doors, tuple(edges)), name="bench")


def warm(n_rooms: int, n_objects: int, n_questions: int) -> None:
    from tsm_kg.api import KnowledgeMap

    print(f"\n2. warm answers on a generated map of {n_rooms} rooms and {n_objects} objects")
    t = time.perf_counter()
    tsm = generate(n_rooms, n_objects)
    n_rel = sum(len(r.scene_graph.relations) for r in tsm.rooms.values())
    print(f"   generated in {time.perf_counter() - t:.1f} s: {len(tsm.doors)} doors, {len(tsm.edges)} edges, {n_rel} relations")
    km = KnowledgeMap(tsm)
    t = time.perf_counter()
    km.ask("how do I get from room_1 to room_2")
    print(f"   first route question (indices built) {time.perf_counter() - t:.2f} s")
    t = time.perf_counter()
    km.ask("what is on the table in room_1")
    print(f"   first store question (RDF store built, rules applied) {time.perf_counter() - t:.1f} s; {len(km.store)} quads")
    rng = random.Random(3)
    room_ids = list(tsm.rooms)
    labels = [r.label for r in tsm.rooms.values()]

    def room() -> str:
        return room_ids[rng.randrange(len(room_ids))]

    def label() -> str:
        return labels[rng.randrange(len(labels))].replace("_", " ")

    def thing(pool: tuple[str, ...] = LABELS) -> str:
        return pool[rng.randrange(len(pool))].replace("_", " ")

    kinds = {
        "route": lambda: f"how do I get from {room()} to {label()}",
        "distance": lambda: f"how far is {room()} from {room()}",
        "objects_on (one room)": lambda: f"what is on the {thing(SUPPORTS)} in {room()}",
        "objects_in": lambda: f"what is in {room()}",
        "relation (one room)": lambda: f"what is next to the {thing()} in {room()}",
        "count (one room)": lambda: f"how many {thing()}s are in {room()}",
        "exists (one room)": lambda: f"is there a {thing()} in {room()}",
        "describe": lambda: f"describe {room()}",
        "where (whole map)": lambda: f"where is the {thing()}",
        "rooms_with (whole map)": lambda: f"which rooms have a {thing()}",
        "count (whole map)": lambda: f"how many {thing()}s are there",
        "objects_on (whole map)": lambda: f"what is on the {thing(SUPPORTS)}",
        "list_rooms": lambda: "list all rooms",
        "unknown": lambda: f"what is the colour of {thing()}",
    }
    print(f"   calibration loop now {calibration_ms():.2f} ms (idle about 1.5)")
    print(f"   {'question kind':26} {'median':>9} {'p90':>9}   example answer")
    medians = {}
    for kind, make in kinds.items():
        samples = []
        answer = None
        for _ in range(n_questions):
            q = make()
            t = time.perf_counter()
            answer = km.ask(q)
            samples.append(time.perf_counter() - t)
        medians[kind] = _median_ms(samples)
        text = answer.answer if answer is not None else ""
        text = text if len(text) <= 60 else text[:57] + "..."
        print(f"   {kind:26} {medians[kind]:7.2f} ms {_p90_ms(samples):7.2f} ms   [{answer.intent}] {text}")
    aimed = [k for k in medians if k.startswith(("route", "distance")) or "(one room)" in k or k == "objects_in"]
    missed = [k for k in aimed if medians[k] >= 5.0]
    print(f"   aim: median < 5 ms for route and object questions ({', '.join(aimed)}): "
          + ("met" if not missed else f"NOT met for {', '.join(missed)}"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="cold-start runs (default 10)")
    parser.add_argument("--rooms", type=int, default=1000)
    parser.add_argument("--objects", type=int, default=100_000)
    parser.add_argument("--questions", type=int, default=50, help="questions per kind (default 50)")
    parser.add_argument("--skip-cold", action="store_true")
    parser.add_argument("--skip-fallback", action="store_true")
    parser.add_argument("--skip-warm", action="store_true")
    args = parser.parse_args()
    os.environ["TSM_KG_EMBEDDINGS"] = "0"
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}; python {sys.version.split()[0]}; "
          f"calibration loop {calibration_ms():.2f} ms (idle about 1.5)")
    if not args.skip_cold:
        cold_start(args.runs)
    if not args.skip_fallback:
        fallback(args.runs, args.questions)
    if not args.skip_warm:
        warm(args.rooms, args.objects, args.questions)


if __name__ == "__main__":
    main()
