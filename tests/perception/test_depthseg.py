"""depthseg+classifier: proposals from depth (no model) and the backend on a ray-cast frame."""

from __future__ import annotations

import numpy as np
import pytest

from tsm_kg.errors import ModelError
from tsm_kg.perception.detection import FrameDetections
from tsm_kg.perception.detectors import get_detector, known_detectors
from tsm_kg.perception.detectors.depthseg import propose_segments
from tsm_kg.model.frame import Frame, intrinsics

# --------------------------------------------------------------------------- a tiny exact ray caster

ROOM = (4.0, 4.0, 2.5)  # x, y, z extent of the room (floor z = 0, walls at x = 0, 4 and y = 0, 4)
BOXES = [((1.0, 2.0, 0.0), (1.6, 2.5, 0.7)), ((2.4, 1.8, 0.0), (3.1, 2.4, 0.5))]  # (lo, hi) in world metres


def look_at(eye, target):
    """cam2world (4, 4) of an OpenCV camera (x right, y down, z forward) at ``eye`` looking at ``target``."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    zc = target - eye
    zc /= np.linalg.norm(zc)
    xc = np.cross(zc, [0.0, 0.0, 1.0])
    xc /= np.linalg.norm(xc)
    yc = np.cross(zc, xc)
    T = np.eye(4)
    T[:3, :3] = np.stack([xc, yc, zc], axis=1)
    T[:3, 3] = eye
    return T


def cast(cam2world, K, W, H, boxes=BOXES, room=ROOM):
    """Exact depth (H, W) (camera z, metres) and instance ids (0 room, k for box k) by ray casting."""
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    d_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1)
    d = d_cam @ cam2world[:3, :3].T  # world ray per pixel whose camera z component is 1: t = depth
    o = cam2world[:3, 3]
    best = np.full((H, W), np.inf)
    ids = np.zeros((H, W), dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, bounds in enumerate(((0.0, room[0]), (0.0, room[1]), (0.0, room[2]))):
            for c in bounds:
                t = (c - o[axis]) / d[..., axis]
                best = np.where((t > 1e-6) & (t < best), t, best)
        for k, (lo, hi) in enumerate(boxes, start=1):
            lo, hi = np.asarray(lo), np.asarray(hi)
            t0 = (lo - o) / d
            t1 = (hi - o) / d
            tn = np.nanmax(np.minimum(t0, t1), axis=-1)
            tf = np.nanmin(np.maximum(t0, t1), axis=-1)
            hit = (tn <= tf) & (tn > 1e-6) & (tn < best)
            best = np.where(hit, tn, best)
            ids = np.where(hit, k, ids)
        # a later room plane cannot hide a box: boxes were cast after every room plane
    return best.astype(np.float32), ids


def bbox(mask):
    ys, xs = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return int(xs[0]), int(ys[0]), int(xs[-1]) + 1, int(ys[-1]) + 1


def scene(W=160, H=120):
    K = intrinsics(0.9 * W, 0.9 * W, (W - 1) / 2, (H - 1) / 2)
    T = look_at((2.0, 0.3, 1.6), (2.0, 2.3, 0.2))
    depth, ids = cast(T, K, W, H)
    return K, T, depth, ids


# --------------------------------------------------------------------------- proposals


def test_two_boxes_on_a_floor_seen_from_above_give_their_boxes():
    K = intrinsics(50.0, 50.0, 31.5, 23.5)
    depth = np.full((48, 64), 3.0, np.float32)
    depth[10:20, 8:24] = 2.5
    depth[28:40, 40:56] = 2.0
    segs = propose_segments(depth, K, stride=1)
    assert [s.box for s in segs] == [(40, 28, 56, 40), (8, 10, 24, 20)]
    assert [s.points for s in segs] == [12 * 16, 10 * 16]
    # read on every 2nd pixel, the same boxes on the coarse grid
    assert [s.box for s in propose_segments(depth, K, stride=2)] == [(20, 14, 28, 20), (4, 5, 12, 10)]


def test_ray_cast_room_floor_and_walls_removed_boxes_found():
    K, _T, depth, ids = scene()
    segs = propose_segments(depth, K, stride=1)
    assert len(segs) == 2
    truth = {k: bbox(ids == k) for k in (1, 2)}
    for seg in segs:
        inst = np.bincount(ids[seg.mask]).argmax()
        assert inst in (1, 2)
        # the segment is the box's pixels: at most a one-pixel rim differs
        assert np.abs(np.subtract(seg.box, truth[inst])).max() <= 1
        assert (ids[seg.mask] == inst).mean() > 0.97
        assert seg.mask.sum() > 0.95 * (ids == inst).sum()
    assert {np.bincount(ids[s.mask]).argmax() for s in segs} == {1, 2}


def test_no_depth_and_bad_stride():
    K = intrinsics(50.0, 50.0, 31.5, 23.5)
    assert propose_segments(np.zeros((48, 64), np.float32), K) == []
    with pytest.raises(ValueError, match="stride must be >= 1, got 0"):
        propose_segments(np.ones((4, 4), np.float32), K, stride=0)


def test_an_empty_room_gives_no_proposal():
    W, H = 160, 120
    K = intrinsics(0.9 * W, 0.9 * W, (W - 1) / 2, (H - 1) / 2)
    depth, _ = cast(look_at((2.0, 0.3, 1.6), (2.0, 2.3, 0.2)), K, W, H, boxes=[])
    assert propose_segments(depth, K) == []


# --------------------------------------------------------------------------- the backend


def test_registered():
    assert "depthseg+classifier" in known_detectors()


@pytest.fixture(scope="module")
def detector():
    return get_detector("depthseg+classifier", fallback="none", max_crops=4)


def test_backend_on_a_rendered_frame(detector):
    K, T, depth, ids = scene()
    # flat-shaded colour: a grey room, a red and a blue box; colour at twice the depth resolution
    Kc = intrinsics(2 * K[0, 0], 2 * K[1, 1], (K[0, 2] + 0.5) * 2 - 0.5, (K[1, 2] + 0.5) * 2 - 0.5)
    _, ids_c = cast(T, Kc, 320, 240)
    color = np.full((240, 320, 3), 180, np.uint8)
    color[ids_c == 1] = (200, 40, 40)
    color[ids_c == 2] = (40, 40, 200)
    frame = Frame(3, 0.1, color, depth, T, Kc, K)
    out = detector.detect(frame)
    assert isinstance(out, FrameDetections) and out.frame_index == 3 and out.relations == ()
    assert 1 <= len(out.detections) <= 2  # proposals with no category mass are dropped
    cats = set(detector.categories)
    for det in out.detections:
        assert det.mask.shape == (240, 320) and det.mask.dtype == bool
        inst = np.bincount(ids_c[det.mask]).argmax()
        assert inst in (1, 2) and (ids_c[det.mask] == inst).mean() > 0.9
        assert np.abs(np.subtract(det.box, bbox(ids_c == inst))).max() <= 2
        assert det.box == tuple(float(x) for x in bbox(det.mask))
        scores = [s for _, s in det.labels]
        assert 1 <= len(det.labels) <= 5 and scores == sorted(scores, reverse=True)
        assert {name for name, _ in det.labels} <= cats and 0 < det.score <= 1


def test_backend_frame_without_depth(detector):
    frame = Frame(0, 0.0, np.zeros((12, 16, 3), np.uint8), None, np.eye(4), np.eye(3), np.eye(3))
    assert detector.detect(frame).detections == ()


def test_backend_option_errors():
    with pytest.raises(ModelError, match="fallback must be 'embedding' or 'none', got 'wordnet'"):
        get_detector("depthseg+classifier", fallback="wordnet")
    with pytest.raises(ModelError, match="weights /no/such.pth do not exist"):
        get_detector("depthseg+classifier", weights="/no/such.pth")
