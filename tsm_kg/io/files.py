"""Bounded reading: every reader of the package opens its files here.

A reader must never block, never take memory out of proportion to what the
format allows, and never fail with anything but an error that names the
file. So each read

- refuses what is not a regular file *before* opening it (a FIFO would block
  on open, a device like ``/dev/zero`` would never end), and checks again on
  the open descriptor, which was opened non-blocking (the path may have
  changed in between);
- reads at most ``limit`` bytes, whatever ``stat`` says (``/proc`` files say 0);
- parses JSON and YAML with a bound on nesting depth (no ``RecursionError``)
  and, for YAML, on the number of nodes aliases expand to (no "billion laughs").

The limits are module constants, listed with what happens past each one in
``docs/limits.md``. Every error is the reader's own :class:`~tsm_kg.errors.FormatError`
subclass, passed in as ``error``.

Examples
--------
>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "deep.json"
>>> _ = p.write_text("[" * 200 + "]" * 200)
>>> read_json(p, "JSON file")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
tsm_kg.errors.FormatError: .../deep.json: JSON nested deeper than 100 levels
>>> _ = p.write_text('{"a": [1, 2, {"b": null}]}')
>>> read_json(p, "JSON file")
{'a': [1, 2, {'b': None}]}
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import IO, Any

from tsm_kg.errors import FormatError

__all__ = ["MAX_TEXT_BYTES", "MAX_YAML_BYTES", "MAX_YAML_TOKENS", "MAX_JSON_BYTES", "MAX_RDF_BYTES", "MAX_IMAGE_BYTES", "MAX_DEPTH",
           "MAX_YAML_NODES", "MAX_COORDINATE", "open_regular", "shown", "read_bytes", "read_text", "read_json", "read_yaml",
           "loads_json", "loads_yaml", "check_depth", "human_bytes"]

#: Text inputs read whole: exploration logs, labels.tsv, timestamps, matrices (64 MiB).
MAX_TEXT_BYTES = 64 << 20
#: YAML inputs (map YAML, topology annotation, build configuration): 4 MiB (an annotation of 1,000
#: rooms is about 100 KB).
MAX_YAML_BYTES = 4 << 20
#: Most YAML tokens (counted before parsing, as separators: commas, newlines, dashes, colons,
#: brackets): YAML parsing costs about 20 us a node with libyaml and 240 us in pure Python, so
#: this bounds the time of a read to a few seconds.
MAX_YAML_TOKENS = 250_000
#: JSON inputs (tsm.json, truth.json, report.json): 128 MiB.
MAX_JSON_BYTES = 128 << 20
#: RDF inputs (tsm.ttl and the other export formats): 128 MiB.
MAX_RDF_BYTES = 128 << 20
#: Image files read whole (map PNG, MRPT gridmap, compressed): 256 MiB. Decoded sizes have their own limit.
MAX_IMAGE_BYTES = 256 << 20
#: Deepest nesting of lists and mappings in JSON and YAML.
MAX_DEPTH = 100
#: Most YAML nodes after alias expansion.
MAX_YAML_NODES = 1_000_000
#: Largest coordinate (metres) a map may hold: 10^9 m, beyond any building, small enough that
#: squares and sums of coordinates stay finite in float64.
MAX_COORDINATE = 1e9


def shown(value: object, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters: a hostile file's value goes into a message, not all of it.

    >>> shown("x" * 100, 12)
    "'xxxxxxxx..."
    >>> shown([1, 2])
    '[1, 2]'
    """
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def human_bytes(n: int) -> str:
    """``n`` bytes in words: ``'64 MiB'``, ``'1.5 KiB'``, ``'12 bytes'``.

    >>> human_bytes(64 << 20), human_bytes(1536), human_bytes(12)
    ('64 MiB', '1.5 KiB', '12 bytes')
    """
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << shift:
            return f"{n / (1 << shift):.4g} {unit}"
    return f"{n} bytes"


def _kind_of(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def open_regular(path: str | os.PathLike[str], what: str, error: type[FormatError] = FormatError,
                 missing: str | None = None) -> IO[bytes]:
    """Open ``path`` for binary reading if it is a regular file; ``error`` naming it otherwise.

    ``missing`` replaces the message for a path that does not exist
    (default ``"<path>: no such <what>"``).
    """
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        raise error(f"{p}: {missing or f'no such {what}'}") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(f"{p}: cannot read {what}: {_kind_of(mode)}, not a regular file")
    try:
        # O_NONBLOCK: if a FIFO took the file's place since the stat, open returns at once.
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise error(f"{p}: {missing or f'no such {what}'}") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what}: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(f"{p}: cannot read {what}: {_kind_of(mode)}, not a regular file")
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bytes(path: str | os.PathLike[str], what: str, *, limit: int = MAX_TEXT_BYTES,
               error: type[FormatError] = FormatError, missing: str | None = None) -> bytes:
    """The bytes of regular file ``path``, at most ``limit`` of them (else ``error`` naming the size)."""
    p = Path(path)
    with open_regular(p, what, error, missing) as handle:
        try:
            data = handle.read(limit + 1)
        except OSError as exc:
            raise error(f"{p}: cannot read {what}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise error(f"{p}: {what} is larger than the limit of {human_bytes(limit)} (docs/limits.md)")
    return data


def read_text(path: str | os.PathLike[str], what: str, *, limit: int = MAX_TEXT_BYTES,
              error: type[FormatError] = FormatError, missing: str | None = None) -> str:
    """UTF-8 text of regular file ``path`` (a BOM is dropped), at most ``limit`` bytes."""
    data = read_bytes(path, what, limit=limit, error=error, missing=missing)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{Path(path)}: {what} is not UTF-8 text (byte {exc.start})") from None


# --------------------------------------------------------------------------- JSON


def check_depth(value: Any, source: str, what: str = "JSON", error: type[FormatError] = FormatError,
                limit: int = MAX_DEPTH) -> None:
    """Raise ``error`` if lists and dicts nest deeper than ``limit`` in ``value`` (iterative, no recursion).

    >>> check_depth([[1], {"a": [2]}], "x.json", limit=3)
    >>> check_depth([[[[]]]], "x.json", limit=3)
    Traceback (most recent call last):
    ...
    tsm_kg.errors.FormatError: x.json: JSON nested deeper than 3 levels
    """
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        if depth > limit:
            raise error(f"{source}: {what} nested deeper than {limit} levels")
        stack.extend((c, depth + 1) for c in children if isinstance(c, (dict, list)))


def loads_json(text: str | bytes, source: str, error: type[FormatError] = FormatError) -> Any:
    """Parse JSON text, refusing nesting deeper than :data:`MAX_DEPTH` and non-standard numbers.

    ``NaN`` and ``Infinity`` are not JSON; Python's parser accepts them, this one does not.
    """
    def constant(name: str) -> Any:
        raise error(f"{source}: not valid JSON: {name} is not a JSON number")

    try:
        data = json.loads(text, parse_constant=constant)
    except RecursionError:
        # the C scanner gives up past the interpreter's recursion limit (about 1,000 levels)
        raise error(f"{source}: JSON nested deeper than {MAX_DEPTH} levels") from None
    except json.JSONDecodeError as exc:
        raise error(f"{source}: not valid JSON: {exc}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{source}: not valid JSON: not UTF-8 text (byte {exc.start})") from None
    except ValueError as exc:  # e.g. an integer of more than 4,300 digits
        raise error(f"{source}: not valid JSON: {' '.join(str(exc).split())}") from None
    check_depth(data, source, "JSON", error)
    return data


def read_json(path: str | os.PathLike[str], what: str, *, limit: int = MAX_JSON_BYTES,
              error: type[FormatError] = FormatError, missing: str | None = None) -> Any:
    """Read and parse a JSON file with the bounds of :func:`read_bytes` and :func:`loads_json`."""
    return loads_json(read_text(path, what, limit=limit, error=error, missing=missing), str(Path(path)), error)


# --------------------------------------------------------------------------- YAML


def loads_yaml(text: str, source: str, error: type[FormatError] = FormatError) -> Any:
    """Parse YAML safely: ``yaml.safe_load`` with bounds on tokens, depth and the nodes aliases expand to.

    libyaml's loader is used where PyYAML has it (ten times faster; it stops
    at 1,000 levels by itself); the pure-Python one otherwise, after a scan
    that refuses more than :data:`MAX_DEPTH` open brackets (its flow parser
    is quadratic in depth).
    """
    import yaml

    tokens = sum(text.count(c) for c in ",\n-:[{")
    if tokens > MAX_YAML_TOKENS:
        raise error(f"{source}: YAML of about {tokens:,} items is larger than the limit of {MAX_YAML_TOKENS:,} "
                    "(docs/limits.md)")
    cls = getattr(yaml, "CSafeLoader", None)
    if cls is None:
        _check_brackets(text, source, error)
        cls = yaml.SafeLoader
    loader = cls(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError:
            raise error(f"{source}: YAML nested deeper than {MAX_DEPTH} levels") from None
        except yaml.YAMLError as exc:
            if "maximum nesting depth" in str(exc):
                raise error(f"{source}: YAML nested deeper than {MAX_DEPTH} levels") from None
            raise error(f"{source}: not valid YAML: {' '.join(str(exc).split())}") from None
        if node is None:
            return None
        _check_yaml_nodes(node, source, error)
        try:
            return loader.construct_document(node)
        except RecursionError:
            raise error(f"{source}: YAML nested deeper than {MAX_DEPTH} levels") from None
        except yaml.YAMLError as exc:
            raise error(f"{source}: not valid YAML: {' '.join(str(exc).split())}") from None
        except (ValueError, OverflowError) as exc:  # a timestamp or number that does not exist
            raise error(f"{source}: not valid YAML: {' '.join(str(exc).split())}") from None
    finally:
        dispose = getattr(loader, "dispose", None)
        if dispose is not None:
            dispose()


def _check_brackets(text: str, source: str, error: type[FormatError]) -> None:
    """Refuse more than :data:`MAX_DEPTH` unclosed ``[`` or ``{`` at any point (quotes not parsed: conservative)."""
    import numpy as np

    data = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    step = np.zeros(256, dtype=np.int8)
    step[ord("[")] = step[ord("{")] = 1
    step[ord("]")] = step[ord("}")] = -1
    if data.size and int(np.cumsum(step[data], dtype=np.int64).max()) > MAX_DEPTH:
        raise error(f"{source}: YAML nested deeper than {MAX_DEPTH} levels")


def _check_yaml_nodes(root: Any, source: str, error: type[FormatError]) -> None:
    """Depth and expanded size of a composed YAML node graph, without expanding it.

    Aliases make the graph a DAG (or, through a recursive anchor, a cycle):
    the size of a node is 1 plus the sizes of its children, memoised per node,
    so ``a: &a [*b, *b, ...]`` chains are priced at their expansion without
    being built.
    """
    import yaml

    size: dict[int, int] = {}
    depth_of: dict[int, int] = {}
    on_path: set[int] = set()
    # iterative post-order walk: (node, children visited?)
    stack: list[tuple[Any, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            on_path.discard(key)
            kids = _yaml_children(node, yaml)
            size[key] = 1 + sum(size[id(k)] for k in kids)
            # containers count, as in check_depth: a scalar is depth 0
            is_container = isinstance(node, (yaml.SequenceNode, yaml.MappingNode))
            depth_of[key] = int(is_container) + max((depth_of[id(k)] for k in kids), default=0)
            if depth_of[key] > MAX_DEPTH:
                raise error(f"{source}: YAML nested deeper than {MAX_DEPTH} levels")
            if size[key] > MAX_YAML_NODES:
                raise error(f"{source}: YAML expands to more than {MAX_YAML_NODES:,} nodes (aliases?)")
            continue
        if key in size:
            continue
        if key in on_path:
            raise error(f"{source}: YAML holds a recursive alias")
        on_path.add(key)
        stack.append((node, True))
        stack.extend((k, False) for k in _yaml_children(node, yaml) if id(k) not in size)


def _yaml_children(node: Any, yaml: Any) -> list[Any]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    return []


def read_yaml(path: str | os.PathLike[str], what: str, *, limit: int = MAX_YAML_BYTES,
              error: type[FormatError] = FormatError, missing: str | None = None) -> Any:
    """Read and parse a YAML file with the bounds of :func:`read_bytes` and :func:`loads_yaml`."""
    return loads_yaml(read_text(path, what, limit=limit, error=error, missing=missing), str(Path(path)), error)
