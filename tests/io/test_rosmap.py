"""ROS map_server loader and writer (FORMATS.md section 1)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tsm_kg.errors import MapError
from tsm_kg.io.rosmap import classify, load_map, read_pgm, write_map
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

F, O, U = FREE, OCCUPIED, UNKNOWN


def _yaml(folder: Path, image: str = "map.pgm", **overrides: object) -> Path:
    keys = {
        "image": image,
        "resolution": 0.05,
        "origin": "[0.0, 0.0, 0.0]",
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    keys.update(overrides)
    text = "".join(f"{k}: {v}\n" for k, v in keys.items() if v is not None)
    path = folder / "map.yaml"
    path.write_text(text)
    return path


def _pgm(path: Path, rows: list[list[int]], maxval: int = 255) -> None:
    arr = np.array(rows)
    header = f"P5\n# written by a test\n{arr.shape[1]} {arr.shape[0]}\n{maxval}\n".encode()
    dtype = ">u2" if maxval > 255 else np.uint8
    path.write_bytes(header + arr.astype(dtype).tobytes())


# --------------------------------------------------------------------------- round trip


def test_round_trip_keeps_state_resolution_origin(tmp_path: Path) -> None:
    state = np.array([[F, O, U, F], [O, O, F, U], [U, F, F, F]], dtype=np.int8)
    grid = OccupancyGrid(state, 0.1, (-3.25, 7.5))
    write_map(grid, tmp_path / "house.yaml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house.pgm", "house.yaml"]
    back = load_map(tmp_path / "house.yaml")
    assert np.array_equal(back.state, state)
    assert back.state.dtype == np.int8
    assert back.resolution == 0.1
    assert back.origin == (-3.25, 7.5)
    assert back.source == str(tmp_path / "house.yaml")


def test_written_pixels_are_map_saver_values(tmp_path: Path) -> None:
    grid = OccupancyGrid(np.array([[F, O, U]], dtype=np.int8), 0.05)
    write_map(grid, tmp_path / "m.yaml", image_name="pic.pgm")
    data = (tmp_path / "pic.pgm").read_bytes()
    assert data == b"P5\n3 1\n255\n" + bytes([254, 0, 205])
    text = (tmp_path / "m.yaml").read_text()
    assert "image: pic.pgm\n" in text and "free_thresh: 0.196\n" in text and "negate: 0\n" in text


def test_write_map_rejects_bad_cells_and_names_without_leaving_files(tmp_path: Path) -> None:
    bad = OccupancyGrid(np.array([[F, 7]], dtype=np.int8), 0.05)
    with pytest.raises(MapError, match=r"cell \(0, 1\) has value 7"):
        write_map(bad, tmp_path / "m.yaml")
    good = OccupancyGrid(np.array([[F]], dtype=np.int8), 0.05)
    with pytest.raises(MapError, match="must end in .pgm"):
        write_map(good, tmp_path / "m.yaml", image_name="m.png")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- trinary rule


def test_thresholds_are_strict_and_boundary_is_unknown() -> None:
    # p = (255 - v) / 255: v = 51 gives p = 0.8 exactly, v = 204 gives p = 0.2 exactly.
    values = np.array([51.0, 50.0, 52.0, 204.0, 205.0, 203.0])
    state = classify(values, occupied_thresh=0.8, free_thresh=0.2)
    # p == occupied_thresh is not occupied; p == free_thresh is not free.
    assert state.tolist() == [U, O, U, U, F, U]


def test_negate_swaps_black_and_white(tmp_path: Path) -> None:
    _pgm(tmp_path / "map.pgm", [[0, 255, 128]])
    plain = load_map(_yaml(tmp_path))
    assert plain.state.tolist() == [[O, F, U]]
    negated = load_map(_yaml(tmp_path, negate=1))
    assert negated.state.tolist() == [[F, O, U]]
    assert load_map(_yaml(tmp_path, negate="true")).state.tolist() == [[F, O, U]]


def test_thresholds_from_yaml(tmp_path: Path) -> None:
    _pgm(tmp_path / "map.pgm", [[0, 100, 200, 255]])  # p = 1, 0.608, 0.216, 0
    loose = load_map(_yaml(tmp_path, occupied_thresh=0.5, free_thresh=0.25))
    assert loose.state.tolist() == [[O, O, F, F]]
    tight = load_map(_yaml(tmp_path, occupied_thresh=0.9, free_thresh=0.1))
    assert tight.state.tolist() == [[O, U, U, F]]


def test_raw_mode_reads_values_as_percentages(tmp_path: Path) -> None:
    _pgm(tmp_path / "map.pgm", [[0, 100, 50, 255]])
    grid = load_map(_yaml(tmp_path, mode="raw"))
    assert grid.state.tolist() == [[F, O, U, U]]


# --------------------------------------------------------------------------- image kinds


def test_16_bit_pgm_is_big_endian_and_scaled(tmp_path: Path) -> None:
    # 65535 -> v 255 (free); 0 -> occupied; 0xCD00 = 52480 -> v 204.2 -> p 0.199 (unknown);
    # 0x00FF = 255 (p ~ 0.996, occupied) would be free if read little-endian (0xFF00).
    _pgm(tmp_path / "map.pgm", [[65535, 0], [52480, 255]], maxval=65535)
    assert load_map(_yaml(tmp_path)).state.tolist() == [[F, O], [U, O]]


def test_pgm_with_small_maxval_is_scaled(tmp_path: Path) -> None:
    _pgm(tmp_path / "map.pgm", [[15, 0, 8]], maxval=15)  # v = 255, 0, 136
    assert load_map(_yaml(tmp_path)).state.tolist() == [[F, O, U]]


def test_1000_maxval_16_bit(tmp_path: Path) -> None:
    _pgm(tmp_path / "map.pgm", [[1000, 0, 500]], maxval=1000)
    assert load_map(_yaml(tmp_path)).state.tolist() == [[F, O, U]]


def test_grey_png(tmp_path: Path) -> None:
    Image.fromarray(np.array([[254, 0], [205, 254]], dtype=np.uint8), "L").save(tmp_path / "map.png")
    assert load_map(_yaml(tmp_path, image="map.png")).state.tolist() == [[F, O], [U, F]]


def test_16_bit_png(tmp_path: Path) -> None:
    Image.fromarray(np.array([[65535, 0]], dtype=np.uint16)).save(tmp_path / "map.png")
    assert load_map(_yaml(tmp_path, image="map.png")).state.tolist() == [[F, O]]


def test_rgb_png_averages_channels(tmp_path: Path) -> None:
    rgb = np.array([[[255, 255, 255], [255, 0, 0], [0, 0, 0], [255, 255, 0]]], dtype=np.uint8)
    # means: 255 (free), 85 (p 0.667, occupied), 0 (occupied), 170 (p 0.333, unknown)
    Image.fromarray(rgb, "RGB").save(tmp_path / "map.png")
    assert load_map(_yaml(tmp_path, image="map.png")).state.tolist() == [[F, O, O, U]]


def test_rgba_png_alpha_counts_in_trinary_but_not_in_scale(tmp_path: Path) -> None:
    # White with alpha 0: trinary averages alpha in (mean 191.25, p 0.25: unknown);
    # scale mode leaves alpha out (mean 255: free), like map_server.
    rgba = np.array([[[255, 255, 255, 0], [0, 0, 0, 255], [255, 255, 255, 255]]], dtype=np.uint8)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "map.png")
    assert load_map(_yaml(tmp_path, image="map.png")).state.tolist() == [[U, O, F]]
    assert load_map(_yaml(tmp_path, image="map.png", mode="scale")).state.tolist() == [[F, O, F]]


def test_palette_png(tmp_path: Path) -> None:
    img = Image.fromarray(np.array([[0, 1]], dtype=np.uint8), "P")
    img.putpalette([255, 255, 255, 0, 0, 0])
    img.save(tmp_path / "map.png")
    assert load_map(_yaml(tmp_path, image="map.png")).state.tolist() == [[F, O]]


def test_image_path_relative_to_yaml_and_absolute(tmp_path: Path) -> None:
    (tmp_path / "maps").mkdir()
    _pgm(tmp_path / "maps" / "floor.pgm", [[255]])
    yaml_path = _yaml(tmp_path, image="maps/floor.pgm")
    assert load_map(yaml_path).state.tolist() == [[F]]
    yaml_path = _yaml(tmp_path, image=str(tmp_path / "maps" / "floor.pgm"))
    assert load_map(yaml_path).state.tolist() == [[F]]


# --------------------------------------------------------------------------- origin and cells


def test_non_zero_origin_places_cells(tmp_path: Path) -> None:
    _pgm(tmp_path / "map.pgm", [[255, 255, 255], [255, 255, 255]])
    grid = load_map(_yaml(tmp_path, resolution=0.5, origin="[-1.0, 2.0, 0.0]"))
    x, y = grid.cell2world(0, 0)  # top-left cell: largest y
    assert (float(x), float(y)) == (-0.75, 2.75)
    x, y = grid.cell2world(1, 2)
    assert (float(x), float(y)) == (0.25, 2.25)
    r, c = grid.world2cell(0.25, 2.25)
    assert (int(r), int(c)) == (1, 2)


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize("key", ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"])
def test_missing_key_names_file_and_key(tmp_path: Path, key: str) -> None:
    _pgm(tmp_path / "map.pgm", [[255]])
    path = _yaml(tmp_path, **{key: None})
    with pytest.raises(MapError, match=rf"map\.yaml: missing key '{key}'"):
        load_map(path)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("resolution", "-0.05", r"resolution: expected a number > 0, got -0\.05"),
        ("resolution", "fine", r"resolution: expected a finite number, got 'fine'"),
        ("resolution", ".nan", r"resolution: expected a finite number"),
        ("origin", "[0.0, 0.0]", r"origin: expected \[x, y, yaw\]"),
        ("origin", "[0.0, 0.0, 0.5]", r"origin: yaw 0\.5 is not supported"),
        ("origin", "[a, 0.0, 0.0]", r"origin: expected a finite number, got 'a'"),
        ("negate", "2", r"negate: expected 0 or 1, got 2"),
        ("occupied_thresh", "1.5", r"occupied_thresh: expected a number in \[0, 1\], got 1\.5"),
        ("free_thresh", "0.9", r"free_thresh 0\.9 is above occupied_thresh 0\.65"),
        ("mode", "fancy", r"mode: expected one of trinary, scale, raw, got 'fancy'"),
        ("image", "''", r"image: expected a file name"),
    ],
)
def test_bad_values_name_file_and_key(tmp_path: Path, key: str, value: str, message: str) -> None:
    _pgm(tmp_path / "map.pgm", [[255]])
    with pytest.raises(MapError, match=r"map\.yaml: " + message):
        load_map(_yaml(tmp_path, **{key: value}))


def test_missing_yaml(tmp_path: Path) -> None:
    with pytest.raises(MapError, match=r"nope\.yaml: cannot read map YAML"):
        load_map(tmp_path / "nope.yaml")


def test_yaml_not_a_mapping_or_invalid(tmp_path: Path) -> None:
    (tmp_path / "map.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(MapError, match="expected a mapping"):
        load_map(tmp_path / "map.yaml")
    (tmp_path / "map.yaml").write_text("image: [unclosed\n")
    with pytest.raises(MapError, match="not valid YAML"):
        load_map(tmp_path / "map.yaml")


def test_missing_image_names_yaml_and_image(tmp_path: Path) -> None:
    with pytest.raises(MapError, match=r"map\.yaml: image: cannot read .*gone\.pgm"):
        load_map(_yaml(tmp_path, image="gone.pgm"))


def test_unreadable_image(tmp_path: Path) -> None:
    (tmp_path / "map.png").write_bytes(b"this is not an image")
    with pytest.raises(MapError, match=r"map\.yaml: image: cannot decode .*map\.png"):
        load_map(_yaml(tmp_path, image="map.png"))


def test_truncated_and_ascii_pgm(tmp_path: Path) -> None:
    (tmp_path / "map.pgm").write_bytes(b"P5\n4 4\n255\n\x00\x00")
    with pytest.raises(MapError, match=r"map\.pgm: PGM data is truncated \(2 of 16 bytes"):
        load_map(_yaml(tmp_path))
    (tmp_path / "map.pgm").write_bytes(b"P2\n1 1\n255\n0\n")
    with pytest.raises(MapError, match="P2 netpbm file; only P5 is supported"):
        load_map(_yaml(tmp_path))
    (tmp_path / "map.pgm").write_bytes(b"P5\n4 x\n255\n")
    with pytest.raises(MapError, match="malformed PGM header"):
        load_map(_yaml(tmp_path))


def test_read_pgm_maxval_out_of_range() -> None:
    with pytest.raises(MapError, match="maxval 70000 is not in 1..65535"):
        read_pgm(b"P5 1 1 70000\n\x00\x00")


# --------------------------------------------------------------------------- exact reading and bounds


def test_samples_above_maxval_are_an_error_naming_the_image(tmp_path: Path) -> None:
    _pgm(tmp_path / "map.pgm", [[100, 205, 0], [101, 100, 100]], maxval=100)
    with pytest.raises(MapError, match=r"map\.pgm: 2 PGM sample\(s\) above maxval 100 \(first at row 0, col 1: 205\)"):
        load_map(_yaml(tmp_path))
    _pgm(tmp_path / "map.pgm", [[1000, 1001]], maxval=1000)
    with pytest.raises(MapError, match=r"1 PGM sample\(s\) above maxval 1000 \(first at row 0, col 1: 1001\)"):
        load_map(_yaml(tmp_path))


@pytest.mark.parametrize("maxval", [100, 255, 1000, 4095, 65535])
def test_map_saver_unknown_stays_unknown_at_any_maxval(tmp_path: Path, maxval: int) -> None:
    # The sample nearest to map_saver's 205/255 at this maxval, and the ones around it: p = (maxval - s) / maxval.
    s = round(205 * maxval / 255)
    _pgm(tmp_path / "map.pgm", [[s - 1, s, s + 1, maxval, 0]], maxval=maxval)
    state = load_map(_yaml(tmp_path)).state.tolist()[0]
    # exact rule: free needs p < 0.196, i.e. s > 0.804 * maxval; occupied p > 0.65, i.e. s < 0.35 * maxval
    want = [F if 1000 * x > 804 * maxval else U for x in (s - 1, s, s + 1)] + [F, O]
    assert state == want
    assert state[1] == U or 1000 * s > 804 * maxval  # the map_saver unknown itself is never free by rounding


def test_a_sample_exactly_on_a_threshold_is_unknown() -> None:
    # maxval 1000: s = 804 gives p = 0.196 exactly (not < free_thresh), s = 350 gives p = 0.65 (not > occupied_thresh)
    assert classify(np.array([804, 805, 350, 349]), full=1000).tolist() == [U, F, U, O]
    assert classify(np.array([196, 195]), full=1000, negate=True).tolist() == [U, F]
    # raw: v itself is the percentage, p = v / 100, and v > 100 is unknown
    assert classify(np.array([19, 20, 65, 66, 100, 101]), mode="raw").tolist() == [F, U, U, O, O, U]


def test_classify_refuses_what_is_not_a_sample() -> None:
    with pytest.raises(ValueError, match="integer samples"):
        classify(np.array([1.5]))
    with pytest.raises(ValueError, match=r"samples must lie in 0..255"):
        classify(np.array([256]))


def _png_header(path: Path, width: int, height: int, mode: str = "L") -> None:
    """A real PNG of width x height pixels, all zero: a few hundred KB of zlib for a huge image."""
    import struct
    import zlib

    row = b"\x00" + b"\x00" * width
    raw = zlib.compress(row * min(height, 64), 9)
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", raw) + chunk(b"IEND", b""))


@pytest.mark.parametrize("side", [12000, 20000, 70000])
def test_png_bomb_is_refused_before_decoding_and_without_warnings(tmp_path: Path, side: int) -> None:
    import warnings

    _png_header(tmp_path / "map.png", side, side)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(MapError, match=r"map\.png: image .* larger than the limit of 100,000,000 cells"):
            load_map(_yaml(tmp_path, image="map.png"))
    assert caught == []


def test_pillow_bomb_warning_never_reaches_the_user(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import warnings

    from PIL import Image as PILImage

    Image.fromarray(np.full((4, 5), 254, dtype=np.uint8), "L").save(tmp_path / "map.png")
    monkeypatch.setattr(PILImage, "MAX_IMAGE_PIXELS", 15)  # 20 pixels: Pillow warns; our limit holds
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert load_map(_yaml(tmp_path, image="map.png")).state.shape == (4, 5)
    assert caught == []
    monkeypatch.setattr(PILImage, "MAX_IMAGE_PIXELS", 5)  # 20 > 2 x 5: Pillow's own error, our words
    with pytest.raises(MapError, match=r"map\.png: image declares more than 10 pixels"):
        load_map(_yaml(tmp_path, image="map.png"))


def test_pgm_declaring_too_many_cells_is_refused_before_reading(tmp_path: Path) -> None:
    (tmp_path / "map.pgm").write_bytes(b"P5\n20000 20000\n255\n\x00")
    with pytest.raises(MapError, match=r"map\.pgm: image of 20000x20000 = 400,000,000 cells is larger than"):
        load_map(_yaml(tmp_path))
    (tmp_path / "map.pgm").write_bytes(b"P5\n" + b"9" * 40 + b" 1\n255\n\x00")
    with pytest.raises(MapError, match="malformed PGM header"):
        load_map(_yaml(tmp_path))


def test_map_image_that_is_a_fifo_does_not_block(tmp_path: Path) -> None:
    import os

    os.mkfifo(tmp_path / "map.pgm")
    with pytest.raises(MapError, match=r"map\.pgm: cannot read map image: a FIFO, not a regular file"):
        load_map(_yaml(tmp_path))


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("resolution", "1.0e-300", r"resolution: 1e-300 m is outside \[1e-06, 1000\] m"),
        ("origin", "[1.0e+300, 0.0, 0.0]", r"origin: 1e\+300 is beyond the limit of 1e\+09"),
    ],
)
def test_numbers_that_would_overflow_the_cell_arithmetic(tmp_path: Path, key: str, value: str, message: str) -> None:
    _pgm(tmp_path / "map.pgm", [[255]])
    with pytest.raises(MapError, match=r"map\.yaml: " + message):
        load_map(_yaml(tmp_path, **{key: value}))


def _oracle(s: int, full: int, negate: bool, occ: str, free: str, mode: str) -> int:
    """map_server's rule for one sample in plain fractions: the reference the table is checked against."""
    from fractions import Fraction

    v = Fraction(255 * s, full)
    if negate:
        v = 255 - v
    if mode == "raw":
        if v > 100:
            return U
        p = v / 100
    else:
        p = (255 - v) / 255
    if p > Fraction(occ):
        return O
    if p < Fraction(free):
        return F
    return U


def test_classify_agrees_with_fractions_on_varied_inputs() -> None:
    from hypothesis import given, settings
    from hypothesis import strategies as st

    @settings(max_examples=150, deadline=None, derandomize=True, database=None)
    @given(full=st.sampled_from([1, 7, 100, 255, 256, 765, 1000, 1020, 4095, 65535]),
           negate=st.booleans(), mode=st.sampled_from(["trinary", "scale", "raw"]),
           occ=st.sampled_from(["0.65", "0.8", "0.5", "0.196", "1.0", "0.0", "0.333"]),
           free=st.sampled_from(["0.196", "0.2", "0.25", "0.0", "0.1", "0.5"]), data=st.data())
    def check(full, negate, mode, occ, free, data):
        if float(free) > float(occ):
            free, occ = occ, free
        samples = data.draw(st.lists(st.integers(0, full), min_size=1, max_size=30))
        got = classify(np.array(samples), full=full, negate=negate, occupied_thresh=float(occ),
                       free_thresh=float(free), mode=mode).tolist()
        assert got == [_oracle(s, full, negate, occ, free, mode) for s in samples]

    check()
