"""Held-back checks of the input routes on the demo house (never used to tune them); prints measured figures.

    .venv/bin/python bench/inputs_heldback.py [--cache DIR]

1. ROS bags: the demo house's exploration video (128 x 96 colour, 64 x 48 depth, 1.5 frames a second, a
   different house and resolution from the test suite's) written as a ROS 1 bag (bgr8 + 32FC1, the camera
   on a two-link static mount) and as an mcap (JPEG + compressedDepth, depth 12 ms late), the base's
   odometry at every frame; imported, compared frame by frame, and built (exploration mode, the original's
   2-D labels copied over) against the original's build.
2. Spark-DSG: that build exported and imported back with and without the tsm metadata, and with the map.
3. ONNX: torch-rcnn at its default size exported and run on onnxruntime beside torch.

The test suite's bag writer (tests/io/test_rosbag.py) writes the bags.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def bags(cache: Path, work: Path) -> dict:

    from tsm_kg.build import build
    from tsm_kg.io.rosbag import import_bag
    from tsm_kg.io.scannet import ScanNetSequence
    from tsm_kg.sim.demo import demo_dir
    from tsm_kg.sim.explore import ExploreSettings, explore_demo_house

    kit = _load(ROOT / "tests" / "io" / "test_rosbag.py", "bagkit")
    demo = demo_dir(cache)
    explore = explore_demo_house(cache)
    settings = ExploreSettings()
    rec = kit.Recording(explore, demo / "map.yaml")
    # odometry at every frame: the base under each camera pose (the log is every 1 s, the frames every 2/3 s)
    base2cam = rec.base2cam
    cam2base = np.linalg.inv(base2cam)
    log_t, log_x, log_y, log_yaw = [], [], [], []
    for _, stamp, *_, cam in rec.frames:
        base = cam @ cam2base
        log_t.append((stamp - kit.T0) / 1e9)
        log_x.append(float(base[0, 3]))
        log_y.append(float(base[1, 3]))
        log_yaw.append(float(math.atan2(base[1, 0], base[0, 0])))
    from tsm_kg.io.explog import ExplorationLog

    rec.log = ExplorationLog(tuple(log_t), tuple(log_x), tuple(log_y), tuple(np.unwrap(log_yaw)))
    out: dict = {"frames": len(rec.frames), "video_frames": rec.n_video}

    # a two-link mount: base_link -> camera_link (the translation) -> the optical frame (the rotation)
    mount = np.eye(4)
    mount[:3, 3] = base2cam[:3, 3]
    optical = np.linalg.inv(mount) @ base2cam
    original_tf = kit.BagWriter.tf

    def tf(self, topic, stamp, links):
        if topic == "/tf_static":
            links = [("base_link", "camera_link", mount), ("camera_link", kit.CAMERA, optical)]
        return original_tf(self, topic, stamp, links)

    kit.BagWriter.tf = tf
    kit.DEPTH_LAG = 12_000_000
    cases = {"ros1_bgr8_32fc1": ("bag", "bgr8", "32FC1", "png"), "mcap_jpeg_compressed": ("mcap", "jpeg", "compressed", "jpg")}
    for name, (kind, color, depth, fmt) in cases.items():
        bag = kit.write_recording(rec, work / (f"{name}.bag" if kind == "bag" else name), kind, color, depth)
        t0 = time.perf_counter()
        result = import_bag(bag, work / f"{name}_out", kit.options(color, depth, color_format=fmt), progress=False)
        seconds = time.perf_counter() - t0
        frames = list(ScanNetSequence(result.out_dir, prefetch=0))
        pose_err = max(float(np.abs(f.cam2world - p).max()) for f, (*_, p) in zip(frames, rec.frames))
        color_exact = all(np.array_equal(f.color, r[3]) for f, r in zip(frames, rec.frames))
        depth_exact = all(np.array_equal(np.rint(f.depth * 1000).astype(np.uint16), r[4]) for f, r in zip(frames, rec.frames))
        out[name] = {"frames_read": len(frames), "max_pose_error": pose_err, "color_exact": color_exact,
                     "depth_exact": depth_exact, "chain": result.report["tf"]["camera_chain"],
                     "unmatched": [result.report["frames"]["color_unmatched"], result.report["frames"]["depth_unmatched"]],
                     "import_seconds": round(seconds, 2), "bag_mb": round(sum(p.stat().st_size for p in Path(bag).rglob("*")
                                                                              if p.is_file()) / 1e6 if Path(bag).is_dir()
                                                                          else Path(bag).stat().st_size / 1e6, 2)}  # fmt: skip

    # the build from the mcap import (JPEG copied) with the original's labels, against the original's build
    name = "mcap_jpeg_compressed"
    video = work / "video"
    shutil.copytree(work / f"{name}_out", video)
    original = explore / "video"
    for sub in ("label-filt", "instance-filt"):
        (video / sub).mkdir()
        for k, (i, *_) in enumerate(rec.frames):
            shutil.copy(original / sub / f"{i}.png", video / sub / f"{k}.png")
    shutil.copy(original / "labels.tsv", video / "labels.tsv")
    for f in ("topology.yaml", "map.yaml", "map.pgm"):
        shutil.copy(demo / f, work / f)
    from tsm_kg.io import explog

    # both builds read a log with one row per frame, so that only the import differs between them
    explog.write(rec.log, work / "orig_log.csv")
    interval = round(float(np.median(np.diff(log_t))), 6)

    def config(video: Path, log: Path) -> dict:
        return {"name": "demo_house", "topology": "topology.yaml",
                "exploration": {"video": str(video), "log": str(log), "robot_speed": settings.speed,
                                "log_interval": interval, "fps": settings.fps},
                "detector": "scannet-labels"}  # fmt: skip

    (work / "mine.yaml").write_text(yaml_dump(config(video, video / "trajectory.csv")))
    (work / "orig.yaml").write_text(yaml_dump(config(original, work / "orig_log.csv")))

    def words(a: str, b: str) -> float:  # the tests' stand-in for the word vectors
        return 1.0 if a == b else 0.2

    mine = build(work / "mine.yaml", work / "mine_out", jobs=1, quiet=True, word_similarity=words)
    build(work / "orig.yaml", work / "orig_out", jobs=1, quiet=True, word_similarity=words)
    a = json.loads((work / "mine_out" / "tsm.json").read_text())["nodes"]
    b = json.loads((work / "orig_out" / "tsm.json").read_text())["nodes"]
    same = moved = total = 0
    worst = 0.0
    labels_equal = True
    for rid, node in a.items():
        if node["type"] != "room":
            continue
        for oa, ob in zip(node["scene_graph"]["objects"], b[rid]["scene_graph"]["objects"]):
            total += 1
            labels_equal &= (oa["id"], oa["label"], oa["labels"]) == (ob["id"], ob["label"], ob["labels"])
            d = max(abs(x - y) for x, y in zip(oa["position"], ob["position"]))
            worst = max(worst, d)
            same += d <= 1e-6
            moved += d > 1e-6
        labels_equal &= len(node["scene_graph"]["objects"]) == len(b[rid]["scene_graph"]["objects"])
        labels_equal &= node["scene_graph"]["relations"] == b[rid]["scene_graph"]["relations"] or all(
            (x["subject"], x["predicate"], x["object"]) == (y["subject"], y["predicate"], y["object"])
            for x, y in zip(node["scene_graph"]["relations"], b[rid]["scene_graph"]["relations"]))  # fmt: skip
    out["build"] = {"objects": total, "identical_to_1e-6": same, "moved": moved, "largest_move_m": worst,
                    "ids_labels_relations_equal": bool(labels_equal), "rooms": len(mine.tsm.rooms)}  # fmt: skip
    kit.BagWriter.tf = original_tf
    return out, work / "orig_out", demo


def dsg(build_dir: Path, demo: Path, work: Path) -> dict:
    from tsm_kg.io import tsmjson
    from tsm_kg.io.dsg import read_dsg, write_dsg
    from tsm_kg.io.rosmap import load_map
    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.topology.infer_doors import tsm_from_dsg

    tsm = read_tsm(build_dir)
    path = write_dsg(tsm, work / "demo.json")
    exact, _ = tsm_from_dsg(read_dsg(path), map_ref=tsm.map)
    out = {"rooms": len(tsm.rooms), "doors": len(tsm.doors), "objects": sum(len(r.scene_graph.objects) for r in tsm.rooms.values()),
           "metadata_round_trip_identical": tsmjson.dumps(exact) == tsmjson.dumps(tsm)}  # fmt: skip
    for mode, grid in (("places", None), ("map", load_map(demo / "map.yaml"))):
        back, report = tsm_from_dsg(read_dsg(path), grid, use_metadata=False, map_ref="map.yaml")
        ok_rooms = sum(back.rooms[r].label == tsm.rooms[r].label and back.rooms[r].position == tsm.rooms[r].position
                       for r in tsm.rooms if r in back.rooms)  # fmt: skip
        placed = {o.id: rid for rid, r in back.rooms.items() for o in r.scene_graph.objects}
        truth = {o.id: rid for rid, r in tsm.rooms.items() for o in r.scene_graph.objects}
        pairs_true = sorted(tuple(sorted(d.rooms)) for d in tsm.doors.values())
        pairs = sorted(tuple(sorted(d.rooms)) for d in back.doors.values())
        err = []
        for d in back.doors.values():
            near = min(tsm.doors.values(), key=lambda t: math.dist(t.position, d.position))
            err.append(math.dist(near.position, d.position))
        out[mode] = {"doors_from": report["doors_from"], "rooms_with_label_and_position": f"{ok_rooms}/{len(tsm.rooms)}",
                     "objects_in_their_room": f"{sum(placed.get(k) == v for k, v in truth.items())}/{len(truth)}",
                     "door_room_pairs_equal": pairs == pairs_true, "doors": len(back.doors),
                     "largest_door_offset_m": round(max(err), 3) if err else None}  # fmt: skip
    return out


def onnx_check(work: Path) -> dict:
    import torch

    from tsm_kg.perception.detectors.onnx_model import export_torch_rcnn, match_outputs
    from tsm_kg.perception.detectors.torchvision_model import TwoStageDetector, save_detector

    torch.manual_seed(1)
    model = TwoStageDetector({"num_classes": 11, "score_threshold": 0.05}).eval()
    with torch.no_grad():
        model.cls_score.bias.copy_(torch.linspace(-1, 2, 11))
    save_detector(model, work / "w.pt")
    t0 = time.perf_counter()
    path = export_torch_rcnn(work / "w.pt", work / "rcnn.onnx", example_size=(640, 480))
    export_s = time.perf_counter() - t0
    import onnxruntime as ort

    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(5)
    worst = 0.0
    n = 0
    t_torch = t_ort = 0.0
    swapped = 0
    for H, W in ((480, 640), (480, 642), (360, 480)):
        x = rng.standard_normal((3, H, W)).astype(np.float32)
        t0 = time.perf_counter()
        with torch.inference_mode():
            b, c, p = (t.numpy() for t in model(torch.from_numpy(x)))
        t_torch += time.perf_counter() - t0
        t0 = time.perf_counter()
        ob, oc, _, op = sess.run(None, {"image": x})
        t_ort += time.perf_counter() - t0
        order = match_outputs((b, c, p), (ob, oc, _, op))
        assert order is not None, (ob.shape, b.shape)
        worst = max(worst, float(np.abs(ob[order] - b).max()), float(np.abs(op[order] - p).max()))
        swapped += int((order != np.arange(len(order))).sum())
        n += len(b)
    return {"detections_compared": n, "max_abs_difference": worst, "pairs_in_another_order": swapped, "export_seconds": round(export_s, 1),
            "onnxruntime_over_torch_time": round(t_ort / t_torch, 2)}  # fmt: skip


def yaml_dump(data) -> str:
    import yaml

    return yaml.safe_dump(data, sort_keys=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, default=None, help="where the demo house is filmed (default: a temp folder)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="tsm-heldback-"))
    cache = args.cache or work / "cache"
    t0 = time.perf_counter()
    figures, build_dir, demo = bags(cache, work)
    print(json.dumps({"bags": figures}, indent=1))
    print(json.dumps({"dsg": dsg(build_dir, demo, work)}, indent=1))
    print(json.dumps({"onnx": onnx_check(work)}, indent=1))
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
