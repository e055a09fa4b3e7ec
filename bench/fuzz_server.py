"""The long run of the endpoint's request fuzzing: many hostile requests, then how many held.

Run: ``.venv/bin/python bench/fuzz_server.py [--cases 3000] [--seed 0]``.

The cases come from the strategies of ``tests/fuzz/test_server_requests.py``
(the short run of ``make test``); each is sent over a raw socket to one
running endpoint, and holds when the answer is zero or more well-formed
HTTP/1.1 answers, none of them a 500, and the server's log stays free of
errors and tracebacks. Failing cases are shown (the first five) and the
run goes on. At the end the server must still answer a query.
"""

from __future__ import annotations

import argparse
import os
import importlib.util
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def load_harness():
    spec = importlib.util.spec_from_file_location("server_fuzz", ROOT / "tests" / "fuzz" / "test_server_requests.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    from hypothesis import HealthCheck, given, seed, settings

    fz = load_harness()
    harness = fz.Harness()
    failures: list[tuple[bytes, str]] = []
    statuses: dict[int, int] = {}

    @seed(args.seed)
    @settings(max_examples=args.cases, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(raw=fz.hostile_requests())
    def run(raw: bytes) -> None:
        before = len(harness.records)
        try:
            for status in fz.exercise(harness, raw):
                statuses[status] = statuses.get(status, 0) + 1
        except AssertionError as exc:
            failures.append((raw, str(exc)[:200]))
            del harness.records[before:]  # judge the next case on its own

    started = time.monotonic()
    try:
        run()
        up = fz.answers_in(harness.exchange(b"GET /sparql?query=ASK%7B%7D&format=csv HTTP/1.1\r\nHost: x\r\n\r\n")) == [200]
    finally:
        harness.close()
    print(f"server fuzz: {harness.tried} cases tried, {harness.tried - len(failures)} held, {len(failures)} broke "
          f"a promise, in {time.monotonic() - started:.0f} s; server up after: {'yes' if up else 'NO'}")
    print("answers by status: " + ", ".join(f"{k}: {v}" for k, v in sorted(statuses.items())))
    for raw, why in failures[:5]:
        print(f"  {raw[:int(os.environ.get('FUZZ_SHOW', '120'))]!r}\n    {why}")
    return 0 if not failures and up else 1


if __name__ == "__main__":
    raise SystemExit(main())
