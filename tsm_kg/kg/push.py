"""Push a TSM into a remote triple store with the SPARQL 1.1 Graph Store HTTP Protocol.

Scale-out for many buildings: every map lives in its own named graphs of one
shared store, so one SPARQL query can span them (``GRAPH ?g { ... }``, or a
store whose default graph is the union of its named graphs).

A push sends two graphs, each with one ``PUT`` (which *replaces* the graph,
so pushing a map again never leaves stale triples):

* the asserted graph, ``https://w3id.org/tsm-kg/graph/<name>`` (or
  ``graph_iri``), with what :func:`tsm_kg.io.rdf.emit.emit` says about the map;
* the inferred graph, the same IRI plus ``/inferred``, with what the
  reasoning rules (:mod:`tsm_kg.kg.reason`) derive from it, so that remote
  queries see the same closure (``locatedIn`` chains, symmetric ``next_to``)
  as the local store. ``inferred=False`` skips it.

The body is N-Triples (``application/n-triples``), which every Graph Store
implementation reads. The store URL is either a server's base URL, to which
Oxigraph's Graph Store path ``/store`` is added (``http://host:7878`` ->
``http://host:7878/store?graph=...``), or a full Graph Store endpoint URL
with a path (``http://host/ds/data``), used as it is.

Examples
--------
>>> gsp_url("http://127.0.0.1:7878", "https://w3id.org/tsm-kg/graph/flat")
'http://127.0.0.1:7878/store?graph=https%3A%2F%2Fw3id.org%2Ftsm-kg%2Fgraph%2Fflat'
>>> gsp_url("http://h/ds/data?x=1", "urn:g")
'http://h/ds/data?x=1&graph=urn%3Ag'
"""

from __future__ import annotations

import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterable
from dataclasses import dataclass

import pyoxigraph as ox

from tsm_kg.errors import PushError, TsmError
from tsm_kg.model import TSM

__all__ = ["PushError", "PushedGraph", "push", "gsp_url"]


@dataclass(frozen=True)
class PushedGraph:
    """One graph a push replaced: its IRI, how many triples it now holds, and the store's HTTP status."""

    graph: str
    triples: int
    status: int


def gsp_url(store_url: str, graph: str) -> str:
    """The Graph Store Protocol URL of ``graph`` at ``store_url`` (indirect graph identification)."""
    split = urllib.parse.urlsplit(store_url)
    if split.scheme not in ("http", "https") or not split.netloc:
        raise PushError(f"store URL {store_url!r} is not an http(s) URL like http://127.0.0.1:7878")
    path = split.path if split.path not in ("", "/") else "/store"
    query = urllib.parse.urlencode({"graph": graph})
    query = f"{split.query}&{query}" if split.query else query
    return urllib.parse.urlunsplit((split.scheme, split.netloc, path, query, ""))


def _put(url: str, triples: Iterable[ox.Triple], timeout_s: float) -> int:
    body = ox.serialize(list(triples), format=ox.RdfFormat.N_TRIPLES)
    request = urllib.request.Request(url, data=body, method="PUT", headers={"Content-Type": "application/n-triples"})
    try:
        with urllib.request.urlopen(request, timeout=timeout_s) as response:
            response.read()
            return response.status
    except urllib.error.HTTPError as exc:
        detail = " ".join(exc.read(300).decode("utf-8", "replace").split())
        raise PushError(f"PUT {url} failed with HTTP {exc.code} {exc.reason}" + (f": {detail}" if detail else "")) from None
    except (urllib.error.URLError, OSError) as exc:
        reason = getattr(exc, "reason", exc)
        raise PushError(f"PUT {url} failed: cannot reach the store ({reason})") from None


def push(
    tsm: TSM,
    store_url: str,
    graph_iri: str | None = None,
    *,
    inferred: bool = True,
    timeout_s: float = 60.0,
) -> list[PushedGraph]:
    """Replace a map's graphs in a remote store over the SPARQL 1.1 Graph Store HTTP Protocol.

    Parameters
    ----------
    tsm : TSM
        The map.
    store_url : str
        A store's base URL (Oxigraph: ``http://host:7878``) or a full Graph
        Store endpoint URL.
    graph_iri : str, optional
        The IRI of the asserted graph (default: the map's own graph IRI); the
        inferred graph is this IRI plus ``/inferred``.
    inferred : bool
        Whether to push the inferred graph too.
    timeout_s : float
        Network time limit of each request.

    Returns
    -------
    list of PushedGraph
        The asserted graph, then the inferred one.

    Raises
    ------
    PushError
        If a request fails; the message names the URL and the HTTP status.
        A failure on the inferred graph leaves the asserted one replaced.
    """
    from tsm_kg.io.rdf import iris
    from tsm_kg.io.rdf.emit import emit

    if graph_iri is not None:
        try:
            asserted_iri = ox.NamedNode(graph_iri).value
        except ValueError as exc:
            raise PushError(f"graph IRI {graph_iri!r} is not an absolute IRI: {exc}") from None
        inferred_iri = asserted_iri + "/inferred"
    else:
        asserted_iri = iris.graph_iri(tsm.name).value
        inferred_iri = iris.inferred_graph_iri(tsm.name).value
    asserted = [q.triple for q in emit(tsm)]
    url = gsp_url(store_url, asserted_iri)
    pushed = [PushedGraph(asserted_iri, len(asserted), _put(url, asserted, timeout_s))]
    if inferred:
        from tsm_kg.kg.reason import infer

        derived = [q.triple for q in infer(tsm).quads]
        url = gsp_url(store_url, inferred_iri)
        pushed.append(PushedGraph(inferred_iri, len(derived), _put(url, derived, timeout_s)))
    return pushed
