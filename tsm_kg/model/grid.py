"""The occupancy grid of a ROS map and its cell/world transforms (FORMATS.md section 1).

Cell ``(r, c)`` has its centre at ``x = origin_x + (c + 0.5) * resolution``,
``y = origin_y + (height - r - 0.5) * resolution``: row 0 is the top of the
image, the largest y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FREE = 0
OCCUPIED = 1
UNKNOWN = -1


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A trinary occupancy grid.

    Attributes
    ----------
    state : ndarray, shape (H, W), int8
        ``FREE`` (0), ``OCCUPIED`` (1) or ``UNKNOWN`` (-1) per cell.
    resolution : float
        Metres per cell.
    origin : (float, float)
        World position of the lower-left corner of the lower-left cell.
    source : str
        The file the grid came from, for messages (``""`` if generated).
    """

    state: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    source: str = ""

    @property
    def height(self) -> int:
        return int(self.state.shape[0])

    @property
    def width(self) -> int:
        return int(self.state.shape[1])

    @property
    def free(self) -> np.ndarray:
        """Boolean mask of traversable cells, shape (H, W)."""
        return self.state == FREE

    def cell2world(self, rows: np.ndarray | int, cols: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """World ``(x, y)`` of cell centres; ``rows`` and ``cols`` broadcast."""
        rows = np.asarray(rows, dtype=float)
        cols = np.asarray(cols, dtype=float)
        x = self.origin[0] + (cols + 0.5) * self.resolution
        y = self.origin[1] + (self.height - rows - 0.5) * self.resolution
        return x, y

    def world2cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Integer ``(row, col)`` of the cells containing world points (may lie outside the grid)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        col = np.floor((x - self.origin[0]) / self.resolution).astype(np.int64)
        row = (self.height - 1 - np.floor((y - self.origin[1]) / self.resolution)).astype(np.int64)
        return row, col

    def contains(self, row: int, col: int) -> bool:
        return 0 <= row < self.height and 0 <= col < self.width
