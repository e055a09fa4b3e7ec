"""The demo house (or the held-back apartment) built from noisy detections: one noise kind at a time, then all.

Run: ``.venv/bin/python bench/perception_noise.py [--house demo|apartment] [--styles checker,textured,photo]
[--kinds none,missed,relabel,morph,split,spurious,permute,walker,all] [--modes rooms,exploration]
[--frames 48] [--fps 3] [--jobs 2] [--cache DIR]``

For each appearance style the house is written (map, topology, truth),
each room filmed as its own sequence (``--frames`` frames at 160x120, as
the demo's per-room inputs) and the whole house explored once (128x96,
``--fps`` frames a second, doors open). For each noise kind
(:mod:`tsm_kg.sim.noise`, at its documented rate; ``all`` is every kind
together, ``none`` the exact masks) the sequences are copied with noisy
``label-filt``/``instance-filt`` (seed 5), built with ``tsm-kg build``'s
defaults (``scannet-labels``, the offline word vectors) and scored by
``tsm-kg evaluate`` against the house's truth. Everything lands in
``--cache`` (default ``$TSM_KG_CACHE/noise_bench``); inputs are reused.

Prints one row per style, mode and noise kind: object precision and
recall, duplicates as a share of the objects built, ``on`` recall, the
median centre error of matched objects, the per-room precision (objects
in the right room) and the build's seconds.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tsm_kg.sim.noise import NOISE_KINDS, DetectionNoise, add_detection_noise, noisy_exploration  # noqa: E402

KINDS = ("none",) + NOISE_KINDS + ("all",)


def _house(name: str):
    if name == "demo":
        from tsm_kg.sim.layouts import demo_house

        return demo_house()
    from tsm_kg.sim.apartment import apartment

    return apartment()


def inputs(house_name: str, style: str, root: Path, frames: int, fps: float) -> Path:
    """Write (or reuse) the house, its per-room sequences and its exploration in one style."""
    from tsm_kg.sim.appearance import Look
    from tsm_kg.sim.explore import ExploreSettings, explore_cached
    from tsm_kg.sim.render import render_house
    from tsm_kg.sim.write import write_house

    house = _house(house_name)
    base = root / f"{house_name}_{style}"
    look = Look(style=style)
    if not (base / "truth.json").is_file():
        write_house(house, base)
    render_house(house, base / "scans", n_frames=frames, size=(160, 120), look=look, progress=False)
    settings = dataclasses.replace(ExploreSettings(), fps=fps, appearance=look)
    explore_cached(house, base / "explore", settings)
    return base


def noisy(base: Path, kind: str, house, fps: float) -> dict[str, Path]:
    """The noisy copies of one kind and their two build configurations."""
    noise = DetectionNoise.none() if kind == "none" else DetectionNoise() if kind == "all" else DetectionNoise.only(kind)
    out = base / f"noisy_{kind}"
    stamp = out / "done.txt"
    # remade when the model or any input it copies changed (the inputs' own cache keys)
    made_from = f"{noise!r} {(base / 'explore' / 'explore_key.txt').read_text().strip()}\n"
    made_from += "".join((base / "scans" / r.id / "render_key.txt").read_text() for r in house.rooms)
    if not stamp.is_file() or stamp.read_text() != made_from:
        for k, room in enumerate(house.rooms):
            add_detection_noise(base / "scans" / room.id, out / "scans" / room.id, noise, seed=5 + k)
        noisy_exploration(base / "explore", out / "explore", noise, seed=5)
        stamp.write_text(made_from)
    topo = (base / "topology.yaml").resolve()
    rooms = "".join(f"  {r.id}: {(out / 'scans' / r.id).resolve()}\n" for r in house.rooms)
    (out / "rooms.yaml").write_text(f"name: {house.name}\ntopology: {topo}\nrooms:\n{rooms}detector: scannet-labels\n")
    (out / "exploration.yaml").write_text(
        f"name: {house.name}\ntopology: {topo}\nexploration:\n  video: {(out / 'explore' / 'video').resolve()}\n"
        f"  log: {(out / 'explore' / 'trajectory.csv').resolve()}\n  robot_speed: 0.4\n  log_interval: 1.0\n"
        f"  fps: {fps}\ndetector: scannet-labels\n")  # fmt: skip
    return {"rooms": out / "rooms.yaml", "exploration": out / "exploration.yaml"}


def score(config: Path, out: Path, base: Path, mode: str, jobs: int) -> dict:
    from tsm_kg.build import build
    from tsm_kg.evaluate import evaluate_dir, room_precision

    t0 = time.perf_counter()
    with contextlib.redirect_stderr(io.StringIO()):
        build(config, out, jobs=jobs, quiet=True)
    seconds = time.perf_counter() - t0
    frames = base / "explore" / "exploration_truth.json" if mode == "exploration" else None
    s = evaluate_dir(out, base / "truth.json", frames=frames)
    o = s["objects"]
    on = s["relations"]["per_predicate"].get("on", {})
    return {"P": o["precision"], "R": o["recall"], "dup": o["duplicates"] / max(o["built"], 1),
            "on_R": on.get("recall"), "median": o["median_centre_error"], "room_P": room_precision(o["per_room"]),
            "built": o["built"], "true": o["true"], "seconds": seconds}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--house", default="demo", choices=("demo", "apartment"))
    parser.add_argument("--styles", default="checker,textured,photo")
    parser.add_argument("--kinds", default=",".join(KINDS))
    parser.add_argument("--modes", default="rooms,exploration")
    parser.add_argument("--frames", type=int, default=72)
    parser.add_argument("--fps", type=float, default=3.0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=None)
    args = parser.parse_args(argv)
    root = args.cache or Path(os.environ.get("TSM_KG_CACHE", Path.home() / ".cache" / "tsm-kg")) / "noise_bench"
    house = _house(args.house)
    kinds = args.kinds.split(",")
    print(f"{args.house}: per-room sequences {args.frames} frames at 160x120, exploration at 128x96 {args.fps:g} fps; "
          f"scannet-labels on noisy masks (seed 5), default parameters")
    print(f"{'style':<9} {'mode':<12} {'noise':<9} {'P':>6} {'R':>6} {'dup':>6} {'on R':>6} {'median':>7} "
          f"{'room P':>6} {'built':>5} {'s':>5}")
    for style in args.styles.split(","):
        base = inputs(args.house, style, root, args.frames, args.fps)
        for kind in kinds:
            configs = noisy(base, kind, house, args.fps)
            for mode in args.modes.split(","):
                r = score(configs[mode], base / f"noisy_{kind}" / f"out_{mode}_fps{args.fps:g}", base, mode, args.jobs)
                f = lambda v: "  n/a" if v is None else f"{v:.3f}"  # noqa: E731
                print(f"{style:<9} {mode:<12} {kind:<9} {f(r['P']):>6} {f(r['R']):>6} {f(r['dup']):>6} {f(r['on_R']):>6} "
                      f"{f(r['median']):>7} {f(r['room_P']):>6} {r['built']:>5} {r['seconds']:>5.0f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
