"""The per-map route index gives exactly the routes of tsm_kg.topology.routes.route, for every pair of nodes."""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import pytest

from tsm_kg.errors import NoRouteError, UnknownNodeError
from tsm_kg.qa.routing import RouteIndex
from tsm_kg.topology.routes import route

ROOT = Path(__file__).resolve().parents[2]


def same_routes(topo):
    index = RouteIndex(topo)
    nodes = list(topo.node_ids())
    checked = 0
    for s, g in itertools.product(nodes, nodes):
        try:
            want = route(topo, s, g)
        except NoRouteError:
            with pytest.raises(NoRouteError, match=f"no route from {s} "):
                index.route(s, g)
            continue
        assert index.route(s, g) == want, (s, g)
        checked += 1
    return checked


def test_small_house(tsm):
    assert same_routes(tsm.topo) == 10 * 10


def test_demo_house():
    from tsm_kg.io import tsmjson

    demo = tsmjson.read(ROOT / "tsm_kg" / "data" / "demo_tsm.json")
    assert same_routes(demo.topo) == 15 * 15
    assert RouteIndex(demo.topo).route("room_3", "room_8").nodes == ("room_3", "door_3", "door_5", "door_7", "room_8")


def test_generated_grid_with_ties_and_parallel_edges():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from qa import generate  # bench/qa.py: a grid of equal rooms, so many routes tie
    finally:
        sys.path.pop(0)
    tsm = generate(16, 16)
    assert same_routes(tsm.topo) > 1000


def test_disconnected_and_unknown(tsm):
    from tsm_kg.model import TSM, Room, TopoMap

    t = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (0, 0)), "room_2": Room("room_2", "hall_1", (1, 0))}, {}))
    with pytest.raises(NoRouteError, match=r"no route from room_1 \(kitchen_1\) to room_2 \(hall_1\)"):
        RouteIndex(t.topo).route("room_1", "room_2")
    with pytest.raises(UnknownNodeError, match="no node 'room_9' in the map"):
        RouteIndex(tsm.topo).route("room_1", "room_9")
    assert RouteIndex(tsm.topo).route("room_2", "room_2").text == "already at corridor_1"
