"""The ScanNet-layout renderer of the demo house: geometry against an independent caster, files, truth."""

import hashlib
import math

import numpy as np
import pytest
from scipy.ndimage import binary_erosion

from tsm_kg.errors import FormatError
from tsm_kg.io.scannet import ScanNetSequence, read_labels_tsv
from tsm_kg.perception.geometry import backproject, depth_in_color, transform_points
from tsm_kg.sim.house import Furniture, House, HouseRoom, Rect
from tsm_kg.sim.layouts import demo_house
from tsm_kg.sim.render import (
    Caster,
    camera_pose,
    read_truth,
    render_house,
    render_room_sequence,
    room_scene,
)


def _slow_hit(o, d, boxes, room):
    """Nearest hit along one ray, the plain way: every box face, then the room's inside."""
    best = (math.inf, None)
    for b in boxes:
        lo, hi = np.array(b.lo), np.array(b.hi)
        for axis in range(3):
            if d[axis] == 0:
                continue
            for plane in (lo[axis], hi[axis]):
                t = (plane - o[axis]) / d[axis]
                if t <= 0:
                    continue
                p = o + t * d
                others = [k for k in range(3) if k != axis]
                if all(lo[k] - 1e-9 <= p[k] <= hi[k] + 1e-9 for k in others) and t < best[0]:
                    best = (t, b.instance)
    (x0, y0, x1, y1, h) = room
    lo, hi = np.array([x0, y0, 0.0]), np.array([x1, y1, h])
    t_room = min(((hi[k] if d[k] > 0 else lo[k]) - o[k]) / d[k] for k in range(3) if d[k] != 0)
    return best if best[0] < t_room else (t_room, "room")


def test_caster_matches_a_plain_ray_box_intersection():
    house = demo_house()
    scene = room_scene(house, "room_2")
    K = np.array([[60.0, 0, 39.5], [0, 60.0, 29.5], [0, 0, 1]])
    caster = Caster(K, (80, 60))
    pose = camera_pose([4.9, 3.1, 1.4], math.radians(-40), math.radians(-20))
    hits = caster.cast(scene, pose)
    r = scene.rects[0]
    n = len(scene.boxes)
    rng = np.random.default_rng(0)
    for v, u in zip(rng.integers(0, 60, 150), rng.integers(0, 80, 150)):
        d = pose[:3, :3] @ np.array([(u - 39.5) / 60.0, (v - 29.5) / 60.0, 1.0])
        t, what = _slow_hit(pose[:3, 3], d, scene.boxes, (r.x0, r.y0, r.x1, r.y1, scene.height))
        assert hits.depth[v, u] == pytest.approx(t, abs=1e-4)  # rays have camera z = 1: t is depth
        if what == "room":
            assert hits.instances[v, u] > n  # wall, floor or ceiling
        else:
            assert hits.instances[v, u] == what
    # something of the furniture is in view, and the labels follow the instances
    assert (hits.instances <= n).sum() > 100
    for inst, fid in scene.furniture_ids.items():
        sel = hits.instances == inst
        if sel.any() and inst <= n:
            label = house.piece(fid).label
            assert {scene.label_names[int(x)] for x in np.unique(hits.labels[sel])} == {label}


def test_camera_pose_axes():
    T = camera_pose([1.0, 2.0, 1.5], math.pi / 2, 0.0)
    np.testing.assert_allclose(T[:3, 2], [0, 1, 0], atol=1e-12)  # looks along +y
    np.testing.assert_allclose(T[:3, 1], [0, 0, -1], atol=1e-12)  # image down is world down
    np.testing.assert_allclose(T[:3, 0], [1, 0, 0], atol=1e-12)  # image right is +x
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("render") / "room_3"
    truth = render_room_sequence(demo_house(), "room_3", out, n_frames=36, size=(96, 72), seed=5)
    return out, truth


def test_files_follow_the_scannet_layout(small):
    out, truth = small
    import cv2

    assert sorted(p.name for p in out.iterdir()) == sorted([
        "align.txt", "color", "depth", "instance-filt", "intrinsic", "label-filt", "labels.tsv",
        "pose", "render_truth.json", "timestamps.txt",
    ])
    assert cv2.imread(str(out / "color" / "0.jpg")).shape == (72, 96, 3)
    depth = cv2.imread(str(out / "depth" / "0.png"), cv2.IMREAD_UNCHANGED)
    assert depth.shape == (36, 48) and depth.dtype == np.uint16 and depth.min() > 0
    assert cv2.imread(str(out / "label-filt" / "0.png"), cv2.IMREAD_UNCHANGED).shape == (72, 96)
    names = read_labels_tsv(out / "labels.tsv")
    assert names[1] == "wall" and names[2] == "floor" and names[3] == "ceiling" and "sofa" in names.values()
    seq = ScanNetSequence(out)
    frames = list(seq)
    assert seq.stats.no_pose == len(truth.no_pose) == 2
    assert [f.index for f in frames] == [i for i in range(36) if i not in truth.no_pose]
    assert frames[1].timestamp == pytest.approx(1 / 30)
    np.testing.assert_allclose(seq.align, truth.align)
    f = frames[-1]
    np.testing.assert_allclose(f.cam2world, truth.cam2seq[f.index], atol=1e-12)
    # align maps the sequence frame to the map frame: seq2map @ cam2seq = cam2map
    np.testing.assert_allclose(seq.align @ f.cam2world, truth.cam2map[f.index], atol=1e-9)
    assert not np.allclose(seq.align, np.eye(4))  # the two frames really differ
    assert truth.still == (0, 6)
    assert all(np.array_equal(truth.cam2map[0], truth.cam2map[i]) for i in range(6))
    assert not set(truth.blurred) & set(range(6)) and len(truth.blurred) == 3
    assert read_truth(out).to_json() == truth.to_json()


def test_depth_and_instances_agree_with_the_boxes(small):
    """Depth pixels of each instance, registered to colour and lifted into the map, lie on its box."""
    out, truth = small
    seq = ScanNetSequence(out)
    checked = 0
    for f in seq:
        z = depth_in_color(f)
        cam2map = seq.align @ f.cam2world
        for obj in truth.objects:
            # stay two colour pixels (a depth pixel) away from the outline, where registration
            # may pick the neighbour's depth
            inner = binary_erosion(f.instances == obj.instance, iterations=2)
            v, u = np.nonzero(inner & (z > 0))
            if len(u) < 5:
                continue
            pts = transform_points(cam2map, backproject(f, u, v, z[v, u]))
            lo = np.array(obj.centre_map) - np.array(obj.size) / 2
            hi = np.array(obj.centre_map) + np.array(obj.size) / 2
            # depth is stored in whole millimetres, and a depth pixel spans ~2 colour pixels
            tol = 0.03
            assert np.all(pts >= lo - tol) and np.all(pts <= hi + tol), obj.furniture_id
            checked += 1
            # truth in the sequence frame is the same point
            np.testing.assert_allclose(
                transform_points(np.linalg.inv(seq.align), np.array([obj.centre_map]))[0], obj.centre_seq, atol=1e-9
            )
    assert checked > 20


def test_same_seed_same_bytes(small, tmp_path):
    out, truth = small
    again = render_room_sequence(demo_house(), "room_3", tmp_path / "again", n_frames=36, size=(96, 72), seed=5)

    def digest(root):
        h = hashlib.sha256()
        for p in sorted(root.rglob("*")):
            if p.is_file() and p.name != "render_truth.json":
                h.update(p.relative_to(root).as_posix().encode() + p.read_bytes())
        return h.hexdigest()

    assert digest(out) == digest(tmp_path / "again")
    assert again.blurred == truth.blurred and again.no_pose == truth.no_pose
    other = render_room_sequence(demo_house(), "room_3", tmp_path / "other", n_frames=36, size=(96, 72), seed=6)
    assert digest(tmp_path / "other") != digest(out)
    assert other.align != truth.align


def test_render_house_caches(tmp_path):
    house = demo_house()
    first = render_house(house, tmp_path, rooms=["room_6", "room_8"], n_frames=12, size=(48, 36), progress=False)
    assert set(first) == {"room_6", "room_8"}
    stamp = (tmp_path / "room_6" / "color" / "0.jpg").stat().st_mtime_ns
    again = render_house(house, tmp_path, rooms=["room_6"], n_frames=12, size=(48, 36), progress=False)
    assert (tmp_path / "room_6" / "color" / "0.jpg").stat().st_mtime_ns == stamp
    assert again["room_6"].to_json() == first["room_6"].to_json()
    # room seeds follow the house order
    assert first["room_6"].seed == 5 and first["room_8"].seed == 7
    changed = render_house(house, tmp_path, rooms=["room_6"], n_frames=13, size=(48, 36), progress=False)
    assert changed["room_6"].n_frames == 13 and len(list((tmp_path / "room_6" / "color").iterdir())) == 13


def test_errors():
    cramped = House(
        name="cupboard",
        rooms=(HouseRoom("room_1", "closet_1", (Rect(0, 0, 0.8, 0.8),), (0.4, 0.4)),),
        doors=(),
        furniture=(Furniture("box_1", "box", "room_1", (0.4, 0.4, 1.0), (0.3, 0.3, 2.0)),),
    )
    with pytest.raises(FormatError, match="room room_1 has no clear path for the camera"):
        render_room_sequence(cramped, "room_1", "/nonexistent/never", n_frames=12)
    with pytest.raises(ValueError, match="n_frames must be at least 12"):
        render_room_sequence(demo_house(), "room_1", "/nonexistent/never", n_frames=5)
    with pytest.raises(FormatError, match="has no room 'room_99'"):
        render_room_sequence(demo_house(), "room_99", "/nonexistent/never")
    scene = room_scene(demo_house(), "room_1")
    caster = Caster(np.eye(3), (4, 4))
    with pytest.raises(FormatError, match="is not inside room room_1"):
        caster.cast(scene, camera_pose([20.0, 0.0, 1.0], 0.0, 0.0))


def test_command_films_every_demo_room(tmp_path, capsys):
    from tsm_kg.sim.render import main

    assert main([str(tmp_path), "--frames", "12", "--size", "48x36", "--depth-size", "32x24", "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in lines] == [f"room_{k}" for k in range(1, 9)]
    truth = read_truth(tmp_path / "demo_house_scans" / "room_5")
    assert truth.color_size == (48, 36) and truth.depth_size == (32, 24) and truth.seed == 4
