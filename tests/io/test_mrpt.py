"""MRPT grid maps: the binary layout, thresholds, errors, conversion to map_server."""

from __future__ import annotations

import gzip
import struct

import numpy as np
import pytest

from tsm_kg.errors import MapError
from tsm_kg.io.mrpt import convert_mrpt, load_mrpt_gridmap, parse_mrpt_gridmap
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN


def blob(cells: list[int], size=(3, 2), limits=(0.0, 0.3, 1.0, 1.2), res=0.1, version=3, bits=8, name=b"COccupancyGridMap2D") -> bytes:
    head = bytes([0x80 | len(name)]) + name + bytes([version])
    if version >= 2:
        head += bytes([bits])
    head += struct.pack("<II5f", size[0], size[1], limits[0], limits[1], limits[2], limits[3], res)
    fmt = "<%db" % len(cells) if bits == 8 else "<%dh" % len(cells)
    return head + struct.pack(fmt, *cells) + b"\x00" * 16  # trailing options are ignored


def test_cells_thresholds_and_orientation():
    # Bottom row (y_min) first: v = 127 free, 0 unknown, -128 occupied,
    # and the thresholds' edges: v = 23 -> p_occ 0.189 free, v = 22 -> 0.202 unknown,
    # v = -10 -> p_occ 0.651 occupied.
    grid = parse_mrpt_gridmap(blob([127, 0, -128, 23, 22, -10]))
    assert grid.state.tolist() == [[FREE, UNKNOWN, OCCUPIED], [FREE, UNKNOWN, OCCUPIED]]
    assert grid.resolution == 0.1 and grid.origin == (0.0, 1.0)
    # Row 0 is the top: world y of its centre is y_min + 1.5 * res.
    x, y = grid.cell2world(0, 0)
    assert (float(x), float(y)) == pytest.approx((0.05, 1.15))


def test_custom_thresholds():
    grid = parse_mrpt_gridmap(blob([22, 0, -5, 9, 1, -1]), free_thresh=0.4, occupied_thresh=0.55)
    # p_occ: 22 -> 0.20, 0 -> 0.5, -5 -> 0.578, 9 -> 0.363, 1 -> 0.484, -1 -> 0.516
    assert grid.state.tolist() == [[FREE, UNKNOWN, UNKNOWN], [FREE, UNKNOWN, OCCUPIED]]


def test_sixteen_bit_cells_and_old_version():
    grid = parse_mrpt_gridmap(blob([127 * 256, 0, -128 * 256, 0, 0, 0], bits=16))
    assert grid.state[1].tolist() == [FREE, UNKNOWN, OCCUPIED]
    old = parse_mrpt_gridmap(blob([127, 0, -128, 0, 0, 0], version=1))
    assert old.state[1].tolist() == [FREE, UNKNOWN, OCCUPIED]


def test_errors_name_file_and_field():
    with pytest.raises(MapError, match=r"m.gridmap: holds an MRPT 'CSimplePointsMap'"):
        parse_mrpt_gridmap(blob([0] * 6, name=b"CSimplePointsMap"), "m.gridmap")
    with pytest.raises(MapError, match="version 9 is not supported"):
        parse_mrpt_gridmap(blob([0] * 6, version=9))
    with pytest.raises(MapError, match="bits per cell is 12"):
        parse_mrpt_gridmap(blob([0] * 6, bits=12))
    with pytest.raises(MapError, match=r"truncated: 3 x 2 cells need 6 bytes, 4 left"):
        parse_mrpt_gridmap(blob([0] * 6)[:-16][:-2])
    with pytest.raises(MapError, match="truncated in the map header"):
        parse_mrpt_gridmap(blob([0] * 6)[:30])
    with pytest.raises(MapError, match="disagrees with limits"):
        parse_mrpt_gridmap(blob([0] * 6, size=(6, 1)))
    with pytest.raises(MapError, match="resolution 0.0 must be positive"):
        parse_mrpt_gridmap(blob([0] * 6, res=0.0))
    with pytest.raises(MapError, match="not an MRPT serialized object"):
        parse_mrpt_gridmap(b"P5\n")
    with pytest.raises(MapError, match=r"free_thresh \(0.7\) <= occupied_thresh \(0.65\)"):
        parse_mrpt_gridmap(blob([0] * 6), free_thresh=0.7)


def test_files_gzip_plain_missing_broken(tmp_path):
    data = blob([127, 0, -128, 127, 0, -128])
    (tmp_path / "a.gridmap").write_bytes(data)
    (tmp_path / "a.gridmap.gz").write_bytes(gzip.compress(data))
    a = load_mrpt_gridmap(tmp_path / "a.gridmap")
    b = load_mrpt_gridmap(tmp_path / "a.gridmap.gz")
    assert np.array_equal(a.state, b.state) and b.source.endswith("a.gridmap.gz")
    with pytest.raises(MapError, match="nope.gridmap: cannot read"):
        load_mrpt_gridmap(tmp_path / "nope.gridmap")
    (tmp_path / "bad.gz").write_bytes(gzip.compress(data)[:20])
    with pytest.raises(MapError, match="bad.gz: broken gzip data"):
        load_mrpt_gridmap(tmp_path / "bad.gz")


def test_convert_to_map_server_round_trip(tmp_path):
    from tsm_kg.io.rosmap import load_map

    (tmp_path / "m.gridmap.gz").write_bytes(gzip.compress(blob([127, 0, -128, 23, 22, -10])))
    grid = convert_mrpt(tmp_path / "m.gridmap.gz", tmp_path / "out" / "map.yaml")
    back = load_map(tmp_path / "out" / "map.yaml")
    assert np.array_equal(back.state, grid.state)
    assert back.resolution == pytest.approx(0.1) and back.origin == pytest.approx((0.0, 1.0))
    assert (tmp_path / "out" / "map.pgm").is_file()


def test_gzip_bomb_is_refused_after_the_header_not_after_inflating(tmp_path):
    # a header declaring 20000 x 20000 cells, then 32 MB of zeros in 32 KB of gzip: refused by the header
    head = blob([], size=(20000, 20000), limits=(0.0, 1000.0, 0.0, 1000.0), res=0.05)[:-16]
    import zlib

    compressor = zlib.compressobj(9, zlib.DEFLATED, 16 + zlib.MAX_WBITS)
    data = compressor.compress(head) + b"".join(compressor.compress(b"\x00" * (1 << 20)) for _ in range(32))
    (tmp_path / "bomb.gridmap.gz").write_bytes(data + compressor.flush())
    with pytest.raises(MapError, match=r"bomb.gridmap.gz: map of 20000 x 20000 = 400,000,000 cells is larger than "
                                       r"the limit of 100,000,000 cells"):
        load_mrpt_gridmap(tmp_path / "bomb.gridmap.gz")


def test_broken_and_short_gzip(tmp_path):
    good = gzip.compress(blob([127] * 6))
    (tmp_path / "short.gz").write_bytes(good[: len(good) // 2])
    with pytest.raises(MapError, match=r"short.gz: (broken gzip data|truncated)"):
        load_mrpt_gridmap(tmp_path / "short.gz")
    (tmp_path / "junk.gz").write_bytes(b"\x1f\x8b" + b"\xff" * 30)
    with pytest.raises(MapError, match=r"junk.gz: broken gzip data"):
        load_mrpt_gridmap(tmp_path / "junk.gz")


@pytest.mark.parametrize(("limits", "res", "message"), [
    ((0.0, 3e30, 1.0, 1.2), 0.1, r"limits .* are not finite numbers within 1e\+09 m"),
    ((0.0, 0.3, 1.0, 1.2), 1e-9, r"resolution 9.99999\d*e-10 m is outside \[1e-06, 1000\] m"),
])
def test_header_numbers_beyond_the_limits(limits, res, message):
    with pytest.raises(MapError, match=message):
        parse_mrpt_gridmap(blob([0] * 6, limits=limits, res=res))
