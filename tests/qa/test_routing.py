"""Route answers against networkx as the oracle: every pair of nodes of three maps, distances and paths.

The oracle is the paper's rule written out as a plain graph for each pair: a route may leave only its
source room (LR), enter only its target room (ER) and otherwise go door to door (CR). networkx's
Dijkstra on that graph gives the shortest distance; the route index and the question answerer must
give the same distance and a path that the oracle graph holds, edge by edge.
"""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import networkx as nx
import pytest

from tsm_kg.errors import NoRouteError, UnknownNodeError
from tsm_kg.model import Behavior
from tsm_kg.topology.routes import RouteIndex

ROOT = Path(__file__).resolve().parents[2]


def oracle(topo, source, target):
    g = nx.DiGraph()
    g.add_nodes_from(topo.node_ids())
    for e in topo.edges:
        if e.source in topo.rooms and (e.source != source or e.behavior is not Behavior.LR):
            continue
        if e.target in topo.rooms and (e.target != target or e.behavior is not Behavior.ER):
            continue
        if not g.has_edge(e.source, e.target) or e.distance < g[e.source][e.target]["weight"]:
            g.add_edge(e.source, e.target, weight=e.distance)
    return g


def check_all_pairs(topo):
    index = RouteIndex(topo)
    reachable = 0
    for s, t in itertools.product(list(topo.node_ids()), repeat=2):
        g = oracle(topo, s, t)
        try:
            want = nx.dijkstra_path_length(g, s, t)
        except nx.NetworkXNoPath:
            with pytest.raises(NoRouteError, match=f"no route from {s} "):
                index.route(s, t)
            continue
        got = index.route(s, t)
        assert math.isclose(got.distance, want, rel_tol=1e-12, abs_tol=1e-12), (s, t)
        assert got.nodes[0] == s and got.nodes[-1] == t
        steps = list(zip(got.nodes, got.nodes[1:]))
        assert all(g.has_edge(a, b) for a, b in steps), (s, t, got.nodes)
        assert math.isclose(sum(g[a][b]["weight"] for a, b in steps), want, rel_tol=1e-12, abs_tol=1e-12)
        reachable += 1
    return reachable


def test_small_house(tsm):
    assert check_all_pairs(tsm.topo) == 10 * 10


def test_demo_house():
    from tsm_kg.io import tsmjson
    from tsm_kg.resources import package_file

    demo = tsmjson.read(package_file("demo_tsm.json"))
    assert check_all_pairs(demo.topo) == 15 * 15
    # the paper's example route (Figure 3)
    assert RouteIndex(demo.topo).route("room_3", "room_8").nodes == ("room_3", "door_3", "door_5", "door_7", "room_8")


def test_generated_grid_with_ties_and_parallel_edges():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from qa import generate  # bench/qa.py: a grid of equal rooms, so many routes tie
    finally:
        sys.path.pop(0)
    tsm = generate(25, 100)
    assert check_all_pairs(tsm.topo) > 1000


def test_route_answers_match_the_oracle(km, tsm):
    for s, t in [("room_3", "room_5"), ("room_4", "room_1"), ("room_1", "room_4"), ("room_5", "room_3")]:
        a = km.ask(f"how do I get from {s} to {t}")
        want = nx.dijkstra_path_length(oracle(tsm.topo, s, t), s, t)
        assert a.intent == "route" and a.results["nodes"][0] == s and a.results["nodes"][-1] == t
        assert math.isclose(a.results["distance"], want)


def test_disconnected_and_unknown(tsm):
    from tsm_kg.model import TSM, Room, TopoMap

    t = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (0, 0)), "room_2": Room("room_2", "hall_1", (1, 0))}, {}))
    with pytest.raises(NoRouteError, match=r"no route from room_1 \(kitchen_1\) to room_2 \(hall_1\)"):
        RouteIndex(t.topo).route("room_1", "room_2")
    with pytest.raises(UnknownNodeError, match="no node 'room_9' in the map"):
        RouteIndex(tsm.topo).route("room_1", "room_9")
    assert RouteIndex(tsm.topo).route("room_2", "room_2").text == "already at corridor_1"
