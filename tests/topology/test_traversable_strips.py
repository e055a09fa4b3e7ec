"""traversable() decides a robot radius strip by strip (bounded memory): the same mask as one whole-grid transform."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from tsm_kg.model.grid import FREE, OCCUPIED, OccupancyGrid
from tsm_kg.topology import distances


@pytest.mark.parametrize("strip", [1, 7, 64, 10**9])
def test_strips_give_the_whole_grid_answer(monkeypatch: pytest.MonkeyPatch, strip: int) -> None:
    rng = np.random.default_rng(strip)
    monkeypatch.setattr(distances, "_STRIP_CELLS", strip)
    for _ in range(8):
        h, w = (int(v) for v in rng.integers(1, 50, 2))
        state = np.where(rng.random((h, w)) < rng.uniform(0.02, 0.3), OCCUPIED, FREE).astype(np.int8)
        grid = OccupancyGrid(state, float(rng.choice([0.05, 0.1, 1.0])))
        radius = float(rng.uniform(0.01, 3.0))
        whole = ndimage.distance_transform_edt(np.pad(state == FREE, 1, constant_values=False))[1:-1, 1:-1]
        assert np.array_equal(distances.traversable(grid, radius), (state == FREE) & (whole * grid.resolution > radius))
