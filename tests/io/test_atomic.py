"""io/atomic: whole files and folders or nothing, stale temporaries of dead writers, umask modes, output checks."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tsm_kg.errors import OutputError
from tsm_kg.io import atomic


def _entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


# --------------------------------------------------------------------------- files


def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "a.json"
    atomic.atomic_write(target, "one")
    atomic.atomic_write(target, b"two")
    assert target.read_text() == "two"
    assert _entries(tmp_path) == ["a.json"]


def test_failed_write_keeps_the_old_file_and_removes_made_folders(tmp_path: Path) -> None:
    target = tmp_path / "a.json"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic.atomic_open(target) as handle:
            handle.write("half")
            raise RuntimeError("stop")
    assert target.read_text() == "old"
    deep = tmp_path / "x" / "y" / "b.json"
    with pytest.raises(RuntimeError):
        with atomic.atomic_open(deep):
            raise RuntimeError("stop")
    assert _entries(tmp_path) == ["a.json"]


def test_modes_follow_the_umask(tmp_path: Path, umask_027) -> None:
    atomic.atomic_write(tmp_path / "f.txt", "x")
    with atomic.atomic_dir(tmp_path / "d") as tmp:
        (tmp / "inner.txt").write_text("y")
        (tmp / "sub").mkdir()
    assert oct((tmp_path / "f.txt").stat().st_mode & 0o777) == "0o640"
    assert oct((tmp_path / "d").stat().st_mode & 0o777) == "0o750"
    assert oct((tmp_path / "d" / "inner.txt").stat().st_mode & 0o777) == "0o640"
    assert oct((tmp_path / "d" / "sub").stat().st_mode & 0o777) == "0o750"
    assert (atomic.file_mode(), atomic.dir_mode()) == (0o640, 0o750)


def test_a_file_cannot_replace_a_folder_or_a_device(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(OutputError, match=r"/d: is a folder, and a file is to be written there"):
        atomic.atomic_write(tmp_path / "d", "x")
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(OutputError, match=r"/fifo: is not a regular file, and a file is to be written there"):
        atomic.atomic_write(tmp_path / "fifo", "x")


# --------------------------------------------------------------------------- folders


def test_atomic_dir_swaps_whole_folders(tmp_path: Path) -> None:
    target = tmp_path / "out"
    with atomic.atomic_dir(target) as tmp:
        (tmp / "tsm.json").write_text("1")
        (tmp / "old_only.txt").write_text("gone later")
    with atomic.atomic_dir(target) as tmp:
        (tmp / "tsm.json").write_text("2")
    assert _entries(target) == ["tsm.json"] and (target / "tsm.json").read_text() == "2"
    assert _entries(tmp_path) == ["out"]


def test_atomic_dir_failure_keeps_the_old_folder(tmp_path: Path) -> None:
    target = tmp_path / "out"
    target.mkdir()
    (target / "tsm.json").write_text("old")
    with pytest.raises(KeyError):
        with atomic.atomic_dir(target) as tmp:
            (tmp / "tsm.json").write_text("new")
            raise KeyError("boom")
    assert (target / "tsm.json").read_text() == "old"
    assert _entries(tmp_path) == ["out"]


def test_the_two_rename_fallback_gives_the_same_result(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)  # a filesystem without RENAME_EXCHANGE
    target = tmp_path / "out"
    for text in ("1", "2"):
        with atomic.atomic_dir(target) as tmp:
            (tmp / "tsm.json").write_text(text)
    assert (target / "tsm.json").read_text() == "2"
    assert _entries(tmp_path) == ["out"]


def test_exchange_swaps_two_folders(tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "x").write_text("")
    if not atomic._exchange(tmp_path / "a", tmp_path / "b"):
        pytest.skip("this filesystem has no renameat2 RENAME_EXCHANGE")
    assert (_entries(tmp_path / "a"), _entries(tmp_path / "b")) == ([], ["x"])


# --------------------------------------------------------------------------- stale temporaries


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_stale_temporaries_of_dead_writers_are_removed_live_ones_kept(tmp_path: Path) -> None:
    dead = _dead_pid()
    stale_dir = tmp_path / f".out.{dead}-12345.abcd.tmp"
    stale_dir.mkdir()
    (stale_dir / "tsm.json").write_text("half")
    stale_old = tmp_path / f".out.{dead}-12345.old.tmp"
    stale_old.mkdir()
    live = tmp_path / f".out.{atomic._owner_tag()}.efgh.tmp"
    live.mkdir()
    other = tmp_path / f".other.{dead}-1.x.tmp"  # another target's: not ours to touch
    other.mkdir()
    legacy = tmp_path / ".out.k2j3h4g5.tmp"  # no writer recorded: left alone
    legacy.mkdir()
    with atomic.atomic_dir(tmp_path / "out") as tmp:
        (tmp / "tsm.json").write_text("{}")
    assert _entries(tmp_path) == sorted([live.name, other.name, legacy.name, "out"])


def test_a_reused_pid_is_not_the_writer(tmp_path: Path) -> None:
    # our own pid with another start time: a process that reused the pid, so the writer is gone
    stale = tmp_path / f".a.json.{os.getpid()}-1.x.tmp"
    stale.write_text("half")
    atomic.atomic_write(tmp_path / "a.json", "x")
    assert _entries(tmp_path) == ["a.json"]


def test_kill_9_inside_atomic_dir_leaves_the_old_folder_and_the_next_write_cleans_up(tmp_path: Path) -> None:
    target = tmp_path / "out"
    with atomic.atomic_dir(target) as tmp:
        (tmp / "tsm.json").write_text("old")
    script = textwrap.dedent(f"""
        import sys, time
        from tsm_kg.io.atomic import atomic_dir
        with atomic_dir({str(target)!r}) as tmp:
            (tmp / "tsm.json").write_text("new, half written")
            print("inside", flush=True)
            time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "inside\n"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    left = [n for n in _entries(tmp_path) if n != "out"]
    assert len(left) == 1 and left[0].startswith(f".out.{proc.pid}-") and left[0].endswith(".tmp")
    assert (target / "tsm.json").read_text() == "old"
    with atomic.atomic_dir(target) as tmp:
        (tmp / "tsm.json").write_text("next")
    assert _entries(tmp_path) == ["out"] and (target / "tsm.json").read_text() == "next"


# --------------------------------------------------------------------------- output checks


def test_check_output_accepts_new_and_replaceable_paths(tmp_path: Path) -> None:
    assert atomic.check_output(tmp_path / "new" / "deeper" / "tsm.json") == tmp_path / "new" / "deeper" / "tsm.json"
    assert not (tmp_path / "new").exists()  # checking writes nothing
    (tmp_path / "tsm.json").write_text("{}")
    atomic.check_output(tmp_path / "tsm.json", "file")
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "tsm.json").write_text("{}")
    atomic.check_output(tmp_path / "build", "folder", ours=("tsm.json",))
    (tmp_path / "empty").mkdir()
    atomic.check_output(tmp_path / "empty", "folder", ours=("tsm.json",))
    assert _entries(tmp_path) == ["build", "empty", "tsm.json"]


def test_check_output_refusals(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("years of work")
    cases = [
        ((tmp_path / "file", "folder"), {}, r"/file: a file is there and a folder is to be written \(use --force"),
        ((tmp_path / "mine", "folder"), {"ours": ("tsm.json",)},
         r"/mine: the folder holds other files \(none of tsm.json\): use --force to replace it"),
        ((tmp_path / "mine", "file"), {}, r"/mine: is a folder, and a file is to be written there"),
        ((tmp_path / "file" / "x.json", "file"), {}, r"x.json: .*/file is not a folder"),
        (("/dev/null", "file"), {}, r"/dev/null: is a device, not a place for a file"),
        (("/proc/x", "folder"), {}, r"/proc/x: cannot write in /proc: "),
        ((tmp_path / "..", "file"), {}, r"not a name an output can have"),
    ]
    for args, kwargs, message in cases:
        with pytest.raises(OutputError, match=message):
            atomic.check_output(*args, **kwargs)
    # force lifts the two "replace" refusals, never the impossible ones
    atomic.check_output(tmp_path / "file", "folder", force=True)
    atomic.check_output(tmp_path / "mine", "folder", force=True, ours=("tsm.json",))
    with pytest.raises(OutputError, match="is a device"):
        atomic.check_output("/dev/null", "folder", force=True)
    assert _entries(tmp_path) == ["file", "mine"]


def test_atomic_dir_with_force_replaces_a_file(tmp_path: Path) -> None:
    (tmp_path / "out").write_text("a file")
    with pytest.raises(OutputError):
        with atomic.atomic_dir(tmp_path / "out"):
            pass
    with atomic.atomic_dir(tmp_path / "out", force=True) as tmp:
        (tmp / "tsm.json").write_text("{}")
    assert _entries(tmp_path / "out") == ["tsm.json"]
    assert _entries(tmp_path) == ["out"]
