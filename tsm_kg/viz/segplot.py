"""Picture of an automatic segmentation: regions in colours, doors as lines, room ids at their positions.

Meant for a person to review ``tsm-kg topology --auto`` before editing the
annotation: the map in grey levels (free white, occupied black, unknown
grey), each region tinted in its own colour, each door a red line from jamb
to jamb with its id, each room's id at its position.
"""

from __future__ import annotations

import io
import os

import numpy as np

from tsm_kg.io.atomic import atomic_write
from tsm_kg.model.grid import FREE, OCCUPIED, OccupancyGrid
from tsm_kg.topology.segment import Segmentation


def plot_segmentation(grid: OccupancyGrid, seg: Segmentation, path: str | os.PathLike[str], *,
                      title: str | None = None, room_names: list[str] | None = None,
                      door_names: list[str] | None = None) -> None:
    """Write a PNG of ``seg`` over ``grid`` to ``path`` (atomically).

    Rooms are labelled ``room_<k>`` and doors ``door_<k>``, as
    :func:`tsm_kg.topology.segment.auto_annotate` names them, unless
    ``room_names`` / ``door_names`` are given.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    res = grid.resolution
    x0, y0 = grid.origin
    extent = (x0, x0 + grid.width * res, y0, y0 + grid.height * res)
    image = np.full(grid.state.shape + (3,), 0.7)
    image[grid.state == FREE] = 1.0
    image[grid.state == OCCUPIED] = 0.0
    labels = seg.labels
    if labels.shape != grid.state.shape:
        from tsm_kg.errors import MapError

        raise MapError(f"segmentation of shape {labels.shape} does not belong to the grid of shape {grid.state.shape}")
    # tab20 without its two greys, which would read as unknown space.
    palette = [c for i, c in enumerate(colormaps["tab20"].colors) if i not in (14, 15)]
    colours = np.array([(1.0, 1.0, 1.0)] + [palette[(k * 7) % len(palette)] for k in range(seg.n_rooms)])
    tinted = colours[labels]
    inside = labels > 0
    image[inside] = 0.45 * image[inside] + 0.55 * tinted[inside]
    aspect = grid.height / max(grid.width, 1)
    fig = Figure(figsize=(10, max(3.0, 10 * aspect) + 0.6), dpi=110)
    ax = fig.add_subplot()
    ax.imshow(image, extent=extent, interpolation="nearest", origin="upper")
    font = max(4, min(9, int(220 / max(1, seg.n_rooms) ** 0.5)))
    for k, o in enumerate(seg.openings, start=1):
        ax.plot([o.a[0], o.b[0]], [o.a[1], o.b[1]], "-", color="red", lw=2)
        name = door_names[k - 1] if door_names else f"door_{k}"
        ax.text((o.a[0] + o.b[0]) / 2, (o.a[1] + o.b[1]) / 2, name, fontsize=font - 1, color="darkred")
    for k, (x, y) in enumerate(seg.positions, start=1):
        ax.plot(x, y, "o", color="black", ms=3)
        name = room_names[k - 1] if room_names else f"room_{k}"
        ax.text(x, y, f" {name}", fontsize=font, color="black", weight="bold")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{seg.n_rooms} rooms, {len(seg.openings)} doors")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write(path, buf.getvalue())


def plot_annotation_file(topology_yaml: str | os.PathLike[str], path: str | os.PathLike[str], *,
                         title: str | None = None) -> None:
    """Draw a topology annotation over its map: each room's region as the builder floods it, doors, room ids."""
    from pathlib import Path

    from tsm_kg.io import annotation as annotation_io
    from tsm_kg.io.rosmap import load_map
    from tsm_kg.topology.evaluate_segmentation import annotation_labels
    from tsm_kg.topology.segment import Opening

    ann = annotation_io.read(topology_yaml)
    grid = load_map(annotation_io.map_path(topology_yaml, ann))
    index = {r.id: k for k, r in enumerate(ann.rooms, start=1)}
    openings = tuple(
        Opening(d.a, d.b, (index[d.rooms[0]], index[d.rooms[1]]) if d.rooms else (0, 0),
                round(float(np.hypot(d.a[0] - d.b[0], d.a[1] - d.b[1])), 6))
        for d in ann.doors)
    seg = Segmentation(annotation_labels(grid, ann, str(topology_yaml)), openings, tuple(r.position for r in ann.rooms))
    plot_segmentation(grid, seg, path, title=title or f"{Path(topology_yaml).name}: {len(ann.rooms)} rooms, "
                      f"{len(ann.doors)} doors", room_names=[r.id for r in ann.rooms],
                      door_names=[d.id for d in ann.doors])
