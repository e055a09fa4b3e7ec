"""Write the hand-made maps of tests/topology (run from the repository root; output is committed).

Every map is 0.1 m a cell, drawn cell by cell below; the expected distances in
the tests are worked out by hand from these drawings.

``row``: three rooms in a row (11 x 31 cells; # wall, . free, ? unknown,
1 2 3 the room cells used by the tests, D the door node cells)::

      col 0         1         2         3
          0123456789012345678901234567890
       0  ###############################
       1  #.........#.........#.........#
       2  #.........#.........#.......3.#
       3  #.........#.........#.........#
       4  #.............................#
       5  #....1....D....2....D.........#
       6  #.............................#
       7  #.........#.........#......???#
       8  #.........#.........#......???#
       9  #.........#.........#......???#
      10  ###############################

``hub``: a room (room_c) with three doors, two of them to the same room (21 x 31)::

    rows 1-9   room_b, cols 1-29
    row 10     wall, open at cols 13-15 (door_2), 17-19 (door_3), 24-26 (door_4)
    rows 11-19 room_a cols 1-9 | wall col 10 open rows 14-16 (door_1) |
               room_c cols 11-19 | wall col 20 | room_d cols 21-29
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tsm_kg.io.rosmap import write_map
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

HERE = Path(__file__).parent


def row_map() -> np.ndarray:
    s = np.full((11, 31), FREE, dtype=np.int8)
    s[0, :] = s[-1, :] = OCCUPIED
    s[:, 0] = s[:, -1] = OCCUPIED
    s[:, 10] = s[:, 20] = OCCUPIED
    s[4:7, 10] = s[4:7, 20] = FREE
    s[7:10, 27:30] = UNKNOWN
    return s


def hub_map() -> np.ndarray:
    s = np.full((21, 31), FREE, dtype=np.int8)
    s[0, :] = s[-1, :] = OCCUPIED
    s[:, 0] = s[:, -1] = OCCUPIED
    s[10, :] = OCCUPIED
    s[10, 13:16] = s[10, 17:20] = s[10, 24:27] = FREE
    s[10:, 10] = s[10:, 20] = OCCUPIED
    s[14:17, 10] = FREE
    return s


def main() -> None:
    write_map(OccupancyGrid(row_map(), 0.1, (0.0, 0.0)), HERE / "row.yaml")
    write_map(OccupancyGrid(row_map(), 0.1, (-2.0, 3.5)), HERE / "row_offset.yaml", image_name="row.pgm")
    write_map(OccupancyGrid(hub_map(), 0.1, (0.0, 0.0)), HERE / "hub.yaml")


if __name__ == "__main__":
    main()
