"""Kills: a build's workers and resource tracker die with it; a killed sim leaves no half-written house."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent


def _children(pid: int) -> list[int]:
    kids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                stat = handle.read()
        except OSError:
            continue
        if int(stat[stat.rfind(")") + 2:].split()[1]) == pid:
            kids.append(int(entry))
    return kids


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as handle:
            stat = handle.read()
    except OSError:
        return False
    return stat[stat.rfind(")") + 2:].split()[0] != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_build_leaves_no_worker_or_tracker(small_inputs: Path, tmp_path: Path, sig: signal.Signals) -> None:
    out = tmp_path / "out"
    proc = subprocess.Popen([str(BIN / "tsm-kg"), "build", str(small_inputs / "rooms.yaml"), "-o", str(out),
                             "--jobs", "2", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    kids: list[int] = []
    while time.monotonic() < deadline and proc.poll() is None:
        kids = _children(proc.pid)
        if len(kids) >= 2:  # the resource tracker and the first worker
            break
        time.sleep(0.1)
    assert len(kids) >= 2, "the build started no worker"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGTERM:
        assert (proc.returncode, err) == (143, "tsm-kg: terminated\n")
    else:
        assert proc.returncode == -signal.SIGKILL and "Warning" not in err
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_running(k) for k in kids):
        time.sleep(0.1)
    assert [k for k in kids if _running(k)] == []
    assert not out.exists()


def test_kill_9_during_sim_leaves_no_house_folder_and_the_next_sim_cleans_up(tmp_path: Path) -> None:
    out = tmp_path / "house"
    script = textwrap.dedent(f"""
        import time
        from tsm_kg.sim import write
        from tsm_kg.sim.layouts import LAYOUTS

        real = write.atomic_write
        def slow(path, data):
            real(path, data)
            print("wrote", path.name, flush=True)
            time.sleep(60)
        write.atomic_write = slow  # truth.json is the last file: stop right after it
        write.write_house_dir(LAYOUTS["demo"](), {str(out)!r})
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "wrote truth.json\n"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    names = [p.name for p in tmp_path.iterdir()]
    assert len(names) == 1 and names[0].startswith(f".house.{proc.pid}-") and not out.exists()
    done = subprocess.run([str(BIN / "tsm-kg"), "sim", str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stderr == ""
    assert [p.name for p in tmp_path.iterdir()] == ["house"]
