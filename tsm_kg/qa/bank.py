"""The phrase bank: questions about the demo house with their intent and slots, and its vectors for the fallback.

``tsm_kg/data/qa_bank.jsonl`` holds one example a line, ``{"q": question,
"intent": name, "slots": {slot: words}}``, across every intent, with typos,
politeness, fragments, purposes and things the map lacks. The tests ask each
one and check intent and slots; :mod:`tsm_kg.qa.fallback` classifies a
question the grammar does not take by its nearest examples.

For that the bank ships its vectors, ``tsm_kg/data/qa_bank_vectors.npz``:
each example's :func:`~tsm_kg.qa.fallback.skeleton` (names of the demo house
replaced by ``room`` and ``thing``) encoded by all-MiniLM-L6-v2, float16,
with the SHA-256 of the bank file they were made from. Nothing is trained or
encoded at run time; ``python -m tsm_kg.qa.bank`` writes the vectors again
after the bank changes, and a test fails while they are stale.
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from tsm_kg.errors import FormatError
from tsm_kg.resources import package_file

__all__ = ["BANK_FILE", "VECTORS_FILE", "Bank", "Example", "digest", "examples", "load", "write_vectors"]

BANK_FILE = "qa_bank.jsonl"
VECTORS_FILE = "qa_bank_vectors.npz"


@dataclass(frozen=True, slots=True)
class Example:
    """One line of the bank: a question, its intent and its slots as the words said."""

    question: str
    intent: str
    slots: dict[str, str]


@dataclass(frozen=True)
class Bank:
    """The bank's vectors: one unit vector (float32) per example, with its intent and skeleton."""

    vectors: Any
    intents: tuple[str, ...]
    skeletons: tuple[str, ...]
    digest: str


def digest(path: Path | None = None) -> str:
    """The SHA-256 of the bank file (what the shipped vectors were made from)."""
    p = path if path is not None else package_file(BANK_FILE)
    return hashlib.sha256(p.read_bytes()).hexdigest()


def load(path: Path | None = None) -> list[Example]:
    """The bank's examples, in file order; :class:`FormatError` naming the line of a bad one."""
    from tsm_kg.qa.parse import INTENTS

    p = path if path is not None else package_file(BANK_FILE)
    out: list[Example] = []
    for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            item = json.loads(line)
            example = Example(str(item["q"]), str(item["intent"]), {str(k): str(v) for k, v in item["slots"].items()})
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise FormatError(f"{p}:{n}: not a bank example ({exc})") from None
        if example.intent not in INTENTS:
            raise FormatError(f"{p}:{n}: unknown intent {example.intent!r}")
        out.append(example)
    return out


@cache
def examples() -> Bank | None:
    """The shipped vectors, loaded once; ``None`` where the file is missing."""
    import numpy as np

    path = package_file(VECTORS_FILE, must_exist=False)
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as data:
        return Bank(
            data["vectors"].astype(np.float32),
            tuple(str(x) for x in data["intents"]),
            tuple(str(x) for x in data["skeletons"]),
            str(data["digest"]),
        )


def skeletons(items: Sequence[Example]) -> list[str]:
    """The skeleton of each example, its names found as in the demo house."""
    from tsm_kg.io import tsmjson
    from tsm_kg.qa.fallback import Reader, skeleton
    from tsm_kg.qa.parse import normalise
    from tsm_kg.qa.resolve import ObjectIndex, Semantics
    from tsm_kg.topology.names import PlaceNames

    demo = tsmjson.read(package_file("demo_tsm.json"))
    names = PlaceNames(demo)
    semantics = Semantics()
    reader = Reader(names, ObjectIndex(demo, names, semantics), semantics)  # spans only: no bank needed
    out = []
    for e in items:
        text = reader.correct(normalise(e.question))
        out.append(skeleton(text, reader.spans(text)))
    return out


def write_vectors(path: Path | None = None) -> Path:
    """Encode the bank's skeletons and write them with the bank's digest (float16)."""
    import numpy as np

    from tsm_kg import textmodel

    items = load()
    shapes = skeletons(items)
    vectors = textmodel.encoder().encode(shapes).astype(np.float16)
    target = path if path is not None else package_file(VECTORS_FILE, must_exist=False)
    tmp = target.with_name(f".{target.name}.tmp.npz")
    np.savez_compressed(tmp, vectors=vectors, intents=np.array([e.intent for e in items]),
                        skeletons=np.array(shapes), digest=np.array(digest()))
    tmp.replace(target)
    examples.cache_clear()
    return target


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tsm_kg.qa.bank``: write the bank's vectors again and print how many."""
    path = write_vectors()
    print(f"wrote {path}: {len(load())} examples")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
