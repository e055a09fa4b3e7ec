"""``tsm-kg sim`` (write a synthetic house's inputs and truth) and ``tsm-kg mrpt2map`` (MRPT map -> ROS map)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tsm_kg.cli.args import add_force, number


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim",
        help="write a synthetic house: map.yaml/pgm, topology.yaml, truth.json",
        description="Write a seeded synthetic house (the paper's eight-room demo house by default) as "
        "a ROS map, a topology annotation without door rooms (topology.yaml), one with them "
        "(topology_rooms.yaml) and its ground truth (truth.json). OUT is written as a whole, atomically: "
        "an earlier house folder there is replaced.",
    )
    p.add_argument("out", type=Path, help="output folder")
    p.add_argument("--layout", default="demo", metavar="LAYOUT",
                   help="demo (default), office, or seg:NAME, a floor plan of the segmentation set "
                   "(writes map.yaml/pgm and regions.png; names in docs/topology-auto.md)")
    p.add_argument("--noise", type=number(float, minimum=0.0, maximum=1.0), default=0.0,
                   help="sensor noise level of the grid, a probability (default 0: off)")
    p.add_argument("--seed", type=number(int, minimum=0), default=0, help="seed of the noise (default 0)")
    add_force(p)
    p.set_defaults(func=_sim, parser=p)

    m = sub.add_parser(
        "mrpt2map",
        help="convert an MRPT .gridmap(.gz) into a ROS map_server map",
        description="Read an MRPT COccupancyGridMap2D file and write map_server YAML + PGM; occupancy "
        "thresholds as in map_server (on the occupied probability).",
    )
    m.add_argument("gridmap", type=Path, help="MRPT .gridmap or .gridmap.gz")
    m.add_argument("-o", "--out", type=Path, required=True, help="map YAML to write (the PGM goes beside it)")
    m.add_argument("--occupied-thresh", type=number(float, minimum=0.0, maximum=1.0), default=0.65, help="default 0.65")
    m.add_argument("--free-thresh", type=number(float, minimum=0.0, maximum=1.0), default=0.196, help="default 0.196")
    m.set_defaults(func=_mrpt2map)


def _sim(args: argparse.Namespace) -> int:
    from tsm_kg.sim.layouts import LAYOUTS
    from tsm_kg.sim.write import write_house_dir

    if args.layout.startswith("seg:"):
        from tsm_kg.sim.floorplans import case_named, write_case

        for role, path in write_case(case_named(args.layout[4:]), args.out, force=args.force).items():
            print(f"{role}: {path}")
        return 0
    if args.layout not in LAYOUTS:
        args.parser.error(f"argument --layout: invalid choice {args.layout!r} (demo, office or seg:NAME)")
    for role, path in write_house_dir(LAYOUTS[args.layout](), args.out, noise=args.noise, seed=args.seed,
                                      force=args.force).items():
        print(f"{role}: {path}")
    return 0


def _mrpt2map(args: argparse.Namespace) -> int:
    from tsm_kg.io.atomic import check_output
    from tsm_kg.io.mrpt import convert_mrpt

    check_output(args.out, "file")
    grid = convert_mrpt(args.gridmap, args.out, occupied_thresh=args.occupied_thresh, free_thresh=args.free_thresh)
    print(f"{args.out}: {grid.width}x{grid.height} cells at {grid.resolution} m, origin {list(grid.origin)}")
    return 0
