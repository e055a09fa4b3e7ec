"""``tsm-kg import-bag``, ``export-dsg`` and ``import-dsg`` from the command line: outputs, one-line errors, exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tsm_kg.cli import main

S = 1_000_000_000


def tiny_bag(path, *, encoding: str = "rgb8") -> str:
    """Two 8 x 6 frames 0.1 s apart, a fixed camera 1 m above a base that moves 1 m in x between them."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types

    def header(t, frame):
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=t // S, nanosec=t % S), frame_id=frame)

    def transform(parent, child, t, x, y, z):
        tr = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                                              rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
        return T["geometry_msgs/msg/TransformStamped"](header=header(t, parent), child_frame_id=child, transform=tr)

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}

        def put(topic, msgtype, msg, t):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            w.write(conns[topic], t, ts.serialize_cdr(msg, msgtype))

        t0 = 10 * S
        put("/tf_static", "tf2_msgs/msg/TFMessage",
            T["tf2_msgs/msg/TFMessage"](transforms=[transform("base_link", "cam", t0, 0.0, 0.0, 1.0)]), t0)
        for k in range(2):
            t = t0 + k * S // 10
            put("/tf", "tf2_msgs/msg/TFMessage",
                T["tf2_msgs/msg/TFMessage"](transforms=[transform("map", "base_link", t, float(k), 0.0, 0.0)]), t)
            roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
            info = T["sensor_msgs/msg/CameraInfo"](header=header(t, "cam"), height=6, width=8, distortion_model="",
                                                   d=np.zeros(0), k=np.array([10.0, 0, 3.5, 0, 10.0, 2.5, 0, 0, 1]),
                                                   r=np.eye(3).reshape(-1), p=np.zeros(12), binning_x=0, binning_y=0,
                                                   roi=roi)  # fmt: skip
            put("/cam/camera_info", "sensor_msgs/msg/CameraInfo", info, t)
            rgb = np.full((6, 8, 3), 40 * (k + 1), np.uint8)
            put("/cam/image", "sensor_msgs/msg/Image",
                T["sensor_msgs/msg/Image"](header=header(t, "cam"), height=6, width=8, encoding=encoding,
                                           is_bigendian=0, step=24, data=rgb.reshape(-1)), t)  # fmt: skip
            mm = np.full((6, 8), 1500 + k, np.uint16)
            put("/depth/image", "sensor_msgs/msg/Image",
                T["sensor_msgs/msg/Image"](header=header(t + 5_000_000, "cam"), height=6, width=8, encoding="16UC1",
                                           is_bigendian=0, step=16, data=mm.view(np.uint8).reshape(-1)), t)  # fmt: skip
    return str(path)


def test_import_bag(tmp_path, capsys):
    bag = tiny_bag(tmp_path / "run")
    out = tmp_path / "out"
    assert main(["import-bag", bag, "-o", str(out), "--rgb", "/cam/image", "--depth", "/depth/image",
                 "--color-format", "png"]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "imported" in text and "2 frames (0 without a pose, 0 corrupt)" in text and "map -> base_link -> cam" in text
    assert sorted(p.name for p in out.iterdir()) == ["color", "depth", "import.json", "intrinsic", "pose",
                                                     "timestamps.txt", "trajectory.csv"]  # fmt: skip
    assert (out / "pose" / "1.txt").read_text().split()[3] == "1.0"  # the camera 1 m along x at the second frame
    assert (out / "trajectory.csv").read_text() == "t,x,y,yaw\n10.0,0.0,0.0,0.0\n10.1,1.0,0.0,0.0\n"
    assert json.loads((out / "import.json").read_text())["frames"]["largest_pair_dt"] == pytest.approx(0.005)
    assert main(["import-bag", bag, "-o", str(out), "--rgb", "/cam/image", "--depth", "/depth/image", "--quiet"]) == 0
    assert capsys.readouterr().out.strip() == str(out)


def test_import_bag_errors_are_one_line(tmp_path, capsys):
    bag = tiny_bag(tmp_path / "run", encoding="yuv422")
    out = tmp_path / "out"
    assert main(["import-bag", bag, "-o", str(out), "--rgb", "/cam/image", "--depth", "/depth/image", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tsm-kg: error: topic /cam/image message at 10.000000000 s: "
                                                   "colour encoding 'yuv422' is not supported")  # fmt: skip
    assert not out.exists()
    assert main(["import-bag", bag, "-o", str(out), "--rgb", "/cam/image", "--depth", "/depth/image",
                 "--map-frame", "world"]) == 2  # fmt: skip
    assert "no transform between frames 'world' (--map-frame) and 'cam' (camera)" in capsys.readouterr().err
    assert main(["import-bag", bag, "-o", str(out), "--rgb", "/cam/image", "--depth", "/depth/image",
                 "--map-topic", "/map"]) == 2  # fmt: skip
    assert "no topic '/map' for the map (--map-topic)" in capsys.readouterr().err
    assert main(["import-bag", str(tmp_path / "none.bag"), "-o", str(out), "--rgb", "/a", "--depth", "/b"]) == 2
    assert "none.bag: bag not found" in capsys.readouterr().err
    assert not out.exists()


def test_export_and_import_dsg(tmp_path, tsm_path, capsys):
    graph = tmp_path / "graph.json"
    assert main(["export-dsg", str(tsm_path), "-o", str(graph)]) == 0
    assert capsys.readouterr().out == f"wrote {graph}: 5 rooms, 21 objects, 10 places\n"
    out = tmp_path / "out"
    assert main(["import-dsg", str(graph), "-o", str(out)]) == 0
    assert "5 rooms, 5 doors (from the metadata), 21 objects, 36 edges" in capsys.readouterr().out
    assert (out / "tsm.json").read_text() == tsm_path.read_text()
    assert sorted(p.name for p in out.iterdir()) == ["import.json", "tsm.json", "tsm.ttl"]
    assert main(["import-dsg", str(graph), "-o", str(tmp_path / "inferred"), "--ignore-metadata"]) == 0
    assert "(from the places)" in capsys.readouterr().out
    from tsm_kg.cli import ask_main

    assert ask_main(["--tsm", str(tmp_path / "inferred"), "--json", "where is the wardrobe?"]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert answer["intent"] == "where" and [r["room"] for r in answer["results"]] == ["room_4"]


def test_dsg_errors_are_one_line(tmp_path, capsys):
    assert main(["import-dsg", str(tmp_path / "no.json"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no.json: scene graph file not found" in err
    (tmp_path / "g.json").write_text("[1, 2")
    assert main(["import-dsg", str(tmp_path / "g.json"), "-o", str(tmp_path / "out"), "--map", "m.yaml"]) == 2
    assert "m.yaml" in capsys.readouterr().err  # the map is read first
    assert main(["export-dsg", str(tmp_path / "none"), "-o", str(tmp_path / "g2.json")]) == 2
    assert capsys.readouterr().err.startswith("tsm-kg: error: ")
    assert not (tmp_path / "out").exists() and not (tmp_path / "g2.json").exists()


def test_the_command_line_and_the_question_path_load_none_of_these_libraries(tsm_path):
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from tsm_kg.cli import build_parser\n"
        "from tsm_kg.cli.ask import main\n"
        "build_parser()\n"
        f"rc = main(['--tsm', {str(tsm_path)!r}, 'where is the bed?'])\n"
        "print(rc, sorted(m for m in ('rosbags', 'onnxruntime', 'onnx', 'spark_dsg', 'pycocotools') if m in sys.modules))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[-1] == "0 []"
