"""The relation prior: eqs. 18-19 by hand, its JSON file, the shipped default, counting one from Visual Genome."""

from __future__ import annotations

import json
import math

import pytest

from tsm_kg.errors import FormatError
from tsm_kg.perception.prior import (
    PredicateStats,
    RelationPrior,
    build_prior_from_vg,
    default_prior,
    gaussian,
    load_prior,
    pixel_distance,
    save_prior,
)


def test_gaussian_eq19_by_hand():
    # phi_{0.3, 0.1^2}(0.5) = exp(-2) / sqrt(2 pi 0.01) = 0.135335 * 3.989423
    assert gaussian(0.5, 0.3, 0.1) == pytest.approx(0.539910, abs=1e-6)
    assert gaussian(0.3, 0.3, 0.1) == pytest.approx(3.989423, abs=1e-6)


def test_pixel_distance_by_hand():
    # centres (1, 1) and (5, 1); union box 6 x 2 -> diagonal sqrt(40)
    assert pixel_distance((0, 0, 2, 2), (4, 0, 6, 2)) == pytest.approx(4 / math.sqrt(40))
    # concentric boxes: distance 0; resizing both boxes keeps d the same
    assert pixel_distance((0, 0, 10, 10), (4, 4, 6, 6)) == 0.0
    assert pixel_distance((0, 0, 20, 20), (8, 0, 12, 4)) == pytest.approx(pixel_distance((0, 0, 10, 10), (4, 0, 6, 2)))

def test_prior_round_trip(tmp_path):
    prior = RelationPrior(
        {("cup", "table"): {"on": PredicateStats(0.75, 0.3, 0.12, 3)}, ("chair", "desk"): {"next_to": PredicateStats(1.0, 0.45, 0.1, 1)}},
        "test",
    )
    save_prior(prior, tmp_path / "p.json")
    back = load_prior(tmp_path / "p.json")
    assert back.pairs == prior.pairs and back.source == "test"


def test_default_prior_ships_indoor_pairs():
    prior = default_prior()
    assert prior.probability("cup", "on", "table", prior.stats("cup", "on", "table").mu) == pytest.approx(0.75)
    assert prior.knows_pair("chair", "table") and prior.knows_pair("pillow", "bed")
    for by_predicate in prior.pairs.values():
        assert sum(s.p for s in by_predicate.values()) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "content, match",
    [
        (None, "does not exist"),
        ("{not json", "not readable JSON"),
        ('{"format": "other"}', "'format' must be"),
        ('{"format": "tsm-kg-relation-prior", "pairs": {}}', "'pairs' must be a list"),
        ('{"format": "tsm-kg-relation-prior", "pairs": [{"subject": "a"}]}', r"pairs\[0\] is missing"),
        (
            '{"format": "tsm-kg-relation-prior", "pairs": [{"subject": "a", "object": "b", '
            '"predicates": {"on": {"p": 1.5, "mu": 0, "sigma": 1}}}]}',
            "predicate 'on' needs 0 <= p <= 1",
        ),
    ],
)
def test_load_prior_errors(tmp_path, content, match):
    path = tmp_path / "prior.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(FormatError, match=match):
        load_prior(path)

# --------------------------------------------------------------------------- Visual Genome


def _write_vg(folder):
    """Two images: cup on table (twice, d 0.1 and 0.3), cup near table once, a chair next to a table by object_id."""
    objects = [
        {"image_id": 1, "objects": [{"object_id": 10, "x": 0, "y": 0, "w": 4, "h": 4, "names": ["Chair"]},
                                    {"object_id": 11, "x": 8, "y": 0, "w": 4, "h": 4, "names": ["table"]}]},
        {"image_id": 2, "objects": []},
    ]  # fmt: skip

    def end(name, cx, cy, w, h):
        return {"name": name, "x": cx - w / 2, "y": cy - h / 2, "w": w, "h": h}

    # Both boxes centred on x = 0; the table 10 x 10 holds the 1 x 1 cup, so the union is the table (diag sqrt(200)).
    diag = math.sqrt(200)
    rels = [
        {"image_id": 1, "relationships": [
            {"predicate": "ON", "subject": end("cup", 0, -0.1 * diag, 1, 1), "object": end("table", 0, 0, 10, 10)},
            {"predicate": "next to", "subject": {"object_id": 10}, "object": {"object_id": 11}},
        ]},
        {"image_id": 2, "relationships": [
            {"predicate": "on", "subject": end("cup", 0, -0.3 * diag, 1, 1), "object": end("table", 0, 0, 10, 10)},
            {"predicate": "near", "subject": end("cup", 0, 0, 2, 2), "object": end("table", 0, 0, 10, 10)},
        ]},
    ]  # fmt: skip
    (folder / "objects.json").write_text(json.dumps(objects))
    (folder / "relationships.json").write_text(json.dumps(rels))


def test_build_prior_from_vg_by_hand(tmp_path):
    _write_vg(tmp_path)
    prior = build_prior_from_vg(tmp_path)
    on = prior.stats("cup", "on", "table")
    # 2 of the 3 cup-table relations are "on"; d = 0.1 and 0.3 -> mu 0.2, sigma 0.1
    assert on.p == pytest.approx(2 / 3) and on.count == 2
    assert on.mu == pytest.approx(0.2) and on.sigma == pytest.approx(0.1)
    near = prior.stats("cup", "near", "table")
    assert near.p == pytest.approx(1 / 3) and near.mu == 0.0 and near.sigma == 0.05  # sigma_min
    # resolved through objects.json: centres 4 apart, union 12 x 4
    nt = prior.stats("chair", "next_to", "table")
    assert nt.p == 1.0 and nt.mu == pytest.approx(8 / math.sqrt(160))
    assert len(build_prior_from_vg(tmp_path, min_count=2)) == 1  # only cup-table has >= 2
    assert len(build_prior_from_vg(tmp_path, classes=["cup", "table"])) == 1


def test_build_prior_from_vg_resolves_bare_ids_from_other_relationships(tmp_path):
    rels = [{"image_id": 1, "relationships": [
        {"predicate": "near", "subject": {"object_id": 7}, "object": {"object_id": 8}},
        {"predicate": "on", "subject": {"object_id": 7, "name": "lamp", "x": 0, "y": 0, "w": 2, "h": 2},
         "object": {"object_id": 8, "names": ["desk"], "x": 0, "y": 2, "w": 2, "h": 2}},
    ]}]  # fmt: skip
    (tmp_path / "relationships.json").write_text(json.dumps(rels))
    prior = build_prior_from_vg(tmp_path)  # no objects.json needed
    assert prior.stats("lamp", "near", "desk").p == 0.5 and prior.stats("lamp", "on", "desk").p == 0.5


def test_build_prior_from_vg_errors(tmp_path):
    with pytest.raises(FormatError, match="relationships.json does not exist"):
        build_prior_from_vg(tmp_path)
    (tmp_path / "relationships.json").write_text('{"a": 1}')
    with pytest.raises(FormatError, match="must hold a JSON list"):
        build_prior_from_vg(tmp_path)
    (tmp_path / "relationships.json").write_text('[{"image_id": 1, "relationships": [{"predicate": "on", "subject": {"object_id": 5}, "object": {"object_id": 6}}]}]')
    with pytest.raises(FormatError, match="objects.json does not resolve it"):
        build_prior_from_vg(tmp_path)


def test_cli_priors(tmp_path, capsys):
    import argparse

    from tsm_kg.cli import perception, run

    _write_vg(tmp_path)
    parser = argparse.ArgumentParser(prog="tsm-kg")
    perception.register(parser.add_subparsers())
    out = tmp_path / "prior.json"
    args = parser.parse_args(["priors", "--vg", str(tmp_path), "-o", str(out)])
    assert run(lambda: args.func(args), "tsm-kg") == 0
    assert "2 class pairs, 3 predicates" in capsys.readouterr().out
    assert load_prior(out).stats("cup", "on", "table").count == 2
    args = parser.parse_args(["priors", "--vg", str(tmp_path / "missing"), "-o", str(out)])
    assert run(lambda: args.func(args), "tsm-kg") == 2
    assert "relationships.json does not exist" in capsys.readouterr().err
