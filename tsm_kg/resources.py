"""Locate every data file the package reads: the user-facing folders and the shipped tables.

``ontology/``, ``grammar/`` and ``queries/`` are top-level folders beside the
``tsm_kg`` package in a checkout (and an editable install); in a built wheel
they are mapped into ``tsm_kg/_data/``. :func:`data_dir` finds them either
way. The package's own tables (the embedded demo map, the default SDR relation
prior, the ImageNet tables of the depthseg detector) live in ``tsm_kg/data/``
and are found by :func:`package_file`. No other module builds a data path
from ``__file__``.

>>> package_file("demo_tsm.json").name
'demo_tsm.json'
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from tsm_kg.errors import TsmError

_PACKAGE = Path(__file__).resolve().parent
KINDS = ("ontology", "grammar", "queries")


@cache
def data_dir(kind: str) -> Path:
    """Return the folder of one data kind: ``"ontology"``, ``"grammar"`` or ``"queries"``."""
    if kind not in KINDS:
        raise ValueError(f"unknown data kind {kind!r}; expected one of {KINDS}")
    for candidate in (_PACKAGE / "_data" / kind, _PACKAGE.parent / kind):
        if candidate.is_dir():
            return candidate
    raise TsmError(f"data folder {kind!r} not found beside {_PACKAGE}: the installation is incomplete")


def data_file(kind: str, name: str) -> Path:
    """Return the path of one file in a data folder, e.g. ``data_file("queries", "route.rq")``."""
    path = data_dir(kind) / name
    if not path.is_file():
        raise TsmError(f"{kind}/{name} not found in {data_dir(kind)}")
    return path


def read_text(kind: str, name: str) -> str:
    """Return the text of one data file."""
    return data_file(kind, name).read_text(encoding="utf-8")


#: The folder of the package's own tables (shipped inside the package, checkout and wheel alike).
PACKAGE_DATA = _PACKAGE / "data"


def package_file(name: str, *, must_exist: bool = True) -> Path:
    """The path of one of the package's own tables in ``tsm_kg/data/`` (``"demo_tsm.json"``, ...)."""
    path = PACKAGE_DATA / name
    if must_exist and not path.is_file():
        raise TsmError(f"tsm_kg/data/{name} not found in {PACKAGE_DATA}: the installation is incomplete")
    return path
