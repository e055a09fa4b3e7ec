"""``tsm-kg topology``, ``tsm-kg route`` and ``tsm-kg plot``: the topological map from the command line.

::

    tsm-kg topology TOPOLOGY.yaml -o tsm.json [--robot-radius M] [--quiet]
    tsm-kg topology --auto map.yaml -o topology.yaml [--method M] [--seal] [--plot seg.png] [--quiet]
    tsm-kg evaluate-segmentation MAP.yaml TOPOLOGY.yaml --truth REGIONS.png [--json]
    tsm-kg route TSM FROM TO [--json]
    tsm-kg plot TSM -o map.png [--title TEXT] [--objects]

TSM is a ``tsm.json``, a ``tsm.ttl`` or a build folder; FROM and TO are place
words as ``tsm-ask`` reads them (``room_8``, ``bedroom_2``, ``"Bedroom 2"``,
``"the second bedroom"``, ``garden``, ``kitchn``), by the one resolver of
:mod:`tsm_kg.topology.names`.

Examples
--------
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers()
>>> register(sub)
>>> p.parse_args(["route", "out", "kitchen_1", "Bedroom 2", "--json"]).target
'Bedroom 2'
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tsm_kg.cli.args import number

#: A robot radius in metres, as the build configuration bounds it (docs/limits.md).
_radius = number(float, minimum=0.0, maximum=1e3, unit="metres")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "topology",
        help="build the topological map of an annotation (or propose an annotation with --auto)",
        description="Build the navigation-behaviour topological map (rooms, doors, LR/ER/CR edges with grid "
        "distances) of a topology annotation and write it as tsm.json; with --auto, segment a ROS map "
        "into rooms and doors and write a topology annotation to review.",
    )
    p.add_argument("topology", nargs="?", type=Path, metavar="TOPOLOGY.yaml", help="the topology annotation")
    p.add_argument("--auto", type=Path, metavar="MAP.yaml", help="segment this ROS map automatically instead")
    p.add_argument("--seal", action="store_true",
                   help="with --auto: wall up small non-door gaps in a copy of the map (noisy laser maps)")
    p.add_argument("--method", default="passage", metavar="M",
                   help="with --auto: passage (default), neck, voronoi, morphological or distance")
    p.add_argument("--plot", type=Path, metavar="PNG",
                   help="with --auto: also draw the regions, doors and room ids in this PNG")
    p.add_argument("-o", "--out", type=Path, required=True, help="tsm.json to write (topology.yaml with --auto)")
    p.add_argument("--robot-radius", type=_radius, default=0.0, metavar="M",
                   help="inflate obstacles and unknown cells by this radius in metres (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_topology, parser=p)

    p = sub.add_parser(
        "evaluate-segmentation",
        help="score a topology annotation's rooms and doors against a true region image",
        description="Score the rooms and doors of a topology annotation (e.g. from topology --auto) on a ROS "
        "map against a true region image of the map's size: a black-and-white image whose doorways are "
        "closed with black lines (each white area a room), or one colour per room. Prints Bormann "
        "recall and precision, pixel-pooled precision and recall, room precision/recall/F1 at IoU >= 0.5 "
        "(one to one) and door precision/recall (midpoints within 0.5 m).",
    )
    p.add_argument("map", type=Path, metavar="MAP.yaml", help="the ROS map")
    p.add_argument("topology", type=Path, metavar="TOPOLOGY.yaml", help="the annotation to score")
    p.add_argument("--truth", type=Path, required=True, metavar="REGIONS.png", help="the true region image")
    p.add_argument("--json", action="store_true", help="print every figure as one JSON object")
    p.set_defaults(func=_evaluate_segmentation)

    p = sub.add_parser(
        "route",
        help="shortest route between two nodes of a TSM, with its text",
        description="Print the shortest route (node sequence, distance, human text) between two nodes; "
        "rooms on the way are crossed by their doors.",
    )
    p.add_argument("tsm", type=Path, metavar="TSM", help="tsm.json or a build folder holding one")
    p.add_argument("source", metavar="FROM", help="node id, room label or place words ('the second bedroom')")
    p.add_argument("target", metavar="TO", help="node id, room label or place words ('garden')")
    p.add_argument("--json", action="store_true", help='print {"nodes": [...], "distance": m, "text": ...}')
    p.set_defaults(func=_route)

    p = sub.add_parser(
        "plot",
        help="draw a TSM's topological map over its ROS map (PNG)",
        description="Draw rooms, doors, point groups and LR/ER/CR edges with distances over the ROS map "
        "named by the TSM's map field.",
    )
    p.add_argument("tsm", type=Path, metavar="TSM", help="tsm.json or a build folder holding one")
    p.add_argument("-o", "--out", type=Path, required=True, help="PNG to write")
    p.add_argument("--title", help="title above the picture (default: the TSM's name)")
    p.add_argument("--objects", action="store_true", help="also place each room's objects, labelled")
    p.set_defaults(func=_plot)


def _topology(args: argparse.Namespace) -> int:
    from tsm_kg.io.atomic import check_output

    if (args.topology is None) == (args.auto is None):
        args.parser.error("give either TOPOLOGY.yaml or --auto MAP.yaml")
    if (args.seal or args.plot or args.method != "passage") and args.auto is None:
        args.parser.error("--seal, --plot and --method apply to --auto")
    check_output(args.out, "file")
    if args.auto is not None:
        if args.robot_radius:
            args.parser.error("--robot-radius applies to building a map, not to --auto")
        from tsm_kg.topology.build import auto_annotation_file

        ann = auto_annotation_file(args.auto, args.out, seal=args.seal, method=args.method)
        print(f"wrote {args.out}: {len(ann.rooms)} rooms, {len(ann.doors)} doors (review the labels)")
        if args.plot:
            from tsm_kg.viz.segplot import plot_annotation_file

            plot_annotation_file(args.out, args.plot)
            print(f"wrote {args.plot}")
        return 0
    from tsm_kg.topology.build import build_topomap_file

    tsm = build_topomap_file(args.topology, args.out, robot_radius=args.robot_radius, progress=not args.quiet)
    print(f"wrote {args.out}: {len(tsm.rooms)} rooms, {len(tsm.doors)} doors, {len(tsm.edges)} edges")
    return 0


def _route(args: argparse.Namespace) -> int:
    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.topology.routes import route, route_dict

    r = route(read_tsm(args.tsm), args.source, args.target)
    if args.json:
        print(json.dumps(route_dict(r)))
    else:
        print(" -> ".join(r.nodes))
        print(f"distance: {r.distance:.2f} m")
        print(r.text)
    return 0


def _plot(args: argparse.Namespace) -> int:
    from tsm_kg.io.atomic import check_output
    from tsm_kg.viz.mapplot import plot_tsm_file

    check_output(args.out, "file")
    plot_tsm_file(args.tsm, args.out, title=args.title, objects=args.objects)
    print(f"wrote {args.out}")
    return 0


def _evaluate_segmentation(args: argparse.Namespace) -> int:
    from tsm_kg.topology.evaluate_segmentation import evaluate_segmentation_files

    sc = evaluate_segmentation_files(args.map, args.topology, args.truth)
    if args.json:
        print(json.dumps(sc.as_dict()))
        return 0
    print(f"Bormann recall {sc.bormann_recall:.3f}, precision {sc.bormann_precision:.3f} "
          f"(per room and per segment, averaged)")
    print(f"pixel-pooled precision {sc.area_precision:.3f}, recall {sc.area_recall:.3f}")
    print(f"rooms: {sc.rooms_matched} of {sc.rooms_true} true matched by {sc.rooms_found} found at IoU >= 0.5: "
          f"precision {sc.room_precision:.3f}, recall {sc.room_recall:.3f}, F1 {sc.room_f1:.3f}, "
          f"mean IoU {sc.mean_iou:.3f}")
    print(f"doors: {sc.doors_matched} of {sc.doors_true} true matched by {sc.doors_found} found within 0.5 m: "
          f"precision {sc.door_precision:.3f}, recall {sc.door_recall:.3f}, "
          f"{sc.door_rooms_correct} join the right rooms")
    return 0
