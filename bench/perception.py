"""Perception benchmarks: front-end throughput against the decode-only limit (and, below, the pipeline's).

Run: ``.venv/bin/python bench/perception.py [--frames 200] [--keep DIR]``

Front end (engineer F1's part): frames per second of reading + ABIR + KGE
over a ScanNet-sized sequence (1296x968 colour JPEG, 640x480 uint16 depth
PNG), against the decode-only limit measured in the same run: the same
reader over the same files doing nothing else. Aim: at least 0.7 of
decode-only. Both run with the reader's default read-ahead thread and
again without it; a third figure runs KGE on every frame whatever ABIR
says (the worst case, where no frame is blurry).

The sequence is generated into a temporary folder: the demo house's
bedroom filmed by :mod:`tsm_kg.sim.render` from 50 places along its camera
path at half size (the exact caster is slow at full size), scaled up 2x
nearest-neighbour with a little camera noise so the JPEGs carry realistic
detail, depth likewise with +-2 mm sensor noise so the PNGs do not compress
unrealistically well; each view fills four consecutive frames. Besides
wall-clock frames/s (best pass), the process CPU time per frame (all
threads) of that pass is printed: on a shared machine it shows the work
done, which wall time on a busy machine does not. Each figure is the best of ``--repeats`` passes (the machine is
shared; the best pass is the least disturbed one).

Whole-pipeline and merge timings (engineer F2) hook in at
:func:`pipeline_figures`, below the marked line.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tsm_kg.io.scannet import ScanNetSequence, ScanNetWriter  # noqa: E402
from tsm_kg.model.frame import scale_intrinsics  # noqa: E402
from tsm_kg.perception.abir import Abir  # noqa: E402
from tsm_kg.perception.kge import FrontEndStats, Kge, keyframe_groups  # noqa: E402

COLOR_SIZE = (1296, 968)
DEPTH_SIZE = (640, 480)


def make_scannet_frames(root: Path, n_frames: int = 200, seed: int = 0, distinct: int = 50) -> Path:
    """Write a ScanNet-sized sequence of ``n_frames`` into ``root/scene`` and return that folder.

    ``distinct`` views are filmed along the camera path (colour at 648x484,
    depth at 320x240, each scaled up 2x nearest-neighbour so edges and
    texture stay crisp, plus camera noise); each is written for
    ``n_frames / distinct`` consecutive frames with its own pose.
    """
    import cv2

    from tsm_kg.sim.layouts import demo_house
    from tsm_kg.sim.render import Caster, _intrinsics_for, _trajectory, room_scene, shade

    house = demo_house()
    scene = room_scene(house, "room_8")
    rng = np.random.default_rng(seed)
    poses, _ = _trajectory(scene, distinct, rng)
    small_c, small_d = (COLOR_SIZE[0] // 2, COLOR_SIZE[1] // 2), (DEPTH_SIZE[0] // 2, DEPTH_SIZE[1] // 2)
    Kc_small, Kd_small = _intrinsics_for(small_c), _intrinsics_for(small_d)
    Kc = scale_intrinsics(Kc_small, 2.0, 2.0)
    Kd = scale_intrinsics(Kd_small, 2.0, 2.0)
    cc, cd = Caster(Kc_small, small_c), Caster(Kd_small, small_d)
    out = root / "scene"
    views = []
    for pose in poses:
        color = shade(scene, cc.cast(scene, pose))
        depth = cd.cast(scene, pose, surfaces=False).depth
        views.append((cv2.resize(color, COLOR_SIZE, interpolation=cv2.INTER_NEAREST),
                      cv2.resize(depth, DEPTH_SIZE, interpolation=cv2.INTER_NEAREST), pose))
    with ScanNetWriter(out, Kc, Kd, label_names=scene.label_names, jpeg_quality=90) as w:
        for i in range(n_frames):
            color, depth, pose = views[i * distinct // n_frames]
            noisy = np.clip(color + rng.normal(0, 2.5, color.shape), 0, 255).astype(np.uint8)
            w.write(i, noisy, depth + rng.integers(-2, 3, depth.shape) / 1000.0, pose, timestamp=i / 30.0)
    return out


#: Process CPU seconds (all threads) of the best pass of the last :func:`_best_of` call.
_last_cpu = [0.0]


def _best_of(repeats: int, fn: Callable[[], int]) -> tuple[float, int]:
    best = float("inf")
    n = 0
    for _ in range(repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        n = fn()
        wall = time.perf_counter() - t0
        if wall < best:
            best, _last_cpu[0] = wall, time.process_time() - c0
    return best, n


def decode_only(seq_dir: Path, prefetch: int = 2) -> int:
    """Read every frame (pose, colour JPEG, depth PNG) and do nothing else."""
    return sum(1 for _ in ScanNetSequence(seq_dir, load_labels=False, prefetch=prefetch))


def front_end(seq_dir: Path, stats: FrontEndStats | None = None, prefetch: int = 2) -> int:
    """Read + ABIR + KGE as the pipeline runs them (blurry frames never reach KGE); returns frames read."""
    stats = stats if stats is not None else FrontEndStats()
    for _ in keyframe_groups(ScanNetSequence(seq_dir, load_labels=False, prefetch=prefetch), stats=stats):
        pass
    return stats.frames


def front_end_every_frame(seq_dir: Path, prefetch: int = 2) -> int:
    """Worst case: ABIR on every frame and KGE on every frame too, whatever ABIR says."""
    abir, kge = Abir(), Kge()
    n = 0
    for frame in ScanNetSequence(seq_dir, load_labels=False, prefetch=prefetch):
        abir.update(frame.color)
        kge.push(frame)
        n += 1
    kge.finish()
    return n


def front_end_figures(seq_dir: Path, repeats: int = 3) -> dict[str, float]:
    """Frames/s of decode-only and of the front end, and their ratios, best of ``repeats`` each.

    The three measurements take turns, pass after pass, so that each sees
    the same changing load of a shared machine.
    """
    decode_only(seq_dir)  # warm the page cache and OpenCV
    out: dict[str, float] = {}
    for prefetch in (2, 0):
        stats = FrontEndStats()

        def paper() -> int:
            nonlocal stats
            stats = FrontEndStats()
            return front_end(seq_dir, stats, prefetch)

        runs = {
            "decode_only": lambda: decode_only(seq_dir, prefetch),
            "front_end": paper,
            "every_frame": lambda: front_end_every_frame(seq_dir, prefetch),
        }
        best = {k: (float("inf"), 0.0) for k in runs}
        n = 0
        for _ in range(repeats):
            for key, fn in runs.items():
                wall, n = _best_of(1, fn)
                if wall < best[key][0]:
                    best[key] = (wall, _last_cpu[0])
        tag = f"prefetch{prefetch}"
        t_dec = best["decode_only"][0]
        out["frames"] = n
        for key, (wall, cpu) in best.items():
            out[f"{tag}_{key}_fps"] = n / wall
            out[f"{tag}_{key}_cpu_ms"] = 1000 * cpu / n
        out[f"{tag}_ratio"] = t_dec / best["front_end"][0]
        out[f"{tag}_every_frame_ratio"] = t_dec / best["every_frame"][0]
        out.update({k: v for k, v in stats.as_dict().items() if k != "frames"})
    return out


# =====================================================================================
# F2: whole per-room pipeline (scannet-labels) and same-node merge timings hook in here.
# Return figures as a dict; main() prints them after the front end.
# =====================================================================================


def make_labelled_frames(root: Path, n_frames: int = 200, seed: int = 0, distinct: int = 50,
                         room: str = "room_2", color_size: tuple[int, int] = COLOR_SIZE,
                         depth_size: tuple[int, int] = DEPTH_SIZE, name: str = "labelled") -> Path:  # fmt: skip
    """Like :func:`make_scannet_frames`, with ``label-filt``/``instance-filt`` and ``labels.tsv`` (for
    ``scannet-labels``), of the demo house's dining room (12 pieces: a table ringed by six chairs)."""
    COLOR_SIZE, DEPTH_SIZE = color_size, depth_size  # noqa: N806 - the module's sizes, overridden
    import cv2

    from tsm_kg.sim.layouts import demo_house
    from tsm_kg.sim.render import Caster, _intrinsics_for, _trajectory, room_scene, shade

    scene = room_scene(demo_house(), room)
    rng = np.random.default_rng(seed)
    poses, _ = _trajectory(scene, distinct, rng)
    small_c, small_d = (COLOR_SIZE[0] // 2, COLOR_SIZE[1] // 2), (DEPTH_SIZE[0] // 2, DEPTH_SIZE[1] // 2)
    Kc_small, Kd_small = _intrinsics_for(small_c), _intrinsics_for(small_d)
    Kc, Kd = scale_intrinsics(Kc_small, 2.0, 2.0), scale_intrinsics(Kd_small, 2.0, 2.0)
    cc, cd = Caster(Kc_small, small_c), Caster(Kd_small, small_d)
    out = root / name
    views = []
    near = cv2.INTER_NEAREST
    for pose in poses:
        hits = cc.cast(scene, pose)
        views.append((cv2.resize(shade(scene, hits), COLOR_SIZE, interpolation=near),
                      cv2.resize(cd.cast(scene, pose, surfaces=False).depth, DEPTH_SIZE, interpolation=near),
                      cv2.resize(hits.labels, COLOR_SIZE, interpolation=near),
                      cv2.resize(hits.instances, COLOR_SIZE, interpolation=near), pose))  # fmt: skip
    with ScanNetWriter(out, Kc, Kd, label_names=scene.label_names, jpeg_quality=90) as w:
        for i in range(n_frames):
            color, depth, labels, instances, pose = views[i * distinct // n_frames]
            # sensor noise of sigma 4: ABIR must see these 2x-upscaled views as sharp (at 1.5 it rejects them all)
            noisy = np.clip(color + rng.normal(0, 4.0, color.shape), 0, 255).astype(np.uint8)
            w.write(i, noisy, depth, pose, labels=labels, instances=instances, timestamp=i / 30.0)
    return out


def whole_pipeline(seq_dir: Path, report: dict | None = None) -> int:
    """The per-room pipeline with ``scannet-labels`` over a sequence; returns the frames read."""
    from tsm_kg.perception.pipeline import build_room_graph

    rep = build_room_graph(ScanNetSequence(seq_dir, lazy_labels=True), progress=False, room_id="room_2").report.as_dict()
    if report is not None:
        report.clear()
        report.update(rep)
    return rep["frames"]


def merge_timings(sizes=(100, 1_000, 10_000), frames: int = 50, per_frame: int = 20, seed: int = 0,
                  words=None, repeats: int = 3) -> dict[int, float]:  # fmt: skip
    """Seconds per merged frame (``per_frame`` local objects) into maps of ``sizes`` nodes, best of ``repeats``.

    The map is a square floor with one object per 1.5 m x 1.5 m cell (so a
    bigger map is a bigger building, not a denser room), ten labels, random
    colours. Each frame's objects are re-observations of random nodes (a few
    centimetres off, so they merge) and new objects in empty spots.
    """
    from types import SimpleNamespace

    from tsm_kg.perception.global_graph import GlobalSceneGraph

    labels = ["chair", "table", "sofa", "bed", "lamp", "cabinet", "plant", "tv", "desk", "shelf"]
    out: dict[int, float] = {}
    for n in sizes:
        rng = np.random.default_rng(seed)
        side = int(np.ceil(np.sqrt(n)))
        g = GlobalSceneGraph(word_similarity=words)

        def obj(temp, centre, label, hist):
            half = np.array([0.25, 0.25, 0.4])
            return SimpleNamespace(temp_id=temp, labels=((label, 0.9), (labels[0], 0.05)), mean=centre,
                                   var=np.full(3, 0.004), points=200, hist=hist, thumbnail=None,
                                   lo=centre - half, hi=centre + half, instance=None, score=0.9,
                                   label=label, frame_index=0)  # fmt: skip

        cells = [(i, j) for i in range(side) for j in range(side)][:n]
        truth = []
        for k, (i, j) in enumerate(cells):
            centre = np.array([i * 1.5, j * 1.5, 0.5])
            label = labels[k % len(labels)]
            hist = rng.integers(0, 50, 512).astype(float)
            truth.append((centre, label, hist))
            g.merge([obj(0, centre, label, hist)])
        assert len(g) == n, (len(g), n)
        batches = []
        for _ in range(frames):
            batch = []
            for t in range(per_frame):
                if t % 2 == 0:
                    centre, label, hist = truth[int(rng.integers(n))]
                    batch.append(obj(t, centre + rng.normal(0, 0.02, 3), label, hist))
                else:  # a new object between the cells
                    i, j = rng.integers(side, size=2)
                    batch.append(obj(t, np.array([i * 1.5 + 0.75, j * 1.5 + 0.75, 0.5]), labels[t % 10],
                                     rng.integers(0, 50, 512).astype(float)))  # fmt: skip
            batches.append(batch)
        best = float("inf")
        for _ in range(repeats):  # later passes re-observe what earlier ones added: the map stays ~n
            t0 = time.perf_counter()
            for batch in batches:
                g.merge(batch)
            best = min(best, (time.perf_counter() - t0) / frames)
        out[n] = best
    return out


def speed_figures(root: Path, n_frames: int = 200, repeats: int = 3, size: tuple[int, int] = (640, 480)) -> dict:
    """The per-room pipeline with ``scannet-labels`` on ``size`` frames against decode-only, in one run (issue 10).

    ``decode only`` reads what the pipeline reads for every frame: pose,
    colour JPEG and depth PNG (label images are decoded only for the frames
    KGE keeps, by the detector). Passes take turns, best of ``repeats``.
    """
    from tsm_kg.perception.global_graph import word_vector_similarity

    name = f"labelled_{size[0]}x{size[1]}"
    seq = root / name
    if not (seq / "color").is_dir():
        t0 = time.perf_counter()
        make_labelled_frames(root, n_frames, color_size=size, depth_size=size, name=name)
        print(f"generated {n_frames} labelled {size[0]}x{size[1]} frames in {time.perf_counter() - t0:.1f} s")
    words = word_vector_similarity()
    words("chair", "table")
    whole_pipeline(seq)  # warm the page cache and the word cache
    report: dict = {}
    best = {"decode": float("inf"), "pipeline": float("inf")}
    cpu = {}
    for _ in range(repeats):
        for key, fn in (("decode", lambda: sum(1 for _ in ScanNetSequence(seq, lazy_labels=True))),
                        ("pipeline", lambda: whole_pipeline(seq, report))):  # fmt: skip
            wall, n = _best_of(1, fn)
            if wall < best[key]:
                best[key], cpu[key] = wall, _last_cpu[0]
    load = os.getloadavg()
    return {
        "frames": n, "size": f"{size[0]}x{size[1]}",
        "decode_fps": n / best["decode"], "pipeline_fps": n / best["pipeline"],
        "ratio": best["decode"] / best["pipeline"],
        "decode_cpu_ms": 1000 * cpu["decode"] / n, "pipeline_cpu_ms": 1000 * cpu["pipeline"] / n,
        "processed": report["keyframes"] + report["anchor_frames"] + report.get("support_views", 0),
        "views": report.get("support_views", 0), "objects": report["objects"],
        "load": load,
    }


def pipeline_figures(seq_dir: Path, repeats: int = 3) -> dict[str, float]:
    """Whole per-room pipeline (``scannet-labels``) frames/s and same-node merge time per frame by map size.

    The pipeline runs over its own labelled sequence (the front end's has no
    labels), generated beside ``seq_dir``; the sentence model for label
    similarity is loaded before the clock starts (its one-off load is given
    apart). Decoding the same files (colour, depth, label-filt and
    instance-filt), and reading them through ABIR and KGE, are timed in the
    same run as the limits the pipeline works within.
    """
    from tsm_kg.perception.global_graph import word_vector_similarity

    n_frames = sum(1 for _ in (seq_dir / "color").iterdir())
    labelled = seq_dir.parent / "labelled"
    if not (labelled / "color").is_dir():
        t0 = time.perf_counter()
        make_labelled_frames(seq_dir.parent, n_frames)
        print(f"generated {n_frames} labelled frames in {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    words = word_vector_similarity()
    words("chair", "table")
    load = time.perf_counter() - t0
    whole_pipeline(labelled)  # warm: page cache, word-vector cache of this room's labels
    report: dict = {}
    t_pipe, n = _best_of(repeats, lambda: whole_pipeline(labelled, report))
    t_dec, _ = _best_of(repeats, lambda: sum(1 for _ in ScanNetSequence(labelled)))
    def front_end_labelled() -> int:
        stats = FrontEndStats()
        for _ in keyframe_groups(ScanNetSequence(labelled), stats=stats):
            pass
        return stats.frames

    t_fe, _ = _best_of(repeats, front_end_labelled)
    merge = merge_timings(words=words, repeats=repeats)
    sizes = sorted(merge)
    figures: dict[str, float] = {
        "pipeline frames": n,
        "pipeline frames/s": round(n / t_pipe, 1),
        "  (aim >= 15)": "",
        "decode with labels frames/s": round(n / t_dec, 1),
        "read + ABIR + KGE, labels frames/s": round(n / t_fe, 1),
        "pipeline keyframes+anchors": report["keyframes"] + report["anchor_frames"],
        "pipeline objects": f"{report['objects']} (before merge {report['objects_before_merge']})",
        "word model load s": round(load, 1),
    }
    for size in sizes:
        figures[f"merge ms/frame, {size} objects"] = round(1000 * merge[size], 3)
    figures[f"merge ratio {sizes[-1]} / {sizes[0]}"] = round(merge[sizes[-1]] / merge[sizes[0]], 2)
    figures["  (aim <= 2)"] = ""
    return figures


# =====================================================================================


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200, help="frames to generate (200)")
    parser.add_argument("--repeats", type=int, default=3, help="passes per figure; the best counts (3)")
    parser.add_argument("--keep", type=Path, help="generate into (or reuse) this folder instead of a temporary one")
    parser.add_argument("--front-end-only", action="store_true", help="skip the whole-pipeline and merge figures")
    parser.add_argument("--speed-only", action="store_true",
                        help="only the per-room pipeline on 640x480 frames against decode-only (issue 10's aim)")
    args = parser.parse_args(argv)
    tmp = None
    if args.speed_only:
        root = args.keep or Path(tempfile.mkdtemp(prefix="tsm-bench-perception-"))
        root.mkdir(parents=True, exist_ok=True)
        try:
            f = speed_figures(root, args.frames, args.repeats)
        finally:
            if args.keep is None:
                shutil.rmtree(root, ignore_errors=True)
        print(f"per-room pipeline, scannet-labels, {f['frames']} frames of {f['size']} (best of {args.repeats}), "
              f"load average {f['load'][0]:.1f} {f['load'][1]:.1f} {f['load'][2]:.1f}:")
        print(f"  decode only (pose, colour, depth)  {f['decode_fps']:6.1f} frames/s   cpu {f['decode_cpu_ms']:5.1f} ms/frame")
        print(f"  whole pipeline                     {f['pipeline_fps']:6.1f} frames/s   cpu {f['pipeline_cpu_ms']:5.1f} ms/frame"
              f"   ratio {f['ratio']:.2f} of decode-only (aim: 15 frames/s)")
        print(f"  {f['processed']} frames went through detection ({f['views']} of them support views); "
              f"{f['objects']} objects")
        return 0
    if args.keep is not None:
        root = args.keep
        seq_dir = root / "scene"
        if not (seq_dir / "color").is_dir():
            root.mkdir(parents=True, exist_ok=True)
            t0 = time.perf_counter()
            make_scannet_frames(root, args.frames)
            print(f"generated {args.frames} frames in {time.perf_counter() - t0:.1f} s")
    else:
        tmp = Path(tempfile.mkdtemp(prefix="tsm-bench-perception-"))
        t0 = time.perf_counter()
        seq_dir = make_scannet_frames(tmp, args.frames)
        print(f"generated {args.frames} frames in {time.perf_counter() - t0:.1f} s")
    try:
        f = front_end_figures(seq_dir, args.repeats)
        print(f"front end, {f['frames']} frames of {COLOR_SIZE[0]}x{COLOR_SIZE[1]} JPEG + "
              f"{DEPTH_SIZE[0]}x{DEPTH_SIZE[1]} PNG (best of {args.repeats}):")
        for prefetch, what in ((2, "reader prefetching 2 frames (default)"), (0, "reader in the caller's thread")):
            tag = f"prefetch{prefetch}"
            print(f"  {what}:")
            print(f"    decode only                       {f[tag + '_decode_only_fps']:6.1f} frames/s"
                  f"   cpu {f[tag + '_decode_only_cpu_ms']:5.1f} ms/frame")
            print(f"    read + ABIR + KGE                 {f[tag + '_front_end_fps']:6.1f} frames/s"
                  f"   cpu {f[tag + '_front_end_cpu_ms']:5.1f} ms/frame   ratio {f[tag + '_ratio']:.2f} (aim >= 0.70)")
            print(f"    read + ABIR + KGE on every frame  {f[tag + '_every_frame_fps']:6.1f} frames/s"
                  f"   cpu {f[tag + '_every_frame_cpu_ms']:5.1f} ms/frame   ratio {f[tag + '_every_frame_ratio']:.2f}")
        print(f"  ABIR/KGE: blurry {f['blurry']}, keyframes {f['keyframes']}, anchors {f['anchor_frames']}, "
              f"garbage {f['garbage_frames']}, groups {f['groups']}")
        extra = {} if args.front_end_only else pipeline_figures(seq_dir, args.repeats)
        for key, value in extra.items():
            print(f"  {key:<28} {value}")
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
