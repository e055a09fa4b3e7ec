"""tsm_kg.io.rosbag: bags written with rosbags' own writers from the small house's exploration, imported back.

The exploration video (FORMATS.md 4, poses camera-to-map) and its log (base poses) become a recording as a
robot makes one: the base moves in ``odom`` (``/tf``, at the log's times), ``odom`` drifts in ``map``
(``/tf``, a few samples, translation linear and yaw at a constant rate in time, so that interpolation between
them is exact), the camera sits on the base (``/tf_static``), colour and depth come a few milliseconds apart,
and the map is latched on ``/map``. The two frames without a pose are left out of the bag, as a robot's
recording has a pose for every image it keeps.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from tsm_kg.errors import BagError
from tsm_kg.io.rosbag import (
    BagOptions,
    TfBuffer,
    decode_depth_message,
    grid_from_message,
    import_bag,
    quaternion_matrix,
    slerp,
)

T0 = 1_700_000_000_000_000_000  # ns: the recording's first frame, a real epoch time
CAMERA = "camera_color_optical_frame"
DEPTH_LAG = 4_000_000  # ns: each depth image is stamped 4 ms after its colour image


# --------------------------------------------------------------------------- writing bags


class BagWriter:
    """Messages of one ROS version, written with rosbags' Writer of ``kind`` (``bag``, ``db3``, ``mcap``)."""

    def __init__(self, path: Path, kind: str) -> None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self.kind = kind
        self.ros1 = kind == "bag"
        if self.ros1:
            from rosbags.rosbag1 import Writer

            self.ts = get_typestore(Stores.ROS1_NOETIC)
            # ROS 1 Noetic's store lacks tf2_msgs; its definition is one line
            self.ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
            self.writer = Writer(path)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            self.ts = get_typestore(Stores.ROS2_HUMBLE)
            plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer(path, version=9, storage_plugin=plugin)
        self.T = self.ts.types
        self.conns: dict[str, object] = {}
        self.writer.open()

    def close(self) -> None:
        self.writer.close()

    def header(self, stamp: int, frame: str):
        time = self.T["builtin_interfaces/msg/Time"](sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
        if self.ros1:
            return self.T["std_msgs/msg/Header"](seq=0, stamp=time, frame_id=frame)
        return self.T["std_msgs/msg/Header"](stamp=time, frame_id=frame)

    def write(self, topic: str, msgtype: str, msg, stamp: int) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.writer.add_connection(topic, msgtype, typestore=self.ts)
        data = self.ts.serialize_ros1(msg, msgtype) if self.ros1 else self.ts.serialize_cdr(msg, msgtype)
        self.writer.write(self.conns[topic], stamp, data)

    def image(self, topic: str, stamp: int, frame: str, pixels: np.ndarray, encoding: str) -> None:
        h, w = pixels.shape[:2]
        data = np.ascontiguousarray(pixels).view(np.uint8).reshape(-1)
        msg = self.T["sensor_msgs/msg/Image"](header=self.header(stamp, frame), height=h, width=w, encoding=encoding,
                                              is_bigendian=0, step=data.size // h, data=data)  # fmt: skip
        self.write(topic, "sensor_msgs/msg/Image", msg, stamp + 1_000_000)

    def compressed(self, topic: str, stamp: int, frame: str, data: bytes, fmt: str) -> None:
        msg = self.T["sensor_msgs/msg/CompressedImage"](header=self.header(stamp, frame), format=fmt,
                                                        data=np.frombuffer(data, np.uint8))  # fmt: skip
        self.write(topic, "sensor_msgs/msg/CompressedImage", msg, stamp + 1_000_000)

    def camera_info(self, topic: str, stamp: int, frame: str, K: np.ndarray, size: tuple[int, int]) -> None:
        T = self.T
        P = np.zeros(12)
        P[[0, 2, 5, 6, 10]] = K[0, 0], K[0, 2], K[1, 1], K[1, 2], 1.0
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        fields = dict(header=self.header(stamp, frame), height=size[1], width=size[0], distortion_model="plumb_bob",
                      binning_x=0, binning_y=0, roi=roi)  # fmt: skip
        arrays = {"d": np.zeros(5), "k": K.reshape(-1).astype(np.float64), "r": np.eye(3).reshape(-1), "p": P}
        fields.update({(k.upper() if self.ros1 else k): v for k, v in arrays.items()})
        self.write(topic, "sensor_msgs/msg/CameraInfo", T["sensor_msgs/msg/CameraInfo"](**fields), stamp)

    def tf(self, topic: str, stamp: int, links: list[tuple[str, str, np.ndarray]]) -> None:
        T = self.T
        items = []
        for parent, child, M in links:
            x, y, z, w = Rotation.from_matrix(M[:3, :3]).as_quat()
            tr = T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=M[0, 3], y=M[1, 3], z=M[2, 3]),
                rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
            )
            items.append(T["geometry_msgs/msg/TransformStamped"](header=self.header(stamp, parent), child_frame_id=child,
                                                                 transform=tr))  # fmt: skip
        self.write(topic, "tf2_msgs/msg/TFMessage", T["tf2_msgs/msg/TFMessage"](transforms=items), stamp)

    def grid(self, topic: str, stamp: int, grid) -> None:
        from tsm_kg.model.grid import FREE, OCCUPIED

        T = self.T
        cells = np.full(grid.state.shape, -1, np.int8)
        cells[grid.state == FREE] = 0
        cells[grid.state == OCCUPIED] = 100
        pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=grid.origin[0], y=grid.origin[1], z=0.0),
                                          orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))  # fmt: skip
        info = T["nav_msgs/msg/MapMetaData"](map_load_time=self.header(stamp, "").stamp, resolution=grid.resolution,
                                             width=grid.width, height=grid.height, origin=pose)  # fmt: skip
        msg = T["nav_msgs/msg/OccupancyGrid"](header=self.header(stamp, "map"), info=info, data=cells[::-1].reshape(-1))
        self.write(topic, "nav_msgs/msg/OccupancyGrid", msg, stamp)


def planar(x: float, y: float, yaw: float) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    M[:2, 3] = x, y
    return M


def map2odom(t: float) -> np.ndarray:
    """The odometry's drift in the map: linear in time (so that lerp and slerp reproduce it exactly)."""
    return planar(0.3 + 0.01 * t, -0.2 + 0.004 * t, 0.1 + 0.002 * t)


class Recording:
    """The small house's exploration, read from its files."""

    def __init__(self, explore: Path, map_yaml: Path) -> None:
        from tsm_kg.io import explog
        from tsm_kg.io.rosmap import load_map
        from tsm_kg.io.scannet import ScanNetSequence, read_timestamps

        video = explore / "video"
        seq = ScanNetSequence(video, prefetch=0)
        self.K, self.Kd = seq.color_intrinsics, seq.depth_intrinsics
        stamps = read_timestamps(video / "timestamps.txt")
        self.frames = []  # (original index, stamp ns, jpeg bytes, rgb, depth mm, cam2map)
        for rank, i in enumerate(seq.indices):
            pose = seq.pose(i)
            if pose is None:
                continue
            import cv2

            jpeg = (video / "color" / f"{i}.jpg").read_bytes()
            rgb = cv2.cvtColor(cv2.imread(str(video / "color" / f"{i}.jpg")), cv2.COLOR_BGR2RGB)
            mm = cv2.imread(str(video / "depth" / f"{i}.png"), cv2.IMREAD_UNCHANGED)
            self.frames.append((i, T0 + round(stamps[rank] * 1e9), jpeg, rgb, mm, pose))
        self.n_video = len(seq.indices)
        self.log = explog.read(explore / "trajectory.csv")
        self.grid = load_map(map_yaml)
        # the camera's mount on the base: one frame's camera pose seen from its base pose
        i0, t0, *_, cam0 = self.frames[0]
        k = self.log.t.index(round((t0 - T0) * 1e-9, 9))
        self.base2cam = np.linalg.inv(planar(self.log.x[k], self.log.y[k], self.log.yaw[k])) @ cam0
        # the base pose in the map at every logged time and at every frame's time (the video runs faster
        # than the log, and the drive turns between log rows, so a pose between them is not interpolated)
        cam2base = np.linalg.inv(self.base2cam)
        self.base = {T0 + round(t * 1e9): planar(x, y, yaw) for t, x, y, yaw in zip(self.log.t, self.log.x, self.log.y,
                                                                                   self.log.yaw)}  # fmt: skip
        self.base.update({stamp: pose @ cam2base for _, stamp, *_, pose in self.frames})


def write_recording(rec: Recording, path: Path, kind: str, color: str, depth: str, *,
                    depth_info: bool = True, extra_depth: bool = True) -> Path:  # fmt: skip
    """Write ``rec`` as a bag: colour as ``rgb8``/``bgr8``/``mono8``/``jpeg``, depth as ``16UC1``/``32FC1``/``compressed``."""
    import cv2

    w = BagWriter(path, kind)
    size = (rec.frames[0][3].shape[1], rec.frames[0][3].shape[0])
    dsize = (rec.frames[0][4].shape[1], rec.frames[0][4].shape[0])
    w.camera_info("/camera/color/camera_info", T0, CAMERA, rec.K, size)
    if depth_info:
        w.camera_info("/camera/depth/camera_info", T0, CAMERA, rec.Kd, dsize)
    w.tf("/tf_static", T0, [("base_link", CAMERA, rec.base2cam)])
    empty = type(rec.grid)(np.full((4, 4), -1, np.int8), 0.1, (0.0, 0.0))
    w.grid("/map", T0, empty)  # a first, empty map: the import keeps the last one
    last = T0 + round(rec.log.t[-1] * 1e9)
    for t in np.arange(0.0, rec.log.t[-1] + 5.0, 5.0):
        stamp = T0 + round(t * 1e9)
        w.tf("/tf", stamp, [("map", "odom", map2odom(t))])
    for stamp, base in sorted(rec.base.items()):
        w.tf("/tf", stamp, [("odom", "base_link", np.linalg.inv(map2odom((stamp - T0) * 1e-9)) @ base)])
    for _, stamp, jpeg, rgb, mm, _ in rec.frames:
        if color == "jpeg":
            w.compressed("/camera/color/image_raw/compressed", stamp, CAMERA, jpeg, "rgb8; jpeg compressed bgr8")
        elif color == "mono8":
            w.image("/camera/color/image_raw", stamp, CAMERA, cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), "mono8")
        else:
            w.image("/camera/color/image_raw", stamp, CAMERA, rgb if color == "rgb8" else rgb[:, :, ::-1], color)
        d_stamp = stamp + DEPTH_LAG
        if depth == "compressed":
            png = cv2.imencode(".png", mm)[1].tobytes()
            header = np.array([0], "<i4").tobytes() + np.array([0.0, 0.0], "<f4").tobytes()
            w.compressed("/camera/depth/image_raw/compressedDepth", d_stamp, CAMERA, header + png,
                         "16UC1; compressedDepth png")  # fmt: skip
        elif depth == "32FC1":
            w.image("/camera/depth/image_raw", d_stamp, CAMERA, (mm / 1000.0).astype(np.float32), "32FC1")
        else:
            w.image("/camera/depth/image_raw", d_stamp, CAMERA, mm, "16UC1")
    if extra_depth:  # a depth image with no colour image near it: counted, not imported
        mm = rec.frames[-1][4]
        w.image("/camera/depth/image_raw", last + 500_000_000, CAMERA, mm, "16UC1") if depth != "compressed" else \
            w.compressed("/camera/depth/image_raw/compressedDepth", last + 500_000_000, CAMERA,
                         cv2.imencode(".png", mm)[1].tobytes(), "16UC1; compressedDepth png")  # fmt: skip
    w.grid("/map", last, rec.grid)
    w.close()
    return path


COLOR_TOPIC = {"jpeg": "/camera/color/image_raw/compressed"}
DEPTH_TOPIC = {"compressed": "/camera/depth/image_raw/compressedDepth"}


def options(color: str, depth: str, **kw) -> BagOptions:
    return BagOptions(COLOR_TOPIC.get(color, "/camera/color/image_raw"), DEPTH_TOPIC.get(depth, "/camera/depth/image_raw"),
                      camera_info="/camera/color/camera_info", **kw)  # fmt: skip


#: (bag kind, colour, depth, colour format written): each row one bag of the suite
CASES = {
    "ros1": ("bag", "rgb8", "16UC1", "png"),
    "ros2": ("db3", "jpeg", "compressed", "jpg"),
    "mcap": ("mcap", "bgr8", "32FC1", "png"),
}


@pytest.fixture(scope="module")
def rec(small_inputs) -> Recording:
    return Recording(small_inputs / "explore", small_inputs / "map.yaml")


@pytest.fixture(scope="module")
def imported(rec, tmp_path_factory):
    """Each case's bag and the folder imported from it."""
    root = tmp_path_factory.mktemp("bags")
    out = {}
    for name, (kind, color, depth, fmt) in CASES.items():
        bag = write_recording(rec, root / (f"{name}.bag" if kind == "bag" else name), kind, color, depth,
                              depth_info=name != "ros2")  # fmt: skip
        result = import_bag(bag, root / f"{name}_out", options(color, depth, color_format=fmt), progress=False)
        out[name] = (bag, result)
    return out


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("name", list(CASES))
def test_frames_intrinsics_and_poses_come_back(name, rec, imported):
    from tsm_kg.io.scannet import ScanNetSequence, read_timestamps

    _, result = imported[name]
    seq = ScanNetSequence(result.out_dir, prefetch=0)
    frames = list(seq)
    assert len(frames) == len(rec.frames) == rec.n_video - 2
    np.testing.assert_array_equal(seq.color_intrinsics, rec.K)
    np.testing.assert_array_equal(seq.depth_intrinsics, rec.Kd)
    stamps = read_timestamps(result.out_dir / "timestamps.txt")
    worst = 0.0
    for frame, (i, stamp, jpeg, rgb, mm, pose) in zip(frames, rec.frames):
        assert stamps[frame.index] == stamp / 1e9
        np.testing.assert_array_equal(frame.color, rgb)
        np.testing.assert_array_equal(np.rint(frame.depth * 1000).astype(np.uint16), mm)
        worst = max(worst, float(np.abs(frame.cam2world - pose).max()))
        if CASES[name][1] == "jpeg":
            assert (result.out_dir / "color" / f"{frame.index}.jpg").read_bytes() == jpeg
    assert worst < 1e-6
    assert seq.stats.no_pose == 0


@pytest.mark.parametrize("name", list(CASES))
def test_trajectory_and_map_come_back(name, rec, imported):
    from tsm_kg.io import explog
    from tsm_kg.io.rosmap import load_map

    _, result = imported[name]
    log = explog.read(result.out_dir / "trajectory.csv")
    # one row per frame: the base pose at the frame's time
    bases = [rec.base[stamp] for _, stamp, *_ in rec.frames]
    assert [round(t - T0 * 1e-9, 6) for t in log.t] == [round((stamp - T0) * 1e-9, 6) for _, stamp, *_ in rec.frames]
    np.testing.assert_allclose(log.x, [b[0, 3] for b in bases], atol=1e-6)
    np.testing.assert_allclose(log.y, [b[1, 3] for b in bases], atol=1e-6)
    yaw = np.array([np.arctan2(b[1, 0], b[0, 0]) for b in bases])
    np.testing.assert_allclose(np.angle(np.exp(1j * (np.asarray(log.yaw) - yaw))), 0.0, atol=1e-6)
    grid = load_map(result.out_dir / "map.yaml")
    np.testing.assert_array_equal(grid.state, rec.grid.state)
    assert (grid.resolution, grid.origin) == (rec.grid.resolution, rec.grid.origin)


def test_import_report(rec, imported):
    bag, result = imported["ros2"]
    report = json.loads((result.out_dir / "import.json").read_text())
    assert report == result.report
    n = len(rec.frames)
    assert report["format"] == "rosbag2-sqlite3"
    assert report["frames"]["written"] == n and report["frames"]["no_pose"] == 0
    assert (report["frames"]["color_unmatched"], report["frames"]["depth_unmatched"]) == (0, 1)
    assert report["frames"]["largest_pair_dt"] == pytest.approx(DEPTH_LAG * 1e-9)
    assert report["tf"]["camera_chain"] == ["map", "odom", "base_link", CAMERA]
    assert [link["kind"] for link in report["tf"]["camera_links"]] == ["dynamic", "dynamic", "static"]
    assert report["depth_camera_info"] == "colour intrinsics scaled to the depth resolution"
    assert report["topics"]["/map"] == {"type": "nav_msgs/msg/OccupancyGrid", "messages": 2}
    assert report["map"]["messages"] == 2 and report["map"]["size"] == [rec.grid.width, rec.grid.height]
    assert report["time_span"] == [rec.frames[0][1] / 1e9, rec.frames[-1][1] / 1e9]
    assert imported["mcap"][1].report["format"] == "rosbag2-mcap"
    assert imported["ros1"][1].report["format"] == "rosbag1"


def test_build_from_the_imported_folder_equals_the_original(rec, imported, small_inputs, tmp_path, kit):
    """The ROS 2 import (JPEG copied through) with the original's 2-D labels builds the same scene graphs."""
    from tsm_kg.build import build

    _, result = imported["ros2"]
    video = tmp_path / "video"
    shutil.copytree(result.out_dir, video)
    original = small_inputs / "explore" / "video"
    for sub in ("label-filt", "instance-filt"):
        (video / sub).mkdir()
        for k, (i, *_) in enumerate(rec.frames):
            shutil.copy(original / sub / f"{i}.png", video / sub / f"{k}.png")
    shutil.copy(original / "labels.tsv", video / "labels.tsv")
    for name in ("topology.yaml", "map.yaml", "map.pgm"):
        shutil.copy(small_inputs / name, tmp_path / name)
    cfg = tmp_path / "explore.yaml"
    text = (small_inputs / "explore.yaml").read_text()
    cfg.write_text(text.replace("explore/video", "video").replace("explore/trajectory.csv", "video/trajectory.csv"))
    mine = build(cfg, tmp_path / "out", jobs=1, quiet=True, word_similarity=kit.words)
    theirs = build(small_inputs / "explore.yaml", tmp_path / "orig", jobs=1, quiet=True, word_similarity=kit.words)
    a = json.loads((tmp_path / "out" / "tsm.json").read_text())
    b = json.loads((tmp_path / "orig" / "tsm.json").read_text())
    graphs = {rid: n["scene_graph"] for rid, n in a["nodes"].items() if n["type"] == "room"}
    # The poses agree to ~1e-15 (composed through three links, not copied). The point clouds are float32,
    # which turns that into ~1e-6 m, enough to move a point lying at a border of the 5 cm grid of seen cells
    # (perception.global_graph) into the next cell: positions and sigmas agree to one cell, all else exactly.
    assert_same(graphs, {rid: n["scene_graph"] for rid, n in b["nodes"].items() if n["type"] == "room"},
                loose={"position": 0.05 + 1e-9, "sigma": 0.05})
    assert sum(len(g["objects"]) for g in graphs.values()) >= 6
    assert mine.tsm.rooms.keys() == theirs.tsm.rooms.keys()


def assert_same(a, b, path="", tol=1e-6, loose=None):
    """Equal structures: numbers within ``tol`` (within ``loose[key]`` under those keys), all else exactly."""
    loose = loose or {}
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}", loose.get(k, tol), loose)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{k}]", tol, loose)
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, abs=tol), path
    else:
        assert a == b, path


# --------------------------------------------------------------------------- tf and decoders, by hand


def test_slerp_matches_scipy_and_takes_the_short_arc():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = Rotation.random(2, random_state=rng.integers(1 << 30))
        s = float(rng.uniform())
        want = Slerp([0.0, 1.0], Rotation.concatenate([a, b]))([s]).as_matrix()[0]
        got = quaternion_matrix(slerp(a.as_quat(), b.as_quat(), s))
        np.testing.assert_allclose(got, want, atol=1e-9)
        flipped = quaternion_matrix(slerp(a.as_quat(), -b.as_quat(), s))
        np.testing.assert_allclose(flipped, want, atol=1e-9)


def test_tf_chain_inverse_links_static_and_extrapolation():
    tf = TfBuffer()
    # camera on the base: 10 cm forward, 1 m up, looking along the base's x (optical z forward)
    base2cam = np.array([[0.0, 0.0, 1.0, 0.1], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.0], [0, 0, 0, 1]])
    q = Rotation.from_matrix(base2cam[:3, :3]).as_quat()
    tf.add("/base_link", "camera", 0, base2cam[:3, 3], q, static=True)
    # published child -> parent: the map as seen from odom (a half turn and 2 m)
    tf.add("odom", "map", 1_000_000_000, (2.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0))
    tf.add("odom", "map", 3_000_000_000, (2.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0))
    tf.add("odom", "base_link", 1_000_000_000, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    tf.add("odom", "base_link", 3_000_000_000, (4.0, 0.0, 0.0), Rotation.from_euler("z", 90, degrees=True).as_quat())
    assert [(p, c, f) for p, c, f in tf.chain("map", "camera")] == [
        ("odom", "map", False), ("odom", "base_link", True), ("base_link", "camera", True)]  # fmt: skip
    T = tf.lookup("map", "camera", 2_000_000_000)
    # at 2 s the base is at odom (2, 0) turned 45 degrees; map = half turn about odom (2, 0) -> base at map (0, 0)
    yaw = math.radians(45)
    cam_in_odom = np.array([2.0 + 0.1 * math.cos(yaw), 0.1 * math.sin(yaw), 1.0])
    cam_in_map = np.array([2.0 - cam_in_odom[0], -cam_in_odom[1], 1.0])
    np.testing.assert_allclose(T[:3, 3], cam_in_map, atol=1e-12)
    # the optical axis points along the base's heading, turned by the map's half turn: yaw 45 + 180 degrees
    np.testing.assert_allclose(T[:3, 2], [math.cos(yaw + math.pi), math.sin(yaw + math.pi), 0.0], atol=1e-12)
    assert tf.lookup("map", "camera", 999_999_999) is None and tf.lookup("map", "camera", 3_000_000_001) is None
    assert tf.lookup("camera", "base_link", 10**15) is not None  # static links hold at every time
    assert tf.chain("map", "nowhere") is None


def test_compressed_depth_32fc1_and_the_map_message():
    import cv2
    from types import SimpleNamespace

    # image_transport's quantisation: v = A / d + B with A = q (q + 1), B = 1 - A / max_depth
    q, max_depth = 100.0, 10.0
    a = q * (q + 1.0)
    b = 1.0 - a / max_depth
    metres = np.array([[0.5, 1.0], [2.0, 0.0]])
    v = np.where(metres > 0, a / np.where(metres > 0, metres, 1) + b, 0).astype(np.uint16)
    data = np.array([0], "<i4").tobytes() + np.array([a, b], "<f4").tobytes() + cv2.imencode(".png", v)[1].tobytes()
    msg = SimpleNamespace(format="32FC1; compressedDepth png", data=data)
    mm = decode_depth_message(msg, "sensor_msgs/msg/CompressedImage", "t")
    # v rounds down to whole units: 20200.999 -> 20200 etc.; the decoded depth moves by < 0.1 mm at 2 m
    np.testing.assert_array_equal(mm, [[500, 1000], [2000, 0]])
    grid_msg = SimpleNamespace(
        info=SimpleNamespace(width=3, height=2, resolution=0.5,
                             origin=SimpleNamespace(position=SimpleNamespace(x=1.0, y=-2.0),
                                                    orientation=SimpleNamespace(x=0.0, y=0.0, z=0.0, w=1.0))),
        data=[-1, 0, 25, 26, 65, 100])  # fmt: skip
    grid = grid_from_message(grid_msg, "topic /map")
    # the message's first row is the bottom of the map
    assert grid.state.tolist() == [[-1, 1, 1], [-1, 0, 0]] and grid.origin == (1.0, -2.0)
    grid_msg.info.origin.orientation = SimpleNamespace(x=0.0, y=0.0, z=math.sin(0.3), w=math.cos(0.3))
    with pytest.raises(BagError, match=r"topic /map: the map origin is rotated \(yaw 34.377"):
        grid_from_message(grid_msg, "topic /map")


# --------------------------------------------------------------------------- varied input, errors


def test_mono8_colour_frames_before_the_tf_and_a_log_interval(rec, tmp_path):
    """Grey colour, no depth camera info, and frames stamped before the first odometry: -inf poses, counted."""
    import cv2

    early = Recording.__new__(Recording)
    early.__dict__.update(rec.__dict__)
    shift = 2_000_000_000  # the first two seconds of images come before the first odom -> base_link sample
    early.frames = [(i, stamp - shift if k < 2 else stamp, *rest) for k, (i, stamp, *rest) in enumerate(rec.frames)]
    bag = write_recording(early, tmp_path / "mono", "mcap", "mono8", "16UC1", depth_info=False, extra_depth=False)
    result = import_bag(bag, tmp_path / "out", options("mono8", "16UC1", log_interval=2.0), progress=False)
    assert result.report["frames"]["no_pose"] == 2 and result.report["frames"]["written"] == len(rec.frames)
    assert (tmp_path / "out" / "pose" / "0.txt").read_text().split()[0] == "-inf"
    from tsm_kg.io import explog
    from tsm_kg.io.scannet import ScanNetSequence

    seq = ScanNetSequence(tmp_path / "out", prefetch=0)
    frames = list(seq)
    assert seq.stats.no_pose == 2 and len(frames) == len(rec.frames) - 2
    grey = cv2.cvtColor(rec.frames[2][3], cv2.COLOR_RGB2GRAY)
    assert np.abs(frames[0].color.astype(int) - grey[:, :, None]).max() <= 2  # JPEG of a grey image
    log = explog.read(tmp_path / "out" / "trajectory.csv")
    assert np.allclose(np.diff(log.t), 2.0) and log.t[0] == pytest.approx(rec.frames[2][1] * 1e-9)


def _bad_bag(rec, tmp_path, **changes):
    """A one-frame ROS 2 bag; ``changes`` alter its colour encoding or drop its tf."""
    w = BagWriter(tmp_path / "bad", "db3")
    _, stamp, _, rgb, mm, _ = rec.frames[0]
    if changes.get("info", True):
        w.camera_info("/camera/color/camera_info", stamp, CAMERA, rec.K, (rgb.shape[1], rgb.shape[0]))
    if changes.get("tf", True):
        w.tf("/tf_static", stamp, [("map", CAMERA, np.eye(4)), ("map", "base_link", np.eye(4))])
    else:
        w.tf("/tf", stamp, [("odom", "base_link", np.eye(4))])
    encoding = changes.get("encoding", "rgb8")
    pixels = np.zeros(rgb.shape[:2] + (2,), np.uint8) if encoding == "yuv422" else rgb
    w.image("/camera/color/image_raw", stamp, CAMERA, pixels, encoding)
    w.image("/camera/depth/image_raw", stamp, CAMERA, mm, "16UC1")
    w.close()
    return tmp_path / "bad"


def test_errors_name_the_topic_frame_or_encoding(rec, tmp_path):
    bag = _bad_bag(rec, tmp_path / "a", encoding="yuv422")
    out = tmp_path / "out"
    with pytest.raises(BagError, match=r"topic /camera/color/image_raw message at 1700000000\.0+ s: colour encoding "
                                       r"'yuv422' is not supported"):  # fmt: skip
        import_bag(bag, out, options("rgb8", "16UC1"), progress=False)
    assert not out.exists() and list(tmp_path.glob(".out.*")) == []
    with pytest.raises(BagError, match=r"no topic '/camera/rgb' for the colour images \(--rgb\) \(topics: /camera/color"):
        import_bag(bag, out, BagOptions("/camera/rgb", "/camera/depth/image_raw"), progress=False)
    with pytest.raises(BagError, match=r"topic '/camera/color/camera_info' \(depth images \(--depth\)\) carries "
                                       r"sensor_msgs/msg/CameraInfo, expected sensor_msgs/msg/Image"):  # fmt: skip
        import_bag(bag, out, BagOptions("/camera/color/image_raw", "/camera/color/camera_info"), progress=False)
    with pytest.raises(BagError, match=r"no camera info for /camera/color/image_raw \(no topic /camera/color/camera_info\)"):
        import_bag(_bad_bag(rec, tmp_path / "d", info=False), out, BagOptions("/camera/color/image_raw",
                                                                              "/camera/depth/image_raw"), progress=False)
    notf = _bad_bag(rec, tmp_path / "b", tf=False)
    with pytest.raises(BagError, match=r"no transform between frames 'map' \(--map-frame\) and "
                                       rf"'{CAMERA}' \(camera\) in /tf and /tf_static \(frames: base_link, odom\)"):  # fmt: skip
        import_bag(notf, out, options("rgb8", "16UC1"), progress=False)
    with pytest.raises(BagError, match=r"within --max-dt 0.0 s|no colour message"):
        import_bag(_shifted_depth_bag(rec, tmp_path / "c"), out, options("rgb8", "16UC1", max_dt=0.0), progress=False)
    assert not out.exists()


def _shifted_depth_bag(rec, tmp_path):
    w = BagWriter(tmp_path / "shift", "db3")
    _, stamp, _, rgb, mm, _ = rec.frames[0]
    w.camera_info("/camera/color/camera_info", stamp, CAMERA, rec.K, (rgb.shape[1], rgb.shape[0]))
    w.tf("/tf_static", stamp, [("map", CAMERA, np.eye(4)), ("map", "base_link", np.eye(4))])
    w.image("/camera/color/image_raw", stamp, CAMERA, rgb, "rgb8")
    w.image("/camera/depth/image_raw", stamp + 1, CAMERA, mm, "16UC1")
    w.close()
    return tmp_path / "shift"


def test_a_failed_import_keeps_the_old_folder(rec, imported, tmp_path):
    _, result = imported["ros1"]
    out = tmp_path / "out"
    shutil.copytree(result.out_dir, out)
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    with pytest.raises(BagError):
        import_bag(_bad_bag(rec, tmp_path / "a", encoding="yuv422"), out, options("rgb8", "16UC1"), progress=False)
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before


def test_slerp_of_a_small_turn_is_exact():
    """A 0.01 rad turn over 5 s, asked at 1 s: 0.002 rad to rounding (a linear blend would be off by ~1e-9)."""
    q0 = Rotation.from_euler("z", 0.1).as_quat()
    q1 = Rotation.from_euler("z", 0.11).as_quat()
    got = Rotation.from_quat(slerp(q0, q1, 0.2)).as_euler("xyz")[2]
    assert abs(got - 0.102) < 1e-15


def test_a_corrupt_image_is_skipped_and_counted(rec, tmp_path):
    """Three JPEG frames, the middle one cut short: two frames imported, numbered 0 and 2, one counted corrupt."""
    from tsm_kg.io.scannet import ScanNetSequence

    w = BagWriter(tmp_path / "cut", "db3")
    w.camera_info("/camera/color/camera_info", T0, CAMERA, rec.K, (rec.frames[0][3].shape[1], rec.frames[0][3].shape[0]))
    w.tf("/tf_static", T0, [("map", "base_link", np.eye(4)), ("base_link", CAMERA, rec.frames[0][5])])
    for k, (_, stamp, jpeg, _, mm, _) in enumerate(rec.frames[:3]):
        w.compressed("/camera/color/image_raw/compressed", stamp, CAMERA, jpeg[: len(jpeg) // 2] if k == 1 else jpeg,
                     "jpeg")  # fmt: skip
        w.image("/camera/depth/image_raw", stamp, CAMERA, mm, "16UC1")
    w.close()
    result = import_bag(tmp_path / "cut", tmp_path / "out", options("jpeg", "16UC1"), progress=False)
    assert (result.report["frames"]["written"], result.report["frames"]["corrupt"]) == (2, 1)
    assert sorted(p.name for p in (tmp_path / "out" / "color").iterdir()) == ["0.jpg", "2.jpg"]
    seq = ScanNetSequence(tmp_path / "out", prefetch=0)
    frames = list(seq)
    assert [f.index for f in frames] == [0, 2]
    assert [f.timestamp for f in frames] == [rec.frames[0][1] / 1e9, rec.frames[2][1] / 1e9]
    np.testing.assert_allclose(frames[1].cam2world, rec.frames[0][5], atol=1e-12)  # through a quaternion
