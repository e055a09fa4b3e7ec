"""Splitting an exploration video by the doors' point groups (paper III-D, eq. 29) on hand-made logs.

The house: a corridor ``room_2`` (y < 2) under three rooms in a row (y > 2):
``room_1`` (x < 2), ``room_3`` (2 < x < 4), ``room_4`` (x > 4), joined to it
by ``door_1``, ``door_2`` and ``door_3`` on the line y = 2. The true room of a
position is read off the plan, so every frame's expected room is exact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tsm_kg.errors import SequenceError
from tsm_kg.io.explog import ExplorationLog
from tsm_kg.model import Door, Room, TopoMap
from tsm_kg.perception.split import d_threshold, ranges_of, split_video
from tsm_kg.topology.doors import point_group

V, N, B = 0.2, 2.0, 0.4  # the paper's turtlebot: m/s, s, m
D = d_threshold(V, N, B)


def door(i: int, x: float, rooms: tuple[str, str]) -> Door:
    a, b = (x - 0.4, 2.0), (x + 0.4, 2.0)
    return Door(f"door_{i}", (x, 2.0), a, b, rooms, point_group(f"door_{i}", a, b, B))


def house(room_positions=None) -> TopoMap:
    pos = {"room_1": (1.0, 3.0), "room_2": (3.0, 1.0), "room_3": (3.0, 3.0), "room_4": (5.0, 3.0)}
    pos.update(room_positions or {})
    rooms = {rid: Room(rid, f"r_{rid[-1]}", p) for rid, p in pos.items()}
    doors = {d.id: d for d in (door(1, 1.0, ("room_1", "room_2")), door(2, 3.0, ("room_3", "room_2")),
                               door(3, 5.0, ("room_4", "room_2")))}  # fmt: skip
    return TopoMap(rooms, doors)


def true_room(x: float, y: float) -> str | None:
    if abs(y - 2.0) < 1e-9:
        return None  # on the line: either room is right
    if y < 2.0:
        return "room_2"
    return "room_1" if x < 2 else ("room_3" if x < 4 else "room_4")


def walk(*waypoints, step: float = V * N, stay: dict[int, list[tuple[float, float]]] | None = None):
    """Log samples every ``step`` metres along the polyline; ``stay[k]`` inserts positions after waypoint k."""
    pts = [np.asarray(waypoints[0], float)]
    carry = 0.0
    for k in range(1, len(waypoints)):
        p, q = np.asarray(waypoints[k - 1], float), np.asarray(waypoints[k], float)
        length = float(np.linalg.norm(q - p))
        s = step - carry
        while s <= length + 1e-12:
            pts.append(p + (q - p) * (s / length))
            s += step
        carry = length - (s - step)
        for extra in (stay or {}).get(k, []):
            pts.append(np.asarray(extra, float))
            carry = 0.0
    t = tuple(N * k for k in range(len(pts)))
    return ExplorationLog(t, tuple(float(p[0]) for p in pts), tuple(float(p[1]) for p in pts))


def frames_for(log: ExplorationLog, fps: float = 2.0):
    n = int(log.t[-1] * fps) + 1
    return [(i, i / fps) for i in range(n)]


def check_every_frame(topo, log, fps: float = 2.0):
    frames = frames_for(log, fps)
    split = split_video(topo, log, frames, threshold=D)
    ft = np.array([t for _, t in frames])
    xs, ys = np.interp(ft, log.t, log.x), np.interp(ft, log.t, log.y)
    wrong = [(i, room, true_room(x, y)) for (i, room), x, y in zip(split.frame_rooms, xs, ys)
             if true_room(x, y) is not None and room != true_room(x, y)]  # fmt: skip
    assert not wrong, wrong[:5]
    return split


def test_d_threshold_is_eq_29():
    assert D == pytest.approx(math.sqrt(0.4**2 + (2.0 * 0.2 / 2) ** 2))
    assert D == pytest.approx(0.4472, abs=1e-4)
    assert d_threshold(0.5, 1.0, 0.3) == pytest.approx(math.hypot(0.3, 0.25))
    with pytest.raises(ValueError, match="robot_speed must be a finite number > 0, got 0"):
        d_threshold(0, 2.0, 0.4)


def test_three_door_room_corridor_between_different_doors():
    # room_1 -> door_1 -> corridor -> door_2 -> room_3 -> door_2 -> corridor -> door_3 -> room_4
    log = walk((1.0, 3.5), (1.0, 1.0), (3.0, 1.0), (3.0, 3.5), (3.0, 1.0), (5.0, 1.0), (5.0, 3.5))
    split = check_every_frame(house(), log)
    assert [(c.door, c.source, c.target) for c in split.crossings] == [
        ("door_1", "room_1", "room_2"), ("door_2", "room_2", "room_3"),
        ("door_2", "room_3", "room_2"), ("door_3", "room_2", "room_4"),
    ]  # fmt: skip
    assert list(split.ranges) == ["room_1", "room_2", "room_3", "room_4"]
    assert len(split.ranges["room_2"]) == 2 and len(split.ranges["room_3"]) == 1
    # consecutive ranges tile the video: no frame is lost with door_frames="side"
    spans = sorted(r for rs in split.ranges.values() for r in rs)
    assert spans[0][0] == 0 and spans[-1][1] == split.frame_rooms[-1][0]
    assert all(b[0] == a[1] + 1 for a, b in zip(spans, spans[1:]))
    assert all(split.zone_times[d] for d in ("door_1", "door_2", "door_3"))


def test_lingering_in_a_doorway_stepping_across_the_line():
    # down from room_1 into door_1, stand in the doorway stepping to and fro across y = 2, go on to room_3
    jitter = [(1.0, 2.05), (1.02, 1.96), (1.0, 2.04), (0.98, 2.03), (1.0, 1.95), (1.01, 1.97), (1.0, 2.06)]
    log = walk((1.0, 3.5), (1.0, 2.1), (1.0, 1.0), (3.0, 1.0), (3.0, 3.5), stay={1: jitter})
    split = check_every_frame(house(), log)
    through_door_1 = [c for c in split.crossings if c.door == "door_1"]
    # in: 2.1 -> 2.05 -> 1.96 (out), 2.04 (in), 2.03, 1.95 (out), 1.97, 2.06 (in), then down the corridor
    assert len(through_door_1) == 5
    assert through_door_1[-1].target == "room_2"
    assert split.crossings[-1] == split.crossings[-1].__class__(split.crossings[-1].t, "door_2", "room_2", "room_3")
    assert len(split.zone_times["door_1"]) >= len(jitter)


def test_turn_back_in_a_doorway_does_not_change_room():
    # from the corridor up into door_2, short of its line, back down, then on into room_4 by door_3
    log = walk((2.0, 0.6), (3.0, 0.6), (3.0, 1.85), (3.0, 0.6), (5.0, 0.6), (5.0, 3.5))
    split = check_every_frame(house(), log)
    assert [(c.door, c.source, c.target) for c in split.crossings] == [("door_3", "room_2", "room_4")]
    assert split.zone_times["door_2"]
    assert "room_3" not in split.ranges
    # a naive split that alternates rooms at every door visit would have put the corridor's middle in room_3
    corridor_after_turn = [i for i, r in split.frame_rooms if r == "room_2"]
    assert len(split.ranges["room_2"]) == 1 and len(corridor_after_turn) > 10


def test_turn_back_just_past_the_line():
    # into door_2 a little past its line (y = 2.15: in room_3) and straight back out
    log = walk((3.0, 0.6), (3.0, 2.15), (3.0, 0.6), (1.0, 0.6), (1.0, 3.5))
    split = check_every_frame(house(), log)
    assert [(c.door, c.source, c.target) for c in split.crossings] == [
        ("door_2", "room_2", "room_3"), ("door_2", "room_3", "room_2"), ("door_1", "room_2", "room_1")]
    assert len(split.ranges["room_2"]) == 2


def test_double_pass_through_the_same_door():
    # corridor -> room_3 (door_2), round room_3, back to the corridor (door_2), along it, and into room_3 again
    log = walk((2.5, 0.8), (3.0, 0.8), (3.0, 3.5), (2.4, 3.5), (3.0, 3.0), (3.0, 0.8), (4.0, 0.8), (3.0, 0.8),
               (3.0, 3.2))  # fmt: skip
    split = check_every_frame(house(), log)
    assert [(c.door, c.source, c.target) for c in split.crossings] == [
        ("door_2", "room_2", "room_3"), ("door_2", "room_3", "room_2"), ("door_2", "room_2", "room_3")]
    assert [len(split.ranges[r]) for r in ("room_2", "room_3")] == [2, 2]
    assert ranges_of(split)["room_3"][0] == list(split.ranges["room_3"][0])


def test_drop_policy_leaves_door_frames_to_no_room():
    log = walk((1.0, 3.5), (1.0, 1.0), (3.0, 1.0), (3.0, 3.5))
    frames = frames_for(log)
    keep = split_video(house(), log, frames, threshold=D)
    drop = split_video(house(), log, frames, threshold=D, door_frames="drop")
    assert keep.door_frames == drop.door_frames and drop.door_frames
    dropped = {i for i, r in drop.frame_rooms if r is None}
    assert dropped == set(drop.door_frames)
    assert sum(b - a + 1 for rs in drop.ranges.values() for a, b in rs) == len(frames) - len(dropped)
    assert {i: r for i, r in keep.frame_rooms if i not in dropped} == {i: r for i, r in drop.frame_rooms if r}
    with pytest.raises(ValueError, match="door_frames must be one of"):
        split_video(house(), log, frames, threshold=D, door_frames="maybe")


def test_sides_learnt_from_connectivity_when_room_nodes_do_not_tell():
    # room_1's node below the door line, on the corridor's side: the stretch between door_1 and door_2 teaches
    topo = house({"room_1": (1.0, 1.5)})
    log = walk((1.0, 3.5), (1.0, 1.0), (3.0, 1.0), (3.0, 3.5))
    check_every_frame(topo, log)
    # ... but a log that only ever uses door_1 cannot tell its sides apart
    only = walk((1.0, 3.5), (1.0, 1.0), (2.0, 1.0))
    with pytest.raises(SequenceError, match="cannot tell which side of door door_1 is which room"):
        split_video(topo, only, frames_for(only), threshold=D)


def test_log_far_from_every_door_is_an_error():
    log = walk((0.5, 3.5), (1.5, 3.5))
    with pytest.raises(SequenceError, match="never comes near a door"):
        split_video(house(), log, frames_for(log), threshold=D)


@pytest.mark.parametrize("phase", [0.0, 0.1, 0.2, 0.3])
@pytest.mark.parametrize("offset", [-0.39, -0.2, 0.0, 0.25, 0.39])
def test_every_crossing_leaves_a_logged_position_in_the_zone(offset, phase):
    # eq. 29's promise: positions n * v apart, wherever the robot crosses the opening, one lands in the zone
    x = 3.0 + offset
    log = walk((x, 0.5 + phase), (x, 3.5))
    split = check_every_frame(house(), log)
    assert split.zone_times["door_2"]
    assert [(c.door, c.source, c.target) for c in split.crossings] == [("door_2", "room_2", "room_3")]


def test_two_doors_between_the_same_rooms_time_the_crossing_at_the_right_one():
    topo = house()
    # a second, narrow door (no side points: its node alone is its group) from room_1 to the corridor
    topo = TopoMap(topo.rooms, {**topo.doors, "door_4": Door("door_4", (1.7, 2.0), (1.5, 2.0), (1.9, 2.0),
                                                             ("room_1", "room_2"), {})})  # fmt: skip
    log = walk((0.4, 1.0), (1.7, 1.0), (1.7, 3.5))
    split = check_every_frame(topo, log)
    assert [c.door for c in split.crossings] == ["door_4"]
