"""Whether two versions of segment() give the same rooms and doors on every plan of the ground-truth set.

Run with one version on the path to save its results, then with the other
to compare::

    PYTHONPATH=/tmp/old .venv/bin/python bench/segmentation_equal.py --save /tmp/seg_old
    .venv/bin/python bench/segmentation_equal.py --compare /tmp/seg_old

A speed-up of the segmentation must leave its output unchanged; this checks
that exactly: per plan (all 30, tuning and held-back) and method, the label
image cell for cell, the openings (jambs, regions, width) and the room
positions; ``--real`` adds MRPT's two laser maps. ``--methods`` picks the methods (default: all, and ``passage+``,
the merging ``tsm-kg topology --auto`` runs).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from tsm_kg.sim.floorplans import segmentation_set
from tsm_kg.topology.segment import METHODS, segment


class _RealMap:
    """One of MRPT's laser maps, standing in for a case of the set (no truth)."""

    def __init__(self, name: str, path: str):
        self.name, self.path = name, path

    def draw(self):
        from tsm_kg.io.mrpt import load_mrpt_gridmap

        return load_mrpt_gridmap(self.path), None, None


def _run(case, method: str):
    grid, _, _ = case.draw()
    t0 = time.perf_counter()
    seg = segment(grid, method=method.rstrip("+"), merge_through_gaps=method.endswith("+"))
    secs = time.perf_counter() - t0
    doors = [[list(o.a), list(o.b), list(o.regions), o.width] for o in seg.openings]
    return seg.labels, {"doors": doors, "positions": [list(p) for p in seg.positions]}, secs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", type=Path, help="write this version's results into the folder")
    group.add_argument("--compare", type=Path, help="compare this version's results with the folder's")
    parser.add_argument("--methods", default=",".join(("passage+",) + METHODS))
    parser.add_argument("--only", help="comma-separated case names")
    parser.add_argument("--real", action="store_true",
                        help="also MRPT's two laser maps (Debian package mrpt-common)")
    args = parser.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    cases = segmentation_set(None)
    if args.real:
        from segmentation import REAL_MAPS

        cases += [_RealMap(name, path) for name, path in REAL_MAPS.items() if Path(path).is_file()]
    if args.only:
        keep = set(args.only.split(","))
        cases = [c for c in cases if c.name in keep]
    folder = args.save or args.compare
    if args.save:
        folder.mkdir(parents=True, exist_ok=True)
    differ = 0
    total = {m: 0.0 for m in methods}
    for case in cases:
        for method in methods:
            labels, rest, secs = _run(case, method)
            total[method] += secs
            stem = folder / f"{case.name}__{method}"
            if args.save:
                np.save(stem.with_suffix(".npy"), labels)
                stem.with_suffix(".json").write_text(json.dumps(rest))
                print(f"{case.name:<24} {method:<14} {int(labels.max()):>3} rooms {len(rest['doors']):>3} doors {secs:6.2f} s")
                continue
            old_labels = np.load(stem.with_suffix(".npy"))
            old = json.loads(stem.with_suffix(".json").read_text())
            same_labels = old_labels.shape == labels.shape and bool((old_labels == labels).all())
            new = json.loads(json.dumps(rest))  # the same float -> text -> float path as the saved side
            what = []
            if not same_labels:
                what.append(f"labels differ in {int((old_labels != labels).sum())} cells")
            if old["doors"] != new["doors"]:
                what.append(f"doors {len(old['doors'])} -> {len(new['doors'])} (or moved)")
            if old["positions"] != new["positions"]:
                what.append("room positions differ")
            differ += bool(what)
            print(f"{case.name:<24} {method:<14} {'SAME' if not what else 'DIFFERS: ' + '; '.join(what)} {secs:6.2f} s")
    print("seconds per method over the set: " + ", ".join(f"{m} {t:.1f}" for m, t in total.items()))
    if args.compare:
        print(f"{differ} of {len(cases) * len(methods)} results differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
