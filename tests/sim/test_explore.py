"""The exploration drive of a synthetic house: tour, video files in the map frame, log, truth, cache."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tsm_kg.errors import FormatError
from tsm_kg.io import explog
from tsm_kg.io.scannet import ScanNetSequence, read_matrix4
from tsm_kg.perception.split import d_threshold, split_video
from tsm_kg.sim.explore import ExploreSettings, explore_cached, plan_tour, read_explore_truth
from tsm_kg.sim.house import House, HouseRoom, Rect
from tsm_kg.topology.build import build_topomap


def test_tour_of_the_small_house(kit):
    rooms, passes = plan_tour(kit.small_house())
    assert rooms == ["room_1", "room_2", "room_3"]
    assert passes == [("door_1", "room_1", "room_2"), ("door_2", "room_2", "room_3")]  # no walk back at the end
    rooms, passes = plan_tour(kit.small_house(), start="room_2")
    assert rooms == ["room_2", "room_1", "room_3"]
    assert [d for d, _, _ in passes] == ["door_1", "door_1", "door_2"]


def test_tour_needs_doors_to_every_room():
    house = House("apart", (HouseRoom("room_1", "a_1", (Rect(0, 0, 3, 3),), (1.5, 1.5)),
                            HouseRoom("room_2", "b_1", (Rect(4, 0, 7, 3),), (5.5, 1.5))), ())  # fmt: skip
    with pytest.raises(FormatError, match=r"rooms \['room_2'\] cannot be reached by doors from room_1"):
        plan_tour(house)


def test_video_log_and_truth(small_inputs, kit):
    folder = small_inputs / "explore"
    truth = read_explore_truth(folder)
    s = kit.SETTINGS
    seq = ScanNetSequence(folder / "video")
    assert len(seq) == truth.n_frames == len(truth.frame_rooms) == len(truth.positions)
    assert seq.align is None  # poses are in the map frame already
    assert truth.linger is not None and truth.turn_back is not None
    # the pose files hold the camera at the true position and eye height, looking along the true yaw
    for i in (0, truth.n_frames // 2, truth.n_frames - 1):
        if i in truth.no_pose:
            continue
        pose = read_matrix4(folder / "video" / "pose" / f"{i}.txt")
        assert pose[:3, 3].tolist() == pytest.approx([*truth.positions[i], s.eye], abs=1e-3)
        assert math.atan2(pose[1, 2], pose[0, 2]) == pytest.approx(math.remainder(truth.yaws[i], 2 * math.pi), abs=1e-3)
    for i in truth.no_pose:
        assert not np.isfinite(read_matrix4(folder / "video" / "pose" / f"{i}.txt")).any()
    log = explog.read(folder / "trajectory.csv")
    assert np.allclose(np.diff(log.t), s.log_interval) and log.yaw is not None
    assert log.t[-1] <= (truth.n_frames - 1) / s.fps + s.log_interval


def _furniture_rooms_per_frame(folder, house, truth):
    """For every frame of the video, the rooms whose furniture its instance image shows."""
    import cv2

    room_of = {truth.instances[f.id]: f.room for f in house.furniture}
    structure = set(range(len(house.furniture) + 1, len(house.furniture) + 4))
    out = []
    for i in range(truth.n_frames):
        ids = set(np.unique(cv2.imread(str(folder / "video" / "instance-filt" / f"{i}.png"), cv2.IMREAD_UNCHANGED)))
        furniture = ids - structure - {0}
        assert furniture <= set(room_of), (i, ids)
        out.append({room_of[k] for k in furniture})
    return out


def test_frames_look_through_open_doors_into_the_next_room(small_inputs, kit):
    house = kit.small_house()
    folder = small_inputs / "explore"
    truth = read_explore_truth(folder)
    neighbours = {r.id: {r.id} | {d.rooms[0] if d.rooms[1] == r.id else d.rooms[1] for d in house.doors_of(r.id)}
                  for r in house.rooms}  # fmt: skip
    shown = _furniture_rooms_per_frame(folder, house, truth)
    assert len(shown) == truth.n_frames > 0
    assert all(rooms <= neighbours[truth.frame_rooms[i]] for i, rooms in enumerate(shown))
    through = [i for i, rooms in enumerate(shown) if rooms - {truth.frame_rooms[i]}]
    # the sofa and tv of the middle room are seen from both end rooms, through the open doors
    assert {truth.frame_rooms[i] for i in through} >= {"room_1", "room_3"}
    assert set().union(*shown) == {"room_1", "room_2", "room_3"}


def test_shut_doors_show_only_the_furniture_of_the_camera_s_room(tmp_path, kit):
    house = kit.small_house()
    s = dataclasses.replace(kit.SETTINGS, open_doors=False, hard_cases=False)
    truth = explore_cached(house, tmp_path / "shut", s)
    shown = _furniture_rooms_per_frame(tmp_path / "shut", house, truth)
    assert len(shown) == truth.n_frames > 0
    assert all(rooms <= {truth.frame_rooms[i]} for i, rooms in enumerate(shown))
    assert set().union(*shown) == {"room_1", "room_2", "room_3"}


def test_loop_drive_split_by_the_log(small_inputs, kit, tmp_path):
    s = dataclasses.replace(kit.SETTINGS, look="loop")
    truth = explore_cached(kit.small_house(), tmp_path / "loop", s)
    spin = read_explore_truth(small_inputs / "explore")
    assert truth.n_frames > spin.n_frames  # a loop round each room is longer than a turn on the spot
    seq = ScanNetSequence(tmp_path / "loop" / "video")
    topo = build_topomap(small_inputs / "topology.yaml").topo
    split = split_video(topo, explog.read(tmp_path / "loop" / "trajectory.csv"),
                        [(i, seq.timestamp(r, i)) for r, i in enumerate(seq.indices)],
                        threshold=d_threshold(s.speed, s.log_interval, 0.4))  # fmt: skip
    right = sum(room == truth.frame_rooms[i] for i, room in split.frame_rooms)
    assert right / truth.n_frames >= 0.97
    # cached: the same house and settings reuse the folder as it is
    stamp = (tmp_path / "loop" / "video" / "color" / "0.jpg").stat().st_mtime_ns
    assert explore_cached(kit.small_house(), tmp_path / "loop", s) == truth
    assert (tmp_path / "loop" / "video" / "color" / "0.jpg").stat().st_mtime_ns == stamp
    with pytest.raises(ValueError, match="look must be 'loop' or 'spin'"):
        explore_cached(kit.small_house(), tmp_path / "bad", dataclasses.replace(s, look="stare"))
    assert ExploreSettings().look == "spin"


def test_the_held_back_apartment_can_be_driven_through_every_door():
    # its sofa once stood across door_5 and a chair and a plant in two other ways in: the drive stopped at the door
    from tsm_kg.sim import explore
    from tsm_kg.sim.apartment import apartment

    house = apartment()
    _drive, order, passed, _cases = explore._drive_house(house, ExploreSettings())
    assert sorted(order) == sorted(r.id for r in house.rooms)
    assert set(passed) == {d.id for d in house.doors}
