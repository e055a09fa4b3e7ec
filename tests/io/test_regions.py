"""Region images: colour round trip, closed-doorway images, errors that name the file."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from tsm_kg.errors import FormatError
from tsm_kg.io.regions import closing_lines, read_regions, write_regions


def test_colour_round_trip(tmp_path):
    labels = np.zeros((6, 9), dtype=np.int32)
    labels[1:5, 1:4] = 2
    labels[1:5, 5:8] = 1
    labels[0, 8] = 3
    write_regions(tmp_path / "r.png", labels)
    kind, back = read_regions(tmp_path / "r.png")
    # Renumbered in scan order of first pixel: the label at (0, 8) comes first.
    assert kind == "colours"
    assert (back[0, 8], back[1, 1], back[1, 5]) == (1, 2, 3)
    assert ((back > 0) == (labels > 0)).all()


def test_closed_doorways_image(tmp_path):
    px = np.zeros((5, 9), dtype=np.uint8)
    px[1:4, 1:8] = 255
    px[1:4, 4] = 0                   # the doorway line
    Image.fromarray(px).save(tmp_path / "gt.png")
    kind, labels = read_regions(tmp_path / "gt.png")
    assert kind == "closed"
    assert labels.tolist()[2] == [0, 1, 1, 1, 0, 2, 2, 2, 0]
    assert closing_lines(tmp_path / "gt.png")[2, 4]


def test_errors_name_the_file(tmp_path):
    with pytest.raises(FormatError, match="missing.png: no such region image"):
        read_regions(tmp_path / "missing.png")
    (tmp_path / "bad.png").write_bytes(b"not a png")
    with pytest.raises(FormatError, match="bad.png: not a readable region image"):
        read_regions(tmp_path / "bad.png")
    Image.fromarray(np.full((3, 3, 3), [0, 0, 0], dtype=np.uint8)).save(tmp_path / "black.png")
    with pytest.raises(FormatError, match="black.png: the region image holds no room"):
        read_regions(tmp_path / "black.png")
