"""``tsm-kg priors``: build the relation prior of SDR from a Visual Genome folder."""

from __future__ import annotations

import argparse

from tsm_kg.cli.args import number


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "priors",
        help="count a relation prior (SDR, eqs. 18-19) from Visual Genome annotations",
        description="Count a relation prior from Visual Genome's relationships.json (+ objects.json) "
        "and write it as the JSON file SDR reads.",
    )
    p.add_argument("--vg", required=True, metavar="DIR", help="folder holding relationships.json and objects.json")
    p.add_argument("-o", "--output", required=True, metavar="PRIOR_JSON", help="prior file to write")
    p.add_argument("--min-count", type=number(int, minimum=1), default=1, metavar="N", help="drop class pairs seen fewer than N times")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=_priors)


def _priors(args: argparse.Namespace) -> int:
    from tsm_kg.io.atomic import check_output
    from tsm_kg.perception.prior import build_prior_from_vg, save_prior

    check_output(args.output, "file")
    prior = build_prior_from_vg(args.vg, min_count=args.min_count)
    save_prior(prior, args.output)
    if not args.quiet:
        n_pred = sum(len(v) for v in prior.pairs.values())
        print(f"wrote {args.output}: {len(prior)} class pairs, {n_pred} predicates ({prior.source})")
    return 0
