"""``tsm-kg serve`` (a read-only SPARQL endpoint over a TSM) and ``tsm-kg push`` (into a triple store)."""

from __future__ import annotations

import argparse
import sys


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "serve",
        help="serve a TSM as a read-only SPARQL 1.1 endpoint (/sparql, /ontology, /ask)",
        description="Serve the TSM at PATH (a build folder, tsm.ttl or tsm.json) over HTTP: the SPARQL 1.1 "
        "Protocol at /sparql, the ontology at /ontology and plain-language questions at /ask?q=. "
        "Read-only; Ctrl-C stops it.",
    )
    p.add_argument("path", metavar="PATH", help="build folder, tsm.ttl or tsm.json")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default: loopback only)")
    p.add_argument("--port", type=int, default=7878, help="port to listen on; 0 picks a free one (default 7878)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S", help="time limit of one query in seconds (default 10)")
    p.add_argument("--max-results", type=int, default=10000, metavar="N", help="most rows or triples per answer (default 10000)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="queries run at once (default: CPU count, 2 to 8)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=_serve)

    p = subparsers.add_parser(
        "push",
        help="replace a TSM's graphs in a triple store (SPARQL 1.1 Graph Store HTTP Protocol)",
        description="PUT the asserted and inferred graphs of the TSM at PATH into the store at URL "
        "(an Oxigraph base URL such as http://127.0.0.1:7878, or a full Graph Store endpoint URL).",
    )
    p.add_argument("path", metavar="PATH", help="build folder, tsm.ttl or tsm.json")
    p.add_argument("--store", required=True, metavar="URL", help="the store's base URL or Graph Store endpoint")
    p.add_argument("--graph", default=None, metavar="IRI", help="IRI of the asserted graph (default: the map's own)")
    p.add_argument("--no-inferred", action="store_true", help="push the asserted graph only")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=_push)


def _serve(args: argparse.Namespace) -> int:
    from tsm_kg.server.app import serve

    def ready(url: str) -> None:
        if not args.quiet:
            print(f"serving {args.path} at {url}/sparql (questions at {url}/ask?q=, Ctrl-C stops)", flush=True)

    try:
        serve(args.path, args.host, args.port, timeout_s=args.timeout, max_results=args.max_results,
              workers=args.workers, ready=ready)
    except KeyboardInterrupt:
        if not args.quiet:
            print("stopped", file=sys.stderr)
    return 0


def _push(args: argparse.Namespace) -> int:
    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.kg.push import push

    pushed = push(read_tsm(args.path), args.store, args.graph, inferred=not args.no_inferred)
    if not args.quiet:
        for graph in pushed:
            print(f"{graph.graph}: {graph.triples} triples (HTTP {graph.status})")
    return 0
