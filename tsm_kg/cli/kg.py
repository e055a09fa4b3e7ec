"""``tsm-kg export`` and ``tsm-kg reason``: the knowledge graph of a TSM on the command line."""

from __future__ import annotations

import argparse
import json
import sys

from tsm_kg.cli.args import add_force
from tsm_kg.io.rdf.formats import EXPORT_FORMATS


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export",
        help="write TSMs as RDF (ttl, nt, jsonld, trig, nq) or into an on-disk Oxigraph store",
        description="Write one or more TSMs (build folders, tsm.json or tsm.ttl files) as RDF under the TSM "
        "ontology, one named graph per map, or into an Oxigraph store folder that `oxigraph serve "
        "--location DIR` opens.",
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="build folder, tsm.json or RDF file of a TSM")
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("-o", "--output", metavar="FILE", help="output file ('-' for stdout), written atomically")
    target.add_argument("--oxigraph", metavar="DIR", help="on-disk Oxigraph store (created, or maps replaced in it)")
    p.add_argument("--format", default="ttl", choices=[f.name for f in EXPORT_FORMATS], help="RDF format (default ttl)")
    p.add_argument("--inferred", action="store_true", help="add the triples the reasoning rules infer")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    add_force(p, "the --oxigraph folder")
    p.set_defaults(func=_export)

    p = subparsers.add_parser(
        "reason",
        help="materialise the reasoning rules for a TSM and print counts per rule",
        description="Run the SPARQL UPDATE reasoning rules over a TSM to a fixpoint and report how many "
        "triples each rule inferred; --check also runs HermiT (Java) for consistency and room classes.",
    )
    p.add_argument("path", metavar="PATH", help="build folder, tsm.json or RDF file of a TSM")
    p.add_argument("--check", action="store_true", help="also check consistency and classify with HermiT (needs Java)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.set_defaults(func=_reason)


def _export(args: argparse.Namespace) -> int:
    from tsm_kg.io.atomic import check_output
    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.kg import export

    if args.oxigraph is not None:
        check_output(args.oxigraph, "folder", force=True)  # where it can be written; the store checks come next
    elif args.output != "-":
        check_output(args.output, "file")
    tsms = [read_tsm(p) for p in args.paths]
    if args.oxigraph is not None:
        report = export.export_oxigraph(tsms, args.oxigraph, sources=args.paths, force=args.force)
    elif args.output == "-":
        data, report = export.render(tsms, args.format, inferred=args.inferred, sources=args.paths)
        sys.stdout.buffer.write(data)
        sys.stdout.flush()
        return 0
    else:
        report = export.export_file(tsms, args.output, args.format, inferred=args.inferred, sources=args.paths)
    if not args.quiet:
        print(report.format_text())
    return 0


def _reason(args: argparse.Namespace) -> int:
    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.kg import reasoning_report

    report = reasoning_report.run(read_tsm(args.path), check_with_hermit=args.check)
    print(json.dumps(report) if args.json else reasoning_report.format_report(report))
    if args.check and not report["check"]["consistent"]:
        return 1
    return 0
