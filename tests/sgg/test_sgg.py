"""F-Net (tsm_kg.sgg): VG parsing, evaluator, checkpoints, resume, training beats the frequency baseline, backend."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from tsm_kg.errors import ConfigError, ModelError
from tsm_kg.sgg.data import VGFormatError, Vocabulary, load_visual_genome, make_synthetic_vg, normalize_name
from tsm_kg.sgg.evaluate import FrequencyBaseline, GroundTruth, evaluate_predictions
from tsm_kg.sgg.model import FNet, FNetConfig, cluster_subgraphs, load_checkpoint, roi_align, save_checkpoint
from tsm_kg.sgg.predict import Prediction, predict
from tsm_kg.sgg.train import evaluate_frequency, evaluate_model, train

TINY = dict(channels=(8, 16), obj_dim=32, sub_dim=16, sub_pool=4, sri_channels=4)
VOCAB = {"objects": ["box", "ball", "cone", "plate"], "predicates": ["on", "under", "near"]}


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    root = tmp_path_factory.mktemp("vg")
    return make_synthetic_vg(root / "train", 120, seed=0), make_synthetic_vg(root / "test", 30, seed=1)


@pytest.fixture(scope="module")
def trained(synth, tmp_path_factory):
    torch.set_num_threads(1)
    ck = tmp_path_factory.mktemp("ck") / "fnet.pt"
    anns = load_visual_genome(synth[0])
    cfg = FNetConfig.tiny(4, 3, **TINY)
    result = train(synth[0], ck, steps=200, batch=2, lr=5e-3, config=cfg, progress=False, annotations=anns)
    return ck, result


# --------------------------------------------------------------------------- VG parsing


def _write_vg(folder, image_data, objects, relationships, image=True):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "image_data.json").write_text(json.dumps(image_data))
    (folder / "objects.json").write_text(json.dumps(objects))
    (folder / "relationships.json").write_text(json.dumps(relationships))
    if image:
        (folder / "VG_100K").mkdir(exist_ok=True)
        (folder / "VG_100K" / "7.jpg").write_bytes(b"not read here")


def test_vg_public_format_quirks(tmp_path):
    image_data = [{"id": 7, "url": "https://x/VG_100K/7.jpg", "width": 100, "height": 80}]
    objects = [{"image_id": 7, "objects": [
        {"object_id": 1, "x": 0, "y": 0, "w": 10, "h": 20, "names": ["Shirts", "top"], "synsets": ["shirt.n.01"]},
        {"id": 2, "x": 5, "y": 5, "w": 30, "h": 30, "name": "the man"},  # v1.0 style: id + name, no synsets
        {"object_id": 3, "x": 1, "y": 1, "w": 2, "h": 2, "names": ["spaceship"]},  # not in VG150: dropped
    ]}]  # fmt: skip
    rels = [{"image_id": 7, "relationships": [
        {"relationship_id": 1, "predicate": "WEARING", "synsets": ["wear.v.01"],
         "subject": {"object_id": 2, "x": 5, "y": 5, "w": 30, "h": 30, "name": "man"},
         "object": {"object_id": 1, "x": 0, "y": 0, "w": 10, "h": 20, "names": ["shirt"]}},
        {"relationship_id": 2, "predicate": "wearing", "subject": {"object_id": 2, "x": 5, "y": 5, "w": 30, "h": 30,
         "name": "man"}, "object": {"object_id": 1, "x": 0, "y": 0, "w": 10, "h": 20, "name": "shirt"}},  # duplicate
        {"relationship_id": 3, "predicate": "On Top Of",  # object 9 is missing from objects.json: its own box
         "subject": {"object_id": 9, "x": 50, "y": 40, "w": 5, "h": 6, "name": "hat"},
         "object": {"object_id": 2, "x": 5, "y": 5, "w": 30, "h": 30, "name": "man"}},
        {"relationship_id": 4, "predicate": "flies over", "subject": {"object_id": 1, "x": 0, "y": 0, "w": 10, "h": 20,
         "name": "shirt"}, "object": {"object_id": 2, "x": 5, "y": 5, "w": 30, "h": 30, "name": "man"}},
        {"relationship_id": 5, "predicate": "on", "subject": {"object_id": 3, "x": 1, "y": 1, "w": 2, "h": 2,
         "name": "spaceship"}, "object": {"object_id": 2, "x": 5, "y": 5, "w": 30, "h": 30, "name": "man"}},
    ]}]  # fmt: skip
    _write_vg(tmp_path, image_data, objects, rels)
    (ann,) = load_visual_genome(tmp_path)
    v = Vocabulary.vg150()
    assert ann.image_id == 7 and ann.path == tmp_path / "VG_100K" / "7.jpg"
    assert [v.objects[c - 1] for c in ann.labels] == ["shirt", "man", "hat"]
    assert ann.boxes.tolist() == [[0, 0, 10, 20], [5, 5, 35, 35], [50, 40, 55, 46]]
    named = [(int(s), v.predicates[p - 1], int(o)) for s, p, o in ann.relations]
    assert named == [(1, "wearing", 0), (2, "on", 1)]


def test_vg_errors(tmp_path):
    with pytest.raises(VGFormatError, match="image_data.json does not exist"):
        load_visual_genome(tmp_path)
    _write_vg(tmp_path, {"not": "a list"}, [], [])
    with pytest.raises(VGFormatError, match="image_data.json must hold a JSON list"):
        load_visual_genome(tmp_path)
    _write_vg(tmp_path, [{"url": "x"}], [], [])
    with pytest.raises(VGFormatError, match="without an integer 'image_id'"):
        load_visual_genome(tmp_path)
    _write_vg(tmp_path, [{"image_id": 8}], [{"image_id": 8, "objects": [{"object_id": 1, "x": 0, "names": ["man"]}]}], [])
    with pytest.raises(VGFormatError, match="objects.json image 8: object without numeric x, y, w, h"):
        load_visual_genome(tmp_path)
    _write_vg(tmp_path, [{"image_id": 8}], [{"image_id": 8, "objects": [
        {"object_id": 1, "x": 0, "y": 0, "w": 3, "h": 3, "names": ["man"]}]}], [], image=False)  # fmt: skip
    with pytest.raises(VGFormatError, match="image 8 of .* has no file"):
        load_visual_genome(tmp_path)
    (tmp_path / "image_data.json").write_text("{broken")
    with pytest.raises(VGFormatError, match="cannot be read as JSON"):
        load_visual_genome(tmp_path)


def test_normalisation_and_vocab_files():
    assert normalize_name(" A  Red Car! ") == "red car"
    v = Vocabulary.vg150()
    assert v.objects[:3] == ("airplane", "animal", "arm") and v.objects[-1] == "zebra"
    assert v.predicates[0] == "above" and v.predicates[-1] == "with" and "in front of" in v.predicates
    assert v.object_index("trees") == v.objects.index("tree") + 1
    assert v.predicate_index("next to") == v.predicates.index("near") + 1
    assert v.predicate_index("in front of") == v.predicates.index("in front of") + 1
    assert v.object_index("spaceship") is None


def test_synthetic_dataset(synth):
    anns = load_visual_genome(synth[0])
    assert len(anns) == 120 and Vocabulary.for_folder(synth[0]).objects == tuple(VOCAB["objects"])
    for a in anns[:20]:
        assert len(a.labels) == 4 and len(a.relations) == 2
        for s, p, o in a.relations:  # the predicate follows from the geometry
            sb, ob = a.boxes[s], a.boxes[o]
            if p == 1:
                assert sb[3] == ob[1]  # subject stands on the object
            elif p == 2:
                assert ob[3] == sb[1]
            else:
                assert sb[3] == ob[3] and (sb[2] < ob[0] or ob[2] < sb[0])


# --------------------------------------------------------------------------- model pieces


def test_roi_align_and_clustering_exact():
    f = torch.arange(16.0).reshape(1, 1, 4, 4)
    # half-cell bins of a 2x2 region at cell centres read the cells themselves
    out = roi_align(f, torch.tensor([[1.0, 1, 3, 3]]), 2, 1.0, 1)
    assert out.flatten().tolist() == [5.0, 6.0, 9.0, 10.0]
    u = torch.tensor([[0.0, 0, 10, 10], [0, 0, 10, 10], [30, 30, 40, 40], [0, 0, 9, 10]])
    assign, regions = cluster_subgraphs(u, torch.tensor([0.1, 0.9, 0.5, 0.2]), 0.8)
    assert assign.tolist() == [0, 0, 1, 0] and regions.tolist()[1] == [30, 30, 40, 40]


def test_smp_attention_respects_membership():
    torch.manual_seed(0)
    m = FNet(FNetConfig.tiny(2, 2, **TINY))
    o, S = torch.randn(3, 32), torch.randn(2, 16, 4, 4)
    member = torch.tensor([[True, False], [True, False], [False, True]])
    o2, S2 = m.smp(0, o, S, member)
    # object 2 only hears subgraph 1: changing subgraph 0 leaves it alone
    S_b = S.clone()
    S_b[0] += 5.0
    o3, S3 = m.smp(0, o, S_b, member)
    assert torch.allclose(o3[2], o2[2]) and not torch.allclose(o3[0], o2[0])
    # subgraph 1 only hears object 2
    o_b = o.clone()
    o_b[0] += 3.0
    _, S4 = m.smp(0, o_b, S, member)
    assert torch.allclose(S4[1], S2[1]) and not torch.allclose(S4[0], S2[0])


def test_config_round_trip_and_errors():
    cfg = FNetConfig.full()
    assert FNetConfig.from_dict(cfg.as_dict()) == cfg and cfg.num_objects == 150 and cfg.smp_iterations == 2
    with pytest.raises(ModelError, match="unknown keys"):
        FNetConfig.from_dict({**cfg.as_dict(), "wings": 2})
    with pytest.raises(ModelError, match="at least one object"):
        FNetConfig.tiny(0, 3)


def test_checkpoint_round_trip_and_errors(tmp_path):
    torch.manual_seed(1)
    m = FNet(FNetConfig.tiny(4, 3, **TINY))
    path = tmp_path / "m.pt"
    save_checkpoint(path, m, VOCAB)
    m2, vocab, state = load_checkpoint(path)
    assert vocab == VOCAB and state is None and m2.config == m.config
    img = (np.random.default_rng(0).random((64, 64, 3)) * 255).astype(np.uint8)
    boxes = np.array([[2, 2, 20, 20], [30, 30, 60, 50]], float)
    a = predict(m, img, "sgcls", boxes)
    b = predict(m2, img, "sgcls", boxes)
    assert np.allclose(a.predicate_scores, b.predicate_scores) and np.array_equal(a.labels, b.labels)
    with pytest.raises(ModelError, match="does not fit a model"):
        save_checkpoint(tmp_path / "x.pt", m, {"objects": ["a"], "predicates": ["b"]})
    with pytest.raises(ModelError, match=r"checkpoint .*nope.pt does not exist"):
        load_checkpoint(tmp_path / "nope.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ModelError, match=r"junk.pt cannot be read as a torch file"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(ModelError, match=r"other.pt is not a 'tsm-kg-fnet' file"):
        load_checkpoint(tmp_path / "other.pt")
    doc = torch.load(path, weights_only=True)
    doc["config"]["obj_dim"] = 8
    torch.save(doc, tmp_path / "bad.pt")
    with pytest.raises(ModelError, match=r"bad.pt does not fit its config"):
        load_checkpoint(tmp_path / "bad.pt")
    with pytest.raises(ConfigError, match="needs the ground-truth boxes"):
        predict(m, img, "predcls")
    with pytest.raises(ConfigError, match="unknown protocol 'sggen'"):
        predict(m, img, "sggen")


def test_resume_gives_the_same_state(synth, tmp_path):
    torch.set_num_threads(1)
    anns = load_visual_genome(synth[0])[:10]
    cfg = FNetConfig.tiny(4, 3, **TINY)
    kw = dict(batch=1, config=cfg, progress=False, annotations=anns)
    train(synth[0], tmp_path / "a.pt", steps=6, **kw)
    train(synth[0], tmp_path / "b.pt", steps=3, **kw)
    _, _, half = load_checkpoint(tmp_path / "b.pt")
    assert half["step"] == 3
    assert train(synth[0], tmp_path / "b.pt", steps=6, resume=True, **kw)["step"] == 6
    a, b = torch.load(tmp_path / "a.pt", weights_only=True), torch.load(tmp_path / "b.pt", weights_only=True)
    assert a["train"]["step"] == b["train"]["step"] == 6
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], b["state_dict"][k]), k
    save_checkpoint(tmp_path / "c.pt", FNet(cfg), VOCAB)
    with pytest.raises(ModelError, match="no training state"):
        train(synth[0], tmp_path / "c.pt", steps=6, resume=True, **kw)


# --------------------------------------------------------------------------- evaluator


def _gt():
    boxes = np.array([[0, 0, 10, 10], [20, 0, 30, 10], [40, 0, 50, 10]], float)
    return GroundTruth(boxes, np.array([1, 2, 1]), np.array([[0, 1, 1], [2, 2, 1], [0, 1, 2]]))


def test_evaluator_exact_on_hand_made_predictions():
    gt = _gt()
    pairs = np.array([[0, 1], [2, 1], [0, 2]])
    # pair 0: predicate 1 best (right); pair 1: predicate 1 best (wrong, 2 is second); pair 2: right but low
    ps = np.array([[0.0, 0.9, 0.1], [0.0, 0.6, 0.4], [0.0, 0.2, 0.1]])
    pred = Prediction(gt.boxes, gt.labels, np.ones(3), np.zeros((3, 3)), pairs, ps)
    r = evaluate_predictions([pred], [gt], "predcls", ks=(1, 2, 3, 4), num_predicates=2)
    assert [r[f"R@{k}"].value for k in (1, 2, 3)] == pytest.approx([1 / 3, 1 / 3, 2 / 3])
    # without constraint the ranking is 0.9 (hit), 0.6, 0.4 (hit), 0.2 (hit)
    assert [r[f"ngR@{k}"].value for k in (1, 2, 3, 4)] == pytest.approx([1 / 3, 1 / 3, 2 / 3, 1.0])
    # mean recall at 3 with constraint: predicate 1 recalled 2 of 2, predicate 2 0 of 1
    # without: predicate 1 recalled 1 of 2 (the third triplet ranks 4th), predicate 2 1 of 1
    assert r["mR@3"].value == pytest.approx(0.5) and r["ngmR@3"].value == pytest.approx(0.75)
    assert str(r["ngR@3"]) == "PredCls R@3 (no graph constraint) = 0.6667 on 1 images"


def test_evaluator_boxes_labels_and_object_scores():
    gt = _gt()
    shifted = gt.boxes + np.array([6.0, 0, 6, 0])  # IoU 4/16 = 0.25 with the truth: no match
    pairs = np.array([[0, 1]])
    ps = np.array([[0.0, 1.0, 0.0]])
    far = Prediction(shifted, gt.labels, np.ones(3), np.zeros((3, 3)), pairs, ps)
    wrong_label = Prediction(gt.boxes, np.array([2, 2, 1]), np.ones(3), np.zeros((3, 3)), pairs, ps)
    near = Prediction(gt.boxes + 1.0, gt.labels, np.ones(3), np.zeros((3, 3)), pairs, ps)  # IoU 81/119 > 0.5
    r = evaluate_predictions([far, wrong_label, near], [gt, gt, gt], "sgdet", ks=(50,), num_predicates=2)
    assert r["R@50"].value == pytest.approx((0 + 0 + 1 / 3) / 3) and r["R@50"].protocol == "sgdet"
    # object scores multiply into the triplet score and so change the ranking
    pairs2 = np.array([[0, 1], [0, 2]])
    ps2 = np.array([[0.0, 0.0, 0.5], [0.0, 0.6, 0.0]])  # (0, 1) wrong at 0.5 x 0.9, (0, 2) right at 0.6 x 0.5
    p = Prediction(gt.boxes, gt.labels, np.array([1.0, 0.9, 0.5]), np.zeros((3, 3)), pairs2, ps2)
    r = evaluate_predictions([p], [gt], "sgcls", ks=(1, 2))
    assert r["R@1"].value == 0.0 and r["R@2"].value == pytest.approx(1 / 3)
    with pytest.raises(ValueError, match="unknown protocol 'sggen'"):
        evaluate_predictions([p], [gt], "sggen")


def test_frequency_baseline_counts():
    fb = FrequencyBaseline(2, 2).fit([(np.array([1, 2]), np.array([[0, 1, 1], [0, 2, 1]])),
                                      (np.array([1, 2]), np.array([[0, 2, 1]]))])  # fmt: skip
    s = fb.scores(np.array([1, 2]), np.array([[0, 1], [1, 0]]))
    assert s.tolist() == [[0.0, 1 / 3, 2 / 3], [0.0, 0.5, 0.5]]  # pair (2, 1) unseen: uniform


# --------------------------------------------------------------------------- training


def test_training_beats_the_frequency_baseline(trained, synth):
    ck, result = trained
    assert result["step"] == 200 and result["images"] == 120
    model, vocab, state = load_checkpoint(ck)
    assert vocab == VOCAB and state["step"] == 200
    train_anns, test_anns = load_visual_genome(synth[0]), load_visual_genome(synth[1])
    fnet = evaluate_model(model, test_anns, "predcls", ks=(5, 50))
    freq = evaluate_frequency(train_anns, test_anns, 4, 3, ks=(5, 50))
    print("\n".join(str(r) for r in [*fnet.values(), *freq.values()]))
    # the synthetic predicates follow from geometry, not from class pairs: the prior sits near chance
    assert freq["R@50"].value < 0.45
    assert fnet["R@50"].value >= freq["R@50"].value + 0.12
    assert fnet["R@5"].value >= freq["R@5"].value + 0.25
    sgcls = evaluate_model(model, test_anns, "sgcls", ks=(50,))
    assert sgcls["R@50"].protocol == "sgcls" and sgcls["R@50"].value >= freq["R@50"].value + 0.1


# --------------------------------------------------------------------------- the fnet backend


def test_fnet_backend_and_room_graph(trained, synth, tmp_path):
    from types import SimpleNamespace

    from tsm_kg.perception.detectors.base import get_detector
    from tsm_kg.model.frame import Frame, intrinsics
    from tsm_kg.perception.pipeline import PerceptionParams, build_room_graph
    from tsm_kg.sgg.data import load_image

    ck, _ = trained
    det = get_detector("fnet", weights=ck, relation_threshold=0.0)
    img = load_image(synth[1] / "images" / "1.png")
    K = intrinsics(60.0, 60.0, 32.0, 32.0)
    frames = [Frame(i, i / 10, img, np.full((64, 64), 2.0, np.float32), np.eye(4), K, K) for i in range(3)]
    out = det.detect(frames[0])
    assert out.frame_index == 0 and out.detections and out.relations
    for d in out.detections:
        assert d.label in VOCAB["objects"] and len(d.labels) == 4
        assert [s for _, s in d.labels] == sorted((s for _, s in d.labels), reverse=True)
    assert {p for _, p, _, _ in out.relations} <= set(VOCAB["predicates"])
    # renamed classes through a vocabulary file; wrong sizes are refused
    names = tmp_path / "names.txt"
    names.write_text("crate\nsphere\npyramid\ntray\n")
    renamed = get_detector("fnet", weights=ck, vocabulary=names).detect(frames[0])
    assert {d.label for d in renamed.detections} <= {"crate", "sphere", "pyramid", "tray"}
    names.write_text("crate\n")
    with pytest.raises(ModelError, match="names 1 objects / 3 predicates but the checkpoint"):
        get_detector("fnet", weights=ck, vocabulary=names)
    with pytest.raises(ModelError, match="does not exist"):
        get_detector("fnet", weights=tmp_path / "missing.pt")
    # the same picture from three camera positions a few centimetres apart: every frame an anchor, so each
    # object is seen three times and has the support a node needs
    seq = [Frame(f.index, f.timestamp, f.color, f.depth, np.array([[1, 0, 0, 0.03 * f.index], [0, 1, 0, 0], [0, 0, 1, 0],
                                                                   [0, 0, 0, 1.0]]), K, K) for f in frames]  # fmt: skip
    params = PerceptionParams(use_abir=False, min_observations=1, unknown_pairs="keep", anchor_threshold=1.0)
    result = build_room_graph(seq, params, det, progress=False, word_similarity=lambda a, b: float(a == b))
    assert result.report.detections_kept > 0 and result.graph.objects
    assert {o.label for o in result.graph.objects} <= set(VOCAB["objects"])


# --------------------------------------------------------------------------- command line


def test_cli_evaluate_predict_and_errors(trained, synth, tmp_path, capsys):
    from tsm_kg.cli import main

    ck, _ = trained
    assert main(["sgg", "evaluate", str(ck), str(synth[1]), "--protocol", "predcls", "--baseline", str(synth[0]),
                 "--quiet"]) == 0  # fmt: skip
    out = capsys.readouterr().out.splitlines()
    assert "model: PredCls R@50 (graph constraint) = " in "\n".join(out)
    assert any(ln.startswith("frequency: PredCls R@100 (no graph constraint) = 1.0000 on 30 images") for ln in out)
    assert main(["sgg", "predict", str(ck), str(synth[1] / "images" / "2.png"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["objects"] and {o["label"] for o in doc["objects"]} <= set(VOCAB["objects"])
    assert all(r["predicate"] in VOCAB["predicates"] for r in doc["relations"])
    assert main(["sgg", "evaluate", str(tmp_path / "none.pt"), str(synth[1])]) == 2
    assert "none.pt does not exist" in capsys.readouterr().err
    assert main(["sgg", "predict", str(ck), str(tmp_path / "none.png")]) == 2
    assert "none.png cannot be read" in capsys.readouterr().err
