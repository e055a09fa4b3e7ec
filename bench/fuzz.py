"""The long fuzz run: every reader's hostile strategies many times, then the hostile corpus through the real CLIs.

Usage::

    .venv/bin/python bench/fuzz.py [--examples N] [--seed S] [--readers map,tsmjson,...] [--no-cli] [--limit-gb G]

Part 1 runs ``tests/fuzz/hostile.py``'s strategies in this process (N cases a reader, random unless --seed) and
prints, per reader, cases tried / held and the first broken cases. Part 2 runs every case of
``tests/fuzz/corpus/cases.json`` as a real ``tsm-kg`` / ``tsm-ask`` process under ``ulimit -v`` (default 2 GB)
and prints, per case, the exit status, the peak resident memory and whether the one-line rule held. The
exit status is 1 if any case broke.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
FUZZ = HERE.parent / "tests" / "fuzz"


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def fuzz_readers(hostile, readers: list[str], examples: int, seed: int | None) -> tuple[int, int]:
    from hypothesis import HealthCheck, Phase, given, seed as hseed, settings

    total_tried = total_held = 0
    print(f"{'reader':<10} {'tried':>7} {'held':>7}  seconds")
    for reader in readers:
        tried: list[int] = [0]
        broken: list[str] = []

        @settings(max_examples=examples, deadline=None, database=None, derandomize=False,
                  phases=(Phase.generate,),
                  suppress_health_check=list(HealthCheck))
        @given(files=hostile.READERS[reader][0]())
        def run(files):
            tried[0] += 1
            ok, detail = hostile.run_case(reader, files)
            if not ok:
                broken.append(f"{sorted(files)}: {detail.splitlines()[0][:200]}")

        if seed is not None:
            run = hseed(seed)(run)
        start = time.perf_counter()
        run()
        held = tried[0] - len(broken)
        print(f"{reader:<10} {tried[0]:>7} {held:>7}  {time.perf_counter() - start:7.1f}")
        for line in broken[:5]:
            print(f"    broke: {line}")
        total_tried += tried[0]
        total_held += held
    print(f"{'all':<10} {total_tried:>7} {total_held:>7}")
    return total_tried, total_held


def fuzz_cli(corpus, limit_gb: float) -> tuple[int, int]:
    import tempfile

    cases = corpus.load_cases()
    held = 0
    print(f"\n{'case':<28} {'exit':>4} {'peak MB':>8}  result")
    for case in cases:
        with tempfile.TemporaryDirectory(prefix="tsm-corpus-") as tmp:
            result = corpus.run_cli_case(case, Path(tmp), limit_bytes=int(limit_gb * (1 << 30)))
        held += result.ok
        print(f"{case['name']:<28} {result.returncode:>4} {result.peak_mb:>8.0f}  {'held' if result.ok else 'BROKE: ' + result.why}")
    print(f"{'all':<28} cases {len(cases)}, held {held}")
    return len(cases), held


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=500, help="cases a reader (default 500)")
    parser.add_argument("--seed", type=int, default=None, help="hypothesis seed (default: random)")
    parser.add_argument("--readers", default=None, help="comma-separated readers (default: all)")
    parser.add_argument("--no-cli", action="store_true", help="skip the corpus through the real CLIs")
    parser.add_argument("--limit-gb", type=float, default=2.0, help="ulimit -v of each CLI process (default 2)")
    args = parser.parse_args()
    hostile = _load("tsm_fuzz_hostile", FUZZ / "hostile.py")
    readers = args.readers.split(",") if args.readers else sorted(hostile.READERS)
    tried, held = fuzz_readers(hostile, readers, args.examples, args.seed)
    broke = tried - held
    if not args.no_cli:
        corpus = _load("tsm_fuzz_corpus", FUZZ / "cli_corpus.py")
        cases, ok = fuzz_cli(corpus, args.limit_gb)
        broke += cases - ok
    return 1 if broke else 0


if __name__ == "__main__":
    sys.exit(main())
