"""Object recall and precision of ``depthseg+classifier`` on the demo house, next to ``scannet-labels``.

Builds the demo house in per-room mode (one rendered sequence per room) twice
from the same inputs, once with each detector, and evaluates both builds
against the house's ``truth.json`` with :func:`tsm_kg.evaluate.evaluate_dir`.
The build configurations are written next to the generated inputs
(``<cache>/demo_house_rooms_<detector>.yaml``); the rendered sequences are
the cached ones (``<cache>/demo_house_scans``, made by
:func:`tsm_kg.sim.render.render_demo_house` when missing).

Run::

    .venv/bin/python bench/depthseg_eval.py [--cache DIR] [--threshold 0.1] [--out DIR]

It prints one line per detector and writes ``<out>/summary.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _config(root: Path, detector: str, threshold: float | None) -> Path:
    from tsm_kg.sim.demo import demo_dir, demo_house

    demo_dir(root)
    rooms = "\n".join(f"  {r.id}: demo_house_scans/{r.id}" for r in demo_house().rooms)
    text = f"name: demo_house\ntopology: demo_house/topology.yaml\nrooms:\n{rooms}\ndetector: {detector}\n"
    if threshold is not None:
        text += f"perception:\n  object_threshold: {threshold}\n"
    path = root / f"demo_house_rooms_{detector.replace('+', '_')}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def class_agnostic(out: Path, truth_path: Path) -> dict:
    """Object precision and recall with every built and true label replaced by ``object``.

    It scores the proposals alone: a built object counts when it lies within
    the matching radius of a true object, whatever either is called.
    """
    import copy
    from dataclasses import replace

    from tsm_kg.evaluate import evaluate
    from tsm_kg.io.truth import read_truth
    from tsm_kg.model import SceneGraph
    from tsm_kg.io.tsmfile import read_tsm

    tsm = read_tsm(out)
    rooms = {rid: replace(r, scene_graph=SceneGraph(tuple(replace(o, label="object") for o in r.scene_graph.objects)))
             for rid, r in tsm.rooms.items()}  # fmt: skip
    truth = copy.deepcopy(read_truth(truth_path))
    for obj in truth["objects"]:
        obj["label"] = "object"
    o = evaluate(replace(tsm, topo=replace(tsm.topo, rooms=rooms)), truth)["objects"]
    return {k: o[k] for k in ("built", "true", "matched", "precision", "recall")}


def main(argv: list[str] | None = None) -> int:
    from tsm_kg.build import build
    from tsm_kg.evaluate import evaluate_dir
    from tsm_kg.sim.demo import default_cache

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=None, help="demo cache (default: the tsm-kg cache)")
    ap.add_argument("--out", type=Path, default=Path("/tmp/tsm-kg-depthseg-eval"))
    ap.add_argument("--threshold", type=float, default=0.1,
                    help="perception object_threshold for depthseg+classifier (its scores are summed ImageNet "
                         "probabilities, rarely above the default 0.25)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--detectors", nargs="+", default=["scannet-labels", "depthseg+classifier"])
    args = ap.parse_args(argv)
    root = args.cache or default_cache()
    scans = root / "demo_house_scans"
    if not scans.is_dir():
        from tsm_kg.sim.render import render_demo_house

        render_demo_house(root, progress=True)
    truth = root / "demo_house" / "truth.json"
    summary = {}
    for detector in args.detectors:
        threshold = None if detector == "scannet-labels" else args.threshold
        cfg = _config(root, detector, threshold)
        out = args.out / detector.replace("+", "_")
        t0 = time.perf_counter()
        result = build(cfg, out, jobs=args.jobs, quiet=True)
        seconds = time.perf_counter() - t0
        ev = evaluate_dir(out, truth)
        o = ev["objects"]
        frames = sum(r["frames"] for r in result.report["rooms"].values())
        kept = sum(r["detections_kept"] for r in result.report["rooms"].values())
        agnostic = class_agnostic(out, truth)
        summary[detector] = {"class_agnostic": agnostic, "object_threshold": threshold if threshold is not None else 0.25,
                             "objects": o, "build_seconds": round(seconds, 1), "frames": frames,
                             "detections_kept": kept}  # fmt: skip
        print(f"{detector:22s} threshold {summary[detector]['object_threshold']:.2f}: built {o.get('built')} "
              f"true {o.get('true')} matched {o.get('matched')} precision {o.get('precision')} "
              f"recall {o.get('recall')} duplicates {o.get('duplicates')}  ({frames} frames, {seconds:.0f} s); "
              f"class-agnostic precision {agnostic['precision']} recall {agnostic['recall']}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2, default=str), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
