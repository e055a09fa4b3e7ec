"""Room and door segmentation per method over the ground-truth set (tsm_kg.sim.floorplans), and on MRPT's maps.

Run: ``.venv/bin/python bench/segmentation.py [--methods passage,voronoi] [--part tune|held|all]
[--detail] [--plots DIR] [--real] [--speed]``.

Per method and group (clean plans, furnished, laser noise; tuning part and
held-back part apart) it prints the means over the maps of: room
precision/recall/F1 (IoU >= 0.5, one to one), Bormann recall and precision
(per room and per segment, averaged), the pixel-pooled precision, door
precision and recall (midpoints within 0.5 m) and seconds per map. The
first row, ``truth``, scores each true segmentation against itself with the
same function (all 1.0), so a scoring bug shows. ``--speed`` times each
method on a 2000 x 2000-cell office map against a baseline measured in the
same run (the distance transform of that map); ``--real`` segments the two
MRPT laser maps when the Debian package mrpt-common is installed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from tsm_kg.io.truth import DoorRecord
from tsm_kg.sim.floorplans import FloorPlan, rasterise_plan, random_office, segmentation_set, two_room_plan
from tsm_kg.topology.evaluate_segmentation import evaluate_segmentation
from tsm_kg.topology.segment import METHODS, segment

REAL_MAPS = {
    "malaga_campus": "/usr/share/mrpt/datasets/2006-MalagaCampus.gridmap.gz",
    "uwb_lab": "/usr/share/mrpt/datasets/uwb_ro-localization_demo_map.gridmap.gz",
}
FIELDS = ("room_precision", "room_recall", "room_f1", "bormann_recall", "bormann_precision",
          "area_precision", "door_precision", "door_recall")


def _group(case) -> str:
    kind = "noise" if case.noise is not None else ("furn" if case.furnished else "clean")
    if case.noise is not None and case.furnished:
        kind = "furn+noise"
    return kind


def _score(case, method: str):
    grid, truth, doors = case.draw()
    t0 = time.perf_counter()
    # "passage+" is what `tsm-kg topology --auto` writes: rooms the raw map
    # still joins away from a door are merged, so that the annotation builds.
    seg = segment(grid, method=method.rstrip("+"), merge_through_gaps=method.endswith("+"))
    secs = time.perf_counter() - t0
    found = [DoorRecord(o.a, o.b, o.regions) for o in seg.openings]
    return grid, seg, evaluate_segmentation(seg.labels, found, truth, doors, resolution=grid.resolution), secs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default=",".join(("passage+",) + METHODS),
                        help="comma-separated (default: all, and passage+ as topology --auto runs it)")
    parser.add_argument("--part", choices=("tune", "held", "all"), default="all")
    parser.add_argument("--detail", action="store_true", help="one row per map as well")
    parser.add_argument("--plots", type=Path, help="write a PNG per map and method into this folder")
    parser.add_argument("--real", action="store_true", help="also segment MRPT's two laser maps")
    parser.add_argument("--speed", action="store_true", help="also time a 2000 x 2000-cell map")
    parser.add_argument("--only", help="comma-separated case names")
    args = parser.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    unknown = [m for m in methods if m.rstrip("+") not in METHODS]
    if unknown:
        parser.error(f"unknown method(s) {unknown}; known: {list(METHODS)} (a + merges through gaps)")
    held = {"tune": False, "held": True, "all": None}[args.part]
    cases = segmentation_set(held)
    if args.only:
        keep = set(args.only.split(","))
        cases = [c for c in cases if c.name in keep]
    if args.plots:
        args.plots.mkdir(parents=True, exist_ok=True)
        from tsm_kg.viz.segplot import plot_segmentation
    print(f"{len(cases)} maps; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    head = (f"{'method':<14} {'part':<5} {'group':<10} {'n':>2} {'room P':>6} {'room R':>6} {'F1':>5} "
            f"{'B-rec':>6} {'B-prec':>6} {'pooledP':>7} {'door P':>6} {'door R':>6} {'s/map':>6}")
    rows: list[tuple[str, str, str, dict[str, float], int, float]] = []
    detail: list[str] = []
    for method in ["truth"] + methods:
        acc: dict[tuple[str, str], list] = {}
        for case in cases:
            if method == "truth":
                grid, truth, doors = case.draw()
                sc = evaluate_segmentation(truth, doors, truth, doors, resolution=grid.resolution)
                secs = 0.0
            else:
                grid, seg, sc, secs = _score(case, method)
                if args.plots:
                    plot_segmentation(grid, seg, args.plots / f"{case.name}_{method}.png",
                                      title=f"{case.name} ({method}): {seg.n_rooms} rooms, {len(seg.openings)} doors")
            part = "held" if case.held_back else "tune"
            acc.setdefault((part, _group(case)), []).append((sc, secs))
            acc.setdefault((part, "all"), []).append((sc, secs))
            if args.detail and method != "truth":
                detail.append(f"{method:<14} {case.name:<24} rooms {sc.rooms_found:>3}/{sc.rooms_true:<3} "
                              f"F1 {sc.room_f1:.2f} B {sc.bormann_recall:.3f}/{sc.bormann_precision:.3f} "
                              f"doors {sc.doors_matched:>3}/{sc.doors_true:<3} found {sc.doors_found:>3} {secs:5.2f}s")
        for (part, group), items in sorted(acc.items()):
            means = {f: float(np.mean([getattr(s, f) for s, _ in items])) for f in FIELDS}
            rows.append((method, part, group, means, len(items), float(np.mean([t for _, t in items]))))
    print(head)
    print("-" * len(head))
    for method, part, group, m, n, secs in rows:
        print(f"{method:<14} {part:<5} {group:<10} {n:>2} {m['room_precision']:>6.3f} {m['room_recall']:>6.3f} "
              f"{m['room_f1']:>5.3f} {m['bormann_recall']:>6.3f} {m['bormann_precision']:>6.3f} "
              f"{m['area_precision']:>7.3f} {m['door_precision']:>6.3f} {m['door_recall']:>6.3f} {secs:>6.2f}")
    if detail:
        print()
        print("\n".join(detail))
    if args.speed:
        _speed(methods)
    if args.real:
        _real(methods, args.plots)
    return 0


def _speed(methods: list[str]) -> None:
    from scipy import ndimage

    from tsm_kg.sim.floorplans import rotated

    # A building whose free space spans about 2000 x 2000 cells (segment()
    # crops to the free cells' box, so unknown margins would cost nothing).
    plan: FloorPlan = rotated(random_office(7), 42)
    grid, _, _ = rasterise_plan(plan, resolution=0.0146, margin=0.2)
    segment(rasterise_plan(two_room_plan(), resolution=0.1)[0])  # imports and first calls, not timed
    print()
    print(f"speed: {grid.width} x {grid.height} cells at {grid.resolution} m ({plan.name}); "
          f"load average {os.getloadavg()[0]:.1f}")
    t0 = time.perf_counter()
    ndimage.distance_transform_edt(grid.state == 0)
    base = time.perf_counter() - t0
    print(f"  baseline (one distance transform): {base:.2f} s")
    for method in methods:
        t0 = time.perf_counter()
        seg = segment(grid, method=method.rstrip("+"), merge_through_gaps=method.endswith("+"))
        secs = time.perf_counter() - t0
        print(f"  {method:<14} {secs:6.2f} s = {secs / base:5.1f} x baseline; {seg.n_rooms} rooms, {len(seg.openings)} doors")


def _real(methods: list[str], plots: Path | None) -> None:
    from tsm_kg.io.mrpt import load_mrpt_gridmap

    print()
    for name, path in REAL_MAPS.items():
        if not Path(path).is_file():
            print(f"{name}: {path} absent (install mrpt-common)")
            continue
        grid = load_mrpt_gridmap(path)
        free_m2 = float((grid.state == 0).sum()) * grid.resolution ** 2
        print(f"{name}: {grid.width}x{grid.height} cells at {grid.resolution} m, {free_m2:.0f} m^2 free")
        for method in methods:
            t0 = time.perf_counter()
            seg = segment(grid, method=method.rstrip("+"), merge_through_gaps=method.endswith("+"))
            secs = time.perf_counter() - t0
            print(f"  {method:<14} {seg.n_rooms:>3} rooms, {len(seg.openings):>3} doors, {secs:.2f} s")
            if plots:
                from tsm_kg.viz.segplot import plot_segmentation

                plot_segmentation(grid, seg, plots / f"{name}_{method}.png", title=f"{name} ({method})")


if __name__ == "__main__":
    sys.exit(main())
