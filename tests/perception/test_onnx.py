"""The ``onnx`` backend: torch-rcnn exported and run on onnxruntime, and hand-built YOLO / torchvision graphs."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import onnx  # the onnx extra (make install)
import pytest
from onnx import TensorProto, helper, numpy_helper

from tsm_kg.errors import ModelError
from tsm_kg.perception.detectors import get_detector
from tsm_kg.perception.detectors.onnx_model import OnnxDetector, export_torch_rcnn, match_outputs



def frame(color: np.ndarray, index: int = 0):
    return SimpleNamespace(index=index, color=color)


# --------------------------------------------------------------------------- torch-rcnn exported


@pytest.fixture(scope="module")
def rcnn(tmp_path_factory):
    """A small torch-rcnn with random weights (a low score threshold, so that it detects plenty), exported."""
    import torch

    from tsm_kg.perception.detectors.torchvision_model import TwoStageDetector, save_detector

    root = tmp_path_factory.mktemp("rcnn")
    torch.manual_seed(0)
    model = TwoStageDetector({"num_classes": 4, "channels": [8, 16], "head_dim": 32, "anchor_sizes": [8, 16, 32],
                              "score_threshold": 0.2, "rpn_pre_nms": 300, "rpn_post_nms": 60, "min_size": 96,
                              "max_size": 400})  # fmt: skip
    # untrained heads give near-uniform classes; a spread bias makes the scores and NMS do real work
    with torch.no_grad():
        model.cls_score.bias.copy_(torch.tensor([0.0, 1.5, 0.5, -0.5]))
        model.rpn_cls.bias.normal_(0, 2)
    save_detector(model, root / "w.pt")
    (root / "classes.txt").write_text("chair\ntable\nlamp\n")
    path = export_torch_rcnn(root / "w.pt", root / "rcnn.onnx", classes=root / "classes.txt", example_size=(128, 96))
    return SimpleNamespace(root=root, model=model.eval(), onnx=path)


def test_onnxruntime_agrees_with_torch(rcnn):
    import onnxruntime as ort
    import torch

    sess = ort.InferenceSession(str(rcnn.onnx), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(1)
    compared = 0
    for H, W in ((96, 128), (120, 90), (64, 200)):  # the traced size and two others: height and width are free
        x = rng.standard_normal((3, H, W)).astype(np.float32)
        with torch.inference_mode():
            boxes, labels, probs = (t.numpy() for t in rcnn.model(torch.from_numpy(x)))
        ob, ol, os_, op = sess.run(None, {"image": x})
        assert ob.shape == boxes.shape and len(boxes) > 5
        # detections in the same order here (distinct scores); match_outputs pairs them either way
        np.testing.assert_array_equal(ol, labels)
        assert np.abs(ob - boxes).max() <= 1e-4
        assert np.abs(op - probs).max() <= 1e-4
        assert np.abs(os_ - probs[np.arange(len(labels)), labels]).max() <= 1e-4
        assert match_outputs((boxes, labels, probs), (ob, ol, os_, op)).tolist() == list(range(len(boxes)))
        compared += len(boxes)
    assert compared > 20


def test_match_outputs_pairs_near_ties_and_refuses_a_wrong_box():
    boxes = np.array([[0, 0, 2, 2], [5, 5, 7, 7]], np.float32)
    labels = np.array([1, 1])
    probs = np.array([[0.1, 0.9], [0.1, 0.9]], np.float32)
    swapped = (boxes[::-1], labels[::-1], probs[::-1, 1], probs[::-1])
    assert match_outputs((boxes, labels, probs), swapped).tolist() == [1, 0]
    moved = (boxes + np.float32(1e-3), labels, probs[:, 1], probs)
    assert match_outputs((boxes, labels, probs), moved) is None


def test_the_onnx_backend_detects_as_torch_rcnn_does(rcnn):
    """The whole backend (resize, normalise, run, map back) against torch-rcnn's own, on real-looking frames."""
    import cv2

    from tsm_kg.perception.detectors.torchvision_model import TorchRcnnDetector

    torch_det = TorchRcnnDetector(rcnn.root / "w.pt", rcnn.root / "classes.txt", top_k=3)
    onnx_det = get_detector("onnx", model=str(rcnn.onnx), top_k=3)  # layout, resize and names from the metadata
    assert (onnx_det.layout, onnx_det.resize, onnx_det.class_names) == ("torchvision", "shorter", ["chair", "table", "lamp"])
    rng = np.random.default_rng(2)
    for H, W in ((48, 64), (32, 80)):  # min_size 96: scales 2 and 3, exact on both axes
        color = cv2.GaussianBlur(rng.integers(0, 256, (H, W, 3)).astype(np.uint8), (5, 5), 0)
        a, b = torch_det.detect(frame(color)).detections, onnx_det.detect(frame(color)).detections
        assert len(a) == len(b) > 0
        for x, y in zip(a, b):
            assert np.abs(np.subtract(x.box, y.box)).max() <= 1e-4
            assert [n for n, _ in x.labels] == [n for n, _ in y.labels]
            assert np.abs(np.subtract([s for _, s in x.labels], [s for _, s in y.labels])).max() <= 1e-4


# --------------------------------------------------------------------------- hand-built graphs


def constant_graph(path, outputs: dict[str, np.ndarray], input_shape, *, meta=None) -> str:
    """A graph whose outputs are constants (plus 0 x the input's mean, so that the input is used)."""
    nodes = [helper.make_node("ReduceMean", ["images"], ["m"], keepdims=0),
             helper.make_node("Mul", ["m", "zero"], ["z"])]  # fmt: skip
    inits = [numpy_helper.from_array(np.zeros((), np.float32), "zero")]
    outs = []
    for name, value in outputs.items():
        inits.append(numpy_helper.from_array(value, f"{name}_c"))
        if value.dtype == np.float32:
            nodes.append(helper.make_node("Add", [f"{name}_c", "z"], [name]))
        else:
            nodes.append(helper.make_node("Identity", [f"{name}_c"], [name]))
        kind = TensorProto.FLOAT if value.dtype == np.float32 else TensorProto.INT64
        outs.append(helper.make_tensor_value_info(name, kind, list(value.shape)))
    graph = helper.make_graph(nodes, "g", [helper.make_tensor_value_info("images", TensorProto.FLOAT, input_shape)],
                              outs, inits)  # fmt: skip
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    for key, value in (meta or {}).items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(model, path)
    return str(path)


def test_a_hand_built_yolo_graph_gives_hand_computed_boxes(tmp_path):
    # candidates in the 64 x 64 letterboxed input: cx, cy, w, h, then the scores of classes a and b
    cands = np.array([
        [20, 20, 10, 10, 0.90, 0.10],   # A: kept
        [21, 20, 10, 10, 0.80, 0.00],   # B: class a, IoU 90/110 = 0.82 with A > 0.7: suppressed
        [21, 20, 10, 10, 0.05, 0.85],   # C: class b: a box of class a does not suppress it
        [40, 40, 8, 8, 0.20, 0.10],     # D: best score 0.2 < 0.25: dropped
        [40, 30, 20, 10, 0.30, 0.60],   # E: class b, top-k (b, a)
    ], np.float32)  # fmt: skip
    model = constant_graph(tmp_path / "yolo.onnx", {"output0": cands.T[None].copy()}, [1, 3, 64, 64],
                           meta={"imgsz": "[64, 64]", "names": "{0: 'apple', 1: 'banana'}"})  # fmt: skip
    det = get_detector("onnx", model=model)  # an ultralytics export: layout and names from its metadata
    color = np.zeros((96, 128, 3), np.uint8)  # scale 0.5 to 64 x 48, 8 rows of grey above and below
    got = det.detect(frame(color)).detections

    def back(cx, cy, w, h):
        return ((cx - w / 2) / 0.5, (cy - h / 2 - 8) / 0.5, (cx + w / 2) / 0.5, (cy + h / 2 - 8) / 0.5)

    assert [d.box for d in got] == [back(20, 20, 10, 10), back(21, 20, 10, 10), back(40, 30, 20, 10)]
    assert [[n for n, _ in d.labels] for d in got] == [["apple", "banana"], ["banana", "apple"], ["banana", "apple"]]
    assert [[s for _, s in d.labels] for d in got] == [pytest.approx(v) for v in ([0.9, 0.1], [0.85, 0.05], [0.6, 0.3])]
    assert got[0].box == (30.0, 14.0, 50.0, 34.0)
    # the same head transposed ([1, N, 4 + nc]) and a classes file in place of the metadata
    (tmp_path / "names.txt").write_text("apple\nbanana\n")
    model2 = constant_graph(tmp_path / "yolo2.onnx", {"output0": cands[None].copy()}, [1, 3, 64, 64])
    again = OnnxDetector(model2, classes=tmp_path / "names.txt", layout="yolo").detect(frame(color)).detections
    assert [d.box for d in again] == [d.box for d in got]
    wider = OnnxDetector(model2, classes=tmp_path / "names.txt", layout="yolo", iou_threshold=0.9)
    assert len(wider.detect(frame(color)).detections) == 4  # B survives an NMS at 0.9


def test_preprocessing_letterbox_and_normalisation(tmp_path):
    model = constant_graph(tmp_path / "y.onnx", {"output0": np.zeros((1, 5, 1), np.float32)}, [1, 3, 8, 8])
    (tmp_path / "n.txt").write_text("x\n")
    det = OnnxDetector(model, classes=tmp_path / "n.txt", layout="yolo", mean=[0.5, 0.5, 0.5], std=[0.25, 0.5, 1.0],
                       channels="bgr")  # fmt: skip
    color = np.zeros((2, 4, 3), np.uint8)
    color[..., 0] = 255  # pure red
    x, how = det.preprocess(color)
    assert x.shape == (1, 3, 8, 8) and how.scale == (2.0, 2.0) and how.pad == (0.0, 2.0)
    grey = 114 / 255
    # channels are BGR: red is the last one; normalised (x - 0.5) / std
    np.testing.assert_allclose(x[0, :, 0, 0], [(grey - 0.5) / 0.25, (grey - 0.5) / 0.5, (grey - 0.5) / 1.0], rtol=1e-6)
    np.testing.assert_allclose(x[0, :, 4, 3], [(0 - 0.5) / 0.25, (0 - 0.5) / 0.5, (1 - 0.5) / 1.0], rtol=1e-6)
    assert how.to_colour(np.array([[0, 2, 8, 6]]), (4, 2)).tolist() == [[0.0, 0.0, 4.0, 2.0]]


def test_a_torchvision_graph_with_masks(tmp_path):
    boxes = np.array([[2, 2, 6, 4], [0, 0, 1, 1]], np.float32)
    masks = np.zeros((2, 1, 8, 16), np.float32)
    masks[0, 0, 2:4, 2:6] = 0.9
    masks[0, 0, 3, 3] = 0.4  # under the mask threshold
    model = constant_graph(tmp_path / "tv.onnx", {"boxes": boxes, "labels": np.array([2, 1], np.int64),
                                                  "scores": np.array([0.8, 0.1], np.float32), "masks": masks},
                           [1, 3, 8, 16])  # fmt: skip
    (tmp_path / "classes.txt").write_text("person\nbicycle\n")
    det = OnnxDetector(model, classes=tmp_path / "classes.txt", layout="torchvision", score_threshold=0.5)
    (d,) = det.detect(frame(np.zeros((4, 8, 3), np.uint8))).detections  # stretched by 2 to the fixed 16 x 8 input
    assert d.box == (1.0, 1.0, 3.0, 2.0) and d.labels == (("bicycle", pytest.approx(0.8)),)
    expect = np.zeros((4, 8), bool)
    expect[1, 1:3] = True
    expect[1, 1] = False  # colour pixel (r, c) samples input pixel (2r + 1, 2c + 1): (1, 1) reads the 0.4
    np.testing.assert_array_equal(d.mask, expect)


def test_model_errors_name_the_file(tmp_path):
    (tmp_path / "bad.onnx").write_text("not a model")
    with pytest.raises(ModelError, match=r"bad\.onnx cannot be loaded"):
        OnnxDetector(tmp_path / "bad.onnx", layout="yolo")
    rank2 = constant_graph(tmp_path / "r2.onnx", {"output0": np.zeros((1, 6, 1), np.float32)}, [3, 64])
    with pytest.raises(ModelError, match=r"r2\.onnx: input 'images' has rank 2"):
        OnnxDetector(rank2, layout="yolo")
    plain = constant_graph(tmp_path / "p.onnx", {"output0": np.zeros((1, 6, 1), np.float32)}, [1, 3, 8, 8])
    with pytest.raises(ModelError, match=r"p\.onnx: unknown output layout None; give layout: torchvision or yolo"):
        OnnxDetector(plain)
    with pytest.raises(ModelError, match=r"p\.onnx: unknown output layout 'ssd'"):
        OnnxDetector(plain, layout="ssd")
    with pytest.raises(ModelError, match=r"p\.onnx names no classes"):
        OnnxDetector(plain, layout="yolo")
    (tmp_path / "three.txt").write_text("a\nb\nc\n")
    det = OnnxDetector(plain, layout="yolo", classes=tmp_path / "three.txt")
    with pytest.raises(ModelError, match=r"p\.onnx: YOLO output of shape \[1, 6, 1\] is not \[1, 4 \+ 3, N\]"):
        det.detect(frame(np.zeros((8, 8, 3), np.uint8)))


def test_a_build_config_names_the_model_and_classes_relative_to_itself(rcnn, tmp_path):
    import shutil

    from tsm_kg.io import config

    shutil.copy(rcnn.onnx, tmp_path / "m.onnx")
    (tmp_path / "names.txt").write_text("chair\ntable\nlamp\n")
    (tmp_path / "topology.yaml").write_text("map: map.yaml\n")
    (tmp_path / "seq").mkdir()
    (tmp_path / "b.yaml").write_text("topology: topology.yaml\nrooms:\n  room_1: seq\n"
                                     "detector: {name: onnx, model: m.onnx, classes: names.txt, top_k: 2}\n")
    cfg = config.read(tmp_path / "b.yaml")
    assert cfg.detector.options == {"model": str(tmp_path / "m.onnx"), "classes": str(tmp_path / "names.txt"), "top_k": 2}
    det = get_detector(cfg.detector.name, **cfg.detector.options)
    assert det.class_names == ["chair", "table", "lamp"] and det.top_k == 2
