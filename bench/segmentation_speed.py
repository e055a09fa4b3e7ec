"""segment() on a 2000 x 2000-cell map: this version against an older one, timed in the same run.

Run: ``.venv/bin/python bench/segmentation_speed.py [--commit REV | --old DIR] [--repeats 3]
[--methods passage,passage+]``.

``--commit`` exports that commit's ``tsm_kg`` into a temporary folder (``git
archive``, nothing in the worktree changes); ``--old`` names such a folder.
Each timing runs in a fresh interpreter with one version on its path, warm
(imports and a small map first), old and new taking turns so that both see
the same load; the table gives each run, the medians and their ratio, and
whether both versions gave the same labels, doors and room positions. The
map is the one ``bench/segmentation.py --speed`` uses: ``office_7_r42``, a
seeded office floor turned by 42 degrees, at 0.0146 m per cell; ``--mrpt``
times one of MRPT's laser maps instead.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _worker(map_file: str, methods: list[str]) -> None:
    from tsm_kg.model.grid import OccupancyGrid
    from tsm_kg.sim.floorplans import rasterise_plan, two_room_plan
    from tsm_kg.topology.segment import segment

    data = np.load(map_file)
    grid = OccupancyGrid(data["state"], float(data["resolution"]), tuple(data["origin"].tolist()))
    segment(rasterise_plan(two_room_plan(), resolution=0.1)[0])  # imports and first calls, not timed
    out = {}
    for method in methods:
        t0 = time.perf_counter()
        seg = segment(grid, method=method.rstrip("+"), merge_through_gaps=method.endswith("+"))
        secs = time.perf_counter() - t0
        digest = hashlib.sha256(seg.labels.tobytes())
        digest.update(repr((seg.openings, seg.positions)).encode())
        out[method] = {"secs": secs, "rooms": seg.n_rooms, "doors": len(seg.openings), "digest": digest.hexdigest()}
    print(json.dumps(out))


def _export(commit: str, into: Path) -> Path:
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "tsm_kg"], check=True,
                             capture_output=True).stdout
    with tarfile.open(fileobj=__import__("io").BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    return into


def _time(src: Path, map_file: Path, methods: list[str]) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    res = subprocess.run([sys.executable, __file__, "--worker", str(map_file), "--methods", ",".join(methods)],
                         env=env, check=True, capture_output=True, text=True, cwd=str(src))
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commit", help="the older version: a commit of this repository")
    parser.add_argument("--old", type=Path, help="the older version: a folder holding its tsm_kg package")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--methods", default="passage,passage+")
    parser.add_argument("--mrpt", type=Path, help="time this MRPT grid map (.gridmap.gz) instead of the office")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    if args.worker:
        _worker(args.worker, methods)
        return 0
    if (args.commit is None) == (args.old is None):
        parser.error("give one of --commit or --old")
    from tsm_kg.sim.floorplans import random_office, rasterise_plan, rotated

    with tempfile.TemporaryDirectory() as tmp:
        old = args.old or _export(args.commit, Path(tmp) / "old")
        if args.mrpt:
            from tsm_kg.io.mrpt import load_mrpt_gridmap

            grid, name = load_mrpt_gridmap(args.mrpt), args.mrpt.name
        else:
            plan = rotated(random_office(7), 42)
            grid, _, _ = rasterise_plan(plan, resolution=0.0146, margin=0.2)
            name = plan.name
        map_file = Path(tmp) / "map.npz"
        np.savez(map_file, state=grid.state, resolution=grid.resolution, origin=np.asarray(grid.origin))
        print(f"{grid.width} x {grid.height} cells at {grid.resolution} m ({name}); "
              f"old: {args.commit or args.old}; {os.cpu_count()} cores")
        runs: dict[str, dict[str, list]] = {"old": {m: [] for m in methods}, "new": {m: [] for m in methods}}
        for k in range(args.repeats):
            for name, src in (("old", old), ("new", ROOT)):
                load = os.getloadavg()[0]
                got = _time(src, map_file, methods)
                for m in methods:
                    runs[name][m].append(got[m])
                print(f"  run {k + 1} {name}: " + ", ".join(f"{m} {got[m]['secs']:.2f} s" for m in methods)
                      + f" (load average {load:.1f})")
        print(f"{'method':<10} {'old s':>7} {'new s':>7} {'new/old':>8}  same output")
        for m in methods:
            o = statistics.median(r["secs"] for r in runs["old"][m])
            n = statistics.median(r["secs"] for r in runs["new"][m])
            same = {r["digest"] for r in runs["old"][m]} == {r["digest"] for r in runs["new"][m]}
            print(f"{m:<10} {o:7.2f} {n:7.2f} {n / o:8.3f}  {'yes' if same else 'NO'} "
                  f"({runs['new'][m][0]['rooms']} rooms, {runs['new'][m][0]['doors']} doors)")
        print(f"load average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
