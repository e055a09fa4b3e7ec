"""``tsm-kg import-bag``, ``export-dsg``, ``import-dsg``: recordings and Hydra scene graphs in and out.

::

    tsm-kg import-bag BAG -o DIR --rgb TOPIC --depth TOPIC [--camera-info TOPIC] [--map-topic /map]
                      [--map-frame map] [--camera-frame FRAME] [--base-frame base_link] [--max-dt 0.02]
    tsm-kg export-dsg TSM -o graph.json
    tsm-kg import-dsg graph.json [--map map.yaml] -o OUT

Examples
--------
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers()
>>> register(sub)
>>> a = p.parse_args(["import-bag", "run.bag", "-o", "out", "--rgb", "/c", "--depth", "/d"])
>>> a.max_dt, a.map_frame, a.base_frame, a.color_format
(0.02, 'map', 'base_link', 'jpg')
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds >= 0, got {text!r}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "import-bag",
        help="import a ROS 1/2 bag (.bag, .db3, .mcap) as a ScanNet-layout folder with its log and map",
        description="Read colour and depth images, camera info, tf and the occupancy grid of a ROS bag "
        "(rosbags; no ROS install) and write DIR as FORMATS.md 8 describes: color/ depth/ pose/ intrinsic/ "
        "timestamps.txt (poses camera-to-map through the tf tree, interpolated at each colour stamp), "
        "trajectory.csv (the base in the map frame), map.yaml/map.pgm and import.json. DIR is replaced only "
        "when the import succeeds.",
    )
    p.add_argument("bag", type=Path, metavar="BAG", help="a ROS 1 .bag, a ROS 2 bag folder, or a .db3/.mcap file")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="DIR", help="folder to write")
    p.add_argument("--rgb", required=True, metavar="TOPIC", help="colour topic (Image or CompressedImage)")
    p.add_argument("--depth", required=True, metavar="TOPIC", help="depth topic (Image or compressedDepth)")
    p.add_argument("--camera-info", metavar="TOPIC",
                   help="colour CameraInfo topic (default: camera_info beside --rgb)")
    p.add_argument("--depth-camera-info", metavar="TOPIC",
                   help="depth CameraInfo topic (default: camera_info beside --depth if the bag has it, else the "
                   "colour intrinsics scaled to the depth resolution)")
    p.add_argument("--map-topic", metavar="TOPIC",
                   help="OccupancyGrid topic; the last message is written (default: /map when the bag has it)")
    p.add_argument("--map-frame", default="map", metavar="FRAME", help="tf frame of the map (default: map)")
    p.add_argument("--camera-frame", metavar="FRAME",
                   help="the camera's optical tf frame (default: the colour messages' frame_id)")
    p.add_argument("--base-frame", default="base_link", metavar="FRAME",
                   help="tf frame of the robot base, for trajectory.csv (default: base_link)")
    p.add_argument("--max-dt", type=_seconds, default=0.02, metavar="S",
                   help="largest colour/depth stamp difference of a pair, seconds (default: 0.02)")
    p.add_argument("--log-interval", type=_seconds, default=None, metavar="S",
                   help="seconds between trajectory.csv rows (default: one row per frame)")
    p.add_argument("--color-format", choices=("jpg", "png"), default="jpg",
                   help="colour files: jpg (JPEG messages copied as they are) or lossless png (default: jpg)")
    p.add_argument("--quiet", action="store_true", help="no progress bars; print only the output folder")
    p.set_defaults(func=_import_bag)

    p = sub.add_parser(
        "export-dsg",
        help="write a TSM as a Spark-DSG scene graph (Hydra's format)",
        description="Save a TSM as a spark_dsg DynamicSceneGraph with spark_dsg's own serialisation (format by "
        "suffix: .json, .sparkdsg, .bson): objects with semantic labels, positions and bounding boxes; room and "
        "door nodes as places with the navigation edges; rooms with labels; the building.",
    )
    p.add_argument("tsm", type=Path, metavar="TSM", help="a build folder, tsm.json or an RDF file of a TSM")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="GRAPH", help="scene graph file to write")
    p.set_defaults(func=_export_dsg)

    p = sub.add_parser(
        "import-dsg",
        help="read a Spark-DSG / Hydra scene graph into a TSM (doors from a map or from the places)",
        description="Read rooms, objects and places of a Spark-DSG file into a TSM and write OUT (tsm.json, "
        "tsm.ttl, import.json). Doors come from the file's own tsm metadata when it has it (a file export-dsg "
        "wrote), else from --map (the free space segmented, regions given to rooms, openings between two "
        "rooms' regions), else from where the rooms' places meet.",
    )
    p.add_argument("graph", type=Path, metavar="GRAPH", help="scene graph file (.json, .sparkdsg or .bson)")
    p.add_argument("--map", type=Path, metavar="MAP.yaml", help="ROS map of the graph's world frame")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="OUT", help="folder to write")
    p.add_argument("--ignore-metadata", action="store_true",
                   help="infer doors and labels even where the file carries tsm metadata")
    p.set_defaults(func=_import_dsg)


def _import_bag(args: argparse.Namespace) -> int:
    from tsm_kg.io.rosbag import BagOptions, import_bag

    options = BagOptions(
        rgb=args.rgb, depth=args.depth, camera_info=args.camera_info, depth_camera_info=args.depth_camera_info,
        map_topic=args.map_topic, map_frame=args.map_frame, base_frame=args.base_frame,
        camera_frame=args.camera_frame, max_dt=args.max_dt, color_format=args.color_format,
        log_interval=args.log_interval or None,
    )  # fmt: skip
    result = import_bag(args.bag, args.out, options, progress=not args.quiet)
    print(result.out_dir if args.quiet else result.format())
    return 0


def _export_dsg(args: argparse.Namespace) -> int:
    from tsm_kg.io.dsg import export_dsg

    tsm, path = export_dsg(args.tsm, args.out)
    n_objects = sum(len(r.scene_graph.objects) for r in tsm.rooms.values())
    print(f"wrote {path}: {len(tsm.rooms)} rooms, {n_objects} objects, {len(tsm.rooms) + len(tsm.doors)} places")
    return 0


def _import_dsg(args: argparse.Namespace) -> int:
    from tsm_kg.topology.infer_doors import import_dsg

    tsm, report = import_dsg(args.graph, args.out, map_yaml=args.map, use_metadata=not args.ignore_metadata)
    print(f"wrote {args.out}: {report['rooms']} rooms, {report['doors']} doors (from the {report['doors_from']}), "
          f"{report['objects']} objects, {len(tsm.edges)} edges")
    return 0
