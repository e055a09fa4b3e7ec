"""Runtime reasoning: the ontology's useful axioms as SPARQL UPDATE rules, run to a fixpoint.

Each rule is a file ``queries/rules/NN_<name>.ru`` (loaded by ``<name>``;
``NN`` fixes the order) holding plain ``INSERT { } WHERE { }`` operations
over the default graph. :func:`infer_triples` runs them in a scratch
pyoxigraph store that holds one map's asserted triples, round after round,
until a round adds nothing, and keeps what they added: the *inferred*
triples, which :func:`materialize` writes into the map's own inferred named
graph so the asserted graph stays exactly what the TSM says.

The rules mirror OWL 2 axioms of ``ontology/tsm.ttl`` (a test checks each
against HermiT): ``tsm:in`` under ``tsm:locatedIn``, the chain ``tsm:on`` o
``tsm:locatedIn``, transitivity of ``tsm:locatedIn``, ``tsm:contains`` as its
inverse, symmetric ``tsm:nextTo`` / ``tsm:near`` / ``tsm:adjacentTo``, the
inverse pairs above/below and behind/inFrontOf, ``tsm:relatedTo`` over every
relation, and door adjacency.

:func:`check` runs HermiT through owlready2 (Java) for consistency and
classification; it is for tests and ``tsm-kg reason --check``, never for the
question path.

Examples
--------
>>> [r.name for r in rules()][:3]
['in_located', 'on_chain', 'transitive_located_in']
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pyoxigraph import BlankNode, Literal, NamedNode, Quad, RdfFormat, Store, Triple, parse

from tsm_kg.errors import QueryError, TsmError
from tsm_kg.io.rdf import iris
from tsm_kg.kg.sparqltok import RDF_TYPE_IRI, tokens
from tsm_kg.resources import data_dir

if TYPE_CHECKING:  # pragma: no cover
    from tsm_kg.model import TSM

_RULE_FILE = re.compile(r"(\d+)_([a-z][a-z0-9_]*)\.ru\Z")
#: Rounds after which a fixpoint that has not been reached is an error (the rules are monotone
#: and finite, so this only guards against a user rule that mints new terms each round).
MAX_ROUNDS = 100


@dataclass(frozen=True)
class Rule:
    """One reasoning rule: its name, its file and its SPARQL UPDATE text."""

    name: str
    path: Path
    text: str


@dataclass(frozen=True)
class Inference:
    """What reasoning inferred for one map.

    ``quads`` are the inferred triples in the map's inferred graph;
    ``counts`` maps each rule name to the number of new triples it added
    (a triple is credited to the first rule that produced it); ``rounds``
    is the number of passes over the rules, the last of which added nothing.
    """

    quads: list[Quad]
    counts: dict[str, int]
    rounds: int
    seconds: float

    @property
    def total(self) -> int:
        return sum(self.counts.values())


@cache
def rules() -> tuple[Rule, ...]:
    """The reasoning rules of ``queries/rules/``, in file order."""
    folder = data_dir("queries") / "rules"
    out = []
    for path in sorted(folder.glob("*.ru")):
        m = _RULE_FILE.match(path.name)
        if not m:
            raise TsmError(f"rule file {path} is not named NN_<name>.ru")
        out.append(Rule(m.group(2), path, path.read_text(encoding="utf-8")))
    return tuple(out)


def rule(name: str) -> Rule:
    """The rule called ``name``; :class:`QueryError` naming the known rules otherwise."""
    for r in rules():
        if r.name == name:
            return r
    raise QueryError(f"unknown rule {name!r}; rules: {', '.join(r.name for r in rules())}")


def _chosen(selected: Iterable[str] | None) -> tuple[Rule, ...]:
    return rules() if selected is None else tuple(rule(n) for n in selected)


@dataclass(frozen=True)
class _Op:
    """One ``INSERT { } WHERE { }`` operation of a rule, with the predicates it reads and writes.

    ``reads`` / ``writes`` are ``None`` when the text is not a plain
    insert over fixed predicates (a variable predicate, a path, FILTER, ...):
    such an operation runs every round and is taken to change anything.
    ``local`` says that the operation's body (each branch of a UNION) is
    one connected pattern and holds every term of its template, so what it
    infers joins resources that its input already joins (see
    :func:`update_inferred`).
    """

    rule: Rule
    text: str
    reads: frozenset[str] | None
    writes: frozenset[str] | None
    local: bool = False


def _operations(r: Rule) -> list[_Op]:
    """Split a rule into its operations and find each one's predicates; one opaque op if unsure.

    Knowing which predicates an operation reads lets the fixpoint skip it in
    a round where none of them changed since it last ran: it would add
    nothing (the rules are monotone inserts), so the result, the counts and
    the number of rounds stay those of running every rule every round.
    """
    whole = [_Op(r, r.text, None, None)]
    toks = tokens(r.text)
    prefixes: dict[str, str] = {}
    i = 0
    while i < len(toks) and toks[i][1].upper() in ("PREFIX", "BASE"):
        if toks[i][1].upper() == "BASE" or i + 2 >= len(toks) or toks[i + 1][0] != "pname" or toks[i + 2][0] != "iri":
            return whole
        prefixes[toks[i + 1][1][:-1]] = toks[i + 2][1][1:-1]
        i += 3
    prologue = r.text[:toks[i][2]] if i < len(toks) else r.text
    ops: list[_Op] = []
    while i < len(toks):
        # INSERT { template } WHERE { body } (;)?
        if toks[i][1].upper() != "INSERT" or i + 1 >= len(toks) or toks[i + 1][1] != "{":
            return whole
        t_end = _group_end(toks, i + 1)
        if t_end < 0 or t_end + 2 >= len(toks) or toks[t_end + 1][1].upper() != "WHERE" or toks[t_end + 2][1] != "{":
            return whole
        b_end = _group_end(toks, t_end + 2)
        if b_end < 0:
            return whole
        writes = _predicates(toks[i + 2:t_end], prefixes)
        reads = _predicates(toks[t_end + 3:b_end], prefixes)
        text = prologue + r.text[toks[i][2]:toks[b_end][3]]
        local = _is_local(toks[i + 2:t_end], toks[t_end + 3:b_end])
        ops.append(_Op(r, text, reads, writes, local and reads is not None and writes is not None))
        i = b_end + 1
        if i < len(toks) and toks[i][1] == ";":
            i += 1
    return ops or whole


def _group_end(toks: list[tuple[str, str, int, int]], at: int) -> int:
    depth = 0
    for j in range(at, len(toks)):
        if toks[j][1] == "{":
            depth += 1
        elif toks[j][1] == "}":
            depth -= 1
            if depth == 0:
                return j
    return -1


def _predicates(toks: list[tuple[str, str, int, int]], prefixes: dict[str, str]) -> frozenset[str] | None:
    """The fixed predicates of a group of plain triple patterns (UNION allowed); ``None`` otherwise."""
    out: set[str] = set()
    pos = "s"
    for kind, value, _, _ in toks:
        if value in ("{", "}") or value.upper() == "UNION":
            pos = "s"
        elif value == ".":
            pos = "s"
        elif value == ";" and pos == "after":
            pos = "p"
        elif value == "," and pos == "after":
            pos = "o"
        elif value in ("/", "+", "*") and pos in ("o", "p"):
            # a sequence or closure path of fixed predicates (tsm:on+/tsm:locatedIn) reads each of them
            pos = "p" if value == "/" else "o"
        elif kind in ("iri", "pname", "var", "lit", "num") or (kind == "word" and value == "a"):
            if pos == "s" and kind in ("iri", "pname", "var"):
                pos = "p"
            elif pos == "p":
                if kind == "iri":
                    out.add(value[1:-1])
                elif kind == "pname" and value.split(":", 1)[0] in prefixes:
                    pfx, local = value.split(":", 1)
                    out.add(prefixes[pfx] + local)
                elif value == "a":
                    out.add(RDF_TYPE_IRI)
                else:
                    return None
                pos = "o"
            elif pos == "o":
                pos = "after"
            else:
                return None
        else:
            return None
    return frozenset(out)


_TERM = ("iri", "pname", "var")


def _triple_patterns(toks: list[tuple[str, str, int, int]]) -> list[tuple[str, str]] | None:
    """``(subject, object)`` of each triple pattern of a plain group (``;`` and ``,`` lists, fixed paths); else None."""
    out: list[tuple[str, str]] = []
    i, n = 0, len(toks)
    while i < n:
        if toks[i][0] not in _TERM:
            return None
        subject = toks[i][1]
        i += 1
        while True:
            j = i
            while j < n and (toks[j][0] in ("iri", "pname") or toks[j][1] in ("a", "/", "+", "*")):
                j += 1
            if j == i:
                return None
            i = j
            while True:
                if i >= n or toks[i][0] not in _TERM + ("lit", "num"):
                    return None
                out.append((subject, toks[i][1]))
                i += 1
                if i < n and toks[i][1] == ",":
                    i += 1
                    continue
                break
            if i < n and toks[i][1] == ";":
                i += 1
                continue
            break
        if i < n:
            if toks[i][1] != ".":
                return None
            i += 1
    return out


def _branches(toks: list[tuple[str, str, int, int]]) -> list[list[tuple[str, str]]] | None:
    """The triple patterns of a WHERE body: one plain group, or ``{ } UNION { } ...``; None for anything else."""
    if not toks or toks[0][1] != "{":
        patterns = _triple_patterns(toks)
        return None if patterns is None else [patterns]
    out = []
    i = 0
    while i < len(toks):
        end = _group_end(toks, i) if toks[i][1] == "{" else -1
        patterns = None if end < 0 else _triple_patterns(toks[i + 1:end])
        if patterns is None:
            return None
        out.append(patterns)
        i = end + 1
        if i < len(toks):
            if toks[i][1].upper() != "UNION":
                return None
            i += 1
    return out


def _is_local(template: list[tuple[str, str, int, int]], body: list[tuple[str, str, int, int]]) -> bool:
    """Whether every branch of ``body`` is connected and holds every term of ``template``."""
    head = _triple_patterns(template)
    branches = _branches(body)
    if not head or not branches:
        return False
    head_terms = {t for pattern in head for t in pattern}
    for patterns in branches:
        if not patterns:
            return False
        parent: dict[str, str] = {}

        def find(x: str) -> str:
            while parent.setdefault(x, x) != x:
                x = parent[x]
            return x

        for a, b in patterns:
            parent[find(a)] = find(b)
        if len({find(t) for t in parent}) != 1 or not head_terms <= set(parent):
            return False
    return True


#: Scratch graph holding the asserted triples the rules could also derive (to tell inferred ones apart).
_ASSERTED = NamedNode("urn:x-tsm-kg:asserted")


def _count(scratch: Store, predicates: Iterable[str] | None) -> dict[str | None, int]:
    """Triples of the scratch store's default graph per predicate (``None``: all of them)."""
    if predicates is None:
        rows = scratch.query("SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }")
        return {None: int(next(iter(rows))["n"].value)}
    preds = sorted(predicates)
    out: dict[str | None, int] = dict.fromkeys(preds, 0)
    if preds:
        values = " ".join(f"<{p}>" for p in preds)
        rows = scratch.query(f"SELECT ?p (COUNT(*) AS ?n) WHERE {{ VALUES ?p {{ {values} }} ?s ?p ?o }} GROUP BY ?p")
        for row in rows:
            out[row["p"].value] = int(row["n"].value)
    return out


def _run_ops(scratch: Store, ops: list[_Op], counts: dict[str, int], written: set[str] | None) -> int:
    """Run ``ops`` over ``scratch`` round after round until a round adds nothing; return the rounds.

    In a round an operation runs only if a predicate it reads has changed
    since it last ran (semi-naive at the level of predicates); ``counts``
    gains each rule's new triples.
    """
    sizes = _count(scratch, written)
    changed_at: dict[str | None, int] = {}  # predicate (None: any) -> clock of the run that last changed it
    started = [-1] * len(ops)
    clock = 0
    rounds = 0
    while True:
        rounds += 1
        added = 0
        for k, op in enumerate(ops):
            if started[k] >= 0 and op.reads is not None:
                last = max([changed_at.get(p, -1) for p in op.reads] + [changed_at.get(None, -1)])
                if last < started[k]:
                    continue  # nothing it reads changed since it last ran: it would add nothing
            clock += 1
            started[k] = clock
            try:
                scratch.update(op.text)
            except SyntaxError as exc:
                raise QueryError(f"rule {op.rule.name} ({op.rule.path}): {exc}") from None
            after = _count(scratch, written if op.writes is None else op.writes)
            new = 0
            for p, n in after.items():
                if n != sizes.get(p):
                    new += n - sizes.get(p, 0)
                    changed_at[p] = clock
            sizes.update(after)
            if op.writes is None and new:
                changed_at[None] = clock
            counts[op.rule.name] = counts.get(op.rule.name, 0) + new
            added += new
        if added == 0:
            return rounds
        if rounds >= MAX_ROUNDS:
            raise QueryError(f"reasoning did not reach a fixpoint in {MAX_ROUNDS} rounds")


def _fixpoint(asserted: bytes | list[Quad] | tuple[Store, NamedNode], chosen: tuple[Rule, ...]
              ) -> tuple[bytes, dict[str, int], int]:
    """Run ``chosen`` over the asserted triples until a round adds nothing.

    ``asserted`` is N-Triples bytes, default-graph quads, or a store and the
    named graph holding them (then only the triples whose predicate some rule
    reads or writes are copied to the scratch store). Returns the
    inferred triples (those the rules added, none of the asserted ones) as
    N-Triples bytes, the new triples per rule and the number of rounds.

    Everything per triple happens inside the store: the asserted triples with
    a predicate some rule writes are copied to a scratch named graph, and the
    inferred ones are the default graph's triples of those predicates not in
    that copy. In a round an operation runs only if a predicate it reads has
    changed since it last ran (semi-naive at the level of predicates).
    """
    ops = [op for r in chosen for op in _operations(r)]
    written: set[str] | None = set()
    used: set[str] | None = set()
    for op in ops:
        written = None if written is None or op.writes is None else written | op.writes
        used = None if used is None or op.reads is None or op.writes is None else used | op.reads | op.writes
    scratch = Store()
    if isinstance(asserted, tuple):
        # only the triples of predicates the rules read or write can change what they infer
        source, graph = asserted
        only = "" if used is None else "VALUES ?p { " + " ".join(f"<{p}>" for p in sorted(used)) + " } "
        data = source.query(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH {graph} {{ {only}?s ?p ?o }} }}")
        asserted = data.serialize(format=RdfFormat.N_TRIPLES) or b""
    if isinstance(asserted, bytes):
        if asserted:
            scratch.bulk_load(asserted, format=RdfFormat.N_TRIPLES, lenient=True)
    else:
        scratch.extend(asserted)
    values = "" if written is None else "VALUES ?p { " + " ".join(f"<{p}>" for p in sorted(written)) + " } "
    scratch.update(f"INSERT {{ GRAPH {_ASSERTED} {{ ?s ?p ?o }} }} WHERE {{ {values}?s ?p ?o }}")

    counts = {r.name: 0 for r in chosen}
    rounds = _run_ops(scratch, ops, counts, written)
    result = scratch.query(
        f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ {values}?s ?p ?o FILTER NOT EXISTS {{ GRAPH {_ASSERTED} {{ ?s ?p ?o }} }} }}"
    )
    return result.serialize(format=RdfFormat.N_TRIPLES) or b"", counts, rounds


def infer_triples(asserted: Iterable[Triple], selected: Iterable[str] | None = None) -> tuple[list[Triple], dict[str, int], int]:
    """Run the rules (all, or those named in ``selected``) to a fixpoint over ``asserted``.

    Returns the inferred triples (those not in ``asserted``), the new triples
    per rule, and the number of rounds.
    """
    chosen = _chosen(selected)
    data, counts, rounds = _fixpoint([Quad(t.subject, t.predicate, t.object) for t in asserted], chosen)
    return [q.triple for q in parse(data, format=RdfFormat.N_TRIPLES)], counts, rounds


def infer(tsm: TSM, selected: Iterable[str] | None = None) -> Inference:
    """Infer the triples of ``tsm``'s map; the quads lie in its inferred graph."""
    from tsm_kg.io.rdf.emit import ntriples

    return _infer(ntriples(tsm), tsm.name, _chosen(selected))[0]


def _infer(asserted: bytes | list[Quad] | tuple[Store, NamedNode], name: str, chosen: tuple[Rule, ...]) -> tuple[Inference, bytes]:
    start = time.perf_counter()
    data, counts, rounds = _fixpoint(asserted, chosen)
    graph = iris.inferred_graph_iri(name)
    tail = f" {graph} .\n".encode()
    nq = data.replace(b" .\n", tail) if data else b""
    quads = list(parse(nq, format=RdfFormat.N_QUADS)) if nq else []
    return Inference(quads, counts, rounds, time.perf_counter() - start), nq


def materialize(
    store: Store, name: str, selected: Iterable[str] | None = None, *, asserted: bytes | list[Quad] | None = None
) -> Inference:
    """Recompute map ``name``'s inferred graph in ``store`` from its asserted graph.

    ``asserted`` may pass the map's asserted triples as default-graph quads
    instead of reading them from the store's asserted graph. Given bytes
    (N-Triples of that graph), the store's copy is read instead, restricted to
    the predicates the rules use, which is less to load.
    """
    return _materialize(store, name, _chosen(selected), asserted)


def _materialize(store: Store, name: str, chosen: tuple[Rule, ...], asserted: bytes | list[Quad] | None = None
                 ) -> Inference:
    if asserted is None or isinstance(asserted, bytes):
        asserted = (store, iris.graph_iri(name))
    inference, nq = _infer(asserted, name, chosen)
    graph = iris.inferred_graph_iri(name)
    if store.contains_named_graph(graph):
        store.remove_graph(graph)
    store.add_graph(graph)
    if nq:
        store.bulk_load(nq, format=RdfFormat.N_QUADS, lenient=True)
    return inference


# --------------------------------------------------------------------------- incremental reasoning


@dataclass(frozen=True)
class Increment:
    """What :func:`update_inferred` did to one map's inferred graph.

    ``added`` / ``removed`` count the inferred triples that appeared and went;
    ``rules`` names the rules that ran again (the others' triples were kept);
    ``region`` is the number of resources whose inferences were recomputed,
    ``None`` when they all were; ``full`` says that the rules could not be
    analysed and the inferred graph was materialised from scratch.
    """

    added: int
    removed: int
    rules: tuple[str, ...]
    region: int | None
    full: bool
    seconds: float


def _closure(ops: list[_Op], changed: set[str]) -> set[str]:
    """The predicates whose inferred triples may change when the asserted triples of ``changed`` do."""
    affected = set(changed)
    grown = True
    while grown:
        grown = False
        for op in ops:
            if op.reads & affected and not op.writes <= affected:
                affected |= op.writes
                grown = True
    return affected


def _values(var: str, terms: Iterable[object]) -> str:
    return f"VALUES ?{var} {{ " + " ".join(str(t) for t in terms) + " }"


#: A change of more than this share of a map's asserted triples (on a map of at least ``FULL_MIN`` triples)
#: is reasoned about from scratch: tracking it costs more than recomputing (a map's first update dates every
#: object, so it touches most of them).
FULL_SHARE = 0.25
FULL_MIN = 2000


def update_inferred(store: Store, name: str, added: Iterable[Triple], removed: Iterable[Triple],
                    selected: Iterable[str] | None = None) -> Increment:
    """Apply a change of map ``name``'s asserted triples and bring its inferred graph up to date incrementally.

    The store must hold the map's asserted graph and an inferred graph that
    is the full materialisation of it (:func:`materialize`). Afterwards the
    asserted graph has lost ``removed`` and gained ``added``, and the inferred
    graph equals what :func:`materialize` would give from scratch, but only
    this work was done:

    1. *Rules.* The predicates of the changed triples, closed under "an
       operation reads one of them, so what it writes may change", are the
       affected predicates; only the operations that write one of them run
       again. Every other inferred triple is kept: the operations that made
       it read nothing that changed (the rules are monotone inserts, so their
       least fixpoint is a function of their input).
    2. *Region.* When each of those operations is local (each branch of its
       body one connected pattern holding every term of its template), a
       derivation never leaves a connected component of the graph of the
       triples they use, so only the components that hold an end of a
       changed triple are recomputed: for a moved cup, the rooms it left and
       entered with their objects, not the house.

    An operation that cannot be analysed (not a plain insert over fixed
    predicates), or a change of more than :data:`FULL_SHARE` of a large
    map's triples, makes the whole inferred graph be materialised again
    (``full``): the result is the same either way.

    Returns
    -------
    Increment
    """
    return _update(store, name, added, removed, _chosen(selected))


def _update(store: Store, name: str, added: Iterable[Triple], removed: Iterable[Triple], chosen: tuple[Rule, ...]
            ) -> Increment:
    start = time.perf_counter()
    asserted_graph, inferred_graph = iris.graph_iri(name), iris.inferred_graph_iri(name)
    added = list(dict.fromkeys(added))
    both = set(added)
    removed = [t for t in dict.fromkeys(removed) if t not in both]
    added = [t for t in added if Quad(t.subject, t.predicate, t.object, asserted_graph) not in store]
    removed = [t for t in removed if Quad(t.subject, t.predicate, t.object, asserted_graph) in store]
    ops = [op for r in chosen for op in _operations(r)]

    def apply_delta() -> None:
        for t in removed:
            store.remove(Quad(t.subject, t.predicate, t.object, asserted_graph))
        store.extend(Quad(t.subject, t.predicate, t.object, asserted_graph) for t in added)

    size = 0
    if len(added) + len(removed) > FULL_SHARE * FULL_MIN:
        rows = store.query(f"SELECT (COUNT(*) AS ?n) WHERE {{ GRAPH {asserted_graph} {{ ?s ?p ?o }} }}")
        size = int(next(iter(rows))["n"].value)
    large = size >= FULL_MIN and len(added) + len(removed) > FULL_SHARE * size
    if large or any(op.reads is None or op.writes is None for op in ops):
        before = {q.triple for q in store.quads_for_pattern(None, None, None, inferred_graph)}
        apply_delta()
        inference = _materialize(store, name, chosen)
        after = {q.triple for q in inference.quads}
        return Increment(len(after - before), len(before - after), tuple(r.name for r in chosen), None, True,
                         time.perf_counter() - start)
    affected = _closure(ops, {t.predicate.value for t in added + removed})
    rerun = [op for op in ops if op.writes & affected]
    used = set().union(*(op.reads | op.writes for op in rerun)) if rerun else set()
    seeds = {term for t in added + removed if t.predicate.value in used for term in (t.subject, t.object)}
    if not rerun or not seeds:
        apply_delta()
        return Increment(0, 0, (), 0, False, time.perf_counter() - start)

    region: list[Any] | None = None
    if all(op.local for op in rerun) and not any(isinstance(s, BlankNode) for s in seeds):
        path = "|".join(f"<{p}>|^<{p}>" for p in sorted(used))
        rows = store.query(f"SELECT DISTINCT ?n WHERE {{ {_values('seed', seeds)} ?seed ({path})* ?n }}",
                           default_graph=[asserted_graph, inferred_graph])
        region = sorted({row["n"] for row in rows} | seeds, key=str)
        if any(isinstance(n, BlankNode) for n in region):
            region = None
    kept = sorted(used - affected)

    def triples_of(graph: NamedNode, predicates: Iterable[str]) -> list[Triple]:
        wanted = set(predicates)
        if not wanted:
            return []
        if region is not None:
            # a few resources: their triples straight from the store's index, subject by subject
            return [q.triple for n in subjects for q in store.quads_for_pattern(n, None, None, graph)
                    if q.predicate.value in wanted]
        data = store.query(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ {_values('p', (f'<{p}>' for p in sorted(wanted)))} "
                           f"GRAPH {graph} {{ ?s ?p ?o }} }}")
        return list(data)

    subjects = [] if region is None else [n for n in region if not isinstance(n, Literal)]
    old = set(triples_of(inferred_graph, affected))
    apply_delta()
    scratch = Store()
    scratch.extend(Quad(t.subject, t.predicate, t.object) for t in triples_of(asserted_graph, used))
    scratch.extend(Quad(t.subject, t.predicate, t.object) for t in triples_of(inferred_graph, kept))
    scratch.update(f"INSERT {{ GRAPH {_ASSERTED} {{ ?s ?p ?o }} }} WHERE {{ ?s ?p ?o }}")
    written = set().union(*(op.writes for op in rerun))
    _run_ops(scratch, rerun, {}, written)
    result = scratch.query(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ {_values('p', (f'<{p}>' for p in sorted(affected)))} "
                           f"?s ?p ?o FILTER NOT EXISTS {{ GRAPH {_ASSERTED} {{ ?s ?p ?o }} }} }}")
    new = set(result)
    for t in old - new:
        store.remove(Quad(t.subject, t.predicate, t.object, inferred_graph))
    store.extend(Quad(t.subject, t.predicate, t.object, inferred_graph) for t in new - old)
    names = tuple(dict.fromkeys(op.rule.name for op in rerun))
    return Increment(len(new - old), len(old - new), names, None if region is None else len(region), False,
                     time.perf_counter() - start)
