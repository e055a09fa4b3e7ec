"""KGE (eqs. 15-17): roles, groups, overlap."""

import numpy as np
import pytest

from tsm_kg.perception.abir import AbirParams
from tsm_kg.model.frame import Frame, intrinsics
from tsm_kg.perception.kge import (
    FrameRole,
    FrontEndStats,
    Kge,
    KgeParams,
    keyframe_groups,
    overlap,
)

W, H = 64, 48
K = intrinsics(50.0, 50.0, 31.5, 23.5)


def _yaw_pose(yaw, position=(0.0, 0.0, 1.2)):
    """Camera (x right, y down, z forward) looking horizontally along yaw, world z up."""
    f = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    r = np.cross(f, [0.0, 0.0, 1.0])
    d = np.cross(f, r)
    T = np.eye(4)
    T[:3, :3] = np.stack([r, d, f], axis=1)
    T[:3, 3] = position
    return T


def _room_depth(cam2world, half=(3.0, 2.5), height=2.6):
    """Exact depth of the inside of a box room [-hx, hx] x [-hy, hy] x [0, height]."""
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1)
    d = rays @ cam2world[:3, :3].T
    o = cam2world[:3, 3]
    lo = np.array([-half[0], -half[1], 0.0])
    hi = np.array([half[0], half[1], height])
    with np.errstate(divide="ignore"):
        t = np.where(d > 0, (hi - o) / d, np.where(d < 0, (lo - o) / d, np.inf))
    return t.min(axis=-1).astype(np.float32)  # along the ray with z_cam = 1: depth = t


def _frame(i, T):
    return Frame(i, i / 30.0, np.zeros((H, W, 3), np.uint8), _room_depth(T), T, K, K)


def test_overlap_identity_and_half():
    T = _yaw_pose(0.0)
    f = _frame(0, T)
    assert overlap(f, f) == 1.0
    # turning by the full horizontal field of view leaves (almost) nothing in common
    fov = 2 * np.arctan(32 / 50.0)
    assert overlap(_frame(1, _yaw_pose(fov + 0.05)), f) == 0.0
    # behind the camera: nothing
    assert overlap(_frame(2, _yaw_pose(np.pi)), f) == 0.0
    # half a field of view (about the optical axis) keeps about half, by angle
    half = overlap(_frame(3, _yaw_pose(fov / 2)), f, n_points=4000)
    assert 0.4 < half < 0.6
    no_depth = Frame(4, 0.0, f.color, None, T, K, K)
    assert np.isnan(overlap(no_depth, f))


def test_still_camera_gives_one_group():
    T = _yaw_pose(0.3)
    stats = FrontEndStats()
    groups = list(keyframe_groups((_frame(i, T) for i in range(40)), use_abir=False, stats=stats))
    assert [g.indices for g in groups] == [(0,)]
    assert (stats.keyframes, stats.anchor_frames, stats.garbage_frames, stats.groups) == (1, 0, 39, 1)


def _turn(n=90, step_deg=4.0):
    return [_frame(i, _yaw_pose(np.radians(step_deg * i))) for i in range(n)]


def test_turning_camera_gives_several_groups():
    frames = _turn()
    stats = FrontEndStats()
    groups = list(keyframe_groups(frames, use_abir=False, stats=stats, record_roles=True))
    assert len(groups) >= 4
    assert [g.keyframe_index for g in groups][0] == 0
    # every frame has one role, groups cover keyframes and anchors exactly once
    indices = [i for g in groups for i in g.indices]
    assert len(indices) == len(set(indices)) == stats.keyframes + stats.anchor_frames
    assert stats.keyframes == len(groups) and stats.anchor_frames >= len(groups)
    assert stats.keyframes + stats.anchor_frames + stats.garbage_frames == 90
    assert sorted(stats.roles) == list(range(90))
    assert all(stats.roles[g.keyframe_index] == "keyframe" for g in groups)
    assert all(isinstance(f, Frame) for g in groups for f in g.frames)


def test_rules_step_by_step():
    """Roles by the rules of III-C-2 on a turning camera (64 px wide, fx 50: about 65 deg of view).

    Turning by a degrees keeps about 0.91 (5), 0.67 (20), 0.70 (18), 0.43 (38) and 0.0 (60)
    of the view (by pixel columns, tan-spaced).
    """
    kge = Kge(KgeParams(anchor_threshold=0.75, keyframe_threshold=0.3, n_points=2000))
    steps = [kge.push(_frame(i, _yaw_pose(np.radians(a)))) for i, a in enumerate([0, 5, 20, 25, 38, 60])]
    roles = [s.role for s in steps]
    assert roles[0] is FrameRole.KEYFRAME and steps[0].closed is None
    assert roles[1] is FrameRole.GARBAGE and steps[1].overlap_keyframe == pytest.approx(0.91, abs=0.03)
    # the first anchor is found against the keyframe
    assert roles[2] is FrameRole.ANCHOR and steps[2].overlap_anchor == steps[2].overlap_keyframe
    assert roles[3] is FrameRole.GARBAGE and steps[3].overlap_anchor == pytest.approx(0.91, abs=0.03)
    # the next against the active anchor (at 20 deg): 18 deg from it, 38 from the keyframe
    assert roles[4] is FrameRole.ANCHOR
    assert steps[4].overlap_anchor == pytest.approx(0.70, abs=0.03)
    assert steps[4].overlap_keyframe == pytest.approx(0.43, abs=0.03)
    assert roles[5] is FrameRole.KEYFRAME and steps[5].overlap_keyframe < 0.3
    assert steps[5].closed.indices == (0, 2, 4)
    assert kge.finish().indices == (5,)
    assert kge.finish() is None


def test_higher_anchor_threshold_gives_more_anchor_frames():
    frames = _turn(60, 3.0)
    counts = []
    for t in (0.25, 0.5, 0.68, 0.9, 1.0):
        stats = FrontEndStats()
        list(keyframe_groups(frames, KgeParams(anchor_threshold=t), use_abir=False, stats=stats))
        counts.append(stats.anchor_frames)
    assert counts == sorted(counts) and counts[0] < counts[2] < counts[-1]
    # t_anchor = 1: every frame that is not a keyframe shows something new (as Table 2, row 5)
    assert counts[-1] + stats.keyframes == 60


def test_frames_without_depth_are_garbage_and_keep_frames_off():
    T = _yaw_pose(0.0)
    kge = Kge(KgeParams(keep_frames=False))
    kge.push(_frame(0, T))
    empty = Frame(1, 0.0, np.zeros((H, W, 3), np.uint8), np.zeros((H, W), np.float32), T, K, K)
    none = Frame(2, 0.0, np.zeros((H, W, 3), np.uint8), None, T, K, K)
    assert kge.push(empty).role is FrameRole.GARBAGE and kge.push(none).role is FrameRole.GARBAGE
    assert kge.no_depth == 2
    g = kge.finish()
    assert g.indices == (0,) and g.frames == () and g.anchor_indices == ()


def test_abir_runs_before_kge():
    T = _yaw_pose(0.0)
    rng = np.random.default_rng(0)

    def tex(i, sharp):
        img = np.kron(rng.integers(0, 256, (6, 8)), np.ones((8, 8))).astype(np.uint8)
        if not sharp:
            img[:] = 128
        return Frame(i, 0.0, np.repeat(img[..., None], 3, 2), _room_depth(T), T, K, K)

    stats = FrontEndStats()
    groups = list(keyframe_groups([tex(0, False), tex(1, True), tex(2, True)], stats=stats, record_roles=True))
    assert stats.blurry == 1 and stats.roles == {0: "blurry", 1: "keyframe", 2: "garbage"}
    assert [g.indices for g in groups] == [(1,)]
    # AbirParams reach ABIR: an offset nobody can pass rejects everything
    stats = FrontEndStats()
    assert list(keyframe_groups([tex(0, True)], abir=AbirParams(offset=1e9), stats=stats)) == []
    assert stats.blurry == 1 and stats.groups == 0


def test_bad_params():
    with pytest.raises(ValueError, match="anchor_threshold must lie in"):
        KgeParams(anchor_threshold=1.5)
    with pytest.raises(ValueError, match="n_points must be positive"):
        KgeParams(n_points=0)
