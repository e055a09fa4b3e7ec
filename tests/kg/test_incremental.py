"""Incremental reasoning: after any sequence of edits the inferred graph equals a full materialisation."""

from __future__ import annotations

import random
from dataclasses import replace

import pytest
from pyoxigraph import Literal, NamedNode, Quad, Store, Triple

from tsm_kg.io.rdf import iris
from tsm_kg.io.rdf.vocab import TSM
from tsm_kg.kg import reason

NAME = "fx"
D = iris.map_prefix(NAME)
ASSERTED, INFERRED = iris.graph_iri(NAME), iris.inferred_graph_iri(NAME)
#: Predicates the random edits draw from: every one some rule reads or writes, and one none uses.
PREDICATES = ("on", "in", "locatedIn", "contains", "nextTo", "near", "above", "below", "behind", "inFrontOf",
              "under", "hasPart", "relatedTo", "firstRoom", "secondRoom", "adjacentTo", "x")
ROOMS = ("kitchen", "hall", "bath")
THINGS = ("cup", "table", "box", "apple", "rug", "lamp", "shelf", "door_a", "door_b")


def n(local):
    return NamedNode(D + local)


def store_with(triples):
    store = Store()
    store.add_graph(ASSERTED)
    store.extend(Quad(t.subject, t.predicate, t.object, ASSERTED) for t in triples)
    reason.materialize(store, NAME)
    return store


def inferred(store):
    return {q.triple for q in store.quads_for_pattern(None, None, None, INFERRED)}


def asserted(store):
    return {q.triple for q in store.quads_for_pattern(None, None, None, ASSERTED)}


def full(store):
    """The inferred graph materialised from scratch from ``store``'s asserted graph."""
    return inferred(store_with(asserted(store)))


def random_triple(rng):
    p = rng.choice(PREDICATES)
    if p == "x":
        return Triple(n(rng.choice(THINGS)), TSM.x, Literal(rng.random()))
    if p in ("firstRoom", "secondRoom"):
        return Triple(n(rng.choice(("door_a", "door_b"))), TSM[p], n(rng.choice(ROOMS)))
    if p == "adjacentTo":
        return Triple(n(rng.choice(ROOMS)), TSM.adjacentTo, n(rng.choice(ROOMS)))
    obj = rng.choice(ROOMS) if p in ("locatedIn",) and rng.random() < 0.6 else rng.choice(THINGS)
    return Triple(n(rng.choice(THINGS)), TSM[p], n(obj))


@pytest.mark.parametrize("seed", range(6))
def test_random_edit_sequences_equal_full_materialisation(seed):
    rng = random.Random(seed)
    start = {random_triple(rng) for _ in range(25)}
    store = store_with(start)
    checked = 0
    for _ in range(12):
        current = sorted(asserted(store), key=str)
        removed = rng.sample(current, k=min(len(current), rng.randint(0, 3)))
        added = [random_triple(rng) for _ in range(rng.randint(0, 3))]
        step = reason.update_inferred(store, NAME, added, removed)
        assert asserted(store) == (set(current) - set(removed)) | set(added)
        assert inferred(store) == full(store), f"seed {seed}, step {checked}: {step}"
        checked += 1
    assert checked == 12


def test_a_change_no_rule_reads_reruns_nothing():
    store = store_with([Triple(n("cup"), TSM.on, n("table")), Triple(n("table"), TSM.locatedIn, n("kitchen"))])
    before = inferred(store)
    step = reason.update_inferred(store, NAME, [Triple(n("cup"), TSM.x, Literal(1.5))], [])
    assert (step.rules, step.added, step.removed, step.full) == ((), 0, 0, False)
    assert inferred(store) == before and Triple(n("cup"), TSM.x, Literal(1.5)) in asserted(store)


def test_a_moved_cup_reruns_only_the_object_rules_over_the_two_rooms():
    triples = [Triple(n("door_a"), TSM.firstRoom, n("kitchen")), Triple(n("door_a"), TSM.secondRoom, n("hall")),
               Triple(n("table"), TSM.locatedIn, n("kitchen")), Triple(n("cup"), TSM.on, n("table")),
               Triple(n("box"), TSM.locatedIn, n("hall")), Triple(n("rug"), TSM.locatedIn, n("bath")),
               Triple(n("lamp"), TSM.nextTo, n("rug"))]
    store = store_with(triples)
    moved = reason.update_inferred(store, NAME, [Triple(n("cup"), TSM.on, n("box"))], [Triple(n("cup"), TSM.on, n("table"))])
    assert "door_adjacency" not in moved.rules and "on_chain" in moved.rules
    # the cup, the table and the kitchen; the box and the hall: not the bath, its rug and lamp, nor the doors
    assert moved.region == 5 and not moved.full
    assert Triple(n("cup"), TSM.locatedIn, n("hall")) in inferred(store)
    assert Triple(n("cup"), TSM.locatedIn, n("kitchen")) not in inferred(store)
    assert inferred(store) == full(store)


def test_an_asserted_triple_leaves_the_inferred_graph_and_comes_back_when_retracted():
    base = [Triple(n("cup"), TSM["in"], n("box"))]
    store = store_with(base)
    t = Triple(n("cup"), TSM.locatedIn, n("box"))
    assert t in inferred(store)
    reason.update_inferred(store, NAME, [t], [])
    assert t not in inferred(store) and t in asserted(store)
    reason.update_inferred(store, NAME, [], [t])
    assert t in inferred(store) and t not in asserted(store)


def test_rule_analysis_locality_and_fallbacks(tmp_path):
    ops = [op for r in reason.rules() for op in reason._operations(r)]
    assert ops and all(op.local for op in ops)
    pfx = "PREFIX tsm: <https://w3id.org/tsm-kg/ontology#>\n"

    def rule(name, text):
        return reason.Rule(name, tmp_path / f"9_{name}.ru", pfx + text)

    unjoined = rule("far", "INSERT { ?a tsm:near ?c } WHERE { ?a tsm:on ?b . ?c tsm:on ?d }")
    headless = rule("head", "INSERT { ?a tsm:near ?z } WHERE { ?a tsm:on ?b }")
    opaque = rule("odd", "INSERT { ?a tsm:near ?b } WHERE { ?a ?p ?b }")
    assert not reason._operations(unjoined)[0].local and not reason._operations(headless)[0].local
    triples = [Triple(n("cup"), TSM.on, n("table")), Triple(n("rug"), TSM.on, n("floor"))]
    cases = ((unjoined, None, False, Triple(n("box"), TSM.near, n("cup"))),
             (opaque, None, True, Triple(n("shelf"), TSM.near, n("box"))))
    for extra, want_region, want_full, want in cases:
        chosen = (reason.rule("symmetric"), extra)
        store = Store()
        store.extend(Quad(t.subject, t.predicate, t.object, ASSERTED) for t in triples)
        reason._materialize(store, NAME, chosen)
        step = reason._update(store, NAME, [Triple(n("box"), TSM.on, n("shelf"))], [], chosen)
        assert (step.region, step.full) == (want_region, want_full)
        assert want in inferred(store)
        fresh = Store()
        fresh.extend(Quad(t.subject, t.predicate, t.object, ASSERTED) for t in asserted(store))
        reason._materialize(fresh, NAME, chosen)
        assert inferred(store) == inferred(fresh)


def test_tsm_store_update_equals_adding_the_new_map(flat, living_flat):
    from tsm_kg.kg.store import TsmStore

    moved = living_flat.rooms["room_1"].scene_graph.object("obj_2")
    bedroom = living_flat.rooms["room_3"]
    rooms = dict(living_flat.rooms)
    # the cup moves on: out of the kitchen's scene graph (with its relation) into the bedroom's
    kitchen = rooms["room_1"].scene_graph
    rooms["room_1"] = replace(rooms["room_1"], scene_graph=replace(
        kitchen, objects=tuple(o for o in kitchen.objects if o.id != "obj_2"),
        relations=tuple(r for r in kitchen.relations if "obj_2" not in (r.subject, r.object))))
    rooms["room_3"] = replace(bedroom, scene_graph=replace(bedroom.scene_graph, objects=bedroom.scene_graph.objects + (moved,)))
    later = replace(living_flat, topo=replace(living_flat.topo, rooms=rooms))
    store = TsmStore.of(flat)
    step = store.update(later)
    assert step.region is not None and step.region < 20
    fresh = TsmStore.of(later)
    graphs = lambda s: {q for q in s.store.quads_for_pattern(None, None, None, None)}  # noqa: E731
    assert graphs(store) == graphs(fresh)
    assert store.tsm() == later
    assert [r["label"].value for r in store.select("objects_in", room="room_3")].count("cup") == 1


def test_tsm_store_update_when_the_topology_changes_too(flat, living_flat):
    from tsm_kg.kg.store import TsmStore

    later = replace(living_flat, topo=replace(living_flat.topo, edges=living_flat.edges[:-2]))
    store = TsmStore.of(flat)
    store.update(later)
    graphs = lambda s: set(s.store.quads_for_pattern(None, None, None, None))  # noqa: E731
    assert graphs(store) == graphs(TsmStore.of(later))


def test_a_change_of_most_of_a_large_map_is_reasoned_from_scratch(monkeypatch):
    monkeypatch.setattr(reason, "FULL_MIN", 10)
    triples = [Triple(n(f"cup{i}"), TSM.on, n("table")) for i in range(12)] + [Triple(n("table"), TSM.locatedIn, n("hall"))]
    store = store_with(triples)
    big = reason.update_inferred(store, NAME, [Triple(n(f"cup{i}"), TSM.on, n("box")) for i in range(6)],
                                 [Triple(n(f"cup{i}"), TSM.on, n("table")) for i in range(6)])
    assert big.full and big.region is None and inferred(store) == full(store)
    small = reason.update_inferred(store, NAME, [Triple(n("box"), TSM.locatedIn, n("hall"))], [])
    assert not small.full and inferred(store) == full(store)
