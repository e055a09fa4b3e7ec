"""The detection-noise model: each kind at its rate on a hand-made sequence, ids permuted, the walker, files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tsm_kg.io.images import decode_ids
from tsm_kg.io.scannet import ScanNetSequence, ScanNetWriter, read_labels_tsv
from tsm_kg.model.frame import intrinsics
from tsm_kg.sim.noise import CONFUSABLE, NOISE_KINDS, DetectionNoise, add_detection_noise

K = intrinsics(60.0, 60.0, 39.5, 29.5)
NAMES = {1: "wall", 2: "floor", 3: "ceiling", 4: "chair", 5: "table"}


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """40 frames of 80x60: a wall, a floor, two chairs and a table, exact masks."""
    root = tmp_path_factory.mktemp("clean")
    labels = np.ones((60, 80), np.uint16)
    labels[40:] = 2
    inst = np.where(labels == 1, 9, 10).astype(np.uint16)
    for k, (x0, lab) in enumerate(((5, 4), (30, 4), (55, 5)), start=1):
        labels[20:50, x0 : x0 + 18] = lab
        inst[20:50, x0 : x0 + 18] = k
    with ScanNetWriter(root, K, K, label_names=NAMES) as w:
        for i in range(40):
            w.write(i, np.full((60, 80, 3), 100, np.uint8), np.full((60, 80), 3.0), np.eye(4), labels=labels,
                    instances=inst, timestamp=i / 30)  # fmt: skip
    return root


def _ids(folder, sub, i):
    return decode_ids((folder / sub / f"{i}.png").read_bytes())


def test_no_noise_copies_the_masks_exactly(clean, tmp_path):
    rec = add_detection_noise(clean, tmp_path / "copy", DetectionNoise.none())
    assert rec["struck"] == {} and rec["active"] == []
    for i in (0, 17, 39):
        assert np.array_equal(_ids(tmp_path / "copy", "label-filt", i), _ids(clean, "label-filt", i))
        assert np.array_equal(_ids(tmp_path / "copy", "instance-filt", i), _ids(clean, "instance-filt", i))
    assert len(list(ScanNetSequence(tmp_path / "copy"))) == 40  # a valid ScanNet folder


def test_missed_objects_at_their_rate(clean, tmp_path):
    rec = add_detection_noise(clean, tmp_path / "n", DetectionNoise.only("missed"), seed=1)
    # 3 pieces x 40 frames: 15% of 120 is 18 expected; the draws are seeded
    assert 8 <= rec["struck"]["missed"] <= 30 and set(rec["struck"]) == {"missed"}
    gone = sum(int(not (_ids(tmp_path / "n", "label-filt", i) >= 4).any(axis=0)[5:23].any()) for i in range(40))
    assert gone > 0  # the first chair vanished in some frames
    structure = [(_ids(tmp_path / "n", "label-filt", i) <= 2).sum() for i in range(40)]
    assert min(structure) >= (_ids(clean, "label-filt", 0) <= 2).sum()  # walls and floor are never touched


def test_relabels_go_to_confusable_classes_and_labels_tsv_names_them(clean, tmp_path):
    rec = add_detection_noise(clean, tmp_path / "n", DetectionNoise.only("relabel"), seed=2)
    names = read_labels_tsv(tmp_path / "n" / "labels.tsv")
    assert {"armchair", "stool", "desk", "coffee_table", "person", "dog"} <= set(names.values())
    seen = set()
    for i in range(40):
        lab, inst = _ids(tmp_path / "n", "label-filt", i), _ids(tmp_path / "n", "instance-filt", i)
        for k, true in ((1, "chair"), (2, "chair"), (3, "table")):
            got = names[int(np.bincount(lab[inst == k]).argmax())]
            assert got == true or got in CONFUSABLE[true]
            seen.add(got)
    assert rec["struck"]["relabel"] > 0 and seen - {"chair", "table"}


def test_split_gives_a_second_id_to_half_a_mask_and_permute_renames_every_id(clean, tmp_path):
    add_detection_noise(clean, tmp_path / "s", DetectionNoise(0.0, 0.0, 0.0, 1.0, (0, 0), False, False), seed=3)
    inst = _ids(tmp_path / "s", "instance-filt", 0)
    assert len(np.unique(inst[20:50, 5:23])) == 2  # the chair in two halves
    add_detection_noise(clean, tmp_path / "p", DetectionNoise.only("permute"), seed=3)
    a, b = _ids(tmp_path / "p", "instance-filt", 0), _ids(tmp_path / "p", "instance-filt", 1)
    assert np.array_equal(a > 0, _ids(clean, "instance-filt", 0) > 0)  # the same pixels
    assert set(np.unique(a)) != set(np.unique(b))  # but other ids in every frame


def test_spurious_blobs_and_the_walker(clean, tmp_path):
    rec = add_detection_noise(clean, tmp_path / "w", DetectionNoise(0, 0, 0, 0, (2, 4), False, True), seed=4)
    assert 80 <= rec["struck"]["spurious"] <= 160  # 2-4 a frame over 40 frames
    names = read_labels_tsv(tmp_path / "w" / "labels.tsv")
    person = next(k for k, v in names.items() if v == "person")
    a, b = rec["walker"]["frames"]
    assert 0 < a < b < 40 and 1.5 <= rec["walker"]["depth"] <= 2.5
    shown = [int((_ids(tmp_path / "w", "label-filt", i) == person).sum()) for i in range(40)]
    assert all(n == 0 for i, n in enumerate(shown) if not a <= i <= b) and max(shown) > 50
    # the person stands in front of the wall: the depth there is hers
    frame = next(f for f in ScanNetSequence(tmp_path / "w") if f.index == (a + b) // 2)
    assert np.isclose(frame.depth, rec["walker"]["depth"], atol=0.002).sum() > 50
    assert json.loads((tmp_path / "w" / "noise.json").read_text())["struck"] == rec["struck"]


def test_noise_models_one_kind_at_a_time():
    assert [DetectionNoise.only(k).active() for k in NOISE_KINDS] == [(k,) for k in NOISE_KINDS]
    assert DetectionNoise().active() == NOISE_KINDS
    with pytest.raises(ValueError, match="noise kind must be one of"):
        DetectionNoise.only("fog")
    with pytest.raises(ValueError, match="must not exceed 1"):
        DetectionNoise(missed=0.6, relabel=0.6)
