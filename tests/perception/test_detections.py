"""The ``detections`` backend (FORMATS.md 9): hand-made files, then a rendered room through the pipeline.

The pipeline test writes one room's ground-truth instances in each of the three forms (per-frame JSON with
RLE, one COCO results file with category ids, instance PNGs with id maps), leaves some frames without a
file and renames one label to a word the relation prior has never seen; each form must build exactly the
scene graph that the same detections give when handed to the pipeline directly.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from tsm_kg.errors import ConfigError, DetectionsError
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.detectors import get_detector
from tsm_kg.perception.detectors.detections import DetectionsDetector


def frame(index: int, size=(8, 6)):
    return SimpleNamespace(index=index, color=np.zeros((size[1], size[0], 3), np.uint8))


def write(path, data) -> None:
    path.write_text(json.dumps(data), encoding="utf-8")


def test_per_frame_json_boxes_labels_polygons_and_clipping(tmp_path):
    write(tmp_path / "0.json", [
        {"label": "cup", "score": 0.9, "bbox": [1, 1, 2, 3], "labels": {"mug": 0.05, "cup": 0.9, "bowl": 0.04}},
        # a square polygon with corners on pixel borders covers exactly the pixels inside it
        {"label": "plate", "score": 0.5, "segmentation": [[4, 1, 7, 1, 7, 3, 4, 3]]},
        {"label": "shelf", "score": 0.7, "bbox": [6, -2, 5, 4]},     # clipped to the 8 x 6 image
        {"label": "ghost", "score": 0.7, "bbox": [20, 2, 3, 3]},     # wholly outside: dropped
    ])  # fmt: skip
    write(tmp_path / "1.json", [])
    det = get_detector("detections", path=str(tmp_path), top_k=2)
    got = det.detect(frame(0)).detections
    assert [(d.box, d.labels) for d in got] == [
        ((1.0, 1.0, 3.0, 4.0), (("cup", 0.9), ("mug", 0.05))),
        ((4.0, 1.0, 7.0, 3.0), (("plate", 0.5),)),
        ((6.0, 0.0, 8.0, 2.0), (("shelf", 0.7),)),
    ]
    expect = np.zeros((6, 8), bool)
    expect[1:3, 4:7] = True
    np.testing.assert_array_equal(got[1].mask, expect)
    assert got[0].mask is None and got[0].instance is None
    assert det.detect(frame(1)).detections == () and det.detect(frame(2)).detections == ()


def test_coco_results_rle_and_category_ids(tmp_path):
    from pycocotools import mask as coco_mask

    m = np.zeros((6, 8), np.uint8)
    m[2:5, 1:3] = 1
    rle = coco_mask.encode(np.asfortranarray(m))
    write(tmp_path / "categories.json", {"categories": [{"id": 7, "name": "chair"}, {"id": 9, "name": "zorblax"}]})
    write(tmp_path / "results.json", [
        {"image_id": 4, "category_id": 7, "score": 0.6, "bbox": [1, 2, 2, 3],
         "segmentation": {"size": [6, 8], "counts": rle["counts"].decode()}},
        # uncompressed RLE runs down the columns (COCO is column-major): 13 off, 2 on = column 2, rows 1-2
        {"frame": 4, "category": "lamp", "score": 0.3, "segmentation": {"size": [6, 8], "counts": [13, 2, 33]}},
        {"frame": 5, "category_id": 9, "score": 1.0, "bbox": [0, 0, 8, 6]},
    ])  # fmt: skip
    det = DetectionsDetector(tmp_path)
    a, b = det.detect(frame(4)).detections
    np.testing.assert_array_equal(a.mask, m.astype(bool))
    assert (a.box, a.label, a.score) == ((1.0, 2.0, 3.0, 5.0), "chair", 0.6)
    assert b.box == (2.0, 1.0, 3.0, 3.0) and b.mask.sum() == 2 and b.mask[1:3, 2].all()
    assert [d.label for d in det.detect(frame(5)).detections] == ["zorblax"]
    assert det.detect(frame(0)).detections == ()


def test_instance_pngs_with_id_maps(tmp_path):
    import cv2

    ids = np.zeros((6, 8), np.uint16)
    ids[0:2, 0:3] = 300  # 16-bit ids
    ids[3:6, 5:8] = 2
    cv2.imwrite(str(tmp_path / "2.png"), ids)
    write(tmp_path / "2.json", {"300": {"label": "book", "score": 0.8}, "2": {"label": "box", "score": 0.4},
                                "99": {"label": "absent", "score": 0.9}})  # fmt: skip
    got = DetectionsDetector(tmp_path).detect(frame(2)).detections
    assert [(d.label, d.box, int(d.mask.sum())) for d in got] == [("box", (5.0, 3.0, 8.0, 6.0), 9),
                                                                  ("book", (0.0, 0.0, 3.0, 2.0), 6)]


def test_errors_name_the_file_entry_and_field(tmp_path):
    cases = {
        "0.json": ([{"label": "cup", "bbox": [0, 0, 1, 1]}], r"0\.json: entry 0: missing field 'score'"),
        "1.json": ([{"label": "cup", "score": 1.5, "bbox": [0, 0, 1, 1]}], r"1\.json: entry 0: score 1\.5 is not"),
        "2.json": ([{"label": "", "score": 0.5, "bbox": [0, 0, 1, 1]}], r"2\.json: entry 0: label '' is not"),
        "3.json": ([{"label": "a", "score": 0.5, "bbox": [0, 0, -1, 1]}], r"3\.json: entry 0: bbox .* negative"),
        "4.json": ([{"label": "a", "score": 0.5, "segmentation": {"size": [3, 3], "counts": [9]}}],
                   r"4\.json: entry 0: segmentation size \[3, 3\] \(h, w\) is not the colour image's \[6, 8\]"),
        "5.json": ({"1": {"label": "a"}}, r"5\.json: expected a list of detections \(or an id map beside 5\.png\)"),
        "6.json": ([{"label": "a", "score": 0.5}], r"6\.json: entry 0: missing field 'bbox'"),
    }
    for name, (data, _) in cases.items():
        write(tmp_path / name, data)
    (tmp_path / "7.json").write_text("[{", encoding="utf-8")
    det = DetectionsDetector(tmp_path)
    for name, (_, pattern) in cases.items():
        with pytest.raises(DetectionsError, match=pattern):
            det.detect(frame(int(name[0])))
    with pytest.raises(DetectionsError, match=r"7\.json: not valid JSON"):
        det.detect(frame(7))
    with pytest.raises(DetectionsError, match=r"nowhere: detections folder not found"):
        DetectionsDetector(tmp_path / "nowhere")
    coco = tmp_path / "coco"
    coco.mkdir()
    write(coco / "results.json", [{"image_id": 0, "category_id": 3, "score": 0.5, "bbox": [0, 0, 1, 1]}])
    with pytest.raises(DetectionsError, match=r"results\.json: entry 0: category_id 3 has no name \(there is no "):
        DetectionsDetector(coco).detect(frame(0))
    write(coco / "results.json", [{"category": "a", "score": 0.5, "bbox": [0, 0, 1, 1]}])
    with pytest.raises(DetectionsError, match=r"results\.json: entry 0: needs an integer 'frame' \(or 'image_id'\)"):
        DetectionsDetector(coco)
    with pytest.raises(ConfigError, match="does not accept options"):
        get_detector("detections", path=str(tmp_path), weights="w.pt")


# --------------------------------------------------------------------------- through the pipeline


class Reference:
    """What the files hold, handed to the pipeline directly: ground-truth instances, some frames blanked."""

    name = "reference"

    def __init__(self, blank: set[int], rename: dict[str, str]) -> None:
        from tsm_kg.perception.detectors.scannet_labels import ScanNetLabelDetector

        self.inner = ScanNetLabelDetector(stride=1)
        self.blank, self.rename = blank, rename

    def prepare(self, sequence) -> None:
        self.inner.prepare(sequence)

    def detect(self, f) -> FrameDetections:
        if f.index in self.blank:
            return FrameDetections(f.index, ())
        dets = self.inner.detect(f).detections
        return FrameDetections(f.index, tuple(
            Detection(d.box, tuple((self.rename.get(n, n), 0.9) for n, _ in d.labels), d.mask) for d in dets))  # fmt: skip


def write_forms(sequence, reference: Reference, root):
    """The reference's detections in the three forms of FORMATS.md 9, under ``root/{json,coco,png}``."""
    import cv2
    from pycocotools import mask as coco_mask

    for sub in ("json", "coco", "png"):
        (root / sub).mkdir()
    results, names = [], {}
    reference.prepare(sequence)
    for f in sequence:
        dets = reference.detect(f).detections
        if f.index in reference.blank:
            continue  # no file: no detections
        entries, ids, id_map = [], np.zeros(f.color.shape[:2], np.uint16), {}
        for k, d in enumerate(dets, start=1):
            rle = coco_mask.encode(np.asfortranarray(d.mask.astype(np.uint8)))
            x0, y0, x1, y1 = d.box
            entry = {"score": d.score, "bbox": [x0, y0, x1 - x0, y1 - y0],
                     "segmentation": {"size": rle["size"], "counts": rle["counts"].decode()}}  # fmt: skip
            entries.append({"label": d.label, **entry})
            cid = names.setdefault(d.label, len(names) + 1)
            results.append({"image_id": f.index, "category_id": cid, **entry})
            ids[d.mask] = k
            id_map[str(k)] = {"label": d.label, "score": d.score}
        write(root / "json" / f"{f.index}.json", entries)
        cv2.imwrite(str(root / "png" / f"{f.index}.png"), ids)
        write(root / "png" / f"{f.index}.json", id_map)
    write(root / "coco" / "results.json", results)
    write(root / "coco" / "categories.json", [{"id": i, "name": n} for n, i in names.items()])


@pytest.mark.parametrize("room", ["room_1", "room_2"])
def test_each_form_builds_the_graph_of_its_detections(room, small_inputs, tmp_path, kit):
    from tsm_kg.io.scannet import ScanNetSequence
    from tsm_kg.perception.pipeline import build_room_graph

    seq = ScanNetSequence(small_inputs / "scans" / room, prefetch=0)
    blank = set(seq.indices[::8])  # two of 16 frames: the support rule wants each piece in two keyframe groups
    ref = Reference(blank, {"table": "zorblax", "tv": "telly_unknown"})
    write_forms(seq, ref, tmp_path)
    res = build_room_graph(seq, detector=ref, progress=False, room_id=room, word_similarity=kit.words)
    want, want_report = res.graph, res.report
    assert want.objects and want_report.detections_kept > 0
    for form in ("json", "coco", "png"):
        det = get_detector("detections", path=str(tmp_path / form))
        got = build_room_graph(seq, detector=det, progress=False, room_id=room, word_similarity=kit.words)
        assert got.graph == want, form
        assert got.report.detections_kept == want_report.detections_kept
    labels = {o.label for o in want.objects}
    assert labels & {"zorblax", "telly_unknown"}  # labels the relation prior does not know are kept


def test_a_sub_folder_per_sequence(small_inputs, tmp_path):
    from tsm_kg.io.scannet import ScanNetSequence

    for room, label in (("room_1", "left"), ("room_2", "right")):
        (tmp_path / room).mkdir()
        write(tmp_path / room / "0.json", [{"label": label, "score": 0.5, "bbox": [0, 0, 4, 4]}])
    write(tmp_path / "0.json", [{"label": "shared", "score": 0.5, "bbox": [0, 0, 4, 4]}])
    det = DetectionsDetector(tmp_path)
    seen = {}
    for room in ("room_1", "room_2", "room_3"):
        seq = ScanNetSequence(small_inputs / "scans" / room, prefetch=0)
        det.prepare(seq)
        seen[room] = det.detect(next(iter(seq))).detections[0].label if seq.indices[0] == 0 else None
    assert seen == {"room_1": "left", "room_2": "right", "room_3": "shared"}
