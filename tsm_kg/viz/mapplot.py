"""Picture of a topological map over its occupancy grid (like the paper's Figures 4 and 6).

The grid is drawn in grey levels (free white, occupied black, unknown
grey) in map coordinates; room nodes are blue discs labelled with their
semantic label, door nodes orange squares labelled with their id, each
door's point group small orange dots along its jambs' segment; edges are
arrows coloured by behaviour (LR, ER, CR, with a legend), each labelled
with its distance in metres. The two directions of an edge have the same
distance, so each node pair gets one label per behaviour and room.

A map that lives (FORMATS.md 10) may also mark what its latest recording
changed (``changes=``, the lists of :func:`tsm_kg.changes.latest_changes`):
an arrow from each moved object's old place to its new one, a green plus
on each new object and a red cross on the empty place of each absent one.

The picture shows the map's extent. Nodes and objects far outside it (a
TSM may hold positions up to 10^9 m) are not drawn, and the legend counts
them: drawing text at such places overflows the rasteriser. A grid larger
than :data:`MAX_IMAGE_CELLS` a side is drawn at a coarser step, a block
showing its darkest cell: the axes are about 800 pixels across, and
letting matplotlib drop rows and columns instead would erase thin walls.
"""

from __future__ import annotations

import io
import os
from typing import Any

import numpy as np

from tsm_kg.io.atomic import atomic_write
from tsm_kg.model import TSM, Behavior
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid  # noqa: F401 (FREE: doctest)

#: Most grid cells drawn per side: larger grids are reduced block by block first.
MAX_IMAGE_CELLS = 800

#: Edge colours by behaviour.
COLORS = {Behavior.LR: "tab:red", Behavior.ER: "tab:green", Behavior.CR: "tab:purple"}
_NAMES = {Behavior.LR: "LR (leave room)", Behavior.ER: "ER (enter room)", Behavior.CR: "CR (cross room)"}


def plot_topology(
    tsm: TSM, grid: OccupancyGrid, path: str | os.PathLike[str], *, title: str | None = None, objects: bool = False,
    changes: Any = None,
) -> None:
    """Write a PNG of ``tsm``'s topological map drawn over ``grid`` to ``path`` (atomically).

    Parameters
    ----------
    tsm : TSM
        Its rooms, doors and edges are drawn; positions in the map frame.
    grid : OccupancyGrid
        The map underneath.
    path : path-like
        The PNG to write.
    title : str, optional
        A title above the picture.
    objects : bool
        Also place each room's objects, labelled (rooms in the map frame
        only; see :func:`tsm_kg.viz.scenegraph.draw_objects`).
    changes : Diff or mapping, optional
        What to mark: ``moved``, ``added`` and ``removed`` lists as
        :func:`tsm_kg.changes.latest_changes` gives them (FORMATS.md 10).
    """
    fig = topology_figure(tsm, grid, title=title, objects=objects, changes=changes)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write(path, buf.getvalue())


def topology_figure(tsm: TSM, grid: OccupancyGrid, *, title: str | None = None, objects: bool = False,
                    changes: Any = None) -> Any:
    """The matplotlib :class:`~matplotlib.figure.Figure` :func:`plot_topology` saves (same parameters)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch

    res = grid.resolution
    x0, y0 = grid.origin
    x1, y1 = x0 + grid.width * res, y0 + grid.height * res
    image, step = grid_image(grid.state)
    # a reduced image covers whole blocks: up to step - 1 cells past the right and bottom edges
    extent = (x0, x0 + image.shape[1] * step * res, y1 - image.shape[0] * step * res, y1)

    aspect = (y1 - y0) / max(x1 - x0, 1e-9)
    width = 10.0
    fig = Figure(figsize=(width, max(3.0, min(width * aspect, 16.0)) + 0.8), dpi=120)
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(image, cmap="gray", vmin=0.0, vmax=1.0, extent=extent, origin="upper", interpolation="nearest")

    pos = {r.id: r.position for r in tsm.rooms.values()}
    pos.update({d.id: d.position for d in tsm.doors.values()})
    span = max(x1 - x0, y1 - y0)
    font = 7 if len(pos) < 40 else 5
    view = (x0 - span, y0 - span, x1 + span, y1 + span)

    def shown(*points: tuple[float, ...]) -> bool:
        return all(view[0] <= p[0] <= view[2] and view[1] <= p[1] <= view[3] for p in points)

    hidden = {node for node, p in pos.items() if not shown(p)}
    labelled: set[tuple[str, str, str, str]] = set()
    for e in tsm.edges:
        if e.source in hidden or e.target in hidden:
            continue
        (ax_, ay_), (bx_, by_) = pos[e.source], pos[e.target]
        color = COLORS[e.behavior]
        # Bend each arrow to its right, so the two directions of a pair stay apart.
        arrow = FancyArrowPatch(
            (ax_, ay_),
            (bx_, by_),
            arrowstyle="-|>",
            mutation_scale=8,
            color=color,
            linewidth=1.0,
            alpha=0.8,
            connectionstyle="arc3,rad=0.12",
            shrinkA=4,
            shrinkB=4,
            zorder=3,
        )
        ax.add_patch(arrow)
        pair = tuple(sorted((e.source, e.target)))
        key = (pair[0], pair[1], e.behavior.value if e.behavior is Behavior.CR else "LR/ER", e.room)
        if key in labelled:
            continue
        labelled.add(key)
        # Label at the middle of the bent arrow: the chord's midpoint pushed along its normal.
        mx, my = (ax_ + bx_) / 2, (ay_ + by_) / 2
        dx, dy = bx_ - ax_, by_ - ay_
        mx, my = mx + 0.06 * dy, my - 0.06 * dx
        ax.text(
            mx, my, f"{e.distance:.2f}", color=color, fontsize=font - 1, ha="center", va="center", zorder=5,
            bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.7},
        )

    for door in tsm.doors.values():
        if door.id in hidden or not shown(door.a, door.b):
            hidden.add(door.id)
            continue
        (ax_, ay_), (bx_, by_) = door.a, door.b
        ax.plot([ax_, bx_], [ay_, by_], color="tab:orange", linewidth=1.0, zorder=4)
        pts = np.array([p for p in door.points.values() if shown(p)])
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], s=6, color="tab:orange", zorder=5)
        ax.scatter([door.position[0]], [door.position[1]], marker="s", s=40, color="tab:orange",
                   edgecolor="black", linewidth=0.5, zorder=6)
        ax.annotate(door.id, door.position, xytext=(4, 4), textcoords="offset points", fontsize=font,
                    color="saddlebrown", zorder=7)
    for room in tsm.rooms.values():
        if room.id in hidden:
            continue
        ax.scatter([room.position[0]], [room.position[1]], s=70, color="tab:blue", edgecolor="black",
                   linewidth=0.5, zorder=6)
        ax.annotate(f"{room.label}\n({room.id})", room.position, xytext=(5, -5), textcoords="offset points",
                    fontsize=font + 1, color="navy", va="top", zorder=7,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75})

    n_objects = 0
    if objects:
        from tsm_kg.viz.scenegraph import draw_objects

        n_objects = draw_objects(ax, tsm, font=max(font - 2, 4))
        far = [t for t in ax.texts if hasattr(t, "xy") and not shown(t.xy)]
        for text in far:  # an object's label far off the map
            text.remove()
        n_objects -= len(far)
        for collection in ax.collections:
            offsets = collection.get_offsets()
            if len(offsets):
                inside = np.array([shown(p) for p in offsets], dtype=bool)
                if not inside.all():
                    collection.set_offsets(offsets[inside])
    marked = _mark_changes(ax, changes, shown) if changes is not None else {}
    handles = [Line2D([0], [0], color=COLORS[b], lw=2, label=_NAMES[b]) for b in (Behavior.LR, Behavior.ER, Behavior.CR)]
    handles.append(Line2D([0], [0], marker="o", color="w", markerfacecolor="tab:blue", markersize=8, label="room node"))
    handles.append(Line2D([0], [0], marker="s", color="w", markerfacecolor="tab:orange", markersize=7, label="door node"))
    handles.append(Line2D([0], [0], marker=".", color="w", markerfacecolor="tab:orange", markersize=7, label="door point group"))
    if n_objects:
        handles.append(Line2D([0], [0], marker="D", color="w", markerfacecolor="gray", markersize=5,
                              label=f"object ({n_objects}; colour per room)"))
    if marked.get("moved"):
        handles.append(Line2D([0], [0], color=CHANGE_COLORS["moved"], lw=1.5, ls="--", marker=">",
                              label=f"moved, old place to new ({marked['moved']})"))
    if marked.get("added"):
        handles.append(Line2D([0], [0], marker="P", color="w", markerfacecolor=CHANGE_COLORS["added"], markersize=9,
                              label=f"new ({marked['added']})"))
    if marked.get("removed"):
        handles.append(Line2D([0], [0], marker="X", color="w", markerfacecolor=CHANGE_COLORS["removed"], markersize=9,
                              label=f"absent: its place seen empty ({marked['removed']})"))
    if hidden:
        handles.append(Line2D([0], [0], color="w", label=f"{len(hidden)} node(s) far off the map, not drawn"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_xlim(x0 - 0.01 * span, x1 + 0.01 * span)
    ax.set_ylim(y0 - 0.01 * span, y1 + 0.01 * span)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


#: The marks of a change on the map picture.
CHANGE_COLORS = {"moved": "darkmagenta", "added": "forestgreen", "removed": "red"}


def _mark_changes(ax: Any, changes: Any, shown: Any) -> dict[str, int]:
    """Draw the marks of ``changes`` on ``ax``; return how many of each kind were drawn (on the map only)."""
    from matplotlib.patches import FancyArrowPatch

    lists = changes.to_json() if hasattr(changes, "to_json") else dict(changes)
    drawn = {"moved": 0, "added": 0, "removed": 0}
    for m in lists.get("moved", []):
        a, b = tuple(m["from"][:2]), tuple(m["to"][:2])
        if not shown(a, b):
            continue
        ax.scatter([a[0]], [a[1]], s=40, facecolor="none", edgecolor=CHANGE_COLORS["moved"], linewidth=1.2, zorder=8)
        ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=12, color=CHANGE_COLORS["moved"],
                                     linewidth=1.5, linestyle="--", shrinkA=3, shrinkB=3, zorder=8))
        drawn["moved"] += 1
    for kind, marker in (("added", "P"), ("removed", "X")):
        points = [tuple(c["position"][:2]) for c in lists.get(kind, []) if shown(tuple(c["position"][:2]))]
        if points:
            xy = np.array(points)
            ax.scatter(xy[:, 0], xy[:, 1], marker=marker, s=90, color=CHANGE_COLORS[kind], edgecolor="white",
                       linewidth=0.6, zorder=8)
        drawn[kind] = len(points)
    return drawn


def grid_image(state: np.ndarray, max_cells: int = MAX_IMAGE_CELLS) -> tuple[np.ndarray, int]:
    """Grey levels of a grid (free 1.0, unknown 0.75, occupied 0.0), reduced to at most ``max_cells`` a side.

    Returns the image and its step: each pixel is a block of step x step
    cells, showing the darkest of them, so a wall one cell thick survives
    the reduction. Blocks past the grid's edge count as free.

    Examples
    --------
    >>> state = np.array([[FREE, FREE, OCCUPIED, FREE], [FREE, UNKNOWN, FREE, FREE]], dtype=np.int8)
    >>> image, step = grid_image(state)
    >>> image.tolist(), step
    ([[1.0, 1.0, 0.0, 1.0], [1.0, 0.75, 1.0, 1.0]], 1)
    >>> image, step = grid_image(state, max_cells=2)
    >>> image.tolist(), step
    ([[0.75, 0.0]], 2)
    """
    # darkness: 0 free, 1 unknown, 2 occupied; a block keeps its largest
    levels = np.zeros(256, dtype=np.uint8)  # by state as a byte: unknown (-1) is 255
    levels[UNKNOWN & 0xFF], levels[OCCUPIED] = 1, 2
    dark = levels[state.view(np.uint8)] if state.dtype == np.int8 else levels[state.astype(np.int8).view(np.uint8)]
    step = max(1, -(-max(dark.shape) // max_cells))
    if step > 1:
        h, w = dark.shape
        padded = np.zeros((-(-h // step) * step, -(-w // step) * step), dtype=np.uint8)
        padded[:h, :w] = dark
        dark = padded.reshape(padded.shape[0] // step, step, padded.shape[1] // step, step).max(axis=(1, 3))
    return np.array([1.0, 0.75, 0.0])[dark], step


def plot_tsm_file(
    tsm_path: str | os.PathLike[str], png_path: str | os.PathLike[str], *, title: str | None = None, objects: bool = False
) -> None:
    """Draw the TSM of a ``tsm.json`` (or build folder) over the ROS map its ``map`` field names.

    Raises
    ------
    MapError
        The TSM has no ``map`` field, or the map cannot be loaded.
    FormatError
        The TSM cannot be read.
    """
    from tsm_kg.errors import MapError
    from tsm_kg.io.rosmap import load_map
    from tsm_kg.io.tsmfile import read_tsm, tsm_file

    tsm = read_tsm(tsm_path)
    file = tsm_file(tsm_path)
    if tsm.map is None:
        raise MapError(f"{file}: no 'map' field: the TSM does not say which ROS map it was built on")
    grid = load_map(file.parent / tsm.map)
    plot_topology(tsm, grid, png_path, title=title if title is not None else tsm.name, objects=objects)
