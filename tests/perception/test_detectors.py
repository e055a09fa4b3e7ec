"""Detector registry, ``scannet-labels``, and the plain-torch two-stage detector loaded from files."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from tsm_kg.errors import ConfigError, ModelError, SequenceError
from tsm_kg.io.scannet import SequenceWarning
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.detectors import get_detector, known_detectors


def frame(index=0, instances=None, labels=None, color=None):
    return SimpleNamespace(index=index, instances=instances, labels=labels, color=color)


# --------------------------------------------------------------------------- registry and types


def test_registry_lists_backends_and_rejects_unknown():
    assert {"scannet-labels", "torch-rcnn"} <= set(known_detectors())
    with pytest.raises(ConfigError, match="unknown detector 'yolo'; known detectors: .*scannet-labels"):
        get_detector("yolo")
    with pytest.raises(ConfigError, match="detector 'scannet-labels' does not accept options \\['weights'\\]"):
        get_detector("scannet-labels", weights="x.pt")


def test_detection_checks():
    with pytest.raises(ValueError, match="has no labels"):
        Detection((0, 0, 1, 1), ())
    with pytest.raises(ValueError, match="is empty"):
        Detection((2, 0, 1, 1), (("a", 1.0),))
    with pytest.raises(ValueError, match="does not join two of its 1 detections"):
        FrameDetections(4, (Detection((0, 0, 1, 1), (("a", 1.0),)),), ((0, "on", 1, 1.0),))


# --------------------------------------------------------------------------- scannet-labels


def test_scannet_labels_one_detection_per_instance():
    inst = np.zeros((6, 8), np.uint16)
    lab = np.zeros((6, 8), np.uint16)
    inst[0:2, 0:3], lab[0:2, 0:3] = 3, 5  # a chair
    inst[3:6, 4:8], lab[3:6, 4:8] = 9, 7  # a table, one pixel of it mislabelled as chair
    lab[5, 7] = 5
    inst[5, 0], lab[5, 0] = 4, 0  # an instance without a label: unannotated, dropped
    det = get_detector("scannet-labels", label_names={5: "chair", 7: "table"}, stride=1)
    out = det.detect(frame(2, inst, lab))
    assert out.frame_index == 2
    assert [(d.box, d.labels, d.instance, int(d.mask.sum())) for d in out.detections] == [
        ((0.0, 0.0, 3.0, 2.0), (("chair", 1.0),), 3, 6),
        ((4.0, 3.0, 8.0, 6.0), (("table", 1.0),), 9, 12),  # the majority label 7 wins over one pixel of 5
    ]
    assert out.detections[1].mask.shape == (6, 8) and out.detections[1].mask[3, 4]
    assert out.rejected == {}


def test_scannet_labels_drops_and_counts_ids_that_labels_tsv_does_not_name(tmp_path):
    inst = np.zeros((6, 8), np.uint16)
    lab = np.zeros((6, 8), np.uint16)
    inst[0:2, 0:3], lab[0:2, 0:3] = 3, 5
    inst[3:6, 4:8], lab[3:6, 4:8] = 9, 5013  # an id labels.tsv lacks
    det = get_detector("scannet-labels", label_names={5: "chair"}, stride=1)
    with pytest.warns(SequenceWarning, match="label id 5013 is not in labels.tsv"):
        out = det.detect(frame(2, inst, lab))
    assert [d.label for d in out.detections] == ["chair"] and out.rejected == {"unknown_label": 1}
    assert det.unknown_ids == {5013: 1}
    (tmp_path / "label-filt").mkdir()
    with pytest.raises(SequenceError, match=r"labels.tsv: not found; detector scannet-labels needs it"):
        get_detector("scannet-labels").prepare(SimpleNamespace(label_names={}, path=tmp_path))


def test_scannet_labels_prepare_takes_the_sequence_names_and_min_pixels():
    inst = np.zeros((4, 4), np.uint16)
    inst[0, 0] = 1
    inst[2:4, 2:4] = 2
    lab = np.where(inst > 0, 1, 0).astype(np.uint16)
    det = get_detector("scannet-labels", min_pixels=2, stride=1)
    det.prepare(SimpleNamespace(label_names={1: "lamp"}))
    assert [(d.label, d.instance) for d in det.detect(frame(0, inst, lab)).detections] == [("lamp", 2)]
    own = get_detector("scannet-labels", label_names={1: "book"}, stride=1)
    own.prepare(SimpleNamespace(label_names={1: "lamp"}))  # names given explicitly win
    assert own.detect(frame(0, inst, lab)).detections[0].label == "book"


def test_scannet_labels_stride_search_is_exact_for_instances_it_hits():
    inst = np.zeros((60, 80), np.uint16)
    inst[13:41, 7:30] = 4  # a 23 x 28 block: its box must come out exact whatever the grid
    inst[13:20, 22:26] = 0  # a notch
    inst[50:52, 3:70] = 6  # a 2-pixel-high strip: rows 50-51 miss every 4th row from 0
    lab = np.where(inst > 0, 1, 0).astype(np.uint16)
    lab[14, 8] = 2  # a stray label under the block: the majority still wins
    fast = get_detector("scannet-labels", label_names={1: "shelf"}, stride=4).detect(frame(0, inst, lab))
    exact = get_detector("scannet-labels", label_names={1: "shelf"}, stride=1).detect(frame(0, inst, lab))
    assert [(d.instance, d.box, d.label) for d in fast.detections] == [(4, (7.0, 13.0, 30.0, 41.0), "shelf")]
    assert np.array_equal(fast.detections[0].mask, inst == 4)
    assert [d.instance for d in exact.detections] == [4, 6]
    with pytest.raises(ValueError, match="stride must be >= 1"):
        get_detector("scannet-labels", stride=0)


def test_scannet_labels_without_instances_uses_components_and_without_both_nothing():
    lab = np.zeros((5, 7), np.uint16)
    lab[0:2, 0:2] = 1
    lab[0:2, 5:7] = 1  # two separate lamps
    lab[4, :] = 2
    det = get_detector("scannet-labels", label_names={1: "lamp", 2: "rug"}, stride=1)
    out = det.detect(frame(0, None, lab))
    assert sorted((d.label, d.box) for d in out.detections) == [
        ("lamp", (0.0, 0.0, 2.0, 2.0)),
        ("lamp", (5.0, 0.0, 7.0, 2.0)),
        ("rug", (0.0, 4.0, 7.0, 5.0)),
    ]
    assert det.detect(frame(0, None, None)).detections == ()


# --------------------------------------------------------------------------- torch-rcnn


@pytest.fixture(scope="module")
def torch():
    return pytest.importorskip("torch")


TINY = {"num_classes": 3, "channels": [4, 8], "head_dim": 16, "anchor_sizes": [8, 16], "aspect_ratios": [1.0],
        "rpn_pre_nms": 50, "rpn_post_nms": 10, "min_size": 32, "max_size": 64}  # fmt: skip


def _tiny(torch, rigged=False):
    from tsm_kg.perception.detectors.torchvision_model import TwoStageDetector

    torch.manual_seed(0)
    model = TwoStageDetector(TINY)
    if rigged:
        # Zero box deltas (boxes = anchors) and a class head that always says "table" with logits (0, 1, 3).
        with torch.no_grad():
            for layer in (model.rpn_box, model.bbox_pred, model.cls_score):
                layer.weight.zero_()
                layer.bias.zero_()
            model.cls_score.bias.copy_(torch.tensor([0.0, 1.0, 3.0]))
    return model.eval()


def _files(tmp_path, torch, rigged=False, names="chair\ntable\n"):
    from tsm_kg.perception.detectors.torchvision_model import save_detector

    model = _tiny(torch, rigged)
    save_detector(model, tmp_path / "w.pt")
    (tmp_path / "classes.txt").write_text(names)
    return model, tmp_path / "w.pt", tmp_path / "classes.txt"


def test_torch_detector_loads_from_disk_and_matches_the_saved_model(tmp_path, torch):
    model, weights, classes = _files(tmp_path, torch)
    det = get_detector("torch-rcnn", weights=str(weights), classes=str(classes), top_k=2)
    for name, tensor in model.state_dict().items():
        assert torch.equal(det.model.state_dict()[name], tensor), name
    rng = np.random.default_rng(1)
    color = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    x, _ = det._input(color)
    with torch.inference_mode():
        a, b = model(x), det.model(x)
    for ta, tb in zip(a, b):
        assert torch.equal(ta, tb)
    out = det.detect(frame(7, color=color))
    assert out.frame_index == 7
    for d in out.detections:
        x0, y0, x1, y1 = d.box
        assert 0 <= x0 < x1 <= 64 and 0 <= y0 < y1 <= 48
        assert 1 <= len(d.labels) <= 2 and {lab for lab, _ in d.labels} <= {"chair", "table"}
        assert d.labels[0][1] >= d.labels[-1][1] and d.mask is None and d.instance is None


def test_torch_detector_rigged_output_by_hand(tmp_path, torch):
    _, weights, classes = _files(tmp_path, torch, rigged=True)
    det = get_detector("torch-rcnn", weights=str(weights), classes=str(classes))
    out = det.detect(frame(0, color=np.full((32, 32, 3), 100, np.uint8)))
    # softmax(0, 1, 3): table e^3 / (1 + e + e^3) = 0.843795, chair e / (...) = 0.114195
    z = 1 + math.e + math.e**3
    assert out.detections, "every proposal scores table 0.84 > 0.05"
    p_table, p_chair = math.e**3 / z, math.e / z
    for d in out.detections:
        assert d.labels == (("table", pytest.approx(p_table, abs=1e-5)), ("chair", pytest.approx(p_chair, abs=1e-5)))
    # boxes are the anchors (deltas zero): 8 or 16 px wide, narrower only where clipped at the border
    for d in out.detections:
        x0, y0, x1, y1 = d.box
        assert (x1 - x0 in (8.0, 16.0) or x0 == 0 or x1 == 32) and (y1 - y0 in (8.0, 16.0) or y0 == 0 or y1 == 32)
    # NMS at 0.5: no two kept boxes overlap more than that
    from tsm_kg.boxes import box_iou

    iou = box_iou([d.box for d in out.detections], [d.box for d in out.detections])
    assert (iou[~np.eye(len(iou), dtype=bool)] <= 0.5).all()


def test_roi_align_on_a_ramp(torch):
    from tsm_kg.perception.detectors.torchvision_model import roi_align

    # feature value = x coordinate of the pixel centre (x + 0.5): bilinear samples reproduce x exactly
    feat = (torch.arange(16, dtype=torch.float32) + 0.5).repeat(8, 1)[None, None]
    out = roi_align(feat, torch.tensor([[2.0, 1.0, 10.0, 5.0]]), size=2, scale=1.0, sampling_ratio=2)
    # bins span x 2-6 and 6-10; samples at 3, 5 and 7, 9
    assert out.shape == (1, 1, 2, 2) and out[0, 0].tolist() == [[4.0, 8.0], [4.0, 8.0]]


def test_torch_detector_errors(tmp_path, torch):
    from tsm_kg.perception.detectors.torchvision_model import TwoStageDetector

    _, weights, classes = _files(tmp_path, torch)
    (tmp_path / "3.txt").write_text("a\nb\nc\n")
    with pytest.raises(ModelError, match="lists 3 classes but the weights .* have 2"):
        get_detector("torch-rcnn", weights=str(weights), classes=str(tmp_path / "3.txt"))
    with pytest.raises(ModelError, match="do not exist"):
        get_detector("torch-rcnn", weights=str(tmp_path / "none.pt"), classes=str(classes))
    (tmp_path / "bad.pt").write_bytes(b"not a torch file")
    with pytest.raises(ModelError, match="cannot be read as a torch file"):
        get_detector("torch-rcnn", weights=str(tmp_path / "bad.pt"), classes=str(classes))
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(ModelError, match="are not a 'tsm-kg-rcnn' file"):
        get_detector("torch-rcnn", weights=str(tmp_path / "other.pt"), classes=str(classes))
    doc = torch.load(weights, weights_only=True)
    doc["config"]["head_dim"] = 32
    torch.save(doc, tmp_path / "mismatch.pt")
    with pytest.raises(ModelError, match="do not fit their config"):
        get_detector("torch-rcnn", weights=str(tmp_path / "mismatch.pt"), classes=str(classes))
    with pytest.raises(ModelError, match="cannot be read"):
        get_detector("torch-rcnn", weights=str(weights), classes=str(tmp_path / "missing.txt"))
    (tmp_path / "blank.txt").write_text("chair\n\ntable\n")
    with pytest.raises(ModelError, match="one non-empty class name a line"):
        get_detector("torch-rcnn", weights=str(weights), classes=str(tmp_path / "blank.txt"))
    with pytest.raises(ModelError, match=r"unknown keys \['depth'\]"):
        TwoStageDetector({"depth": 3})
