"""Milliseconds per 640x480 frame of each detector backend on this CPU.

Run: ``.venv/bin/python bench/sgg.py [--frames 6] [--repeats 2] [--threads N]``

The frames are ray cast here, exactly, with numpy: a 4 x 4 x 2.5 m room
(floor, four walls, ceiling) holding six furniture boxes, seen from
``--frames`` camera poses round the room at 1.4 m, 640x480 colour and depth
sharing one pinhole camera (fx = 525), each box flat-coloured with a little
pixel noise. Every frame carries ScanNet-style ``label-filt`` and
``instance-filt`` images, so ``scannet-labels`` (the baseline: no model)
runs on the same frames as the learned backends:

- ``scannet-labels``: annotation masks to detections;
- ``torch-rcnn``: a two-stage detector with random weights that this script
  builds (backbone channels 16-32-64-128, 10 classes, the default 100
  proposals): the cost of the architecture, not of a trained model;
- ``depthseg+classifier``: depth envelope removal + connected components,
  EfficientNet-Lite0 on at most 8 crops (the fallback to the sentence
  model off, so its one-time load is not timed); ``depthseg proposals``
  times its depth half alone (segments and their colour masks);
- ``fnet``: the Factorizable Network backend, when it is registered (a tiny
  random checkpoint written here), else reported as missing.

Each backend is built once (load time printed separately), warmed up on one
frame, then timed over every frame ``--repeats`` times; the figure is the
median milliseconds per frame, with the process CPU time per frame beside
it (on a shared machine the CPU time shows the work done) and the ratio to
``scannet-labels``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tsm_kg.model.frame import Frame, intrinsics  # noqa: E402

ROOM = (4.0, 4.0, 2.5)
BOXES = [  # (label id, lo, hi) in metres
    (5, (0.2, 0.2, 0.0), (1.8, 2.2, 0.55)),  # bed
    (21, (2.0, 0.2, 0.0), (2.45, 0.6, 0.55)),  # nightstand
    (29, (2.2, 2.4, 0.0), (3.4, 3.3, 0.75)),  # table
    (11, (1.5, 2.7, 0.0), (1.95, 3.15, 0.9)),  # chair
    (34, (3.4, 0.3, 0.0), (3.95, 1.5, 2.0)),  # wardrobe
    (18, (0.3, 3.4, 0.0), (0.65, 3.75, 1.6)),  # lamp
]
NAMES = {5: "bed", 21: "nightstand", 29: "table", 11: "chair", 34: "wardrobe", 18: "lamp"}


def look_at(eye, target) -> np.ndarray:
    """cam2world (4, 4) of an OpenCV camera at ``eye`` looking at ``target`` (z up)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    zc = (target - eye) / np.linalg.norm(target - eye)
    xc = np.cross(zc, [0.0, 0.0, 1.0])
    xc /= np.linalg.norm(xc)
    T = np.eye(4)
    T[:3, :3] = np.stack([xc, np.cross(zc, xc), zc], axis=1)
    T[:3, 3] = eye
    return T


def cast(T: np.ndarray, K: np.ndarray, W: int, H: int) -> tuple[np.ndarray, np.ndarray]:
    """Depth (camera z, m) and label ids (1 wall, 2 floor, 3 ceiling, else the box's) by exact ray casting."""
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    d = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1) @ T[:3, :3].T
    o = T[:3, 3]
    best = np.full((H, W), np.inf)
    ids = np.zeros((H, W), np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis in range(3):
            for c in (0.0, ROOM[axis]):
                t = (c - o[axis]) / d[..., axis]
                hit = (t > 1e-6) & (t < best)
                best = np.where(hit, t, best)
                ids = np.where(hit, 1 if axis < 2 else (2 if c == 0.0 else 3), ids)
        for label, lo, hi in BOXES:
            t0, t1 = (np.asarray(lo) - o) / d, (np.asarray(hi) - o) / d
            tn = np.nanmax(np.minimum(t0, t1), axis=-1)
            tf = np.nanmin(np.maximum(t0, t1), axis=-1)
            hit = (tn <= tf) & (tn > 1e-6) & (tn < best)
            best = np.where(hit, tn, best)
            ids = np.where(hit, label, ids)
    return best.astype(np.float32), ids


def make_frames(n: int, W: int = 640, H: int = 480) -> list[Frame]:
    K = intrinsics(525.0, 525.0, (W - 1) / 2, (H - 1) / 2)
    rng = np.random.default_rng(0)
    palette = {k: rng.integers(40, 230, size=3) for k in (1, 2, 3, *NAMES)}
    frames = []
    for i in range(n):
        a = 2 * np.pi * i / n
        eye = (2.0 + 1.3 * np.cos(a), 2.0 + 1.3 * np.sin(a), 1.4)
        T = look_at(eye, (2.0 - 0.8 * np.cos(a), 2.0 - 0.8 * np.sin(a), 0.4))
        depth, ids = cast(T, K, W, H)
        color = np.zeros((H, W, 3), np.uint8)
        for k, c in palette.items():
            color[ids == k] = c
        color = np.clip(color.astype(np.int16) + rng.integers(-6, 7, size=color.shape), 0, 255).astype(np.uint8)
        labels = np.where(ids > 3, ids, 0).astype(np.uint16)
        frames.append(Frame(i, i / 30.0, color, depth, T, K, K, labels, labels.copy()))
    return frames


def backends(tmp: Path) -> dict[str, object]:
    """name -> callable building the detector (or a string saying why it is missing)."""
    from tsm_kg.perception.detectors import get_detector, known_detectors

    def rcnn():
        import torch

        from tsm_kg.perception.detectors.torchvision_model import TwoStageDetector, save_detector

        torch.manual_seed(0)
        save_detector(TwoStageDetector({"num_classes": 10, "channels": [16, 32, 64, 128], "head_dim": 128}),
                      tmp / "rcnn.pt")  # fmt: skip
        (tmp / "classes.txt").write_text("".join(f"class_{k}\n" for k in range(1, 10)), encoding="utf-8")
        return get_detector("torch-rcnn", weights=str(tmp / "rcnn.pt"), classes=str(tmp / "classes.txt"))

    def fnet():
        import torch

        from tsm_kg.sgg.model import FNet, FNetConfig, save_checkpoint

        torch.manual_seed(0)
        cfg = FNetConfig.tiny(num_objects=6, num_predicates=3)
        vocab = {"objects": sorted(NAMES.values()), "predicates": ["on", "near", "under"]}
        save_checkpoint(tmp / "fnet.pt", FNet(cfg), vocab)
        return get_detector("fnet", weights=str(tmp / "fnet.pt"))

    out: dict[str, object] = {
        "scannet-labels": lambda: get_detector("scannet-labels", label_names=NAMES),
        "torch-rcnn": rcnn,
        "depthseg+classifier": lambda: get_detector("depthseg+classifier", fallback="none"),
    }
    def proposals_only():
        from types import SimpleNamespace

        from tsm_kg.perception.detectors.depthseg import DepthSegClassifier

        det = DepthSegClassifier.__new__(DepthSegClassifier)  # the proposal half alone: no network
        det.max_points, det.max_crops, det.proposal = 19200, 8, {}
        return SimpleNamespace(detect=lambda f: SimpleNamespace(detections=det.segments(f)[0]))

    out["depthseg proposals"] = proposals_only
    out["fnet"] = fnet if "fnet" in known_detectors() else "not registered (engineer I1's backend is not in this tree)"
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    args = ap.parse_args(argv)
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    frames = make_frames(args.frames)
    print(f"{len(frames)} frames 640x480 ray cast in {time.perf_counter() - t0:.1f} s; torch threads "
          f"{torch.get_num_threads()}", flush=True)  # fmt: skip
    results: dict[str, tuple[float, float, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, make in backends(Path(tmp)).items():
            if isinstance(make, str):
                print(f"{name:22s} skipped: {make}")
                continue
            t = time.perf_counter()
            try:
                det = make()
            except Exception as exc:  # noqa: BLE001 - report any backend that cannot be built and go on
                print(f"{name:22s} skipped: cannot be built here: {type(exc).__name__}: {exc}")
                continue
            load = time.perf_counter() - t
            det.detect(frames[0])
            walls, cpus, counts = [], [], []
            for _ in range(args.repeats):
                for f in frames:
                    w, c = time.perf_counter(), time.process_time()
                    n = len(det.detect(f).detections)
                    walls.append(time.perf_counter() - w)
                    cpus.append(time.process_time() - c)
                    counts.append(n)
            results[name] = (1000 * statistics.median(walls), 1000 * statistics.median(cpus), statistics.mean(counts))
            base = results.get("scannet-labels", (None,))[0]
            ratio = f"{results[name][0] / base:8.1f}x scannet-labels" if base else ""
            print(f"{name:22s} {results[name][0]:9.1f} ms/frame (CPU {results[name][1]:9.1f} ms)  "
                  f"{results[name][2]:4.1f} detections/frame  load {load:5.1f} s  {ratio}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
