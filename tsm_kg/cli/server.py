"""``tsm-kg serve`` (a read-only SPARQL endpoint over a TSM) and ``tsm-kg push`` (into a triple store)."""

from __future__ import annotations

import argparse
import os
import sys

from tsm_kg.errors import ServerError

# The library's bound (tsm_kg.server.MAX_WORKERS), repeated so that the help text needs no import of the server.
_MAX_WORKERS = 64


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "serve",
        help="serve a TSM as a read-only SPARQL 1.1 endpoint (/sparql, /ontology, /ask)",
        description="Serve the TSM at PATH (a build folder, tsm.ttl or tsm.json) over HTTP: the SPARQL 1.1 "
        "Protocol at /sparql, the ontology at /ontology and plain-language questions at /ask?q=. "
        "Read-only, and it never connects anywhere (SERVICE is refused); Ctrl-C or SIGTERM stops it.",
    )
    p.add_argument("path", metavar="PATH", help="build folder, tsm.ttl or tsm.json")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default: loopback only)")
    p.add_argument("--port", default="7878", metavar="PORT",
                   help="port to listen on, 0 to 65535; 0 picks a free one (default 7878)")
    p.add_argument("--timeout", default="10", metavar="S",
                   help="time limit of one query or question in seconds (default 10)")
    p.add_argument("--max-results", default="10000", metavar="N", help="most rows or triples per answer (default 10000)")
    p.add_argument("--workers", default=None, metavar="N",
                   help=f"queries run at once, 1 to {_MAX_WORKERS} (default: twice the CPU count)")
    p.add_argument("--memory", default="1024", metavar="MB",
                   help="memory a query worker may add to what it shares with the server; a query past it gets 503 "
                   "(default 1024)")
    p.add_argument("--max-connections", default="512", metavar="N", help="connections open at once (default 512)")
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


def _number(option: str, value: str | None, low: float, high: float | None, whole: bool) -> float | int | None:
    """An option's value as a number in range; a :class:`ServerError` naming the option otherwise."""
    if value is None:
        return None
    def show(x: float) -> str:
        return str(int(x)) if float(x).is_integer() else f"{x:g}"

    span = f"from {show(low)} to {show(high)}" if high is not None else f"at least {show(low)}"
    kind = "a whole number" if whole else "a number"
    try:
        number = int(value) if whole else float(value)
    except ValueError:
        number = None
    if number is None or number != number or number < low or (high is not None and number > high):
        raise ServerError(f"{option} must be {kind} {span}, not {value!r}")
    return number


def _serve(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.server import MAX_RESULTS, MAX_WORKERS, serve

    settings = {
        "port": _number("--port", args.port, 0, 65535, True),
        "timeout_s": _number("--timeout", args.timeout, 0.001, 86400, False),
        "max_results": _number("--max-results", args.max_results, 1, MAX_RESULTS, True),
        "workers": _number("--workers", args.workers, 1, MAX_WORKERS, True),
        "memory_mb": _number("--memory", args.memory, 16, 1 << 22, False),
        "max_connections": _number("--max-connections", args.max_connections, 1, 1 << 20, True),
    }
    tsm = read_tsm(args.path)

    def ready(url: str) -> None:
        if not args.quiet:
            print(f"serving {args.path} at {url}/sparql (questions at {url}/ask?q=, Ctrl-C stops)", flush=True)

    page_dir = args.path if Path(args.path).is_dir() else None
    try:
        serve(tsm, args.host, page_dir=page_dir, ready=ready, **settings)
    except KeyboardInterrupt:  # Ctrl-C before the server had set its own handler
        pass
    if not args.quiet:
        print("stopped", file=sys.stderr)
    # Everything is closed and every worker is gone by now; what is left is the interpreter
    # freeing the map object by object, which on a loaded machine took up to a second and
    # more. The command ends only on a signal, so nothing waits for a return value.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _push(args: argparse.Namespace) -> int:
    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.kg.push import push

    pushed = push(read_tsm(args.path), args.store, args.graph, inferred=not args.no_inferred)
    if not args.quiet:
        for graph in pushed:
            print(f"{graph.graph}: {graph.triples} triples (HTTP {graph.status})")
    return 0
