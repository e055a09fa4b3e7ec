"""Run the hostile corpus (``corpus/cases.json``) through the real command lines under an address-space limit.

A case holds when the process exits 2, prints nothing on stdout and exactly one stderr line
``<prog>: error: ...`` holding the case's message, with no traceback, no warning and no "out of memory",
leaves nothing in its output folder, and stays under the limit. Placeholders in a case's arguments:
``{corpus}`` (this folder's ``corpus/``), ``{out}`` (an output folder that must stay absent or empty) and
``{tmp}`` (a scratch folder; ``"setup": "fifo"`` makes ``{tmp}/fifo.json`` a FIFO there, ``"setup": "outdir"``
makes ``{out}`` an empty folder).
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CORPUS = Path(__file__).resolve().parent / "corpus"
BIN = Path(sys.executable).parent
#: ``ulimit -v`` of every command: 2 GB.
LIMIT_BYTES = 2 << 30
TIMEOUT_S = 120.0
GNU_TIME = "/usr/bin/time"


@dataclass
class Result:
    ok: bool
    why: str
    returncode: int
    peak_mb: float
    stderr: str


def load_cases() -> list[dict[str, Any]]:
    return json.loads((CORPUS / "cases.json").read_text(encoding="utf-8"))


def _limit(limit: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return apply


def run_cli_case(case: dict[str, Any], tmp: Path, *, limit_bytes: int = LIMIT_BYTES) -> Result:
    """Run one case in scratch folder ``tmp``; see the module docstring for the rule."""
    out = tmp / "out"
    scratch = tmp / "scratch"
    scratch.mkdir()
    if case.get("setup") == "fifo":
        os.mkfifo(scratch / "fifo.json")
    if case.get("setup") == "outdir":
        out.mkdir()
    args = [a.format(corpus=CORPUS, out=out, tmp=scratch) for a in case["args"]]
    prog = case.get("cmd", "tsm-kg")
    stdout_path, stderr_path, rss_path = tmp / "stdout", tmp / "stderr", tmp / "rss"
    env = dict(os.environ, TSM_KG_EMBEDDINGS="0", PYTHONWARNINGS="default")
    command = [str(BIN / prog), *args]
    # The rusage of a child counts the pages it shared with this (large) process before exec; GNU time,
    # a small process, forks the command itself and reports the command's own peak.
    if Path(GNU_TIME).exists():
        command = [GNU_TIME, "-q", "-f", "%M", "-o", str(rss_path), *command]
    with open(stdout_path, "wb") as so, open(stderr_path, "wb") as se:
        proc = subprocess.Popen(command, stdout=so, stderr=se, stdin=subprocess.DEVNULL,
                                preexec_fn=_limit(limit_bytes), env=env, cwd=tmp)
    deadline = time.monotonic() + TIMEOUT_S
    status, usage = 0, None
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            os.kill(proc.pid, signal.SIGKILL)
            _, status, usage = os.wait4(proc.pid, 0)
            break
        time.sleep(0.02)
    proc.returncode = os.waitstatus_to_exitcode(status)
    peak_mb = usage.ru_maxrss / 1024.0 if usage is not None else 0.0  # an upper bound (see above)
    try:
        peak_mb = int(rss_path.read_text().split()[-1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    stdout = stdout_path.read_text(errors="replace")
    stderr = stderr_path.read_text(errors="replace")

    def result(why: str = "") -> Result:
        return Result(not why, why, proc.returncode, peak_mb, stderr)

    if time.monotonic() > deadline:
        return result(f"still running after {TIMEOUT_S:.0f} s (blocked?)")
    if proc.returncode != 2:
        return result(f"exit status {proc.returncode}, stderr {stderr[-300:]!r}")
    if stdout:
        return result(f"stdout not empty: {stdout[:200]!r}")
    lines = stderr.splitlines()
    if len(lines) != 1 or not stderr.endswith("\n"):
        return result(f"{len(lines)} stderr lines: {stderr[-500:]!r}")
    line = lines[0]
    if not line.startswith(f"{prog}: error: "):
        return result(f"not '{prog}: error: ...': {line[:200]!r}")
    for bad in ("Traceback", "Warning", "out of memory"):
        if bad in line:
            return result(f"{bad!r} in {line[:200]!r}")
    if case["message"] not in line:
        return result(f"message {case['message']!r} not in {line[:300]!r}")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        return result(f"wrote {sorted(p.name for p in out.iterdir()) if out.is_dir() else out}")
    leftovers = sorted(p.name for p in tmp.iterdir() if p.name not in ("out", "scratch", "stdout", "stderr", "rss"))
    if leftovers:
        return result(f"left {leftovers} beside the output")
    if peak_mb * (1 << 20) > limit_bytes:
        return result(f"peak {peak_mb:.0f} MB over the limit")
    return result()
