"""The pictures of a build: ``OUT/map.png`` and ``OUT/scene_graphs/<room>.png`` (docs/pictures.md),
and the optional object crops ``OUT/thumbnails/<object id>.png`` the report
page shows.

:func:`write_pictures` is what ``tsm-kg build`` calls once the TSM is
complete; each PNG is written atomically.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from tsm_kg.io.atomic import atomic_write
from tsm_kg.model import TSM, check_id
from tsm_kg.model.grid import OccupancyGrid

__all__ = ["write_pictures", "write_thumbnails"]


def write_pictures(tsm: TSM, grid: OccupancyGrid | None, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Draw ``map.png`` (topology over ``grid`` with every room's objects) and one scene-graph PNG per room.

    Parameters
    ----------
    tsm : TSM
        The built map.
    grid : OccupancyGrid or None
        The map underneath; ``None`` skips ``map.png``.
    out_dir : path-like
        The build folder; ``scene_graphs/`` is made inside it.

    Returns
    -------
    list of Path
        The files written: ``map.png`` first (if drawn), then
        ``scene_graphs/<room id>.png`` in room order.
    """
    from tsm_kg.viz.mapplot import plot_topology
    from tsm_kg.viz.scenegraph import plot_scene_graph

    out = Path(out_dir)
    written = []
    if grid is not None:
        plot_topology(tsm, grid, out / "map.png", title=tsm.name, objects=True)
        written.append(out / "map.png")
    folder = out / "scene_graphs"
    folder.mkdir(parents=True, exist_ok=True)
    for room in tsm.rooms.values():
        path = folder / f"{room.id}.png"
        plot_scene_graph(room, path)
        written.append(path)
    return written


def write_thumbnails(thumbnails: Mapping[str, np.ndarray], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write each object's crop as ``out_dir/thumbnails/<object id>.png``; return the paths in id order.

    ``thumbnails`` maps object ids to RGB ``uint8`` arrays of shape (h, w, 3)
    (the perception pipeline's global-graph nodes keep one each). Call it
    before :func:`tsm_kg.viz.html.write_html`, which embeds them.

    Raises
    ------
    FormatError
        An id is not a valid object id, or an array is not (h, w, 3) uint8.
    """
    from PIL import Image

    from tsm_kg.errors import FormatError

    folder = Path(out_dir) / "thumbnails"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for oid in sorted(thumbnails):
        check_id(oid, "object id")
        img = np.asarray(thumbnails[oid])
        if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3 or 0 in img.shape:
            raise FormatError(f"thumbnail of {oid} has shape {img.shape} and dtype {img.dtype}; expected (h, w, 3) uint8")
        buf = io.BytesIO()
        Image.fromarray(img, "RGB").save(buf, format="PNG")
        atomic_write(folder / f"{oid}.png", buf.getvalue())
        written.append(folder / f"{oid}.png")
    return written
