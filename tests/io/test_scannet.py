"""ScanNet export layout reader and writer (FORMATS.md section 4)."""

import tracemalloc
import types
import warnings

import numpy as np
import pytest

from tsm_kg.errors import SequenceError
from tsm_kg.io.scannet import (
    ScanNetSequence,
    ScanNetWriter,
    SequenceWarning,
    read_labels_tsv,
    read_matrix4,
)
from tsm_kg.model.frame import intrinsics

KC = intrinsics(60.0, 60.0, 31.5, 23.5)  # colour 64x48
KD = intrinsics(30.0, 30.0, 15.5, 11.5)  # depth 32x24


def _pose(x):
    T = np.eye(4)
    T[:3, 3] = [x, 0.25, 1.5]
    return T


def _color(i):
    img = np.zeros((48, 64, 3), np.uint8)
    img[..., 0] = 40 + 10 * i
    img[..., 1] = 128
    img[..., 2] = 200
    return img


def _depth(i):
    return np.full((24, 32), 1.0 + 0.001 * i)


def _write(tmp_path, n=4, **kw):
    with ScanNetWriter(tmp_path, KC, KD, **kw) as w:
        for i in range(n):
            w.write(i, _color(i), _depth(i), _pose(i), timestamp=0.5 * i)
    return tmp_path


def test_round_trip_with_labels_at_other_resolution(tmp_path):
    labels = np.arange(24 * 32, dtype=np.uint16).reshape(24, 32) % 700
    instances = (np.arange(24 * 32).reshape(24, 32) % 7).astype(np.uint8)
    align = np.eye(4)
    align[:3, 3] = [1.0, -2.0, 0.0]
    with ScanNetWriter(tmp_path, KC, KD, label_names={3: "chair", 7: "table"}, align=align) as w:
        for i in range(3):
            w.write(i, _color(i), _depth(i), _pose(i), labels=labels, instances=instances, timestamp=10.0 + i)
    seq = ScanNetSequence(tmp_path)
    frames = list(seq)
    assert [f.index for f in frames] == [0, 1, 2]
    assert [f.timestamp for f in frames] == [10.0, 11.0, 12.0]
    assert seq.label_names == {3: "chair", 7: "table"}
    np.testing.assert_array_equal(seq.align, align)
    f = frames[2]
    assert f.color.shape == (48, 64, 3) and f.color.dtype == np.uint8
    assert np.abs(f.color.astype(int) - _color(2)).max() <= 3  # JPEG, RGB order kept
    assert f.depth.shape == (24, 32) and f.depth.dtype == np.float32
    np.testing.assert_allclose(f.depth, 1.002, atol=1e-6)
    np.testing.assert_array_equal(f.cam2world, _pose(2))
    np.testing.assert_array_equal(f.color_intrinsics, KC)
    np.testing.assert_array_equal(f.depth_intrinsics, KD)
    # nearest-neighbour upsampling by exactly 2: every 2x2 block repeats one source pixel
    assert f.labels.shape == (48, 64) and f.labels.dtype == np.uint16
    np.testing.assert_array_equal(f.labels, np.repeat(np.repeat(labels, 2, 0), 2, 1))
    np.testing.assert_array_equal(f.instances, np.repeat(np.repeat(instances, 2, 0), 2, 1).astype(np.uint16))
    assert seq.stats.as_dict() == {
        "seen": 3, "frames": 3, "no_pose": 0, "corrupt": 0, "missing_color": 0, "missing_depth": 0, "bad_labels": 0,
    }


def test_frames_in_numeric_order_and_default_timestamps(tmp_path):
    with ScanNetWriter(tmp_path, KC, KD) as w:
        for i in (10, 2, 0):
            w.write(i, _color(0), _depth(0), _pose(i))
    seq = ScanNetSequence(tmp_path, fps=2.0)
    assert seq.indices == [0, 2, 10]  # numeric, not "0, 10, 2"
    frames = list(seq)
    assert [(f.index, f.timestamp) for f in frames] == [(0, 0.0), (2, 1.0), (10, 5.0)]
    assert not (tmp_path / "timestamps.txt").exists()


def test_zero_padded_names(tmp_path):
    _write(tmp_path, n=2)
    # names with and without padding: all are frame 11
    (tmp_path / "color" / "1.jpg").rename(tmp_path / "color" / "000011.jpg")
    (tmp_path / "depth" / "1.png").rename(tmp_path / "depth" / "0011.png")
    (tmp_path / "pose" / "1.txt").rename(tmp_path / "pose" / "011.txt")
    seq = ScanNetSequence(tmp_path)
    assert seq.indices == [0, 11]
    assert [f.index for f in seq] == [0, 11]


def test_stream_is_a_generator_and_memory_stays_flat(tmp_path):
    with ScanNetWriter(tmp_path, KC, KD) as w:
        for i in range(200):
            w.write(i, _color(i % 5), _depth(i), _pose(0.01 * i))
    seq = ScanNetSequence(tmp_path)
    assert isinstance(iter(seq), types.GeneratorType)

    def peak(n):
        tracemalloc.start()
        for k, frame in enumerate(seq):
            if k + 1 == n:
                break
        _, top = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return top

    small, large = peak(20), peak(200)
    # one frame here is ~12 kB of pixels: holding 200 would add megabytes
    assert large < small + 64 * 1024, (small, large)


def test_bad_poses_are_skipped_and_counted(tmp_path):
    _write(tmp_path, n=5)
    (tmp_path / "pose" / "1.txt").write_text("-inf -inf -inf -inf\n" * 4)
    (tmp_path / "pose" / "2.txt").write_text("1 0 0 nan\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
    (tmp_path / "pose" / "3.txt").unlink()
    seq = ScanNetSequence(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a missing pose is normal: no warning
        assert [f.index for f in seq] == [0, 4]
    assert seq.stats.no_pose == 3 and seq.stats.frames == 2 and seq.stats.seen == 5


def test_corrupt_and_missing_images_are_skipped_counted_and_warned_once(tmp_path):
    _write(tmp_path, n=7)
    good = (tmp_path / "color" / "1.jpg").read_bytes()
    (tmp_path / "color" / "1.jpg").write_bytes(good[: len(good) // 2])  # truncated JPEG
    (tmp_path / "color" / "2.jpg").write_bytes(b"not an image at all")
    (tmp_path / "depth" / "3.png").unlink()
    import cv2

    cv2.imwrite(str(tmp_path / "depth" / "4.png"), np.zeros((24, 32), np.uint8))  # 8-bit: not depth
    (tmp_path / "color" / "5.jpg").unlink()
    seq = ScanNetSequence(tmp_path)
    with pytest.warns(SequenceWarning, match=r"frame 1: colour image 1.jpg cannot be decoded") as caught:
        frames = list(seq)
    assert len([w for w in caught if issubclass(w.category, SequenceWarning)]) == 1
    assert [f.index for f in frames] == [0, 6]
    s = seq.stats
    assert (s.corrupt, s.missing_depth, s.missing_color, s.frames) == (3, 1, 1, 2)
    # a second pass resets the counters and warns again
    with pytest.warns(SequenceWarning):
        assert len(list(seq)) == 2
    assert seq.stats.corrupt == 3


def test_missing_label_image_keeps_the_frame(tmp_path):
    with ScanNetWriter(tmp_path, KC, KD) as w:
        for i in range(2):
            w.write(i, _color(i), _depth(i), _pose(i), labels=np.ones((48, 64), np.uint16))
    (tmp_path / "label-filt" / "1.png").unlink()
    frames = list(seq := ScanNetSequence(tmp_path))
    assert frames[0].labels is not None and frames[1].labels is None and frames[1].instances is None
    assert seq.stats.bad_labels == 1 and seq.stats.frames == 2


def test_scannet_combined_tsv_columns(tmp_path):
    p = tmp_path / "labels.tsv"
    p.write_text(
        "id\traw_category\tcategory\tcount\tnyu40id\teigen13id\tnyuClass\tnyu40class\n"
        "1\twall\twall\t8277\t1\t12\twall\twall\n"
        "\n"
        "22\tcoffee table\tcoffee table\t12\t7\t10\ttable\ttable\n"
    )
    assert read_labels_tsv(p) == {1: "wall", 22: "coffee table"}


@pytest.mark.parametrize(
    "text, match",
    [
        ("name\tcategory\n1\tchair\n", r"labels.tsv: missing column\(s\) id"),
        ("id\tcategory\nx\tchair\n", r"labels.tsv: line 2: id 'x' is not an integer"),
        ("id\tcount\tcategory\n1\t2\n", r"labels.tsv: line 2 has 2 columns"),
        ("", r"labels.tsv: empty file"),
    ],
)
def test_labels_tsv_errors(tmp_path, text, match):
    (tmp_path / "labels.tsv").write_text(text)
    with pytest.raises(SequenceError, match=match):
        read_labels_tsv(tmp_path / "labels.tsv")


def test_axis_alignment_line(tmp_path):
    p = tmp_path / "scene.txt"
    p.write_text("colorHeight = 968\naxisAlignment = 1 0 0 2 0 1 0 3 0 0 1 0 0 0 0 1\n")
    assert read_matrix4(p)[:3, 3].tolist() == [2.0, 3.0, 0.0]


def test_user_errors_name_the_file(tmp_path):
    with pytest.raises(SequenceError, match="nowhere: sequence folder not found"):
        ScanNetSequence(tmp_path / "nowhere")
    _write(tmp_path / "a", n=2)
    (tmp_path / "a" / "intrinsic" / "intrinsic_depth.txt").unlink()
    with pytest.raises(SequenceError, match=r"intrinsic_depth.txt: file not found"):
        ScanNetSequence(tmp_path / "a")
    _write(tmp_path / "b", n=2)
    (tmp_path / "b" / "intrinsic" / "intrinsic_color.txt").write_text("1 2 3\n")
    with pytest.raises(SequenceError, match=r"intrinsic_color.txt: expected 16 numbers of a 4x4 matrix, found 3"):
        ScanNetSequence(tmp_path / "b")
    _write(tmp_path / "c", n=2)
    (tmp_path / "c" / "intrinsic" / "intrinsic_color.txt").write_text(" ".join(["0"] * 15 + ["1"]))
    with pytest.raises(SequenceError, match=r"intrinsic_color.txt: focal lengths must be positive"):
        ScanNetSequence(tmp_path / "c")
    _write(tmp_path / "d", n=2)
    (tmp_path / "d" / "pose" / "1.txt").write_text("1 0 0 0 one 1 0 0 0 0 1 0 0 0 0 1")
    seq = ScanNetSequence(tmp_path / "d")
    with pytest.raises(SequenceError, match=r"pose/1.txt: expected whitespace-separated numbers"):
        list(seq)
    _write(tmp_path / "e", n=3)
    (tmp_path / "e" / "timestamps.txt").write_text("0.0\n0.1\n")
    with pytest.raises(SequenceError, match=r"timestamps.txt: 2 timestamps for 3 frames"):
        ScanNetSequence(tmp_path / "e")
    (tmp_path / "e" / "timestamps.txt").write_text("0.0\nsoon\n0.2\n")
    with pytest.raises(SequenceError, match=r"timestamps.txt: line 2: 'soon' is not a number"):
        ScanNetSequence(tmp_path / "e")
    _write(tmp_path / "f", n=1)
    (tmp_path / "f" / "align.txt").write_text(" ".join(["inf"] * 16))
    with pytest.raises(SequenceError, match=r"align.txt: align matrix has non-finite entries"):
        ScanNetSequence(tmp_path / "f")
    _write(tmp_path / "g", n=1)
    import shutil

    shutil.rmtree(tmp_path / "g" / "color")
    with pytest.raises(SequenceError, match=r"color: colour folder not found"):
        ScanNetSequence(tmp_path / "g")
    with pytest.raises(SequenceError, match=r"fps must be positive"):
        ScanNetSequence(tmp_path / "a", fps=0)


def test_prefetch_gives_the_same_frames_and_counts(tmp_path):
    _write(tmp_path, n=9)
    (tmp_path / "pose" / "4.txt").write_text("-inf " * 16)
    (tmp_path / "depth" / "6.png").write_bytes(b"broken")
    results = []
    for prefetch in (0, 1, 3, 20):
        seq = ScanNetSequence(tmp_path, prefetch=prefetch)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SequenceWarning)
            frames = list(seq)
        results.append(([f.index for f in frames], [f.timestamp for f in frames], seq.stats.as_dict()))
    assert all(r == results[0] for r in results)
    assert results[0][0] == [0, 1, 2, 3, 5, 7, 8]
    # stopping early neither hangs nor loses the reader
    seq = ScanNetSequence(tmp_path, prefetch=3)
    for f in seq:
        break
    with pytest.warns(SequenceWarning, match="frame 6"):
        assert f.index == 0 and [g.index for g in seq][:2] == [0, 1]


def test_prefetch_raises_user_errors_in_the_caller(tmp_path):
    _write(tmp_path, n=5)
    (tmp_path / "pose" / "3.txt").write_text("garbage")
    seq = ScanNetSequence(tmp_path, prefetch=2)
    seen = []
    with pytest.raises(SequenceError, match=r"pose/3.txt"):
        for f in seq:
            seen.append(f.index)
    assert seen == [0, 1, 2]


def test_depth_smaller_than_its_intrinsics_say_is_an_error(tmp_path):
    with ScanNetWriter(tmp_path, KC, KD) as w:
        w.write(0, _color(0), _depth(0), _pose(0))
        w.write(1, _color(1), np.full((12, 16), 1.0), _pose(1))  # half the size intrinsic_depth describes
    seq = ScanNetSequence(tmp_path, prefetch=0)
    frames = seq.frames()
    assert next(frames).index == 0
    with pytest.raises(SequenceError, match=r"depth/1.png: image is 16x12 but .*intrinsic_depth.txt puts the "
                                            r"principal point at \(15.5, 11.5\), which implies about 32x24"):
        next(frames)


def test_colour_at_another_resolution_than_its_intrinsics_is_an_error(tmp_path):
    with ScanNetWriter(tmp_path, intrinsics(60.0, 60.0, 63.5, 47.5), KD) as w:  # intrinsics of a 128x96 camera
        w.write(0, _color(0), _depth(0), _pose(0))
    with pytest.raises(SequenceError, match=r"color/0.jpg: image is 64x48 but .*intrinsic_color.txt"):
        list(ScanNetSequence(tmp_path))


def test_lazy_labels_are_read_on_demand_at_colour_size(tmp_path):
    labels = np.zeros((24, 32), np.uint16)
    labels[5:10, 4:8] = 7
    with ScanNetWriter(tmp_path, KC, KD, label_names={7: "chair"}) as w:
        for i in range(3):
            w.write(i, _color(i), _depth(i), _pose(i), labels=labels, instances=(labels > 0).astype(np.uint16) * 3)
    seq = ScanNetSequence(tmp_path, lazy_labels=True)
    frames = list(seq)
    assert [(f.labels, f.instances) for f in frames] == [(None, None)] * 3
    lab, inst = seq.label_images(2, frames[2].color_size)
    assert lab.shape == inst.shape == (48, 64) and int((lab == 7).sum()) == 4 * 5 * 4
    assert np.array_equal(inst > 0, lab == 7) and seq.label_path(2).name == "2.png"
    assert seq.label_path(9) is None
