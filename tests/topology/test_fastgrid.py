"""The fast grid operations give exactly what the scipy / numpy calls they replace give."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from tsm_kg.sim.floorplans import rasterise_plan, rotated, two_room_plan
from tsm_kg.topology import fastgrid
from tsm_kg.topology.fastgrid import dilate8, edt, first_occurrence, nearest_at, parts


def _masks():
    rng = np.random.default_rng(7)
    out = []
    for h, w, density in ((1, 1, 0.5), (1, 9, 0.7), (13, 2, 0.9), (31, 47, 0.6), (64, 40, 0.97), (50, 50, 0.999)):
        m = rng.random((h, w)) < density
        m.flat[0] = False  # at least one obstacle
        out.append(m)
    # Ties everywhere: a single obstacle in the middle, and rows of obstacles at even steps.
    m = np.ones((21, 21), dtype=bool)
    m[10, 10] = False
    out.append(m)
    m = np.ones((24, 30), dtype=bool)
    m[::4, ::6] = False
    out.append(m)
    # A rotated two-room plan at two resolutions: walls at an angle.
    for res in (0.05, 0.11):
        grid, _, _ = rasterise_plan(rotated(two_room_plan(), 33), resolution=res)
        out.append(grid.state == 0)
    return out


MASKS = _masks()


@pytest.mark.parametrize("k", range(len(MASKS)))
def test_edt_and_nearest_equal_scipy(k):
    mask = MASKS[k]
    dist, ind = ndimage.distance_transform_edt(mask, return_indices=True)
    mine = edt(mask)
    assert mine.dtype == dist.dtype
    assert np.array_equal(mine, dist)
    rows, cols = np.nonzero(np.ones_like(mask))
    got = nearest_at(mask, mine, rows, cols)
    assert np.array_equal(got, ind[:, rows, cols])


@pytest.mark.parametrize("k", range(len(MASKS)))
def test_dilate8_equals_scipy(k):
    for mask in (MASKS[k], ~MASKS[k]):
        want = ndimage.binary_dilation(mask, structure=np.ones((3, 3), dtype=bool))
        assert np.array_equal(dilate8(mask), want)


@pytest.mark.parametrize("k", range(len(MASKS)))
@pytest.mark.parametrize("eight", [False, True])
def test_parts_partition_equals_scipy(k, eight):
    structure = np.ones((3, 3), dtype=bool) if eight else None
    for mask in (MASKS[k], ~MASKS[k]):
        want, n_want = ndimage.label(mask, structure=structure)
        got, n_got = parts(mask, eight)
        assert n_got == n_want
        assert np.array_equal(got == 0, want == 0)
        # One to one between the two numberings.
        pairs = {(int(a), int(b)) for a, b in zip(got[mask], want[mask])}
        assert len(pairs) == n_want == len({a for a, _ in pairs}) == len({b for _, b in pairs})


def test_nearest_breaks_ties_like_scipy():
    # Four obstacles at distance 5 from the centre (3-4-5 offsets and the axis ones).
    mask = np.ones((15, 15), dtype=bool)
    for dr, dc in ((-5, 0), (0, 5), (3, -4), (4, 3)):
        mask[7 + dr, 7 + dc] = False
    got = nearest_at(mask, edt(mask), np.array([7]), np.array([7]))
    assert got[:, 0].tolist() == [10, 3]  # the leftmost column wins
    _, ind = ndimage.distance_transform_edt(mask, return_indices=True)
    assert ind[:, 7, 7].tolist() == [10, 3]


def test_edt_falls_back_without_obstacles_and_for_far_cells(monkeypatch):
    full = np.ones((4, 6), dtype=bool)
    assert np.array_equal(edt(full), ndimage.distance_transform_edt(full))
    rows, cols = np.array([0, 3]), np.array([5, 0])
    _, ind = ndimage.distance_transform_edt(full, return_indices=True)
    assert np.array_equal(nearest_at(full, edt(full), rows, cols), ind[:, rows, cols])
    # Beyond the distance OpenCV's float32 root keeps exact, scipy runs.
    monkeypatch.setattr(fastgrid, "_EXACT_BELOW", 2.0)
    mask = MASKS[3]
    assert np.array_equal(edt(mask), ndimage.distance_transform_edt(mask))


def test_edt_without_opencv(monkeypatch):
    monkeypatch.setattr(fastgrid, "_cv2", lambda: None)
    mask = MASKS[4]
    assert np.array_equal(edt(mask), ndimage.distance_transform_edt(mask))


@pytest.mark.parametrize("labels", [
    np.array([[0, 2, 2], [1, 2, 0]]),
    np.array([[3, 3], [3, 3]]),
    np.array([[0, 0, 5]]),
    np.random.default_rng(3).integers(0, 9, size=(17, 23)),
])
def test_first_occurrence_equals_unique(labels):
    want_values, want_first = np.unique(labels.ravel(), return_index=True)
    values, first = first_occurrence(labels)
    assert values.tolist() == want_values.tolist()
    assert first.tolist() == want_first.tolist()


def _suppress_pairwise(order, mid, a, b, v, sup, share):
    """The crossing suppression as a plain loop over pairs (what segment._suppress must equal)."""
    import math

    def crosses(p1, p2, q1, q2):
        def orient(x, y, z):
            return float((y[0] - x[0]) * (z[1] - x[1]) - (y[1] - x[1]) * (z[0] - x[0]))

        return orient(q1, q2, p1) * orient(q1, q2, p2) < 0 and orient(p1, p2, q1) * orient(p1, p2, q2) < 0

    kept = []
    for i in order:
        if not all(math.dist(mid[i], mid[j]) >= sup and not crosses(a[i], b[i], a[j], b[j]) for j in kept):
            continue
        if any(min(math.dist(e, f) for e in (a[i], b[i]) for f in (a[j], b[j])) <= share
               and abs(float(v[i] @ v[j])) < 0.87 for j in kept):
            continue
        kept.append(i)
    return kept


@pytest.mark.parametrize("seed", range(6))
def test_suppress_equals_the_pairwise_loop(seed):
    from tsm_kg.topology.segment import _suppress

    rng = np.random.default_rng(seed)
    n = 120
    a = rng.integers(0, 40, size=(n, 2)).astype(float)
    b = a + rng.integers(-12, 13, size=(n, 2))
    b[(b == a).all(axis=1), 0] += 1  # no zero-length crossing
    mid = (a + b) / 2
    span = np.hypot(*(b - a).T)
    v = (b - a) / span[:, None]
    order = list(rng.permutation(n))
    # Thresholds that distances on the half-cell lattice hit exactly (5 = |(3, 4)|, 2.5 = |(1.5, 2)|).
    for sup, share in ((5.0, 2.0), (2.5, 5.0), (6.3, 1.0)):
        want = _suppress_pairwise(order, mid, a, b, v, sup, share)
        assert want  # the first crossing is always kept
        assert _suppress(order, mid, a, b, v, sup, share) == want
