"""TUM RGB-D reader: association, poses, depth scale, skips."""

import cv2
import numpy as np
import pytest

from tsm_kg.errors import SequenceError
from tsm_kg.io.tum import TUM_INTRINSICS, TumSequence, associate, quaternion_pose


def _make(root, rgb_t, depth_t, gt_t, name="rgbd_dataset_freiburg2_desk"):
    seq = root / name
    (seq / "rgb").mkdir(parents=True)
    (seq / "depth").mkdir()
    rgb_lines = ["# color images", "# file: 'x.bag'", "# timestamp filename"]
    for t in rgb_t:
        img = np.full((480, 640, 3), 90, np.uint8)
        img[:, :, 2] = int(t * 100) % 256  # blue channel tells frames apart
        cv2.imwrite(str(seq / "rgb" / f"{t:.6f}.png"), img[:, :, ::-1])
        rgb_lines.append(f"{t:.6f} rgb/{t:.6f}.png")
    depth_lines = ["# depth maps"]
    for t in depth_t:
        cv2.imwrite(str(seq / "depth" / f"{t:.6f}.png"), np.full((480, 640), 5000 + int(t * 1000), np.uint16))
        depth_lines.append(f"{t:.6f} depth/{t:.6f}.png")
    gt_lines = ["# ground truth trajectory", "# timestamp tx ty tz qx qy qz qw"]
    for t in gt_t:
        # a quarter turn about z: q = (0, 0, sin 45, cos 45)
        gt_lines.append(f"{t:.4f} {t:.3f} 0.5 1.5 0 0 0.7071067811865476 0.7071067811865476")
    (seq / "rgb.txt").write_text("\n".join(rgb_lines) + "\n")
    (seq / "depth.txt").write_text("\n".join(depth_lines) + "\n")
    (seq / "groundtruth.txt").write_text("\n".join(gt_lines) + "\n")
    return seq


def test_associate_is_one_to_one_closest_first():
    # depth 0.010 is nearest to both 0.000 and 0.015: it goes to 0.015 (0.005 away), 0.000 takes nothing
    assert associate([0.0, 0.015, 0.5], [0.010, 0.6]) == [(1, 0)]
    assert associate([0.0, 0.1], [0.1, 0.019]) == [(0, 1), (1, 0)]
    assert associate([1.0], [1.03]) == []
    assert associate([1.0], [1.03], max_difference=0.05) == [(0, 0)]


def test_quaternion_pose():
    T = quaternion_pose([1, 2, 3], [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    np.testing.assert_allclose(T[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3])
    np.testing.assert_allclose(quaternion_pose([0, 0, 0], [0, 0, 0, 2])[:3, :3], np.eye(3))  # normalised
    with pytest.raises(ValueError, match="no direction"):
        quaternion_pose([0, 0, 0], [0, 0, 0, 0])


def test_reads_associated_frames(tmp_path):
    rgb_t = [1.000, 1.033, 1.066, 1.100, 1.133]
    depth_t = [1.005, 1.030, 1.090, 1.131]  # 1.066 has none within 0.02; 1.100 takes 1.090
    gt_t = [0.99 + 0.01 * k for k in range(12)]  # 0.99 .. 1.10: nothing near 1.133
    seq = TumSequence(_make(tmp_path, rgb_t, depth_t, gt_t))
    np.testing.assert_allclose(seq.color_intrinsics[[0, 1, 0, 1], [0, 1, 2, 2]], TUM_INTRINSICS["freiburg2"])
    frames = list(seq)
    assert [f.index for f in frames] == [0, 1, 3]
    assert [f.timestamp for f in frames] == [1.0, 1.033, 1.1]
    assert seq.stats.missing_depth == 1 and seq.stats.no_pose == 1 and seq.stats.frames == 3
    f = frames[2]
    assert f.color[0, 0].tolist() == [90, 90, 110]  # RGB order: blue = 110 = int(1.1 * 100)
    assert f.depth.dtype == np.float32
    assert f.depth[0, 0] == pytest.approx((5000 + 1090) / 5000.0)  # depth scale 5000
    np.testing.assert_allclose(f.cam2world[:3, 3], [1.10, 0.5, 1.5])  # nearest gt sample: 1.10
    np.testing.assert_allclose(f.cam2world[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-9)
    assert f.labels is None and seq.label_names == {} and seq.align is None


def test_intrinsics_default_and_given(tmp_path):
    seq = TumSequence(_make(tmp_path, [1.0], [1.0], [1.0], name="my_recording"))
    assert seq.color_intrinsics[0, 0] == 525.0 and seq.color_intrinsics[1, 2] == 239.5
    seq = TumSequence(tmp_path / "my_recording", camera_intrinsics=(600, 601, 300, 200))
    assert seq.depth_intrinsics[1, 1] == 601
    with pytest.raises(SequenceError, match=r"camera_intrinsics must be"):
        TumSequence(tmp_path / "my_recording", camera_intrinsics=(1, 2))


def test_corrupt_images_warn_once(tmp_path):
    from tsm_kg.io.scannet import SequenceWarning

    seq_dir = _make(tmp_path, [1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    (seq_dir / "rgb" / "1.000000.png").write_bytes(b"\x89PNG garbage")
    (seq_dir / "depth" / "2.000000.png").unlink()
    seq = TumSequence(seq_dir)
    with pytest.warns(SequenceWarning, match="frame 0: colour image rgb/1.000000.png cannot be decoded") as rec:
        assert [f.index for f in seq] == [2]
    assert len(rec) == 1
    assert (seq.stats.corrupt, seq.stats.missing_depth) == (1, 1)


def test_errors_name_the_file(tmp_path):
    with pytest.raises(SequenceError, match="sequence folder not found"):
        TumSequence(tmp_path / "none")
    seq_dir = _make(tmp_path, [1.0], [1.0], [1.0])
    (seq_dir / "groundtruth.txt").write_text("1.0 0 0 0 0 0 1\n")
    with pytest.raises(SequenceError, match=r"groundtruth.txt: line 1: expected a timestamp and 7 field"):
        TumSequence(seq_dir)
    (seq_dir / "groundtruth.txt").write_text("soon 0 0 0 0 0 0 1\n")
    with pytest.raises(SequenceError, match=r"groundtruth.txt: line 1: timestamp 'soon' is not a number"):
        TumSequence(seq_dir)
    (seq_dir / "groundtruth.txt").write_text("1.0 0 0 0 0 0 0 0\n")
    with pytest.raises(SequenceError, match=r"groundtruth.txt: ground-truth entry 1: quaternion"):
        TumSequence(seq_dir)
    (seq_dir / "depth.txt").unlink()
    with pytest.raises(SequenceError, match=r"depth.txt: file not found"):
        TumSequence(seq_dir)


def test_images_at_another_resolution_than_the_intrinsics_are_an_error(tmp_path):
    seq = TumSequence(_make(tmp_path, [1.0], [1.0], [1.0]), camera_intrinsics=(50.0, 50.0, 15.5, 11.5))
    with pytest.raises(SequenceError, match=r"rgb/1.000000.png: image is 640x480 but camera_intrinsics .* about 32x24"):
        list(seq)
