"""The relation prior of SDR (paper III-C-3, eqs. 18-19): a dictionary counted offline, read online.

The paper's SDR keeps a relation only when "a relation dictionary, which is
extracted from the statistical information of the visual genome dataset"
gives it a probability of at least the threshold. This module holds that
dictionary and everything offline about it: the record types
(:class:`RelationPrior`, :class:`PredicateStats`), its JSON file
(:func:`load_prior`, :func:`save_prior`, the shipped :func:`default_prior`),
and counting one from a Visual Genome folder (:func:`build_prior_from_vg`,
through the package's one Visual Genome reader,
:func:`tsm_kg.sgg.data.read_relationships`). Filtering a frame's relations
with it is :func:`tsm_kg.perception.sdr.prior_filter`.

Pixel distance. The paper stores the pixel distance ``d_pixel`` of a pair
as a Gaussian but does not say how it is measured. Here ``d_pixel`` is the
distance between the two box centres divided by the diagonal of the boxes'
union (:func:`pixel_distance`): a number in [0, 1) that does not change
when an image is resized, so a prior counted on Visual Genome's ~500-pixel
photos applies to ScanNet's 1296x968 frames.
"""

from __future__ import annotations

import json
import math
import os
from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import FormatError
from tsm_kg.resources import package_file

__all__ = [
    "DEFAULT_PRIOR_PATH",
    "PredicateStats",
    "RelationPrior",
    "pixel_distance",
    "gaussian",
    "normalize_label",
    "normalize_predicate",
    "load_prior",
    "save_prior",
    "default_prior",
    "build_prior_from_vg",
]

#: The prior shipped with the package (see ``docs/perception-graphs.md``).
DEFAULT_PRIOR_PATH = package_file("relation_prior.json", must_exist=False)

PRIOR_FORMAT = "tsm-kg-relation-prior"


def normalize_label(name: str) -> str:
    """Lower-case a class name and collapse its white space: ``" Coffee  Table"`` -> ``"coffee table"``."""
    return " ".join(str(name).lower().replace("_", " ").split())


def normalize_predicate(name: str) -> str:
    """Lower-case a predicate and join its words with ``_``: ``"Next to"`` -> ``"next_to"``."""
    return "_".join(str(name).lower().replace("_", " ").split())


def pixel_distance(box_a: tuple[float, ...], box_b: tuple[float, ...]) -> float:
    """``d_pixel`` of two boxes: centre distance over the diagonal of their union box, in [0, 1).

    >>> pixel_distance((0, 0, 2, 2), (2, 0, 4, 2))  # side by side: 2 / sqrt(4**2 + 2**2)
    0.4472135954999579
    """
    ax, ay = (box_a[0] + box_a[2]) / 2, (box_a[1] + box_a[3]) / 2
    bx, by = (box_b[0] + box_b[2]) / 2, (box_b[1] + box_b[3]) / 2
    w = max(box_a[2], box_b[2]) - min(box_a[0], box_b[0])
    h = max(box_a[3], box_b[3]) - min(box_a[1], box_b[1])
    diag = math.hypot(w, h)
    return math.hypot(ax - bx, ay - by) / diag if diag > 0 else 0.0


def gaussian(k: float, mu: float, sigma: float) -> float:
    """The normal density ``phi_{mu, sigma^2}(k)`` of eq. 19.

    >>> round(gaussian(0.0, 0.0, 1.0), 6)
    0.398942
    """
    return math.exp(-0.5 * ((k - mu) / sigma) ** 2) / math.sqrt(2 * math.pi * sigma**2)


@dataclass(frozen=True, slots=True)
class PredicateStats:
    """What the prior knows of one predicate of one class pair.

    ``p`` is ``Pr_dict(r)``, the share of the pair's relations that use this
    predicate; ``mu`` and ``sigma`` describe its ``d_pixel`` as a Gaussian;
    ``count`` is the number of relations behind the figures.
    """

    p: float
    mu: float
    sigma: float
    count: int = 0


@dataclass(frozen=True)
class RelationPrior:
    """The relation dictionary of SDR: class pair -> predicate -> :class:`PredicateStats`.

    Keys are ``(subject, object)`` class names after :func:`normalize_label`;
    predicates are normalised with :func:`normalize_predicate`.
    """

    pairs: Mapping[tuple[str, str], Mapping[str, PredicateStats]] = field(default_factory=dict)
    source: str = ""

    def stats(self, subject: str, predicate: str, obj: str) -> PredicateStats | None:
        """The statistics of ``subject predicate object``, or None when the pair or predicate is unknown."""
        by_predicate = self.pairs.get((normalize_label(subject), normalize_label(obj)))
        if by_predicate is None:
            return None
        return by_predicate.get(normalize_predicate(predicate))

    def knows_pair(self, subject: str, obj: str) -> bool:
        """Whether the prior has any relation of this class pair."""
        return (normalize_label(subject), normalize_label(obj)) in self.pairs

    def probability(self, subject: str, predicate: str, obj: str, d_pixel: float) -> float | None:
        """``Pr(r | d_pixel)`` of eq. 18, or None when the prior does not know the pair.

        ``Pr(r | d) = Pr_dict(r | d) * phi(d) / phi(mu)`` with the Gaussian
        ``phi`` of eq. 19; the ratio is 1 at ``d = mu`` and falls off as
        ``exp(-((d - mu) / sigma)**2 / 2)``. A known pair with a predicate the
        prior never saw gets 0.

        >>> prior = RelationPrior({("cup", "table"): {"on": PredicateStats(0.8, 0.3, 0.1)}})
        >>> round(prior.probability("cup", "on", "table", 0.4), 6)  # 0.8 * exp(-0.5)
        0.485225
        """
        if not self.knows_pair(subject, obj):
            return None
        st = self.stats(subject, predicate, obj)
        if st is None:
            return 0.0
        return st.p * gaussian(d_pixel, st.mu, st.sigma) / gaussian(st.mu, st.mu, st.sigma)

    def __len__(self) -> int:
        return len(self.pairs)


def save_prior(prior: RelationPrior, path: str | os.PathLike[str]) -> None:
    """Write ``prior`` as JSON (atomically); see :func:`load_prior` for the layout."""
    from tsm_kg.io.atomic import atomic_write

    pairs = []
    for (subject, obj), by_predicate in sorted(prior.pairs.items()):
        pairs.append(
            {
                "subject": subject,
                "object": obj,
                "predicates": {
                    p: {"p": round(s.p, 6), "mu": round(s.mu, 6), "sigma": round(s.sigma, 6), "count": s.count}
                    for p, s in sorted(by_predicate.items())
                },
            }
        )
    head = {"format": PRIOR_FORMAT, "version": 1, "distance": "centre distance / union-box diagonal",
            "source": prior.source}  # fmt: skip
    # One pair a line: readable, and diffs of a re-counted prior stay small.
    lines = ",\n  ".join(json.dumps(p, separators=(", ", ": ")) for p in pairs)
    text = json.dumps(head, indent=1)[:-2] + ',\n "pairs": [\n  ' + lines + "\n ]\n}\n"
    atomic_write(path, text)


def load_prior(path: str | os.PathLike[str]) -> RelationPrior:
    """Read a prior JSON file.

    The layout::

        {"format": "tsm-kg-relation-prior", "version": 1, "source": "...",
         "pairs": [{"subject": "cup", "object": "table",
                    "predicates": {"on": {"p": 0.8, "mu": 0.3, "sigma": 0.1, "count": 12}}}]}

    Raises
    ------
    FormatError
        If the file is missing, is not JSON, or a field is missing or invalid
        (the message names the file and the field).
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FormatError(f"relation prior {path} does not exist") from None
    except (OSError, ValueError) as exc:
        raise FormatError(f"relation prior {path} is not readable JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != PRIOR_FORMAT:
        raise FormatError(f"relation prior {path}: 'format' must be {PRIOR_FORMAT!r}")
    pairs: dict[tuple[str, str], dict[str, PredicateStats]] = {}
    entries = doc.get("pairs")
    if not isinstance(entries, list):
        raise FormatError(f"relation prior {path}: 'pairs' must be a list")
    for n, entry in enumerate(entries):
        where = f"relation prior {path}: pairs[{n}]"
        try:
            key = (normalize_label(entry["subject"]), normalize_label(entry["object"]))
            by_predicate = {}
            for predicate, st in entry["predicates"].items():
                s = PredicateStats(float(st["p"]), float(st["mu"]), float(st["sigma"]), int(st.get("count", 0)))
                if not (0.0 <= s.p <= 1.0) or not s.sigma > 0 or not math.isfinite(s.mu):
                    raise FormatError(
                        f"{where} predicate {predicate!r} needs 0 <= p <= 1, sigma > 0 and a finite mu, got {st}"
                    )
                by_predicate[normalize_predicate(predicate)] = s
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise FormatError(f"{where} is missing or has an invalid field ({exc!r})") from None
        pairs[key] = by_predicate
    return RelationPrior(pairs, str(doc.get("source", "")))


_DEFAULT: RelationPrior | None = None


def default_prior() -> RelationPrior:
    """The prior shipped with the package (read once)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_prior(DEFAULT_PRIOR_PATH)
    return _DEFAULT


def _vg_box(end: Mapping[str, Any]) -> tuple[float, float, float, float]:
    x, y, w, h = (float(end[k]) for k in ("x", "y", "w", "h"))
    return (x, y, x + max(w, 1.0), y + max(h, 1.0))


def build_prior_from_vg(
    directory: str | os.PathLike[str],
    *,
    min_count: int = 1,
    sigma_min: float = 0.05,
    classes: Iterable[str] | None = None,
) -> RelationPrior:
    """Count a relation prior from a Visual Genome folder.

    Reads ``relationships.json`` through :func:`tsm_kg.sgg.data.read_relationships`
    (ends named by the first of ``names``, else ``name``; an end given only
    by its ``object_id`` is resolved from another relationship or from
    ``objects.json``).

    For every class pair, ``p`` of a predicate is its share of the pair's
    relations, and ``mu``/``sigma`` are the mean and standard deviation of
    their :func:`pixel_distance` (``sigma`` at least ``sigma_min``, so a
    predicate seen once is not a spike). Pairs with fewer than ``min_count``
    relations are left out; ``classes`` keeps only pairs of these classes.

    Raises
    ------
    FormatError
        If ``relationships.json`` is missing or malformed.
    """
    from tsm_kg.sgg.data import object_name, read_relationships

    directory = Path(directory)
    keep = None if classes is None else {normalize_label(c) for c in classes}
    samples: dict[tuple[str, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for rel in read_relationships(directory):
        predicate = normalize_predicate(rel.predicate)
        s_name, o_name = normalize_label(object_name(rel.subject)), normalize_label(object_name(rel.object))
        if not predicate or (keep is not None and (s_name not in keep or o_name not in keep)):
            continue
        samples[(s_name, o_name)][predicate].append(pixel_distance(_vg_box(rel.subject), _vg_box(rel.object)))
    pairs: dict[tuple[str, str], dict[str, PredicateStats]] = {}
    total = 0
    for key, by_predicate in samples.items():
        n_pair = sum(len(v) for v in by_predicate.values())
        if n_pair < min_count:
            continue
        total += n_pair
        pairs[key] = {
            p: PredicateStats(len(d) / n_pair, float(np.mean(d)), max(float(np.std(d)), sigma_min), len(d))
            for p, d in by_predicate.items()
        }
    return RelationPrior(pairs, f"Visual Genome folder {directory.name}: {total} relationships")
