"""Automatic room segmentation against ground truth, and on MRPT's real laser maps.

Run: ``.venv/bin/python bench/segmentation.py`` (add ``--plots DIR`` to save
PNGs of every result). Prints, per synthetic layout and noise level, room
precision/recall (IoU >= 0.5, one to one), per-cell area precision/recall,
door precision/recall (midpoints within 0.5 m) and the time of
``segment``; then rooms/doors/time on the real maps when mrpt-common is
installed. The baseline is the true segmentation itself, scored by the same
function (all figures 1.0), so a scoring bug shows.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tsm_kg.sim.house import rasterise, room_labels
from tsm_kg.sim.layouts import LAYOUTS
from tsm_kg.sim.truth import true_doors
from tsm_kg.io.truth import DoorRecord
from tsm_kg.topology.evaluate_segmentation import evaluate_segmentation
from tsm_kg.topology.segment import segment, segment_sealed

REAL_MAPS = {
    "malaga_campus": "/usr/share/mrpt/datasets/2006-MalagaCampus.gridmap.gz",
    "uwb_lab": "/usr/share/mrpt/datasets/uwb_ro-localization_demo_map.gridmap.gz",
}


def _plot(grid, seg, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    ext = [grid.origin[0], grid.origin[0] + grid.width * grid.resolution,
           grid.origin[1], grid.origin[1] + grid.height * grid.resolution]
    fig, ax = plt.subplots(figsize=(12, 12 * grid.height / max(grid.width, 1) + 1))
    base = np.where(grid.state == 1, 0.0, np.where(grid.state == 0, 1.0, 0.7))
    ax.imshow(base, cmap="gray", extent=ext, vmin=0, vmax=1, interpolation="nearest")
    ax.imshow(np.ma.masked_equal(seg.labels % 20 + (seg.labels > 0), 0), cmap="tab20", extent=ext,
              alpha=0.55, interpolation="nearest")
    for o in seg.openings:
        ax.plot([o.a[0], o.b[0]], [o.a[1], o.b[1]], "r-", lw=2)
    for i, p in enumerate(seg.positions, start=1):
        ax.plot(*p, "k.", ms=4)
        ax.text(p[0], p[1], str(i), fontsize=6)
    ax.set_title(title)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plots", type=Path, help="write a PNG per result into this folder")
    args = parser.parse_args(argv)
    if args.plots:
        args.plots.mkdir(parents=True, exist_ok=True)
    head = f"{'layout':<8} {'noise':>5} {'rooms':>7} {'room P/R':>11} {'IoU':>5} {'area P/R':>11} {'doors':>7} {'door P/R':>11} {'links':>5} {'err m':>6} {'s':>6}"
    print(head)
    print("-" * len(head))
    cases = [(name, make, False) for name, make in LAYOUTS.items()] + [("demo_f", LAYOUTS["demo"], True)]
    for name, make, furnished in cases:
        house = make()
        truth_doors = true_doors(house)
        for noise in (0.0, 0.005, 0.01, 0.02):
            grid = rasterise(house, noise=noise, seed=1, furniture=furnished)
            truth = room_labels(house, grid)
            if furnished:
                truth[grid.state != 0] = 0  # furniture cells are no room floor
            rows = []
            if noise == 0.0:
                base = evaluate_segmentation(truth, truth_doors, truth, truth_doors, resolution=grid.resolution)
                rows.append(("truth", base, 0.0))
            for what in ("seg", "ann", "seal"):
                t0 = time.perf_counter()
                if what == "seal":
                    seg, _ = segment_sealed(grid)
                else:
                    seg = segment(grid, merge_through_gaps=what == "ann")
                dt = time.perf_counter() - t0
                found = [DoorRecord(o.a, o.b, o.regions) for o in seg.openings]
                s = evaluate_segmentation(seg.labels, found, truth, truth_doors, resolution=grid.resolution)
                rows.append((what, s, dt))
            for what, sc, secs in rows:
                tag = {"truth": f"{name}*", "seg": name, "ann": f"{name}+", "seal": f"{name}#"}[what]
                print(f"{tag:<8} {noise:>5.3f} {sc.rooms_found:>3}/{sc.rooms_true:<3} "
                      f"{sc.room_precision:>5.2f}/{sc.room_recall:<5.2f} {sc.mean_iou:>5.2f} "
                      f"{sc.area_precision:>5.3f}/{sc.area_recall:<5.3f} {sc.doors_found:>3}/{sc.doors_true:<3} "
                      f"{sc.door_precision:>5.2f}/{sc.door_recall:<5.2f} {sc.door_rooms_correct:>5} "
                      f"{sc.mean_door_error:>6.3f} {secs:>6.2f}")
            if args.plots:
                _plot(grid, seg, args.plots / f"{name}_noise{noise}.png", f"{name} noise {noise}")
    print("(* = the true segmentation scored against itself: the baseline, all 1.0;")
    print(" + = with merge_through_gaps, as auto_annotate runs it so that the builder accepts the result;")
    print(" # = auto_annotate_sealed: gaps walled up first, then annotated, also always buildable;")
    print(" demo_f = the demo house with its floor furniture drawn into the grid as obstacles)")
    print()
    from tsm_kg.io.mrpt import load_mrpt_gridmap

    for name, path in REAL_MAPS.items():
        if not Path(path).is_file():
            print(f"{name}: {path} absent (install mrpt-common)")
            continue
        t0 = time.perf_counter()
        grid = load_mrpt_gridmap(path)
        t1 = time.perf_counter()
        free_m2 = float((grid.state == 0).sum()) * grid.resolution**2
        print(f"{name}: {grid.width}x{grid.height} cells at {grid.resolution} m, {free_m2:.0f} m^2 free; load {t1 - t0:.2f} s")
        for mode in ("segment", "auto_annotate", "auto_annotate_sealed"):
            t1 = time.perf_counter()
            if mode == "auto_annotate_sealed":
                seg, _ = segment_sealed(grid)
            else:
                seg = segment(grid, merge_through_gaps=mode == "auto_annotate")
            t2 = time.perf_counter()
            print(f"  {mode}: {seg.n_rooms} rooms, {len(seg.openings)} doors, {t2 - t1:.2f} s")
            if args.plots:
                _plot(grid, seg, args.plots / f"{name}_{mode}.png", f"{name} ({mode})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
