"""ABIR across resolutions and looks: sharp frames kept and blurred frames rejected, paper mode against adaptive.

Run: ``.venv/bin/python bench/perception_abir.py [--sizes 160x120,640x480,960x720,1296x968]
[--styles flat,textured,photo] [--house demo|apartment|both] [--rooms N] [--frames 48] [--cache DIR]``

For every room (the first ``--rooms`` of each house), the renderer's camera
path round the room (:func:`tsm_kg.sim.render._trajectory`) is cast once per
size and shaded in every style (:mod:`tsm_kg.sim.appearance`). A fifth of
the frames after the still stretch (seeded) are blurred: motion blur of 5-25
pixels at any angle, or (three in ten) defocus of a third of that radius;
sensor noise follows the blur in the photo style. Each frame goes through a
JPEG round trip (quality 90), as a ScanNet export stores it, and both ABIR
modes judge the sequence in order. Casts are cached in ``--cache`` (default
``$TSM_KG_CACHE/abir_bench``), so a second run only judges.

Prints, per house, size and style, the share of sharp frames kept and of
blurred frames rejected by each mode, and the adaptive mode's curve as its
``floor`` moves (the paper mode's curve as its offset ``b`` moves).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tsm_kg.perception.abir import Abir, AbirParams, AdaptiveAbir, AdaptiveAbirParams, sharpness_ratio, laplacian_variance  # noqa: E402
from tsm_kg.sim import appearance  # noqa: E402
from tsm_kg.sim.appearance import Look  # noqa: E402


def _house(name: str):
    if name == "demo":
        from tsm_kg.sim.layouts import demo_house

        return demo_house()
    from tsm_kg.sim.apartment import apartment

    return apartment()


def frames_of(house_name: str, room: str, size: tuple[int, int], styles: list[str], n: int, cache: Path):
    """Grey frames (n, H, W) per style and the blur record per frame, for one room at one size (cached)."""
    import cv2

    from tsm_kg.sim.render import Caster, _intrinsics_for, _shade_float, _trajectory, room_scene

    W, H = size
    path = cache / f"{house_name}_{room}_{W}x{H}_{n}.npz"
    if path.is_file():
        data = np.load(path, allow_pickle=True)
        if all(s in data for s in styles):
            return {s: data[s] for s in styles}, list(data["blur"])
    house = _house(house_name)
    scene = room_scene(house, room)
    poses, still = _trajectory(scene, n, np.random.default_rng(7))
    K = _intrinsics_for(size)
    caster = Caster(K, size)
    hits = [caster.cast(scene, p) for p in poses]
    out, blur = {}, [None] * n
    for style in ("flat", "textured", "photo", "checker"):
        look = Look(style=style, blur=(5, 25), defocus=0.3)
        rng = np.random.default_rng(11)
        blurred = set(int(i) for i in rng.choice(np.arange(still, n), size=n // 5, replace=False))
        exposure = appearance.room_exposure(room, 0)
        greys = []
        for i, h in enumerate(hits):
            rgb = _shade_float(scene, h, style=style, fx=K[0, 0], exposure=exposure)
            if i in blurred:
                rgb, kind = look.blur_frame(rgb, W, rng)
                blur[i] = kind
            img = appearance.sensor(rgb, rng, look.sensor_noise)
            ok, buf = cv2.imencode(".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])
            greys.append(cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2GRAY))
        out[style] = np.stack(greys)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, blur=np.array(blur, dtype=object), **out)
    return {s: out[s] for s in styles}, blur


def judge(features, blurred, make) -> tuple[int, int, int, int]:
    """(sharp frames, kept, blurred frames, rejected) of one ABIR over one sequence."""
    abir = make()
    counts = [0, 0, 0, 0]
    for (V, s, g), b in zip(features, blurred):
        res = abir.update_variance(V) if isinstance(abir, Abir) else abir.update_ratio(s, g)
        if b is None:
            counts[0] += 1
            counts[1] += res.sharp
        else:
            counts[2] += 1
            counts[3] += not res.sharp
    return tuple(counts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="160x120,640x480,960x720,1296x968")
    parser.add_argument("--styles", default="flat,textured,photo")
    parser.add_argument("--house", default="both", choices=("demo", "apartment", "both"))
    parser.add_argument("--rooms", type=int, default=3, help="rooms per house (in house order from the list below)")
    parser.add_argument("--frames", type=int, default=48)
    parser.add_argument("--cache", type=Path, default=None)
    args = parser.parse_args(argv)
    cache = args.cache or Path(os.environ.get("TSM_KG_CACHE", Path.home() / ".cache" / "tsm-kg")) / "abir_bench"
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    styles = args.styles.split(",")
    houses = ["demo", "apartment"] if args.house == "both" else [args.house]
    rooms = {"demo": ["room_2", "room_6", "room_4", "room_8"], "apartment": ["room_3", "room_5", "room_2", "room_4"]}
    floors = (0.3, 0.45, 0.6, 0.8, 1.0)
    offsets = (5.0, 25.0, 60.0)
    table: dict = defaultdict(lambda: np.zeros(4, int))
    t0 = time.perf_counter()
    for house in houses:
        for room in rooms[house][: args.rooms]:
            for size in sizes:
                greys, blur = frames_of(house, room, size, styles, args.frames, cache)
                for style in styles:
                    feats = [(laplacian_variance(g), *sharpness_ratio(g)) for g in greys[style]]
                    key = (house, f"{size[0]}x{size[1]}", style)
                    table[key + ("paper",)] += judge(feats, blur, Abir)
                    table[key + ("adaptive",)] += judge(feats, blur, AdaptiveAbir)
                    for fl in floors:
                        table[key + (f"adaptive floor {fl}",)] += judge(feats, blur, lambda: AdaptiveAbir(AdaptiveAbirParams(floor=fl)))
                    for b in offsets:
                        table[key + (f"paper b {b:g}",)] += judge(feats, blur, lambda: Abir(AbirParams(offset=b)))
                print(f"# {house} {room} {len(sizes)} sizes judged ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    print(f"ABIR on {args.frames}-frame renders, {args.rooms} rooms a house, a fifth of the frames blurred "
          f"(motion 5-25 px or defocus), JPEG q90")
    print(f"{'house':<10} {'size':<10} {'style':<9} {'paper kept':>10} {'paper rej':>9} {'adapt kept':>10} {'adapt rej':>9}")
    for house in houses:
        for size in sizes:
            for style in styles:
                key = (house, f"{size[0]}x{size[1]}", style)
                p, a = table[key + ("paper",)], table[key + ("adaptive",)]
                print(f"{house:<10} {key[1]:<10} {style:<9} {p[1] / p[0]:>10.3f} {p[3] / p[2]:>9.3f} "
                      f"{a[1] / a[0]:>10.3f} {a[3] / a[2]:>9.3f}")
        for mode in ("paper", "adaptive"):
            tot = sum((table[(house, f"{s[0]}x{s[1]}", st, mode)] for s in sizes for st in styles), np.zeros(4, int))
            print(f"{house:<10} {'all':<10} {'all':<9} {mode:>10}: sharp kept {tot[1] / tot[0]:.3f} "
                  f"({tot[1]}/{tot[0]}), blurred rejected {tot[3] / tot[2]:.3f} ({tot[3]}/{tot[2]})")
    print("\ncurves (all sizes and styles): sharp kept / blurred rejected")
    for house in houses:
        for name in [f"adaptive floor {fl}" for fl in floors] + [f"paper b {b:g}" for b in offsets]:
            tot = sum((table[(house, f"{s[0]}x{s[1]}", st, name)] for s in sizes for st in styles), np.zeros(4, int))
            worst = min(table[(house, f"{s[0]}x{s[1]}", st, name)][1] / table[(house, f"{s[0]}x{s[1]}", st, name)][0]
                        for s in sizes for st in styles)  # fmt: skip
            print(f"  {house:<10} {name:<20} {tot[1] / tot[0]:.3f} / {tot[3] / tot[2]:.3f}   (worst size-style kept {worst:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
