"""Local graph (eqs. 20-21), same-node detection (eqs. 22-28) and the per-room pipeline on exact synthetic frames.

The frames come from a small exact ray caster written here: a floor (z = 0)
and axis-aligned boxes, each with a label, an instance id and a colour with
seeded texture, seen by a pinhole camera. Depth is exact (noise-free).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest

from tsm_kg.errors import ConfigError
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.detectors.base import get_detector
from tsm_kg.model.frame import Frame, intrinsics
from tsm_kg.perception.global_graph import (
    GlobalSceneGraph,
    WordVectorSimilarity,
    color_similarity,
    label_similarity,
    position_similarity,
)
from tsm_kg.perception.local_graph import build_local_graph, centre_cell, hsv_histogram
from tsm_kg.perception.pipeline import PerceptionParams, build_room_graph

WORDS = {("chair", "table"): 0.45, ("cup", "table"): 0.35, ("chair", "cup"): 0.3}


def cheap_words(a: str, b: str) -> float:
    """A stand-in for the sentence model: fixed similarities of the few labels used here."""
    if a == b:
        return 1.0
    return WORDS.get((a, b), WORDS.get((b, a), 0.1))


# --------------------------------------------------------------------------- the exact caster


@dataclass(frozen=True)
class Box:
    label_id: int
    instance: int
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    rgb: tuple[int, int, int]


LABELS = {1: "chair", 2: "table", 3: "cup", 4: "floor"}


def look_at(eye, target) -> np.ndarray:
    """Camera-to-world pose of an OpenCV camera at ``eye`` looking at ``target`` (world z up)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    f = target - eye
    f /= np.linalg.norm(f)
    right = np.cross(f, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(f, right)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = right, down, f, eye
    return T


def render(boxes, cam2world, K, size=(160, 120), index=0, seed=0) -> Frame:
    """Exact colour, depth, labels and instances of ``boxes`` on a floor (label 4, instance 99)."""
    W, H = size
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    rays_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1).reshape(-1, 3)
    R, o = cam2world[:3, :3], cam2world[:3, 3]
    d = rays_cam @ R.T  # camera z = 1, so the ray parameter t is the z-depth
    best = np.full(len(d), np.inf)
    label = np.zeros(len(d), np.uint16)
    inst = np.zeros(len(d), np.uint16)
    rgb = np.zeros((len(d), 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(d[:, 2] < 0, -o[2] / d[:, 2], np.inf)
        hit = t_floor < best
        best[hit], label[hit], inst[hit] = t_floor[hit], 4, 99
        rgb[hit] = (120, 110, 100)
        for b in boxes:
            lo, hi = np.asarray(b.lo), np.asarray(b.hi)
            t1, t2 = (lo - o) / d, (hi - o) / d
            tmin = np.nanmax(np.minimum(t1, t2), axis=1)
            tmax = np.nanmin(np.maximum(t1, t2), axis=1)
            hit = (tmax >= tmin) & (tmin > 1e-6) & (tmin < best)
            best[hit], label[hit], inst[hit] = tmin[hit], b.label_id, b.instance
            rgb[hit] = b.rgb
    depth = np.where(np.isfinite(best), best, 0.0).reshape(H, W).astype(np.float32)
    rng = np.random.default_rng(seed + index)
    color = np.clip(rgb.reshape(H, W, 3) + rng.normal(0, 12, (H, W, 3)), 0, 255).astype(np.uint8)
    return Frame(index, index / 30, color, depth, cam2world, K, K, label.reshape(H, W), inst.reshape(H, W))


K160 = intrinsics(120.0, 120.0, 79.5, 59.5)
CHAIR = Box(1, 1, (1.8, -0.25, 0.0), (2.3, 0.25, 0.9), (200, 40, 40))
CHAIR_B = Box(1, 2, (1.8, 1.75, 0.0), (2.3, 2.25, 0.9), (200, 40, 40))  # the same chair, 2 m to the left


# --------------------------------------------------------------------------- local graph


def test_centre_cell_of_5x5_split():
    # 50 x 25 box at (10, 20): cells 10 x 5 px, the centre one is columns 30-39, rows 30-34
    assert centre_cell((10, 20, 60, 45), (200, 200)) == (30, 30, 40, 35)


def test_eq20_position_exact_on_a_plane():
    # A wall 2 m in front of the camera: every pixel has depth 2.0.
    K = intrinsics(100.0, 100.0, 49.5, 39.5)
    T = np.eye(4)
    T[:3, 3] = (1.0, 2.0, 3.0)
    frame = Frame(0, 0.0, np.full((80, 100, 3), 128, np.uint8), np.full((80, 100), 2.0, np.float32), T, K, K)
    det = Detection((20, 10, 70, 60), (("picture", 0.9),))
    graph, rejected = build_local_graph(frame, FrameDetections(0, (det,)))
    obj = graph.objects[0]
    # centre cell: columns 40-49, rows 30-39 (100 points); x = (u - 49.5) * 2 / 100
    us, vs = np.arange(40, 50), np.arange(30, 40)
    assert obj.points == 100 and not rejected
    assert obj.mean == pytest.approx([1.0 + (us.mean() - 49.5) * 0.02, 2.0 + (vs.mean() - 39.5) * 0.02, 3.0 + 2.0])
    assert obj.var == pytest.approx([np.var(us * 0.02), np.var(vs * 0.02), 0.0], abs=1e-12)
    assert obj.temp_id == 0 and obj.labels == (("picture", 0.9),)
    # eq. 21: one bin per pixel; grey 128 is hue 0, saturation 0, value 128 -> bin (0, 0, 4)
    assert obj.hist.sum() == 50 * 50 and obj.hist[4] == 2500
    assert obj.thumbnail.shape == (50, 50, 3)


def test_eq20_with_depth_at_another_resolution_and_a_pose():
    # colour 200x160, depth 100x80 of the same camera; pose moves the camera 1 m up
    Kc = intrinsics(200.0, 200.0, 99.5, 79.5)
    Kd = intrinsics(100.0, 100.0, 49.5, 39.5)
    T = np.eye(4)
    T[2, 3] = 1.0
    frame = Frame(0, 0.0, np.zeros((160, 200, 3), np.uint8), np.full((80, 100), 3.0, np.float32), T, Kc, Kd)
    det = Detection((95, 75, 105, 85), (("x", 1.0),))
    obj = build_local_graph(frame, FrameDetections(0, (det,)))[0].objects[0]
    # centre cell: columns 99-100, rows 79-80 -> x, y = (u - 99.5) * 3 / 200, mean 0
    assert obj.points == 4 and obj.mean == pytest.approx([0.0, 0.0, 4.0])


def test_extent_ignores_background_depth_at_mask_edges():
    # colour 40x40, depth 20x20: a square at 1 m (depth pixels 5-14) before a wall at 3 m. The colour mask
    # is one pixel wider than the square on each side, as a mask at twice the depth's resolution can be.
    Kc, Kd = intrinsics(40.0, 40.0, 19.5, 19.5), intrinsics(20.0, 20.0, 9.5, 9.5)
    depth = np.full((20, 20), 3.0, np.float32)
    depth[5:15, 5:15] = 1.0
    mask = np.zeros((40, 40), bool)
    mask[9:31, 9:31] = True
    frame = Frame(0, 0.0, np.zeros((40, 40, 3), np.uint8), depth, np.eye(4), Kc, Kd)
    obj = build_local_graph(frame, FrameDetections(0, (Detection((9, 9, 31, 31), (("box", 1.0),), mask),)))[0].objects[0]
    assert obj.lo[2] == pytest.approx(1.0) and obj.hi[2] == pytest.approx(1.0)
    assert obj.mean[2] == pytest.approx(1.0)


def test_local_graph_without_depth_is_rejected_and_relations_reindexed():
    K = intrinsics(50.0, 50.0, 24.5, 24.5)
    depth = np.full((50, 50), 2.0, np.float32)
    depth[:, :20] = 0.0
    frame = Frame(0, 0.0, np.zeros((50, 50, 3), np.uint8), depth, np.eye(4), K, K)
    dets = FrameDetections(
        0, (Detection((0, 0, 15, 15), (("a", 1.0),)), Detection((25, 25, 45, 45), (("b", 1.0),)),
            Detection((30, 0, 45, 10), (("c", 1.0),))),
        ((1, "near", 2, 0.9), (0, "near", 1, 0.9)),
    )  # fmt: skip
    graph, rejected = build_local_graph(frame, dets)
    assert [o.label for o in graph.objects] == ["b", "c"] and dict(rejected) == {"no_depth": 1}
    assert graph.relations == [(0, "near", 1, 0.9)]


def test_thumbnail_longer_side_and_aspect():
    from tsm_kg.perception.local_graph import _thumbnail

    assert _thumbnail(np.zeros((100, 200, 3), np.uint8), 64).shape == (32, 64, 3)
    assert _thumbnail(np.zeros((500, 1000, 3), np.uint8), 64).shape == (32, 64, 3)
    small = np.ones((10, 20, 3), np.uint8)
    thumb = _thumbnail(small, 64)
    assert thumb.shape == (10, 20, 3) and thumb is not small
    flat = np.full((300, 90, 3), 77, np.uint8)
    assert (_thumbnail(flat, 30) == 77).all() and _thumbnail(flat, 30).shape == (30, 9, 3)


def test_hsv_histogram_sums_and_mask():
    img = np.zeros((4, 4, 3), np.uint8)
    img[:2] = (0, 0, 255)  # pure blue: hue 120 -> bin 5, s 255 -> 7, v 255 -> 7
    hist = hsv_histogram(img)
    assert hist.sum() == 16 and hist[(5 * 8 + 7) * 8 + 7] == 8 and hist[0] == 8
    mask = np.zeros((4, 4), bool)
    mask[0] = True
    assert hsv_histogram(img, mask).sum() == 4
    assert hsv_histogram(img, bins=4).shape == (64,)


# --------------------------------------------------------------------------- similarities


def test_label_similarity_eq22_23():
    # shared labels: |C_o & C_c| / min(|C_o|, |C_c|) * max score
    assert label_similarity([("a", 0.6), ("b", 0.3)], [("b", 0.8), ("a", 0.1)], cheap_words) == pytest.approx(0.8)
    assert label_similarity([("chair", 1.0)], [("chair", 1.0)], cheap_words) == 1.0
    # none shared: word similarity of the best labels times the score
    assert label_similarity([("chair", 0.5)], [("table", 0.9)], cheap_words) == pytest.approx(0.45 * 0.9)


def test_position_similarity_eq24_25():
    mu, sigma = np.array([0.0, 0.0, 0.0]), np.array([0.1, 0.2, 0.1])
    assert position_similarity(mu, sigma, np.array([0.05, -0.15, 0.0])) == 1.0
    # x off by 3 sigma: (1 - Phi(3)) / (1 - Phi(1)) = 0.0013499 / 0.1586553
    assert position_similarity(mu, sigma, np.array([0.3, 0.0, 0.0])) == pytest.approx(0.0085083, abs=1e-6)
    # both x and z off by 2 sigma: the product of the two ratios
    assert position_similarity(mu, sigma, np.array([0.2, 0.0, -0.2])) == pytest.approx(0.1433935**2, abs=1e-6)


def test_color_similarity_eq26_27():
    a = np.array([4.0, 0.0, 4.0])
    assert color_similarity(a, a) == 1.0
    assert color_similarity(a, np.array([0.0, 5.0, 0.0])) == 0.0
    # min(a, b) sums to 3; the smaller histogram holds 4 pixels
    assert color_similarity(a, np.array([1.0, 1.0, 2.0])) == pytest.approx(0.75)


def test_word_vector_similarity_caches_per_label():
    calls = []

    def encode(labels):
        calls.extend(labels)
        return np.array([[1.0, 0.0]]) if labels == ["sofa"] else np.array([[1.0, 1.0]])

    sim = WordVectorSimilarity(encode)
    assert sim("sofa", "couch") == pytest.approx(1 / math.sqrt(2))
    assert sim("couch", "sofa") == pytest.approx(1 / math.sqrt(2))
    assert sim("sofa", "sofa") == 1.0
    assert calls == ["sofa", "couch"]


def test_real_word_vectors(word_model):
    assert word_model("sofa", "couch") > word_model("sofa", "toilet")


@pytest.fixture(scope="session")
def word_model():
    pytest.importorskip("sentence_transformers")
    from tsm_kg.perception.global_graph import word_vector_similarity

    return word_vector_similarity()


# --------------------------------------------------------------------------- same-node detection on frames


def _orbit(n, centre=(2.05, 0.0, 0.45), radius=2.0, start=-0.5, stop=0.5, height=1.3, spread=None):
    """Poses on an arc around ``centre`` looking at it, from angle ``start`` to ``stop`` (rad, around pi)."""
    poses = []
    for a in np.linspace(start, stop, n):
        eye = (centre[0] - radius * math.cos(a), centre[1] - radius * math.sin(a), height)
        poses.append(look_at(eye, centre))
    return poses


def _local(frame, seq2out=None):
    dets = get_detector("scannet-labels", label_names=LABELS).detect(frame)
    dets = FrameDetections(frame.index, tuple(d for d in dets.detections if d.label != "floor"))
    return build_local_graph(frame, dets, seq2out=seq2out)[0]


def test_one_object_in_30_frames_is_one_node():
    g = GlobalSceneGraph(word_similarity=cheap_words)
    for i, T in enumerate(_orbit(30)):
        local = _local(render([CHAIR], T, K160, index=i))
        assert len(local.objects) == 1
        g.merge(local.objects)
    assert len(g) == 1
    node = next(iter(g.nodes.values()))
    assert node.observations == 30 and node.label == "chair"
    # the extent found from 30 views is the chair's box, and the Gaussian lies on its surface
    assert node.lo == pytest.approx(CHAIR.lo, abs=0.05) and node.hi == pytest.approx(CHAIR.hi, abs=0.05)
    assert np.all(node.mean >= np.array(CHAIR.lo) - 0.01) and np.all(node.mean <= np.array(CHAIR.hi) + 0.01)


def test_two_same_class_objects_2m_apart_stay_two():
    g = GlobalSceneGraph(word_similarity=cheap_words)
    for i, T in enumerate(_orbit(12, centre=(2.05, 1.0, 0.45), radius=3.5, start=-0.3, stop=0.3)):
        local = _local(render([CHAIR, CHAIR_B], T, K160, index=i))
        g.merge(local.objects)
    assert len(g) == 2
    assert sorted(tuple(n.instances) for n in g.nodes.values()) == [(1,), (2,)]


def test_same_node_threshold_orders_node_counts():
    frames = [render([CHAIR], T, K160, index=i) for i, T in enumerate(_orbit(10, start=-1.2, stop=1.2))]
    counts = []
    for threshold in (0.2, 0.5, 0.95):
        g = GlobalSceneGraph(threshold=threshold, word_similarity=cheap_words)
        for f in frames:
            g.merge(_local(f).objects)
        counts.append(len(g))
    assert counts[0] <= counts[1] < counts[2]


def test_merge_updates_labels_gaussian_histogram_points_thumbnail():
    def obj(temp, labels, mean, var, points, hist, thumb_value):
        m = np.asarray(mean, float)
        return SimpleNamespace(
            temp_id=temp, labels=labels, mean=m, var=np.asarray(var, float), points=points,
            hist=np.asarray(hist, float), thumbnail=np.full((2, 2, 3), thumb_value, np.uint8),
            lo=m - 0.3, hi=m + 0.3, instance=None, score=labels[0][1], label=labels[0][0], frame_index=0,
            box=(0.0, 0.0, 4.0, 4.0),
        )  # fmt: skip

    g = GlobalSceneGraph(word_similarity=cheap_words)
    g.merge([obj(0, (("chair", 0.6), ("sofa", 0.3)), [0, 0, 0], [0.01, 0.01, 0.01], 10, [4, 0], 1)])
    assert g.nodes[0].observations == 1
    mapping = g.merge([obj(5, (("sofa", 0.9), ("chair", 0.5)), [0.1, 0, 0], [0.01, 0.01, 0.01], 30, [0, 4], 2)])
    assert mapping == {5: 0}
    node = g.nodes[0]
    # label voting: each label's scores summed over the observations (sofa 0.3 + 0.9, chair 0.6 + 0.5), shown as
    # the mean score an observation gave it
    assert node.votes == pytest.approx({"sofa": 1.2, "chair": 1.1})
    assert node.top_labels(5) == [("sofa", pytest.approx(0.6)), ("chair", pytest.approx(0.55))]
    assert node.mean == pytest.approx([0.075, 0, 0])  # (10 * 0 + 30 * 0.1) / 40
    # pooled variance: (10 (0.01 + 0.075^2) + 30 (0.01 + 0.025^2)) / 40
    assert node.var[0] == pytest.approx(0.011875)
    assert node.points == 40 and node.hist.tolist() == [4, 4]
    assert int(node.thumbnail[0, 0, 0]) == 2  # the best label came with the new object
    g.merge([obj(1, (("chair", 0.7),), [0.1, 0, 0], [0.01, 0.01, 0.01], 10, [4, 4], 3)])
    assert int(g.nodes[0].thumbnail[0, 0, 0]) == 3  # chair 0.7 beats the node's best mean score (sofa 0.6): replaced
    assert g.nodes[0].label == "chair"  # the votes now say chair: 0.6 + 0.5 + 0.7 against sofa 0.3 + 0.9
    g.merge([obj(2, (("sofa", 0.5),), [0.1, 0, 0], [0.01, 0.01, 0.01], 10, [4, 4], 4)])
    assert int(g.nodes[0].thumbnail[0, 0, 0]) == 3  # 0.5 is below the best mean score (chair 0.6): kept


def _view(temp, lo, hi, label="bed"):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return SimpleNamespace(
        temp_id=temp, labels=((label, 1.0),), mean=(lo + hi) / 2, var=np.full(3, 0.01), points=100,
        hist=np.ones(4), thumbnail=np.zeros((1, 1, 3), np.uint8), lo=lo, hi=hi, instance=temp, score=1.0,
        label=label, frame_index=0, box=(10.0 * temp, 0.0, 10.0 * temp + 5, 5.0),
    )  # fmt: skip


def test_nodes_from_two_partial_views_join_when_a_view_links_them():
    g = GlobalSceneGraph(word_similarity=cheap_words)
    g.merge([_view(1, (0, 0, 0), (0.6, 2, 0.5))])  # the bed's left end
    g.merge([_view(2, (1.0, 0, 0), (1.6, 2, 0.5))])  # its right end: the extents do not meet
    assert len(g) == 2
    mapping = g.merge([_view(3, (0.3, 0, 0), (1.3, 2, 0.5))])  # a view of the middle meets both
    assert len(g) == 1 and mapping == {3: 0} and g.resolve(1) == 0
    node = g.nodes[0]
    assert node.observations == 3 and node.points == 300 and node.lo.tolist() == [0, 0, 0] and node.hi[0] == 1.6
    assert dict(node.instances) == {1: 1, 2: 1, 3: 1}
    g2 = GlobalSceneGraph(word_similarity=cheap_words, merge_nodes=False)
    for k, (lo, hi) in enumerate([((0, 0, 0), (0.6, 2, 0.5)), ((1.0, 0, 0), (1.6, 2, 0.5)), ((0.3, 0, 0), (1.3, 2, 0.5))]):
        g2.merge([_view(k, lo, hi)])
    assert len(g2) == 2


def test_two_objects_of_one_frame_never_end_in_one_node():
    g = GlobalSceneGraph(word_similarity=cheap_words)
    g.merge([_view(1, (0.0, 0, 0), (1.0, 1, 0.5))])  # an old node spanning both spots below
    # one frame shows two chairs-sized objects, each meeting the old node but not each other's gate
    g2 = g.merge([_view(2, (0.0, 0, 0), (0.4, 1, 0.5)), _view(3, (0.6, 0, 0), (1.0, 1, 0.5))])
    assert len(set(g2.values())) == 2


def test_one_node_takes_one_object_per_frame_and_a_split_piece_rejoins_it():
    g = GlobalSceneGraph(word_similarity=cheap_words)
    frame = render([CHAIR], _orbit(1)[0], K160)
    a = _local(frame).objects[0]
    g.merge([a])
    # one frame, the chair's mask cut in two: the halves' boxes abut, both lie inside the node
    x0, y0, x1, y1 = a.box
    mid = (x0 + x1) / 2
    left, right = _local(frame).objects[0], _local(frame).objects[0]
    left.box, right.box, right.temp_id = (x0, y0, mid, y1), (mid, y0, x1, y1), 1
    assert g.merge([left, right]) == {0: 0, 1: 0} and len(g) == 1
    assert g.nodes[0].observations == 2  # the piece adds no observation of its own
    # a second chair-sized object whose box does not touch the one that matched stays a node of its own
    twin = _local(frame).objects[0]
    other = _local(frame).objects[0]
    other.temp_id, other.box = 1, (x1 + 20, y0, x1 + 40, y1)
    assert sorted(g.merge([twin, other]).values()) == [0, 1]


def test_scene_objects_ids_and_min_observations():
    g = GlobalSceneGraph(word_similarity=cheap_words)
    for i, T in enumerate(_orbit(3)):
        g.merge(_local(render([CHAIR], T, K160, index=i)).objects)
    far = _local(render([CHAIR_B], look_at((0, 2, 1.3), (2.05, 2, 0.45)), K160)).objects
    g.merge(far)
    objects, ids = g.scene_objects("room_3")
    assert [o.id for o in objects] == ["room_3_obj_1", "room_3_obj_2"]
    assert objects[0].label == "chair" and objects[0].labels == (("chair", 1.0),) and objects[0].points > 0
    objects, ids = g.scene_objects("room_3", min_observations=2)
    assert [o.id for o in objects] == ["room_3_obj_1"] and ids == {0: "room_3_obj_1"}


# --------------------------------------------------------------------------- the pipeline


class Sequence(list):
    """An in-memory sequence: frames plus the attributes a reader has."""

    def __init__(self, frames, align=None):
        super().__init__(frames)
        self.align = align
        self.label_names = LABELS
        self.stats = SimpleNamespace(as_dict=lambda: {"seen": len(self) + 2, "frames": len(self), "no_pose": 2})


TABLE = Box(2, 3, (1.6, -0.6, 0.0), (2.5, 0.6, 0.75), (60, 140, 60))
CUP = Box(3, 4, (2.0, -0.05, 0.75), (2.1, 0.05, 0.87), (230, 230, 40))
CHAIR_C = Box(1, 5, (1.0, -0.25, 0.0), (1.5, 0.25, 0.9), (200, 40, 40))


def _room_frames(n=40):
    poses = _orbit(n, centre=(1.8, 0.0, 0.45), radius=2.4, start=-0.9, stop=0.9, height=1.6)
    return [render([TABLE, CUP, CHAIR_C], T, K160, index=i) for i, T in enumerate(poses)]


@pytest.fixture(scope="module")
def room_frames():
    return _room_frames()


def test_pipeline_room_graph_and_report(room_frames):
    align = np.eye(4)
    align[:3, 3] = (10.0, 0.0, 0.0)  # sequence frame -> map frame: 10 m along x
    result = build_room_graph(Sequence(room_frames, align), progress=False, room_id="room_1",
                              word_similarity=cheap_words)  # fmt: skip
    graph, report = result.graph, result.report.as_dict()
    labels = sorted(o.label for o in graph.objects)
    assert labels == ["chair", "cup", "table"]
    by_label = {o.label: o for o in graph.objects}
    assert by_label["table"].position[0] == pytest.approx(12.05, abs=0.5)  # map frame
    rels = {(graph.object(r.subject).label, r.predicate, graph.object(r.object).label) for r in graph.relations}
    assert ("cup", "on", "table") in rels and ("table", "under", "cup") in rels
    assert ("chair", "next_to", "table") in rels
    assert report["frame"] == "map" and report["frames"] == 42 and report["no_pose"] == 2
    assert report["keyframes"] + report["anchor_frames"] + report["garbage_frames"] + report["blurry"] == 40
    assert report["detections_rejected"]["ignored_label"] > 0  # the floor
    # the three pieces are detected in every processed frame: detections add up, nodes do not
    assert report["objects"] == 3 <= report["objects_before_merge"] < report["detections_kept"]
    assert report["unsupported"] == report["objects_before_merge"] - 3 - report["rivals_folded"]
    assert [o.id for o in graph.objects] == [f"room_1_obj_{n}" for n in (1, 2, 3)]
    assert set(result.ids.values()) == {o.id for o in graph.objects} and len(result.nodes) == 3
    again = build_room_graph(Sequence(room_frames, align), progress=False, room_id="room_1",
                             word_similarity=cheap_words)  # fmt: skip
    assert again.graph == graph  # deterministic


def test_pipeline_sequence_frame_without_align(room_frames):
    result = build_room_graph(Sequence(room_frames[:20]), progress=False, word_similarity=cheap_words)
    assert result.report.frame == "sequence"
    assert {o.label: o for o in result.graph.objects}["table"].position[0] == pytest.approx(2.05, abs=0.5)


class NoisyScores:
    """``scannet-labels`` with a score per instance (tests the object threshold)."""

    name = "noisy-scores"

    def __init__(self):
        self.inner = get_detector("scannet-labels", label_names=LABELS)
        self.scores = {3: 0.9, 4: 0.3, 5: 0.2}

    def detect(self, frame):
        out = self.inner.detect(frame)
        dets = tuple(
            Detection(d.box, ((d.label, self.scores.get(d.instance, 1.0)),), d.mask, d.instance) for d in out.detections
        )
        return FrameDetections(out.frame_index, dets)


class WithRelations:
    """``scannet-labels`` plus a relation head that always says cup-on-table, chair-on-table, cup-beside-chair."""

    name = "with-relations"

    def __init__(self):
        self.inner = get_detector("scannet-labels", label_names=LABELS)

    def detect(self, frame):
        out = self.inner.detect(frame)
        at = {d.label: i for i, d in enumerate(out.detections)}
        rels = []
        for s, p, o in (("cup", "on", "table"), ("chair", "on", "table"), ("cup", "beside", "chair")):
            if s in at and o in at:
                rels.append((at[s], p, at[o], 0.9))
        return FrameDetections(out.frame_index, out.detections, tuple(rels))


def test_pipeline_learned_relations_prior_and_votes(room_frames):
    result = build_room_graph(Sequence(room_frames), PerceptionParams(), WithRelations(), progress=False,
                              word_similarity=cheap_words)  # fmt: skip
    graph, report = result.graph, result.report.as_dict()
    rels = {(graph.object(r.subject).label, r.predicate, graph.object(r.object).label) for r in graph.relations}
    # the default prior knows chair-table without "on": Pr = 0 < 0.5, rejected in every frame
    assert ("chair", "on", "table") not in rels and report["relations_rejected"] > 0
    # cup-on-table: the prior keeps it, and it agrees with the geometric relation
    assert ("cup", "on", "table") in rels
    # cup-chair is a pair the prior does not know: kept with the detector's score ("unknown_pairs: keep")
    assert ("cup", "beside", "chair") in rels
    second = build_room_graph(Sequence(room_frames), PerceptionParams(unknown_pairs="reject"), WithRelations(),
                              progress=False, word_similarity=cheap_words)  # fmt: skip
    strict, rep2 = second.graph, second.report.as_dict()
    rels2 = {(strict.object(r.subject).label, r.predicate, strict.object(r.object).label) for r in strict.relations}
    assert ("cup", "beside", "chair") not in rels2 and rep2["relations_rejected"] > report["relations_rejected"]


def test_table2_sweep(room_frames):
    """Paper Table 2: same-node threshold up -> more nodes; object threshold up -> fewer detections; anchor
    threshold up -> more anchor frames."""
    seq = Sequence(room_frames)
    run = lambda **kw: build_room_graph(seq, PerceptionParams(**kw), NoisyScores(), progress=False,
                                        word_similarity=cheap_words).report  # fmt: skip
    # the support rule would drop the extra nodes a high threshold makes (each is seen once): count them before it
    created = [run(same_node_threshold=t).objects_before_merge for t in (0.2, 0.5, 0.8127)]
    assert created[0] <= created[1] < created[2]
    kept = [run(object_threshold=t).detections_kept for t in (0.15, 0.25, 0.35)]
    assert kept[0] > kept[1] > kept[2]
    anchors = [run(anchor_threshold=t).anchor_frames for t in (0.25, 0.68, 1.0)]
    assert anchors[0] < anchors[1] < anchors[2]


def test_params_from_mapping():
    p = PerceptionParams.from_mapping({"anchor_threshold": 0.5, "also_ignore": ["plant"], "use_abir": False,
                                       "top_k": 3, "prior": None})  # fmt: skip
    assert p.anchor_threshold == 0.5 and "plant" in p.ignore_set() and "floor" in p.ignore_set()
    assert PerceptionParams.from_mapping(None) == PerceptionParams()
    assert PerceptionParams.from_mapping({"prior": "p.json"}, "/cfg").prior == "/cfg/p.json"
    assert PerceptionParams.from_mapping({"prior": "/abs/p.json"}, "/cfg").prior == "/abs/p.json"
    assert PerceptionParams.from_mapping({"object_threshold": 1}).object_threshold == 1.0
    with pytest.raises(ConfigError, match="unknown perception parameter 'anchor_treshold'"):
        PerceptionParams.from_mapping({"anchor_treshold": 0.5})
    with pytest.raises(ConfigError, match="perception use_abir must be bool"):
        PerceptionParams.from_mapping({"use_abir": "yes"})
    with pytest.raises(ConfigError, match="perception ignore must be a list of class names"):
        PerceptionParams.from_mapping({"ignore": "floor"})
    with pytest.raises(ConfigError, match=r"same_node_threshold must lie in \[0, 1\]"):
        PerceptionParams.from_mapping({"same_node_threshold": 1.5})
    with pytest.raises(ConfigError, match="perception must be a mapping"):
        PerceptionParams.from_mapping([1, 2])
    with pytest.raises(ConfigError, match="unknown_pairs must be"):
        PerceptionParams(unknown_pairs="drop")


def test_reported_position_is_the_middle_of_the_seen_cells():
    # Two views of one 1 m long piece, each seeing one half (cells 0-9 and 10-19 along x, 5 cm each):
    # the Gaussian mean stays on what was seen, the reported position is the middle of the united cells.
    from tsm_kg.perception.local_graph import LocalObject, voxel_cells

    def view(x0, temp=0):
        xs = np.arange(x0, x0 + 0.5, 0.05) + 0.025
        pts = np.stack([xs, np.full_like(xs, 0.01), np.full_like(xs, 0.01)], axis=1)
        m = pts.mean(axis=0)
        return LocalObject(temp, (("bed", 1.0),), (0, 0, 1, 1), m, np.full(3, 0.04), 10, np.ones(8),
                           np.zeros((1, 1, 3), np.uint8), pts.min(axis=0), pts.max(axis=0), 0, None,
                           voxel_cells(pts))  # fmt: skip

    g = GlobalSceneGraph(word_similarity=cheap_words, merge_nodes=False)
    g.merge([view(0.0)])
    assert g.merge([view(0.5)]) == {0: 0}
    node = g.nodes[0]
    assert len(node.voxels) == 20
    (obj,), _ = g.scene_objects("r")
    # percentiles 2 and 98 of the 20 cell centres 0.025..0.975 are symmetric about 0.5
    assert obj.position == pytest.approx((0.5, 0.025, 0.025))
    assert tuple(node.mean) == pytest.approx((0.5, 0.01, 0.01))  # eq. 20's pooled mean: unchanged meaning
    again = g.merge([view(0.25)])  # cells already seen add nothing: the record stays bounded
    assert again == {0: 0} and len(g.nodes[0].voxels) == 20


# --------------------------------------------------------------------------- a noisy detector, rule by rule


class Noisy:
    """``scannet-labels`` with one of a real detector's habits (ids renamed every frame, a blob, confusion)."""

    name = "noisy"

    def __init__(self, habit, seed=0):
        self.inner = get_detector("scannet-labels", label_names=LABELS)
        self.habit = habit
        self.rng = np.random.default_rng(seed)
        self.calls = 0

    def detect(self, frame):
        out = self.inner.detect(frame)
        dets = list(out.detections)
        self.calls += 1
        if self.habit == "permute":
            dets = [Detection(d.box, d.labels, d.mask, int(self.rng.integers(1, 60000))) for d in dets]
        elif self.habit == "blob" and self.calls == 2:
            H, W = frame.color.shape[:2]
            mask = np.zeros((H, W), bool)
            mask[5:20, 5:25] = True  # a patch of floor and background, called a chair
            dets.append(Detection((5.0, 5.0, 25.0, 20.0), (("chair", 1.0),), mask, None))
        elif self.habit == "confuse" and self.calls % 10 in (3, 6, 9):  # 30% of the frames
            dets = [Detection(d.box, (("cup", 1.0),) if d.label == "table" else d.labels, d.mask, d.instance)
                    for d in dets]  # fmt: skip
        return FrameDetections(out.frame_index, tuple(dets))


def _labels(result):
    return sorted(o.label for o in result.graph.objects)


def test_instance_ids_renamed_every_frame_give_no_duplicates(room_frames):
    clean = build_room_graph(Sequence(room_frames), progress=False, word_similarity=cheap_words)
    renamed = build_room_graph(Sequence(room_frames), PerceptionParams(), Noisy("permute"), progress=False,
                               word_similarity=cheap_words)  # fmt: skip
    assert _labels(renamed) == _labels(clean) == ["chair", "cup", "table"]
    assert [o.position for o in renamed.graph.objects] == [o.position for o in clean.graph.objects]


def test_a_spurious_blob_seen_once_is_dropped(room_frames):
    result = build_room_graph(Sequence(room_frames), PerceptionParams(), Noisy("blob"), progress=False,
                              word_similarity=cheap_words)  # fmt: skip
    assert _labels(result) == ["chair", "cup", "table"]
    assert result.report.unsupported >= 1 and result.report.objects_before_merge > 3


def test_class_confusion_in_30_percent_of_frames_keeps_the_majority_label(room_frames):
    result = build_room_graph(Sequence(room_frames), PerceptionParams(), Noisy("confuse"), progress=False,
                              word_similarity=cheap_words)  # fmt: skip
    assert _labels(result) == ["chair", "cup", "table"]
    table = next(o for o in result.graph.objects if o.label == "table")
    assert table.position[0] == pytest.approx(2.05, abs=0.3)


def test_support_rule_by_hand():
    from tsm_kg.perception.support import supported

    assert not supported(1, 1, 1)  # seen once: never
    assert supported(2, 1, 3) and not supported(2, 2, 6)  # 2/3 of the frames that look there; 2/6 is too few
    assert supported(3, 3, 12) and not supported(3, 3, 12, min_groups=4)  # three keyframe groups
    assert supported(5, 1, 4)  # seen in more frames than counted as covering: share 1


class Counting:
    """``scannet-labels``, counting the frames it is asked to detect in."""

    name = "counting"

    def __init__(self):
        self.inner = get_detector("scannet-labels", label_names=LABELS)
        self.calls = 0

    def detect(self, frame):
        self.calls += 1
        return self.inner.detect(frame)


def test_support_views_detect_garbage_frames_halfway_between_anchors(room_frames):
    seq = Sequence(room_frames)
    plain_detector, views_detector = Counting(), Counting()
    plain = build_room_graph(seq, PerceptionParams(view_threshold=0.0), plain_detector, progress=False,
                             word_similarity=cheap_words)  # fmt: skip
    views = build_room_graph(seq, PerceptionParams(), views_detector, progress=False, word_similarity=cheap_words)
    p, v = plain.report, views.report
    assert p.support_views == 0 and plain_detector.calls == p.kge_kept == p.detected
    # KGE's own roles do not change; some of its garbage frames are detected as well
    assert (v.keyframes, v.anchor_frames, v.garbage_frames) == (p.keyframes, p.anchor_frames, p.garbage_frames)
    assert 0 < v.support_views < v.garbage_frames and views_detector.calls == v.detected == p.detected + v.support_views
    assert v.as_dict()["support_views"] == v.support_views
    assert _labels(views) == _labels(plain) == ["chair", "cup", "table"]
    assert v.groups == p.groups  # a view adds observations, not keyframe groups


def test_a_still_camera_gives_no_support_views(room_frames):
    still = [Frame(i, i / 30, f.color, f.depth, room_frames[0].cam2world, f.color_intrinsics, f.depth_intrinsics,
                   f.labels, f.instances) for i, f in enumerate([room_frames[0]] * 12)]  # fmt: skip
    detector = Counting()
    result = build_room_graph(Sequence(still), PerceptionParams(), detector, progress=False,
                              word_similarity=cheap_words)  # fmt: skip
    assert result.report.support_views == 0 and detector.calls == 1 == result.report.keyframes


def test_pieces_of_one_label_pool_their_support_before_other_rivals_fold():
    from tsm_kg.perception.support import supported

    g = GlobalSceneGraph(word_similarity=cheap_words)
    # one frame shows two vase pieces on one spot (boxes apart: no split host) and a cup read there too
    g.merge([_view(1, (0, 0, 0.8), (0.15, 0.15, 1.1), "vase"), _view(5, (0.01, 0, 0.8), (0.15, 0.14, 1.08), "vase")])
    g.merge([_view(2, (0, 0, 0.8), (0.15, 0.15, 1.1), "cup")])
    assert sorted(n.label for n in g.nodes.values()) == ["cup", "vase", "vase"]
    assert g.resolve_overlaps(same_label=True) == 1
    assert sorted(n.label for n in g.nodes.values()) == ["cup", "vase"]
    assert g.resolve_overlaps() == 1 and [n.label for n in g.nodes.values()] == ["vase"]
    # why before the support test: pieces seen in 3 and 2 of the 9 frames covering the spot each fail it, pooled they pass
    assert not supported(3, 1, 9) and not supported(2, 1, 9) and supported(3 + 2, 1, 9)
