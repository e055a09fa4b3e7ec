"""Benchmark: build the topological map of a 4000 x 4000-cell floor (0.05 m) with 30 rooms and 70 doors.

Run: ``.venv/bin/python bench/topology.py [--size 4000] [--baseline-pairs 6]``.

It generates a floor (an outer wall, a 6 x 5 layout of rooms of unequal
sizes with 0.2 m walls, random furniture, 0.9 m doors: two on every wall
between side-by-side rooms, one on most walls between stacked rooms),
writes it as a ROS map and a topology annotation *without* door rooms, and
times :func:`tsm_kg.topology.build.build_topomap` end to end (map load,
door inference, every edge distance). Peak memory is the process's maximum
resident set (``getrusage``) before the baseline runs (tracemalloc is not
used: it slows numpy's allocations several-fold). Times are wall-clock and
CPU (``process_time``): on a shared machine the CPU time is the fairer one.

Baseline: a plain per-pair networkx search, ``nx.grid_2d_graph`` plus the
diagonal edges (weight sqrt 2, with the same no-squeeze corner rule) and
``nx.astar_path_length`` with the octile heuristic, on the same inputs.
networkx needs about a kilobyte per cell, so the baseline runs on a cropped
part only: the smallest room of the floor (its region and door cells, the
domain our edges use), for up to ``--baseline-pairs`` of its node pairs. The
same pairs are measured with our per-room search on the same crop, their
lengths are checked equal, and the per-distance times are compared.
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tsm_kg.io import annotation as annotation_io  # noqa: E402
from tsm_kg.io.rosmap import write_map  # noqa: E402
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid  # noqa: E402

RES = 0.05
WALL = 4  # cells: 0.2 m
DOOR = 18  # cells: 0.9 m


def make_floor(size: int = 4000, seed: int = 0) -> tuple[OccupancyGrid, Annotation]:
    """A floor of 6 x 5 rooms with walls, furniture and 70 doors (rooms of doors left to inference)."""
    rng = np.random.default_rng(seed)
    state = np.full((size, size), FREE, dtype=np.int8)
    margin = 20
    state[:margin, :] = state[-margin:, :] = state[:, :margin] = state[:, -margin:] = UNKNOWN
    inner = size - 2 * margin
    # Unequal column widths and row heights (fractions of the floor).
    col_frac = np.array([0.08, 0.2, 0.15, 0.22, 0.17, 0.18])
    row_frac = np.array([0.12, 0.22, 0.2, 0.26, 0.2])
    col_edges = margin + np.round(np.concatenate([[0], np.cumsum(col_frac)]) / col_frac.sum() * inner).astype(int)
    row_edges = margin + np.round(np.concatenate([[0], np.cumsum(row_frac)]) / row_frac.sum() * inner).astype(int)
    for e in col_edges:
        state[margin : size - margin, max(e - WALL // 2, margin - WALL // 2) : e + WALL // 2] = OCCUPIED
    for e in row_edges:
        state[max(e - WALL // 2, margin - WALL // 2) : e + WALL // 2, margin : size - margin] = OCCUPIED
    state[:margin - WALL // 2, :] = UNKNOWN
    state[:, :margin - WALL // 2] = UNKNOWN

    grid = OccupancyGrid(state, RES)
    rooms: list[RoomSpec] = []
    centres: dict[tuple[int, int], tuple[int, int]] = {}
    for i in range(len(row_frac)):
        for j in range(len(col_frac)):
            r0, r1 = row_edges[i] + WALL, row_edges[i + 1] - WALL
            c0, c1 = col_edges[j] + WALL, col_edges[j + 1] - WALL
            rc, cc = (r0 + r1) // 2, (c0 + c1) // 2
            # Furniture: a few blocks, kept clear of the centre and of the walls' door bands.
            for _ in range(6):
                h = int(rng.integers(15, 60))
                w = int(rng.integers(15, 80))
                fr = int(rng.integers(r0 + 40, max(r0 + 41, r1 - 40 - h)))
                fc = int(rng.integers(c0 + 40, max(c0 + 41, c1 - 40 - w)))
                if abs(fr + h / 2 - rc) < 60 + h and abs(fc + w / 2 - cc) < 60 + w:
                    continue
                state[fr : fr + h, fc : fc + w] = OCCUPIED
            centres[(i, j)] = (rc, cc)
            k = len(rooms) + 1
            x, y = grid.cell2world(rc, cc)
            rooms.append(RoomSpec(f"room_{k}", f"room_{k}", (float(x), float(y))))

    doors: list[DoorSpec] = []

    def add_vertical_door(col: int, row_mid: int) -> None:
        # Opening in the vertical wall centred on column edge `col`, rows row_mid +- DOOR/2.
        a0, a1 = row_mid - DOOR // 2, row_mid + DOOR // 2
        state[a0:a1, col - WALL // 2 : col + WALL // 2] = FREE
        xa, ya = grid.cell2world(a1 - 0.5, col - 0.5)  # lower jamb (cell edges)
        xb, yb = grid.cell2world(a0 - 0.5, col - 0.5)
        doors.append(DoorSpec(f"door_{len(doors) + 1}", (float(xa), float(ya)), (float(xb), float(yb))))

    def add_horizontal_door(row: int, col_mid: int) -> None:
        a0, a1 = col_mid - DOOR // 2, col_mid + DOOR // 2
        state[row - WALL // 2 : row + WALL // 2, a0:a1] = FREE
        xa, ya = grid.cell2world(row - 0.5, a0 - 0.5)
        xb, yb = grid.cell2world(row - 0.5, a1 - 0.5)
        doors.append(DoorSpec(f"door_{len(doors) + 1}", (float(xa), float(ya)), (float(xb), float(yb))))

    for i in range(len(row_frac)):
        r0, r1 = row_edges[i], row_edges[i + 1]
        for j in range(1, len(col_frac)):
            for frac in (0.3, 0.7):  # two doors on every wall between side-by-side rooms
                add_vertical_door(int(col_edges[j]), int(r0 + frac * (r1 - r0)))
    for i in range(1, len(row_frac)):
        for j in range(len(col_frac) - 1):  # one door on the walls between stacked rooms, but the last column
            c0, c1 = col_edges[j], col_edges[j + 1]
            add_horizontal_door(int(row_edges[i]), int((c0 + c1) // 2 + 0.15 * (c1 - c0)))
    return grid, Annotation("map.yaml", tuple(rooms), tuple(doors), 0.4)


def octile(a: tuple[int, int], b: tuple[int, int]) -> float:
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dr, dc) + (math.sqrt(2) - 1) * min(dr, dc)


def baseline_lengths(mask: np.ndarray, pairs: list[tuple[tuple[int, int], tuple[int, int]]]) -> tuple[list[float], float, float]:
    """nx.grid_2d_graph + diagonals, nx.astar_path_length per pair (in cells). Returns lengths, build and search CPU s."""
    import networkx as nx

    t0 = time.process_time()
    h, w = mask.shape
    g = nx.grid_2d_graph(h, w)
    g.remove_nodes_from([(r, c) for r, c in zip(*np.nonzero(~mask))])
    nx.set_edge_attributes(g, 1.0, "weight")
    s2 = math.sqrt(2)
    for r, c in zip(*np.nonzero(mask[:-1, :-1] & mask[1:, 1:] & (mask[:-1, 1:] | mask[1:, :-1]))):
        g.add_edge((r, c), (r + 1, c + 1), weight=s2)
    for r, c in zip(*np.nonzero(mask[:-1, 1:] & mask[1:, :-1] & (mask[:-1, :-1] | mask[1:, 1:]))):
        g.add_edge((r, c + 1), (r + 1, c), weight=s2)
    t1 = time.process_time()
    out = [nx.astar_path_length(g, s, t, heuristic=octile, weight="weight") for s, t in pairs]
    return out, t1 - t0, time.process_time() - t1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=4000)
    parser.add_argument("--baseline-pairs", type=int, default=6)
    args = parser.parse_args()

    from tsm_kg.topology.build import build_topomap

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t = time.perf_counter()
        grid, ann = make_floor(args.size)
        write_map(grid, folder / "map.yaml")
        annotation_io.write(ann, folder / "topology.yaml")
        gen = time.perf_counter() - t
        print(f"floor: {grid.width} x {grid.height} cells at {RES} m, {len(ann.rooms)} rooms, {len(ann.doors)} doors "
              f"(generated and written in {gen:.1f} s)")

        t, cpu = time.perf_counter(), time.process_time()
        tsm = build_topomap(folder / "topology.yaml")
        build_s = time.perf_counter() - t
        build_cpu = time.process_time() - cpu
        rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        n_edges = len(tsm.edges)
        n_lengths = sum(1 for e in tsm.edges if e.behavior.value != "ER" and (e.behavior.value != "CR" or e.source < e.target))
        print(f"build_topomap: {build_s:.2f} s wall, {build_cpu:.2f} s CPU, for {n_edges} edges ({n_lengths} distinct lengths); "
              f"peak RSS {rss_mb:.0f} MB (whole process, floor generation included)")
        print(f"  aim under 10 s: {'met' if build_s < 10 else 'NOT met'} (wall), "
              f"{'met' if build_cpu < 10 else 'NOT met'} (CPU; the wall time counts other processes' load)")

        # ---- baseline on a cropped part: the smallest room's domain
        from tsm_kg.io.rosmap import load_map
        from tsm_kg.topology.distances import path_lengths, traversable
        from tsm_kg.topology.doors import close_doors

        grid = load_map(folder / "map.yaml")
        regions = close_doors(grid, annotation_io.read(folder / "topology.yaml"))
        sizes = {r: int((regions.labels == g).sum()) for r, g in regions.room_region.items()}
        room = min(sizes, key=sizes.get)
        doors = [d for d in tsm.doors.values() if room in d.rooms]
        g = regions.room_region[room]
        rows, cols = np.nonzero(regions.labels == g)
        for d in doors:
            rr, cc = regions.door_cells[d.id]
            rows, cols = np.concatenate([rows, rr]), np.concatenate([cols, cc])
        r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
        domain = regions.labels[r0:r1, c0:c1] == g
        for d in doors:
            rr, cc = regions.door_cells[d.id]
            domain[rr - r0, cc - c0] = True
        domain &= traversable(grid)[r0:r1, c0:c1]
        cells = [tuple(int(v) for v in grid.world2cell(*tsm.rooms[room].position))]
        cells += [tuple(int(v) for v in grid.world2cell(*d.position)) for d in doors]
        local = [(r - r0, c - c0) for r, c in cells]
        all_pairs = [(i, j) for i in range(len(local)) for j in range(i + 1, len(local))]
        pairs = all_pairs[: args.baseline_pairs]
        ours_runs = []
        for _ in range(3):  # best of 3: the machine may be shared
            t = time.process_time()
            ours = path_lengths(domain, 1.0, local)
            ours_runs.append(time.process_time() - t)
        ours_s = min(ours_runs)
        ours_per = ours_s / len(all_pairs)
        print(f"cropped part: {room}, {domain.shape[0]} x {domain.shape[1]} cells ({int(domain.sum())} traversable), "
              f"{len(doors)} doors, {len(all_pairs)} node pairs")
        print(f"  ours (CPU, best of 3): {ours_s * 1000:.0f} ms for all {len(all_pairs)} pairs = {ours_per * 1000:.1f} ms per distance")
        base, build_nx, search_nx = baseline_lengths(domain, [(local[i], local[j]) for i, j in pairs])
        base_per = search_nx / len(pairs)
        for (i, j), b in zip(pairs, base):
            assert abs(ours[i, j] - b) < 1e-6, (i, j, ours[i, j], b)
        print(f"  networkx A* (CPU): graph built in {build_nx:.1f} s (not counted), {search_nx:.2f} s for {len(pairs)} pairs "
              f"= {base_per * 1000:.0f} ms per distance; lengths equal to ours")
        ratio = base_per / ours_per
        print(f"  speed-up per distance: {ratio:.0f}x (aim >= 50x: {'met' if ratio >= 50 else 'NOT met'})")
        whole_per = build_s / n_lengths
        print(f"  whole build per distinct length: {whole_per * 1000:.1f} ms (load and inference included)")


if __name__ == "__main__":
    main()
