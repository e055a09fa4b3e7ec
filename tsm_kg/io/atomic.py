"""Atomic output: write beside the target, then rename; check the target before the work starts.

A crash or a kill while writing never leaves a half-written file or folder:
the target is either the old one or the complete new one.

- :func:`atomic_open` / :func:`atomic_write` write a file into a temporary
  file beside it and rename it over the target.
- :func:`atomic_dir` fills a temporary folder beside the target and swaps it
  in. Where the kernel can (Linux ``renameat2(RENAME_EXCHANGE)``) the two
  folders trade places in one step, so a reader always finds one of them
  whole; elsewhere the old folder is moved aside first.
- :func:`check_output` refuses, before any work, an output a command could not
  write or must not replace: a folder where a file goes, a device or FIFO, a
  regular file where a folder goes (unless ``force``), a folder of someone
  else's files (unless ``force``), a place where nothing can be created.

Temporary names carry the writer's pid and start time,
``.NAME.<pid>-<start>.<random>.tmp``: the next write of the same target
removes the temporaries of writers that are gone (killed with ``kill -9``),
and leaves those of live ones alone. New files and folders get the modes the
umask gives (``0o666`` and ``0o777`` less the umask), as ``open`` and
``mkdir`` would, not the ``0o600``/``0o700`` of :mod:`tempfile`.

Examples
--------
>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> atomic_write(folder / "a.txt", "one")
>>> with atomic_dir(folder / "out") as tmp:
...     _ = (tmp / "tsm.json").write_text("{}")
>>> sorted(p.name for p in folder.iterdir())
['a.txt', 'out']
>>> check_output(folder / "a.txt", "folder")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
tsm_kg.errors.OutputError: .../a.txt: a file is there and a folder is to be written (use --force to replace it)
"""

from __future__ import annotations

import errno
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from tsm_kg.errors import OutputError

__all__ = ["atomic_open", "atomic_write", "atomic_dir", "check_output", "remove_stale", "file_mode", "dir_mode"]

#: At most this many characters of the target's name go into a temporary name (names stay under 255 bytes).
_NAME_CHARS = 80


# --------------------------------------------------------------------------- modes and owners


def _umask() -> int:
    # os.umask can only be read by setting it, for every thread at once; Linux shows it in /proc.
    try:
        with open("/proc/self/status", encoding="ascii", errors="replace") as handle:
            for line in handle:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode a new file gets from ``open``: ``0o666`` less the umask."""
    return 0o666 & ~_umask()


def dir_mode() -> int:
    """The mode a new folder gets from ``mkdir``: ``0o777`` less the umask."""
    return 0o777 & ~_umask()


def _start_time(pid: int) -> str | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux), ``None`` if it is gone or unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            text = handle.read().decode("ascii", "replace")
    except OSError:
        return None
    # field 22, counted after the command name, which is in parentheses and may hold spaces
    fields = text[text.rfind(")") + 2:].split()
    return fields[19] if len(fields) > 19 else None


def _owner_tag() -> str:
    pid = os.getpid()
    return f"{pid}-{_start_time(pid) or 0}"


def _alive(pid: int, start: str) -> bool:
    """Whether the writer ``pid`` that started at ``start`` still runs (a reused pid is not it)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # another user's process: alive
    now = _start_time(pid)
    return now is None or start == "0" or now == start


def _stem(name: str) -> str:
    return name[:_NAME_CHARS]


def remove_stale(target: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporaries that writers of ``target`` left when they were killed; return them.

    Only names of the form ``.NAME.<pid>-<start>.<random>.tmp`` (and the
    ``.old.tmp`` folders of a swap) are looked at, and only those whose
    writer is no longer running are removed.
    """
    t = Path(target)
    pattern = re.compile(rf"\.{re.escape(_stem(t.name))}\.(\d+)-(\d+)\.[^/]*\.tmp\Z")
    removed = []
    try:
        entries = list(os.scandir(t.parent))
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m is None or _alive(int(m.group(1)), m.group(2)):
            continue
        path = Path(entry.path)
        try:
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()
        except OSError:
            continue
        removed.append(path)
    return removed


# --------------------------------------------------------------------------- checks


def _nearest_existing(path: Path) -> Path:
    p = path
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def _probe(folder: Path, target: Path) -> None:
    """Create and remove a folder in ``folder``: the only sure test that outputs can be made there."""
    try:
        probe = tempfile.mkdtemp(prefix=f".{_stem(target.name)}.{_owner_tag()}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OutputError(f"{target}: cannot write in {folder}: {exc.strerror or exc}") from None
    os.rmdir(probe)


def check_output(path: str | os.PathLike[str], kind: str = "file", *, force: bool = False,
                 ours: Sequence[str] | None = None) -> Path:
    """Check, before any work, that ``path`` can be written as a ``kind`` (``"file"`` or ``"folder"``).

    Parameters
    ----------
    path : path-like
        The output.
    kind : {"file", "folder"}
        What will be written there.
    force : bool
        Allow replacing a regular file by a folder, and a folder that holds
        none of ``ours``.
    ours : sequence of str, optional
        File names that mark a folder as an earlier output of the same kind
        (``tsm.json`` for a build): a non-empty folder holding none of them is
        someone else's and is not replaced without ``force``.

    Returns
    -------
    Path

    Raises
    ------
    OutputError
        The message names the path and says what is wrong.
    """
    if kind not in ("file", "folder"):
        raise ValueError(f"kind must be 'file' or 'folder', not {kind!r}")
    p = Path(path)
    if str(p) in ("", ".") or p.name in ("", ".", ".."):
        raise OutputError(f"{path}: not a name an output can have")
    if "\x00" in str(p):
        raise OutputError(f"{path!r}: a path cannot hold a NUL byte")
    try:
        st = os.lstat(p)
    except (FileNotFoundError, NotADirectoryError):
        st = None  # the parent check below names what is wrong
    except OSError as exc:
        raise OutputError(f"{p}: cannot be written: {exc.strerror or exc}") from None
    if st is not None:
        mode = st.st_mode
        if stat.S_ISDIR(mode):
            if kind == "file":
                raise OutputError(f"{p}: is a folder, and a file is to be written there")
            if not force and ours is not None:
                try:
                    names = set(os.listdir(p))
                except OSError as exc:
                    raise OutputError(f"{p}: cannot read the folder: {exc.strerror or exc}") from None
                if names and not names & set(ours):
                    raise OutputError(f"{p}: the folder holds other files (none of {', '.join(ours)}): "
                                      "use --force to replace it")
        elif stat.S_ISREG(mode) or stat.S_ISLNK(mode):
            if kind == "folder" and not force:
                raise OutputError(f"{p}: a file is there and a folder is to be written (use --force to replace it)")
        else:
            what = "a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else "a device"
            raise OutputError(f"{p}: is {what}, not a place for a {kind}")
    parent = p.parent
    base = _nearest_existing(parent)
    if not base.is_dir():
        raise OutputError(f"{p}: {base} is not a folder")
    _probe(base, p)
    return p


def _make_parents(folder: Path, target: Path) -> list[Path]:
    """``mkdir -p folder``; return the folders it made, outermost first."""
    missing = []
    p = folder
    while not os.path.lexists(p) and p != p.parent:
        missing.append(p)
        p = p.parent
    made = []
    for d in reversed(missing):
        try:
            os.mkdir(d)
        except FileExistsError:
            continue
        except OSError as exc:
            _remove_parents(made)
            raise OutputError(f"{target}: cannot make folder {d}: {exc.strerror or exc}") from None
        made.append(d)
    return made


def _remove_parents(made: list[Path]) -> None:
    for d in reversed(made):
        try:
            os.rmdir(d)
        except OSError:
            break


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# --------------------------------------------------------------------------- files


@contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", encoding: str | None = "utf-8") -> Iterator[IO]:
    """Open a temporary file that replaces ``path`` when the block exits without error.

    ``mode`` is ``"w"`` (text) or ``"wb"`` (binary). On an exception the
    temporary file is removed, folders made for it too, and ``path`` is left
    as it was.

    Raises
    ------
    OutputError
        ``path`` is a folder, a device or a FIFO, or its folder cannot be made.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode must be 'w' or 'wb', not {mode!r}")
    target = Path(path)
    try:
        st = os.lstat(target)
    except OSError:
        st = None
    if st is not None and not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise OutputError(f"{target}: is {kind}, and a file is to be written there")
    made = _make_parents(target.parent, target)
    try:
        remove_stale(target)
        fd, tmp = tempfile.mkstemp(prefix=f".{_stem(target.name)}.{_owner_tag()}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        _remove_parents(made)
        raise OutputError(f"{target}: cannot write: {exc.strerror or exc}") from None
    try:
        os.fchmod(fd, file_mode())
        with os.fdopen(fd, mode, encoding=None if "b" in mode else encoding) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
        _fsync_dir(target.parent)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        _remove_parents(made)
        raise


def atomic_write(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Write ``data`` (text or bytes) to ``path`` atomically."""
    with atomic_open(path, "wb" if isinstance(data, bytes) else "w") as handle:
        handle.write(data)


# --------------------------------------------------------------------------- folders


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap paths ``a`` and ``b`` in one step (Linux ``renameat2``); False where that is not available."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError, ImportError):
        return False
    renameat2.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False  # a filesystem or kernel without the exchange
    raise OSError(err, os.strerror(err), str(b))


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except OSError:
            pass


@contextmanager
def atomic_dir(path: str | os.PathLike[str], *, force: bool = False,
               ours: Sequence[str] | None = None) -> Iterator[Path]:
    """Yield a fresh temporary folder that replaces ``path`` when the block succeeds.

    An earlier ``path`` stays untouched if the block raises or the process is
    killed; on success the folders are swapped and the old one removed.
    ``force`` and ``ours`` are those of :func:`check_output`, which runs
    first.

    Raises
    ------
    OutputError
        As :func:`check_output`.
    """
    target = Path(path)
    check_output(target, "folder", force=force, ours=ours)
    made = _make_parents(target.parent, target)
    tag = _owner_tag()
    try:
        remove_stale(target)
        tmp = Path(tempfile.mkdtemp(prefix=f".{_stem(target.name)}.{tag}.", suffix=".tmp", dir=target.parent))
    except OSError as exc:
        _remove_parents(made)
        raise OutputError(f"{target}: cannot write: {exc.strerror or exc}") from None
    try:
        os.chmod(tmp, dir_mode())
        yield tmp
        if os.path.lexists(target):
            if _exchange(tmp, target):
                _fsync_dir(target.parent)
                _remove(tmp)  # the old folder or file, now under the temporary name
                return
            old = target.with_name(f".{_stem(target.name)}.{tag}.old.tmp")
            os.replace(target, old)
            os.replace(tmp, target)
            _fsync_dir(target.parent)
            _remove(old)
        else:
            os.replace(tmp, target)
            _fsync_dir(target.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_parents(made)
        raise
