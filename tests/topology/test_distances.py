"""Grid shortest-path lengths and robot-radius inflation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tsm_kg.topology.distances import grid_graph, path_lengths, sweep_lengths, traversable
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

S2 = math.sqrt(2.0)


def _mask(rows: list[str]) -> np.ndarray:
    return np.array([[ch == "." for ch in row] for row in rows])


def test_straight_and_diagonal_lengths_in_an_open_room() -> None:
    mask = np.ones((6, 9), dtype=bool)
    d = path_lengths(mask, 0.05, [(0, 0), (0, 8), (5, 8), (3, 2)])
    assert d[0, 1] == pytest.approx(8 * 0.05)  # 8 straight steps
    assert d[0, 2] == pytest.approx((5 * S2 + 3) * 0.05)  # 5 diagonal + 3 straight
    assert d[0, 3] == pytest.approx((2 * S2 + 1) * 0.05)
    assert np.allclose(d, d.T) and np.all(np.diag(d) == 0)


def test_path_goes_around_a_wall() -> None:
    mask = _mask(
        [
            ".....",
            ".###.",
            ".#.#.",
            ".#.#.",
            ".....",
        ]
    )
    # (2, 2) is enclosed on three sides; its only way out is down through (3, 2) then (4, *).
    d = path_lengths(mask, 1.0, [(2, 2), (0, 2)])
    # (2,2) -> (3,2) -> (4,1) d -> (3,0) d -> (2,0) -> (1,0) -> (0,1) d -> (0,2): 4 straight + 3 diagonal
    assert d[0, 1] == pytest.approx(4 + 3 * S2)


def test_no_squeezing_between_two_blocked_corner_cells() -> None:
    mask = _mask(
        [
            ".#",
            "#.",
        ]
    )
    assert path_lengths(mask, 1.0, [(0, 0), (1, 1)])[0, 1] == math.inf
    # One side open: the diagonal may cut past the blocked corner.
    mask = _mask([".#", ".."])
    assert path_lengths(mask, 1.0, [(0, 0), (1, 1)])[0, 1] == pytest.approx(S2)


def test_unreachable_and_blocked_end_cells_are_infinite() -> None:
    mask = _mask(["..#..", "..#..", "..#.."])
    d = path_lengths(mask, 1.0, [(0, 0), (0, 4), (1, 2)])
    assert d[0, 1] == math.inf and d[1, 0] == math.inf
    assert d[0, 2] == math.inf and d[2, 1] == math.inf  # (1, 2) is a wall cell
    assert d[2, 2] == 0.0


def test_search_is_restricted_to_the_mask_bounding_box_with_offset_cells() -> None:
    mask = np.zeros((50, 50), dtype=bool)
    mask[20:25, 30:40] = True
    d = path_lengths(mask, 0.1, [(20, 30), (24, 39)])
    assert d[0, 1] == pytest.approx((4 * S2 + 5) * 0.1)


def test_grid_graph_edge_counts() -> None:
    mask = np.ones((3, 3), dtype=bool)
    g, idx = grid_graph(mask)
    # 12 straight + 8 diagonal undirected edges, both directions.
    assert g.nnz == 2 * (12 + 8)
    assert idx.tolist() == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]


def test_robot_radius_inflates_occupied_unknown_and_border() -> None:
    state = np.full((7, 9), FREE, dtype=np.int8)
    state[3, 4] = OCCUPIED
    state[0, 8] = UNKNOWN
    grid = OccupancyGrid(state, 0.5)
    assert np.array_equal(traversable(grid, 0.0), state == FREE)
    t = traversable(grid, 0.5)  # one cell (0.5 m): the 4-neighbours of blocked cells and the border ring
    expected = state == FREE
    expected[0, :] = expected[-1, :] = expected[:, 0] = expected[:, -1] = False
    expected[2, 4] = expected[4, 4] = expected[3, 3] = expected[3, 5] = False
    expected[1, 8] = expected[0, 7] = False  # already on the ring
    assert np.array_equal(t, expected)
    # sqrt(2) cells = 0.707 m: diagonal neighbours go too.
    t = traversable(grid, 0.75)
    assert not t[2, 3] and not t[4, 5] and t[1, 2] and t[3, 2]


def test_robot_radius_lengthens_a_path_hugging_a_wall() -> None:
    # A 9 x 9 free room with a wall stub hanging from the top down to row 4 at col 4.
    state = np.full((9, 9), FREE, dtype=np.int8)
    state[0:5, 4] = OCCUPIED
    grid = OccupancyGrid(state, 1.0)
    cells = [(1, 2), (1, 6)]
    point = path_lengths(traversable(grid, 0.0), 1.0, cells)[0, 1]
    # point robot: (1,2) down-right to (5,4) under the stub's tip and back up: 2 diag + 2 straight each way
    assert point == pytest.approx(2 * (2 * S2 + 2))
    # radius 1 m: cells 1 m from the stub are blocked (cols 3 and 5 beside it, (5, 4) under
    # its tip), its diagonal neighbours (5, 3) and (5, 5), sqrt(2) m away, are not; pass at row 6:
    # (1,2) -> (4,2) straight 3, -> (5,3) d, -> (6,4) d, -> (5,5) d, -> (4,6) d, -> (1,6) straight 3
    wide = path_lengths(traversable(grid, 1.0), 1.0, cells)[0, 1]
    assert wide == pytest.approx(6 + 4 * S2)


METHODS = ("sweep", "pairs", "dijkstra", "auto")


@pytest.mark.parametrize("seed", range(12))
def test_all_methods_agree_on_random_rooms(seed: int) -> None:
    # Random furniture blocks and speckles, including pockets and unreachable cells.
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(8, 40)), int(rng.integers(8, 40))
    mask = rng.random((h, w)) > 0.12
    for _ in range(int(rng.integers(0, 5))):
        r, c = int(rng.integers(0, h)), int(rng.integers(0, w))
        mask[r : r + int(rng.integers(1, 10)), c : c + int(rng.integers(1, 10))] = False
    cells = [(int(rng.integers(0, h)), int(rng.integers(0, w))) for _ in range(5)]
    tables = {m: path_lengths(mask, 0.05, cells, method=m) for m in METHODS}
    ref = tables["dijkstra"]
    for m, t in tables.items():
        assert np.array_equal(np.isinf(t), np.isinf(ref)), m
        assert np.allclose(t[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=0, atol=1e-12), m


def test_serpentine_needs_many_rounds_and_still_agrees() -> None:
    # A zigzag corridor: 30 wall bars, open at alternate ends. Each round of sweeps carries
    # the lengths past two more turns, so it needs 15 rounds (more than MAX_ROUNDS: the
    # sweep gives up and Dijkstra runs), and the pair search widens its bound again and again.
    h, w = 61, 15
    mask = np.ones((h, w), dtype=bool)
    for k, r in enumerate(range(1, h - 1, 2)):
        mask[r, :] = False
        mask[r, w - 1 if k % 2 == 0 else 0] = True
    assert sweep_lengths(mask, [(0, 0)]) is None
    cells = [(0, 0), (h - 1, 0), (30, 7)]
    ref = path_lengths(mask, 1.0, cells, method="dijkstra")
    # (0,0) -> 13 straight, 1 diagonal into the first gap; 29 gap-to-gap runs of a diagonal,
    # 12 straight and a diagonal; one straight step out of the last gap (row 59) to (60, 0).
    assert ref[0, 1] == pytest.approx(13 + S2 + 29 * (12 + 2 * S2) + 1)
    for m in METHODS:
        assert np.allclose(path_lengths(mask, 1.0, cells, method=m), ref, atol=1e-9), m


def test_unknown_method() -> None:
    with pytest.raises(ValueError, match="method must be"):
        path_lengths(np.ones((2, 2), dtype=bool), 1.0, [(0, 0), (1, 1)], method="bfs")


def test_pure_diagonal_between_blocked_corners_is_not_taken_for_free() -> None:
    # Only the diagonal is open: every step would squeeze between two blocked cells.
    mask = np.eye(5, dtype=bool)
    for m in METHODS:
        assert path_lengths(mask, 1.0, [(0, 0), (4, 4)], method=m)[0, 1] == math.inf, m
    # Open one side cell per step: the diagonal is allowed, 4 sqrt2 long.
    for k in range(4):
        mask[k, k + 1] = True
    for m in METHODS:
        assert path_lengths(mask, 1.0, [(0, 0), (4, 4)], method=m)[0, 1] == pytest.approx(4 * S2), m
