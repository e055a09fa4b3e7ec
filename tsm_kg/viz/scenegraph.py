"""Pictures of scene graphs (like the paper's Figures 7 and 8) and of objects on the map.

:func:`plot_scene_graph` draws one room's scene graph as a graph: every
object a node (a rounded box with its label and id), every relation a
labelled arrow coloured by predicate. A relation that holds both ways with
one predicate (``next_to``, ``near``) is drawn once, as a line with two
heads. The layout keeps the room's geometry readable: nodes start at their
objects' top-down positions, lifted by their height (so a cup on a table
sits above the table), and nodes too close together are pushed apart
(:func:`layout`); the same graph always gives the same picture.

:func:`draw_objects` adds each room's objects to a map axes (used by
:func:`tsm_kg.viz.mapplot.plot_topology` with ``objects=True``).

Examples
--------
>>> from tsm_kg.model import Relation, SceneGraph, SceneObject
>>> g = SceneGraph((SceneObject("cup_1", "cup", (0.0, 0.0, 0.8)), SceneObject("table_1", "table", (0.0, 0.0, 0.4))),
...                (Relation("cup_1", "on", "table_1"),))
>>> pos = layout(g)
>>> sorted(pos), pos["cup_1"][1] > pos["table_1"][1]
(['cup_1', 'table_1'], True)
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from tsm_kg.io.atomic import atomic_write
from tsm_kg.model import CoordinateFrame, TSM, Room, SceneGraph

#: Arrow colours by predicate; others take the colours of :data:`_SPARE` in order of appearance.
PREDICATE_COLORS: Mapping[str, str] = {
    "on": "tab:red", "in": "tab:brown", "next_to": "tab:blue", "near": "tab:cyan", "above": "tab:purple",
    "below": "tab:pink", "under": "tab:pink", "in_front_of": "tab:olive", "behind": "tab:gray",
}
_SPARE = ("tab:green", "tab:orange", "darkgoldenrod", "teal", "slateblue")

#: Marker colours of rooms' objects on the map, cycled in room order.
ROOM_COLORS = ("tab:blue", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan",
               "tab:orange", "tab:gray")


def _colors(graph: SceneGraph) -> dict[str, str]:
    out: dict[str, str] = {}
    spare = iter(_SPARE * 10)
    for r in graph.relations:
        if r.predicate not in out:
            out[r.predicate] = PREDICATE_COLORS.get(r.predicate) or next(spare)
    return out


def layout(graph: SceneGraph, *, lift: float = 1.5, gap: float = 0.34, steps: int = 300) -> dict[str, tuple[float, float]]:
    """Node positions for :func:`plot_scene_graph`, about ``[-1, 1]`` per axis.

    Each node starts at ``(x, y + lift * z)`` of its object, scaled so the
    farthest lies at 1; then nodes closer than ``gap`` are pushed apart
    (repulsion only, no attraction, so the room's geometry survives),
    ``steps`` times at most. Objects at one spot separate along y, in id
    order, so the result is the same on every run.
    """
    objs = graph.objects
    if not objs:
        return {}
    pts = np.array([[o.position[0], o.position[1] + lift * o.position[2]] for o in objs], dtype=float)
    pts -= (pts.max(axis=0) + pts.min(axis=0)) / 2
    pts /= float(np.abs(pts).max()) or 1.0
    n = len(objs)
    for _ in range(steps):
        d = pts[:, None, :] - pts[None, :, :]
        dist = np.hypot(d[..., 0], d[..., 1])
        np.fill_diagonal(dist, np.inf)
        close = dist < gap
        if not close.any():
            break
        # Coincident nodes: split them vertically, the later id upwards.
        same = dist < 1e-9
        d[same] = np.array([0.0, 1.0])
        order = np.arange(n)
        d[same & (order[:, None] < order[None, :])] *= -1
        dist = np.where(same, 1.0, dist)
        push = np.where(close, (gap - dist) / 2, 0.0)[..., None] * d / dist[..., None]
        pts = np.clip(pts + push.sum(axis=1), -1.15, 1.15)
    return {o.id: (float(p[0]), float(p[1])) for o, p in zip(objs, pts)}


def plot_scene_graph(room: Room, path: str | os.PathLike[str], *, title: str | None = None) -> None:
    """Write a PNG of ``room``'s scene graph to ``path`` (atomically).

    Objects are nodes labelled ``<label>`` over ``<id>``; relations are
    arrows from subject to object labelled with the predicate; a symmetric
    pair is one two-headed line. An empty scene graph gives a picture that
    says so.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch

    graph = room.scene_graph
    n = len(graph.objects)
    side = float(min(14.0, max(6.0, 1.2 * np.sqrt(max(n, 1)) + 4.0)))
    fig = Figure(figsize=(side + 1.8, side), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_axis_off()
    ax.set_title(title if title is not None else f"{room.label} ({room.id}): {n} objects, {len(graph.relations)} relations")
    if n == 0:
        ax.text(0.5, 0.5, "no objects", ha="center", va="center", fontsize=14, color="gray", transform=ax.transAxes)
    pos = layout(graph)
    colors = _colors(graph)
    rels = {(r.subject, r.predicate, r.object) for r in graph.relations}
    drawn: set[tuple[str, str, str]] = set()
    font = 9 if n <= 20 else 7
    for r in graph.relations:
        key = (r.subject, r.predicate, r.object)
        if key in drawn or r.subject == r.object:
            continue
        both = (r.object, r.predicate, r.subject) in rels
        drawn.add(key)
        if both:
            drawn.add((r.object, r.predicate, r.subject))
        (x0, y0), (x1, y1) = pos[r.subject], pos[r.object]
        color = colors[r.predicate]
        ax.add_patch(FancyArrowPatch(
            (x0, y0), (x1, y1), arrowstyle="<|-|>" if both else "-|>", mutation_scale=14, color=color,
            linewidth=1.3, alpha=0.85, shrinkA=22, shrinkB=22, connectionstyle="arc3,rad=0.08", zorder=2,
        ))
        ax.text((x0 + x1) / 2, (y0 + y1) / 2, r.predicate, fontsize=font - 1, color=color, ha="center", va="center",
                zorder=3, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
    for o in graph.objects:
        x, y = pos[o.id]
        ax.text(x, y, f"{o.label}\n{o.id}", fontsize=font, ha="center", va="center", zorder=4,
                bbox={"boxstyle": "round,pad=0.35", "fc": "lightyellow", "ec": "black", "lw": 0.8})
    ax.set_xlim(-1.35, 1.35)
    ax.set_ylim(-1.3, 1.3)
    if colors:
        handles = [Line2D([0], [0], color=c, lw=2, label=p) for p, c in colors.items()]
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=9, frameon=False,
                  title="relations")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write(path, buf.getvalue())


def draw_objects(ax: Any, tsm: TSM, *, font: int = 5) -> int:
    """Draw every map-frame room's objects on a map axes: a dot per object, labelled; return how many.

    Rooms whose objects are in their sequence's own frame are skipped (their
    positions mean nothing on the map). Each room's objects share a colour.
    """
    n = 0
    for k, room in enumerate(tsm.rooms.values()):
        if room.frame != CoordinateFrame.MAP or not room.scene_graph.objects:
            continue
        color = ROOM_COLORS[k % len(ROOM_COLORS)]
        objs = sorted(room.scene_graph.objects, key=lambda o: o.position[2])
        xs = [o.position[0] for o in objs]
        ys = [o.position[1] for o in objs]
        ax.scatter(xs, ys, s=12, marker="D", color=color, edgecolor="black", linewidth=0.3, zorder=8)
        seen: dict[tuple[int, int], int] = {}
        for o in objs:
            # Objects stacked at one spot (a cup on a table) get their labels one under the other.
            cell = (round(o.position[0] * 5), round(o.position[1] * 5))
            row = seen.get(cell, 0)
            seen[cell] = row + 1
            ax.annotate(o.label, (o.position[0], o.position[1]), xytext=(3, -3 - 6 * row), textcoords="offset points",
                        fontsize=font, color=color, zorder=9)
            n += 1
    return n
