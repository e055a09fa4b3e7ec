"""Shortest-path lengths on an occupancy grid (the "A star" distances of paper III-A-2 step 5).

The path
    A path is a sequence of traversable cells, each step to one of the 8
    neighbours: a straight step costs one ``resolution``, a diagonal step
    ``sqrt(2) * resolution``. A diagonal step may cut past the corner of one
    blocked cell, but not squeeze between two blocked cells that touch at a
    corner (the gap there has no width, so no robot fits through). The
    length between two positions is the length of the shortest such path
    between the centres of their cells. A* (the paper's choice) returns
    exactly this length with an admissible heuristic.

How it is computed (all exact; the tests check them against each other)
    * :func:`sweep_lengths`: every source's whole length field at once, as
      the fixpoint of relaxing all steps, reached by row and column sweeps
      that numpy vectorises over a row and over the sources;
    * :func:`pair_length`: one pair, a compiled Dijkstra search
      (``scipy.sparse.csgraph``) confined to the cells A* with the octile
      heuristic could visit, widened only when no path fits;
    * a plain Dijkstra per source over the whole mask (``method="dijkstra"``).

    :func:`path_lengths` picks between the first two per room by a cost
    estimate.

Robot radius
    With a radius ``r > 0`` a free cell stays traversable only if the
    centre of every occupied or unknown cell (and of every cell beyond the
    map's border) is more than ``r`` away from its centre (a Euclidean
    distance transform), as in a costmap's inscribed radius.

Examples
--------
A 3 x 4 room with one blocked cell: from the top-left to the bottom-right
cell is one diagonal step, then a straight one, then another diagonal:

>>> mask = np.array([[1, 1, 1, 1],
...                  [1, 1, 0, 1],
...                  [1, 1, 1, 1]], dtype=bool)
>>> d = path_lengths(mask, 1.0, [(0, 0), (2, 3)])
>>> round(float(d[0, 1]), 6) == round(1 + 2 * 2 ** 0.5, 6)
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tsm_kg.model.grid import FREE, OCCUPIED, OccupancyGrid  # noqa: F401 (OCCUPIED: doctest)

SQRT2 = math.sqrt(2.0)


def traversable(grid: OccupancyGrid, robot_radius: float = 0.0) -> np.ndarray:
    """Boolean mask of the cells a robot of ``robot_radius`` metres may occupy.

    Examples
    --------
    One occupied cell at row 2, col 5 of a 5 x 7 free grid (1 m cells), and
    a 1 m radius: cells 1 m from it or from the border are blocked, a cell
    sqrt(2) m away diagonally is not.

    >>> state = np.zeros((5, 7), dtype=np.int8)
    >>> state[2, 5] = OCCUPIED
    >>> print(traversable(OccupancyGrid(state, 1.0), 1.0).astype(int))
    [[0 0 0 0 0 0 0]
     [0 1 1 1 1 0 0]
     [0 1 1 1 0 0 0]
     [0 1 1 1 1 0 0]
     [0 0 0 0 0 0 0]]
    """
    free = grid.state == FREE
    if robot_radius <= 0:
        return free
    from scipy import ndimage

    # The distance transform takes about 24 bytes a cell (float64 distances, int32 indices), 2.4 GB
    # for a 100 Mcell map, so it runs over strips of rows. A strip reaches `reach` rows beyond the rows it
    # decides, and an obstacle within the radius is never farther than that, so the test below is exact;
    # the blocked rows padded around a strip lie farther than the radius from every row it decides.
    reach = int(math.ceil(robot_radius / grid.resolution)) + 1
    height, width = free.shape
    step = max(1, _STRIP_CELLS // max(width, 1))
    out = np.zeros_like(free)
    for top in range(0, height, step):
        bottom = min(height, top + step)
        a, b = max(0, top - reach), min(height, bottom + reach)
        # Pad with a blocked border: the robot cannot leave the map.
        padded = np.pad(free[a:b], 1, constant_values=False)
        clearance = ndimage.distance_transform_edt(padded)[1 + top - a: 1 + bottom - a, 1:-1] * grid.resolution
        out[top:bottom] = free[top:bottom] & (clearance > robot_radius)
    return out


#: Cells of one strip of :func:`traversable`'s distance transform (about 100 MB of work memory).
_STRIP_CELLS = 4_000_000


def path_lengths(
    mask: np.ndarray,
    resolution: float,
    cells: Sequence[tuple[int, int]],
    *,
    method: str = "auto",
) -> np.ndarray:
    """Shortest-path lengths in metres between every pair of ``cells`` over the ``mask``.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
        Cells a path may use.
    resolution : float
        Metres per cell.
    cells : sequence of (row, col)
        The end cells, n of them.
    method : {"auto", "sweep", "pairs", "dijkstra"}
        ``"sweep"``: :func:`sweep_lengths`, all sources at once over the
        whole mask; ``"pairs"``: :func:`pair_length` per pair, each search
        confined to the cells that can lie on a short enough path;
        ``"dijkstra"``: one ``scipy.sparse.csgraph.dijkstra`` search per
        source over the whole mask. ``"auto"`` (default) takes ``"pairs"``
        when the pairs' search boxes (octile distance squared each) add up
        to fewer cells than the sources times the mask's box, else
        ``"sweep"``. All give the same lengths (up to float rounding).

    Returns
    -------
    ndarray, shape (n, n)
        Symmetric lengths; ``inf`` where no path exists or an end cell is
        not in ``mask``; the diagonal is 0.

    Notes
    -----
    The search is restricted to the bounding box of ``mask``. The graph is
    undirected (every step costs the same both ways), so n - 1 sources
    suffice: the last cell's row is the transpose of the others.
    """
    if method not in ("auto", "sweep", "dijkstra", "pairs"):
        raise ValueError(f"method must be 'auto', 'sweep', 'pairs' or 'dijkstra', not {method!r}")
    n = len(cells)
    out = np.full((n, n), np.inf)
    np.fill_diagonal(out, 0.0)
    if n < 2:
        return out
    rows_any = np.flatnonzero(mask.any(axis=1))
    cols_any = np.flatnonzero(mask.any(axis=0))
    if rows_any.size == 0:
        return out
    r0, r1, c0, c1 = rows_any[0], rows_any[-1] + 1, cols_any[0], cols_any[-1] + 1
    crop = np.ascontiguousarray(mask[r0:r1, c0:c1])
    local: list[tuple[int, int] | None] = []
    for r, c in cells:
        rr, cc = r - r0, c - c0
        inside = 0 <= rr < crop.shape[0] and 0 <= cc < crop.shape[1] and bool(crop[rr, cc])
        local.append((rr, cc) if inside else None)
    sources = [i for i in range(n - 1) if local[i] is not None]
    if not sources:
        return out
    if method == "auto":
        ends = [p for p in local if p is not None]
        boxes = sum(
            float(octile(a[0] - b[0], a[1] - b[1])) ** 2 for i, a in enumerate(ends) for b in ends[i + 1 :]
        )
        method = "pairs" if boxes < len(sources) * crop.size else "sweep"
    if method == "pairs":
        for i in range(n):
            for j in range(i + 1, n):
                if local[i] is not None and local[j] is not None:
                    out[i, j] = out[j, i] = pair_length(crop, local[i], local[j]) * resolution
        return out
    if method == "sweep":
        fields = sweep_lengths(crop, [local[i] for i in sources])  # type: ignore[misc]
        if fields is None:  # too many rounds (a maze): Dijkstra is cheaper there
            method = "dijkstra"
        else:
            def at(k: int, j: int) -> float:
                r, c = local[j]  # type: ignore[misc]
                return float(fields[k, r, c])
    if method == "dijkstra":
        from scipy.sparse.csgraph import dijkstra

        graph, index = grid_graph(crop)
        dist = dijkstra(graph, directed=True, indices=[int(index[local[i]]) for i in sources])

        def at(k: int, j: int) -> float:
            return float(dist[k, index[local[j]]])

    for k, i in enumerate(sources):
        for j in range(n):
            if j != i and local[j] is not None:
                value = at(k, j) * resolution
                # Keep the pair symmetric whichever search found it first.
                if value < out[i, j]:
                    out[i, j] = out[j, i] = value
    return out


def octile(dr: np.ndarray | float, dc: np.ndarray | float) -> np.ndarray | float:
    """Octile distance in cells: the path length over a free grid, ``max + (sqrt 2 - 1) * min``.

    >>> round(float(octile(3, -5)), 6) == round(5 + 3 * (2 ** 0.5 - 1), 6)
    True
    """
    a, b = np.abs(dr), np.abs(dc)
    return np.maximum(a, b) + (SQRT2 - 1.0) * np.minimum(a, b)


#: How :func:`pair_length` widens its bound when no path fits (``U <- GROW * U + 8`` cells).
GROW = 1.5


def pair_length(mask: np.ndarray, s: tuple[int, int], t: tuple[int, int]) -> float:
    """Exact path length in cells from ``s`` to ``t`` over ``mask``, searching only where it can run.

    A cell ``x`` can lie on a path of length at most ``U`` only if
    ``octile(s, x) + octile(x, t) <= U`` (the octile distance is a lower
    bound of the path length, as A*'s heuristic). Starting from the lower
    bound ``U = octile(s, t)``, a Dijkstra search runs on just those cells;
    if it finds a path no longer than ``U``, that is the shortest path
    overall, because every shortest path lies inside the searched set. If it
    finds a longer one, its length is a valid ``U`` and one more search over
    the larger set is exact. If it finds none, ``U`` grows until the set
    covers the whole mask. This visits the cells A* would consider, but in
    compiled code.

    Examples
    --------
    >>> m = np.ones((5, 9), dtype=bool)
    >>> m[0:4, 4] = False  # a wall hanging from the top
    >>> round(pair_length(m, (0, 0), (0, 8)), 9) == round(8 * 2 ** 0.5, 9)  # under the wall's tip
    True
    """
    if not (mask[s] and mask[t]):
        return math.inf
    if s == t:
        return 0.0
    from scipy.sparse.csgraph import dijkstra

    h, w = mask.shape
    dr, dc = abs(s[0] - t[0]), abs(s[1] - t[1])
    bound = float(octile(dr, dc))
    eps = 1e-9 * max(1.0, bound)
    first = True
    while True:
        # Rows (columns) farther than (U - dr) / 2 outside the pair's box break the bound.
        mr, mc = (bound - dr) / 2.0, (bound - dc) / 2.0
        r0 = max(0, int(math.floor(min(s[0], t[0]) - mr)))
        r1 = min(h, int(math.ceil(max(s[0], t[0]) + mr)) + 1)
        c0 = max(0, int(math.floor(min(s[1], t[1]) - mc)))
        c1 = min(w, int(math.ceil(max(s[1], t[1]) + mc)) + 1)
        rr = np.arange(r0, r1)[:, None]
        cc = np.arange(c0, c1)[None, :]
        inside = octile(rr - s[0], cc - s[1]) + octile(rr - t[0], cc - t[1]) <= bound + eps
        box = mask[r0:r1, c0:c1]
        if first and dr != dc and bool(box[inside].all()):
            # Every cell of some octile-length path is open (for dr != dc the side cells of
            # its diagonal steps lie inside this set too): the lower bound is reached.
            return bound
        first = False
        sub = box & inside
        graph, index = _search_graph(sub)
        found = float(dijkstra(graph, directed=True, indices=int(index[s[0] - r0, s[1] - c0]))[index[t[0] - r0, t[1] - c0]])
        if found <= bound + eps:
            return found
        if math.isfinite(found):
            bound = found  # a real path: the next search, over a superset, is exact
            continue
        if r0 == 0 and c0 == 0 and r1 == h and c1 == w and bool(inside.all()):
            return math.inf
        bound = bound * GROW + 8.0


def _search_graph(mask: np.ndarray):
    """:func:`grid_graph`'s graph, built without sorting: 8 slots a node, unused ones a self-loop of weight inf.

    Cheaper to build than :func:`grid_graph` and a little slower to search,
    so it suits one search per graph.
    """
    import scipy.sparse as sp

    h, w = mask.shape
    n = int(mask.sum())
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = mask
    index = np.full((h + 2, w + 2), -1, dtype=np.int32)
    index[1:-1, 1:-1][mask] = np.arange(n, dtype=np.int32)
    own = np.arange(n, dtype=np.int32)
    cols, weights = [], []
    for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)):
        nb = index[1 + dr : h + 1 + dr, 1 + dc : w + 1 + dc][mask]
        ok = nb >= 0
        if dr and dc:
            ok &= (pad[1 + dr : h + 1 + dr, 1 : w + 1] | pad[1 : h + 1, 1 + dc : w + 1 + dc])[mask]
        cols.append(np.where(ok, nb, own))
        weights.append(np.where(ok, SQRT2 if dr and dc else 1.0, np.inf))
    graph = sp.csr_matrix(
        (np.stack(weights, axis=1).ravel(), np.stack(cols, axis=1).ravel(), np.arange(0, 8 * n + 1, 8, dtype=np.int32)),
        shape=(n, n),
    )
    return graph, index[1:-1, 1:-1]


#: Rounds of four sweeps after which :func:`sweep_lengths` gives up (a maze-like domain).
MAX_ROUNDS = 12


def step_weights(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step costs (in cells) between neighbouring cells; ``inf`` where the step is not allowed.

    Returns
    -------
    south : ndarray, shape (H - 1, W)
        ``(r, c)`` to ``(r + 1, c)``.
    east : ndarray, shape (H, W - 1)
        ``(r, c)`` to ``(r, c + 1)``.
    south_east : ndarray, shape (H - 1, W - 1)
        ``(r, c)`` to ``(r + 1, c + 1)``.
    south_west : ndarray, shape (H - 1, W - 1)
        ``(r, c + 1)`` to ``(r + 1, c)``.
    """
    m = mask
    south = np.where(m[:-1, :] & m[1:, :], 1.0, np.inf)
    east = np.where(m[:, :-1] & m[:, 1:], 1.0, np.inf)
    nw, ne, sw, se = m[:-1, :-1], m[:-1, 1:], m[1:, :-1], m[1:, 1:]
    south_east = np.where(nw & se & (ne | sw), SQRT2, np.inf)
    south_west = np.where(ne & sw & (nw | se), SQRT2, np.inf)
    return south, east, south_east, south_west


def _sweep_down_up(x: np.ndarray, south: np.ndarray, se: np.ndarray, sw: np.ndarray, buf: np.ndarray) -> None:
    """Relax, in place, every step between consecutive rows: top to bottom, then bottom to top.

    ``x`` has shape (rows, sources, cols), so that one row of every source is
    one contiguous block.
    """
    h = x.shape[0]
    for r in range(1, h):  # steps S, SE, SW into row r
        prev, cur = x[r - 1], x[r]
        np.add(prev, south[r - 1], out=buf)
        np.minimum(cur, buf, out=cur)
        np.add(prev[:, :-1], se[r - 1], out=buf[:, 1:])
        np.minimum(cur[:, 1:], buf[:, 1:], out=cur[:, 1:])
        np.add(prev[:, 1:], sw[r - 1], out=buf[:, :-1])
        np.minimum(cur[:, :-1], buf[:, :-1], out=cur[:, :-1])
    for r in range(h - 2, -1, -1):  # steps N, NE, NW into row r
        prev, cur = x[r + 1], x[r]
        np.add(prev, south[r], out=buf)
        np.minimum(cur, buf, out=cur)
        np.add(prev[:, :-1], sw[r], out=buf[:, 1:])
        np.minimum(cur[:, 1:], buf[:, 1:], out=cur[:, 1:])
        np.add(prev[:, 1:], se[r], out=buf[:, :-1])
        np.minimum(cur[:, :-1], buf[:, :-1], out=cur[:, :-1])


def sweep_lengths(mask: np.ndarray, sources: Sequence[tuple[int, int]]) -> np.ndarray | None:
    """Path lengths in cells from each source to every cell, all sources at once; ``None`` if it would not settle.

    The lengths are the fixpoint of Bellman-Ford relaxation over all steps,
    reached by sweeps: rows top to bottom (every step into a row from the
    row above: S, SE, SW) and bottom to top, then the same over columns
    (E, NE, SE and W, NW, SW). One sweep carries a length along any path
    that moves monotonically in its direction; in an open room every octile
    shortest path has such a form, so one round already gives the exact
    lengths there, and each detour around an obstacle may need one more
    round. Rounds repeat until no step can shorten any length (checked with
    whole-array operations), and that fixpoint of the relaxation is exactly
    the shortest-path length (as Dijkstra gives).
    Each sweep is a loop over rows with a few numpy operations on all
    sources' rows at once, so the cost is about that of a few array passes
    per round.

    Returns
    -------
    ndarray, shape (k, H, W), or None
        ``inf`` where unreachable; ``None`` after :data:`MAX_ROUNDS` rounds
        without settling (a maze: the caller falls back to Dijkstra).

    Examples
    --------
    >>> m = np.ones((3, 4), dtype=bool)
    >>> m[1, 1] = False
    >>> d = sweep_lengths(m, [(0, 0)])
    >>> np.round(d[0], 3).tolist()
    [[0.0, 1.0, 2.0, 3.0], [1.0, inf, 2.414, 3.414], [2.0, 2.414, 3.414, 3.828]]
    """
    south, east, south_east, south_west = step_weights(mask)
    # The column sweeps run on the transposed field with transposed weights.
    east_t = np.ascontiguousarray(east.T)
    se_t = np.ascontiguousarray(south_east.T)
    sw_t = np.ascontiguousarray(south_west.T)
    k = len(sources)
    h, w = mask.shape
    x = np.full((h, k, w), np.inf)  # (row, source, col): see _sweep_down_up
    for i, (r, c) in enumerate(sources):
        x[r, i, c] = 0.0
    buf = np.empty((k, w))
    buf_t = np.empty((k, h))
    xt = np.empty((w, k, h))
    # Scratch space for the fixpoint check, reused: fresh temporaries of this
    # size would cost page faults every round.
    scratch = np.empty((h, k, w))
    flags = np.empty((h, k, w), dtype=bool)
    for _ in range(MAX_ROUNDS):
        _sweep_down_up(x, south, south_east, south_west, buf)
        np.copyto(xt, x.transpose(2, 1, 0))
        _sweep_down_up(xt, east_t, se_t, sw_t, buf_t)
        np.copyto(x, xt.transpose(2, 1, 0))
        if _settled(x, south, east, south_east, south_west, scratch, flags):
            return x.transpose(1, 0, 2)
    return None


def _settled(
    x: np.ndarray,
    south: np.ndarray,
    east: np.ndarray,
    se: np.ndarray,
    sw: np.ndarray,
    scratch: np.ndarray,
    flags: np.ndarray,
) -> bool:
    """Whether no step can shorten any length any more (the fixpoint), ``x`` of shape (rows, sources, cols).

    Checking every step at once with whole-array operations is much cheaper
    than one more round of row-by-row sweeps to see that nothing changes.
    ``scratch`` and ``flags`` are work arrays of ``x``'s shape.
    """
    pairs = (
        (x[:-1], x[1:], south[:, None, :]),
        (x[:, :, :-1], x[:, :, 1:], east[:, None, :]),
        (x[:-1, :, :-1], x[1:, :, 1:], se[:, None, :]),
        (x[:-1, :, 1:], x[1:, :, :-1], sw[:, None, :]),
    )
    for a, b, step in pairs:
        tmp = scratch[: a.shape[0], :, : a.shape[2]]
        hit = flags[: a.shape[0], :, : a.shape[2]]
        for u, v in ((a, b), (b, a)):
            np.add(u, step, out=tmp)
            np.less(tmp, v, out=hit)
            if hit.any():
                return False
    return True


def grid_graph(mask: np.ndarray):
    """The 8-connected step graph of ``mask`` as a CSR matrix, and the node index of each cell.

    Returns
    -------
    graph : scipy.sparse.csr_matrix, shape (N, N)
        Directed edges both ways; weights 1 (straight) and sqrt(2) (diagonal),
        in cells.
    index : ndarray of int, shape (H, W)
        Node number of each cell of ``mask``, -1 elsewhere.

    Examples
    --------
    >>> g, idx = grid_graph(np.array([[1, 0], [0, 1]], dtype=bool))
    >>> g.nnz  # the diagonal squeezes between two blocked cells: no edge
    0
    >>> g, idx = grid_graph(np.array([[1, 1], [0, 1]], dtype=bool))
    >>> sorted(round(float(w), 4) for w in g.data)
    [1.0, 1.0, 1.0, 1.0, 1.4142, 1.4142]
    """
    import scipy.sparse as sp

    h, w = mask.shape
    n = int(mask.sum())
    index = np.full(mask.shape, -1, dtype=np.int64)
    index[mask] = np.arange(n)
    src: list[np.ndarray] = []
    dst: list[np.ndarray] = []
    wts: list[np.ndarray] = []

    def add(a_sel: tuple[slice, slice], b_sel: tuple[slice, slice], ok: np.ndarray, weight: float) -> None:
        ia, ib = index[a_sel][ok], index[b_sel][ok]
        src.extend((ia, ib))
        dst.extend((ib, ia))
        wts.extend((np.full(ia.size, weight), np.full(ia.size, weight)))

    # Straight steps: east and south.
    add((slice(None), slice(0, w - 1)), (slice(None), slice(1, w)), mask[:, :-1] & mask[:, 1:], 1.0)
    add((slice(0, h - 1), slice(None)), (slice(1, h), slice(None)), mask[:-1, :] & mask[1:, :], 1.0)
    # Diagonal steps: south-east and south-west, each needing one of its two
    # side cells open (no squeezing between two blocked corner cells).
    nw, ne, sw, se = mask[:-1, :-1], mask[:-1, 1:], mask[1:, :-1], mask[1:, 1:]
    side_open = ne | sw
    add((slice(0, h - 1), slice(0, w - 1)), (slice(1, h), slice(1, w)), nw & se & side_open, SQRT2)
    side_open = nw | se
    add((slice(0, h - 1), slice(1, w)), (slice(1, h), slice(0, w - 1)), ne & sw & side_open, SQRT2)
    graph = sp.csr_matrix(
        (np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))),
        shape=(n, n),
    )
    return graph, index
