"""The per-room pipeline on a rendered room of the demo house (exact depth): objects, positions, relations.

The same assertions run on renders at two resolutions and in three appearance styles, so that none of them
holds only for the look the defaults were first tried on.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tsm_kg.io.scannet import ScanNetSequence
from tsm_kg.perception.pipeline import build_room_graph
from tsm_kg.sim.appearance import Look
from tsm_kg.sim.layouts import demo_house
from tsm_kg.sim.render import render_room_sequence


def words(a: str, b: str) -> float:
    return 1.0 if a == b else 0.2  # a stand-in for the word vectors: distinct labels are far apart


def distance_to_box(p, obj) -> float:
    """Distance from point ``p`` (map frame) to the true box of ``obj`` (0 inside)."""
    c, half = np.asarray(obj.centre_map), np.asarray(obj.size) / 2
    d = np.asarray(p) - c
    cy, sy = math.cos(-obj.yaw), math.sin(-obj.yaw)
    d = np.array([cy * d[0] - sy * d[1], sy * d[0] + cy * d[1], d[2]])
    return float(np.linalg.norm(np.maximum(np.abs(d) - half, 0.0)))


CASES = {
    "160x120-checker": ((160, 120), Look()),
    "240x180-textured": ((240, 180), Look(style="textured", blur=(5, 15), defocus=0.3)),
    "160x120-photo": ((160, 120), Look(style="photo", blur=(4, 12), defocus=0.3)),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def dining(request, tmp_path_factory):
    size, look = CASES[request.param]
    out = tmp_path_factory.mktemp("scan") / "room_2"
    truth = render_room_sequence(demo_house(), "room_2", out, n_frames=48, size=size, seed=1, look=look)
    result = build_room_graph(ScanNetSequence(out, lazy_labels=True), progress=False, room_id="room_2",
                              word_similarity=words)  # fmt: skip
    return truth, result


def _instances(result):
    """Per object id, the true instance most of its node's observations carried."""
    return {oid: result.nodes.nodes[key].instances.most_common(1)[0][0] for key, oid in result.ids.items()}


def test_every_piece_is_one_node(dining):
    truth, result = dining
    instance_of = _instances(result)
    # six identical chairs around the table stay six nodes; every piece is found once
    assert sorted(instance_of.values()) == sorted(o.instance for o in truth.objects)
    assert sum(o.label == "chair" for o in result.graph.objects) == 6
    assert result.report.objects == len(truth.objects) == 12 < result.report.detections_kept


def test_labels_and_positions_within_5cm_on_noise_free_depth(dining):
    truth, result = dining
    by_instance = {o.instance: o for o in truth.objects}
    pairs = [(result.graph.object(oid), by_instance[inst]) for oid, inst in _instances(result).items()]
    assert len(pairs) == 12
    assert [(o.label, t.label) for o, t in pairs if o.label != t.label] == []
    # the reported position is the middle of what was seen of the piece: it lies on (or in) the true box
    far = [(o.id, t.furniture_id, round(distance_to_box(o.position, t), 3)) for o, t in pairs
           if distance_to_box(o.position, t) > 0.05]  # fmt: skip
    assert far == []


def test_relations_of_the_dining_room(dining):
    truth, result = dining
    graph, report = result.graph, result.report
    rels = {(graph.object(r.subject).label, r.predicate, graph.object(r.object).label) for r in graph.relations}
    assert {("cup", "on", "table"), ("bowl", "on", "table"), ("vase", "on", "cabinet"), ("table", "under", "cup"),
            ("chair", "next_to", "table")} <= rels  # fmt: skip
    assert not any(p == "on" and s == o for s, p, o in rels)
    assert report.frame == "map" and report.no_pose == len(truth.no_pose)
    assert report.blurry >= 1 and report.groups >= 2
