"""One reader for every form a TSM is stored in: ``read_tsm(path)``.

``path`` may be a build folder (FORMATS.md 6: ``tsm.json``, else
``tsm.ttl``, inside), a ``tsm.json``, or an RDF file in any format the
project writes (Turtle, N-Triples, JSON-LD, TriG, N-Quads; by suffix, see
:mod:`tsm_kg.io.rdf.formats`). Every command and the Python API read maps
through it, so a path that works for one works for all.

Examples
--------
>>> import tempfile, pathlib
>>> from tsm_kg.model import TSM, TopoMap, Room
>>> from tsm_kg.io import tsmjson
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> tsm = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 2.0))}, {}))
>>> tsmjson.write(tsm, folder / "tsm.json")
>>> read_tsm(folder) == tsm
True
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from tsm_kg.errors import FormatError
from tsm_kg.model import TSM

__all__ = ["BUILD_FILES", "read_tsm", "tsm_file"]

#: Files a build folder may hold, in order of preference (tsm.json reads fastest).
BUILD_FILES = ("tsm.json", "tsm.ttl")


def tsm_file(path: str | os.PathLike[str]) -> Path:
    """The file ``path`` names: the path itself, or the first of :data:`BUILD_FILES` inside a folder.

    Raises
    ------
    FormatError
        Nothing is there, a folder holds none of the build files, or the path
        is not a regular file (a FIFO or a device would block or never end).
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        raise FormatError(f"{p}: no such file or folder") from None
    except OSError as exc:
        raise FormatError(f"{p}: cannot be read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        for name in BUILD_FILES:
            if (p / name).is_file():
                return p / name
        raise FormatError(f"{p}: folder holds neither {' nor '.join(BUILD_FILES)}")
    if not stat.S_ISREG(mode):
        raise FormatError(f"{p}: not a regular file (a TSM is a build folder, a tsm.json or an RDF file)")
    return p


def read_tsm(path: str | os.PathLike[str]) -> TSM:
    """Read a TSM from a build folder, a ``tsm.json`` or an RDF file.

    Raises
    ------
    FormatError
        The path does not exist, is not a TSM file, or the file is invalid;
        the message names the path.
    """
    p = tsm_file(path)
    suffix = p.suffix.lower()
    if suffix == ".json":
        from tsm_kg.io import tsmjson

        return tsmjson.read(p)
    from tsm_kg.io.rdf import formats

    if formats.by_suffix(suffix) is not None:
        from tsm_kg.io.rdf import parse

        return parse.read(p)
    raise FormatError(f"{p}: not a TSM file (expected a build folder, a .json file or one of "
                      f"{', '.join(formats.suffixes())})")
