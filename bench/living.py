"""A map that lives, measured: change detection on the demo house's second visits, and what an update costs.

Run: ``.venv/bin/python bench/living.py [--cache DIR] [--seeds 0 3 5] [--noise] [--repeat 2]``.

1. **Quality.** The demo house is built from its first visit (per-room sequences, the demo's cache), then
   updated from a second visit per seed (:func:`tsm_kg.sim.changes.write_second_visit`: 5 moved, 2 of them
   to another room, 3 removed, 3 added) and scored per status (:mod:`tsm_kg.evaluate_changes`). Seed 0
   is the demo's; the other seeds are a held-back set the thresholds were never tuned on. ``--size``
   renders the held-back visits at another resolution. With ``--noise``, both visits are detected by
   ``bench/detection_noise.py``'s ``noisy-scannet-labels`` (15 % misses, 5 % confusions at low
   scores, eroded masks, scores 0.6-1.0; one process): a noise model of this bench's own, since the
   perception issue's is not there yet.
2. **Cost.** On the demo's second visit, ``build`` of the new recording (a full rebuild of the same rooms)
   against ``update`` of the first build with it, interleaved, ``--repeat`` times each, on the same
   machine in the same run; the ratio of the medians is the figure (the issue's aim: at most 1/3).
3. **Reasoning.** The store of the first build, then the second: ``TsmStore.update`` (incremental)
   against materialising the whole inferred graph again, as a ratio.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def _scores(line_prefix: str, scores: dict) -> str:
    parts = [f"{s} {r['precision'] if r['precision'] is not None else 'n/a'}/{r['recall'] if r['recall'] is not None else 'n/a'}"
             f" ({r['right']}/{r['predicted']}/{r['true']})" for s, r in scores["per_status"].items()]
    return f"{line_prefix}: " + ", ".join(parts) + f"; recreated {scores['recreated']} (made again {scores.get('made_again', 0)})"


def _rooms_config(path: Path, folder_of: dict[str, Path], topology: Path, detector: str = "scannet-labels") -> Path:
    rooms = "".join(f"  {r}: {folder_of[r]}\n" for r in sorted(folder_of))
    path.write_text(f"name: demo_house\ntopology: {topology}\nrooms:\n{rooms}detector: {detector}\n")
    return path


def _noisy(scans: dict[str, Path], folder: Path, seed: int) -> dict[str, Path]:
    """Each room's sequence copied with the perception issue's detection noise (cached by folder)."""
    from tsm_kg.sim.noise import add_detection_noise

    out = {}
    for i, (room, src) in enumerate(sorted(scans.items())):
        dst = folder / room
        if not (dst / "noise.json").is_file():
            add_detection_noise(src, dst, seed=seed * 100 + i)
        out[room] = dst.resolve()
    return out


def _detector(noise: bool, seed: int) -> str:
    return f"{{name: noisy-scannet-labels, seed: {seed}}}" if noise else "scannet-labels"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cache", type=Path, default=Path("/tmp/tsm-living-bench"))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 3, 5])
    p.add_argument("--size", default="160x120", help="colour WxH of the held-back visits (seed 0: the demo's 160x120)")
    p.add_argument("--noise", action="store_true", help="noisy detections (bench/detection_noise.py) on both visits")
    p.add_argument("--perception-noise", action="store_true",
                   help="the perception issue's noise model (tsm_kg.sim.noise, every kind at its default rate) "
                        "on both visits' label and instance images")
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--skip-cost", action="store_true")
    p.add_argument("--reasoning-only", action="store_true", help="only the large-map reasoning figure")
    args = p.parse_args()
    if args.reasoning_only:
        _large_map_reasoning()
        return 0

    from tsm_kg.build import build
    from tsm_kg.evaluate_changes import evaluate_changes, read_changes
    from tsm_kg.living import update
    from tsm_kg.sim.changes import demo_second_visit, write_second_visit
    from tsm_kg.sim.demo import demo_house
    from tsm_kg.sim.explore import write_demo_configs

    cache = args.cache
    cache.mkdir(parents=True, exist_ok=True)
    first = write_demo_configs(cache)
    visit0 = demo_second_visit(cache)
    topology = (cache / "demo_house" / "topology.yaml").resolve()
    rooms = [r.id for r in demo_house().rooms]
    w, h = (int(v) for v in args.size.lower().split("x"))
    work = cache / ("bench_noisy" if args.noise else "bench_pnoise" if args.perception_noise else "bench")
    work.mkdir(exist_ok=True)

    v1_scans = {r: (cache / "demo_house_scans" / r).resolve() for r in rooms}
    if args.perception_noise:
        v1_scans = _noisy(v1_scans, work / "noisy_v1", seed=1)
    if args.noise:
        import detection_noise  # noqa: F401  (registers noisy-scannet-labels in this process)

        args.jobs = 1  # spawned workers would not know the bench's detector
    v1_config = _rooms_config(work / "v1.yaml", v1_scans, topology, _detector(args.noise, 1))
    t0 = time.perf_counter()
    v1 = build(v1_config, work / "v1", jobs=args.jobs, quiet=True)
    print(f"first visit built in {time.perf_counter() - t0:.1f} s: "
          f"{sum(len(r.scene_graph.objects) for r in v1.tsm.rooms.values())} objects")

    results = []
    for seed in args.seeds:
        if seed == 0:
            visit = cache / "demo_house_visit2"
        else:
            visit = cache / f"visit_seed{seed}_{w}x{h}"
            if not (visit / "changes.json").is_file():
                write_second_visit(demo_house(), visit, seed=seed, size=(w, h), exploration=False)
        scans = {r: (visit / "scans" / r).resolve() for r in rooms}
        if args.perception_noise:
            scans = _noisy(scans, work / f"noisy_seed{seed}", seed=100 + seed)
        config = _rooms_config(work / f"seed{seed}.yaml", scans, topology, _detector(args.noise, 100 + seed))
        t0 = time.perf_counter()
        run = update(v1.out_dir, config, work / f"v2_seed{seed}", jobs=args.jobs, quiet=True)
        scores = evaluate_changes(run.tsm, read_changes(visit / "changes.json"))
        results.append((seed, scores))
        print(_scores(f"seed {seed}{' (demo)' if seed == 0 else ' (held back)'} update {time.perf_counter() - t0:.1f} s",
                      scores))
    for status in ("kept", "moved", "new", "absent"):
        right = sum(s["per_status"][status]["right"] for _, s in results)
        pred = sum(s["per_status"][status]["predicted"] for _, s in results)
        true = sum(s["per_status"][status]["true"] for _, s in results)
        print(f"all seeds {status}: precision {right / pred if pred else float('nan'):.3f} "
              f"recall {right / true if true else float('nan'):.3f} ({right} right, {pred} predicted, {true} true)")
    held = [s for seed, s in results if seed != 0]
    if held:
        for status in ("kept", "moved", "new", "absent"):
            right = sum(s["per_status"][status]["right"] for s in held)
            pred = sum(s["per_status"][status]["predicted"] for s in held)
            true = sum(s["per_status"][status]["true"] for s in held)
            print(f"held-back {status}: precision {right / pred if pred else float('nan'):.3f} "
                  f"recall {right / true if true else float('nan'):.3f}")

    if not args.skip_cost:
        build_times, update_times = [], []
        for k in range(args.repeat):
            t0 = time.perf_counter()
            build(visit0["rooms"], work / f"rebuild_{k}", jobs=args.jobs, quiet=True)
            build_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            update(v1.out_dir, visit0["rooms"], work / f"update_{k}", jobs=args.jobs, quiet=True)
            update_times.append(time.perf_counter() - t0)
        b, u = statistics.median(build_times), statistics.median(update_times)
        print(f"cost: rebuild of the 8 rooms {b:.1f} s (median of {build_times}), update {u:.1f} s "
              f"(median of {update_times}): ratio {u / b:.3f} (aim <= 0.333)")
        report = json.loads((work / "update_0" / "report.json").read_text())
        print(f"update stages: {report['stages']}")
        rb = json.loads((work / "rebuild_0" / "report.json").read_text())
        print(f"rebuild stages: {rb['stages']}")

    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.kg.store import TsmStore

    before, after = v1.tsm, read_tsm(work / f"v2_seed{args.seeds[0]}")
    inc, full = [], []
    for _ in range(3):
        store = TsmStore.of(before)
        t0 = time.perf_counter()
        step = store.update(after)
        inc.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        store.reason()
        full.append(time.perf_counter() - t0)
    print(f"reasoning: incremental {statistics.median(inc) * 1000:.1f} ms (rules {', '.join(step.rules)}; "
          f"{step.region} resources) vs full materialisation {statistics.median(full) * 1000:.1f} ms: "
          f"ratio {statistics.median(inc) / statistics.median(full):.3f}")
    print(f"(first visit config {first['rooms']})")
    _large_map_reasoning()
    return 0


def _large_map_reasoning(rooms: int = 200, objects: int = 50, relations: int = 100) -> None:
    """One object moved between two rooms of a large synthetic map: incremental against full reasoning."""
    from dataclasses import replace

    from kg import make_tsm
    from tsm_kg.kg.store import TsmStore

    tsm = make_tsm(rooms, objects, relations)
    ids = list(tsm.rooms)
    a, b = tsm.rooms[ids[0]], tsm.rooms[ids[1]]
    moved = a.scene_graph.objects[0]
    ra = replace(a, scene_graph=replace(a.scene_graph, objects=a.scene_graph.objects[1:], relations=tuple(
        r for r in a.scene_graph.relations if moved.id not in (r.subject, r.object))))
    rb = replace(b, scene_graph=replace(b.scene_graph, objects=b.scene_graph.objects + (moved,)))
    later = replace(tsm, topo=replace(tsm.topo, rooms={**tsm.rooms, ids[0]: ra, ids[1]: rb}))
    inc, full = [], []
    for _ in range(3):
        store = TsmStore.of(tsm)
        t0 = time.perf_counter()
        step = store.update(later)
        inc.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        store.reason()
        full.append(time.perf_counter() - t0)
    n = len(store)
    print(f"large map ({rooms} rooms, {rooms * objects} objects, {n} triples): one object moved, incremental "
          f"{statistics.median(inc):.3f} s ({step.region} resources recomputed, {step.added} inferred triples in, "
          f"{step.removed} out) vs full {statistics.median(full):.3f} s: ratio "
          f"{statistics.median(inc) / statistics.median(full):.3f}")


if __name__ == "__main__":
    sys.exit(main())
