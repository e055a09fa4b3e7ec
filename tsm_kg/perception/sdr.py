"""Spurious Detection Rejection (SDR, paper III-C-3).

SDR cleans the detector's output at three places:

1. *region proposals*: non-maximum suppression (:func:`tsm_kg.boxes.nms`) deletes boxes
   that repeat a better-scored box;
2. *object recognition*: detections below the object threshold and
   detections of ignored classes (floor, wall, ceiling and the paper's road,
   sky, building, people and animals: :data:`DEFAULT_IGNORE`) are deleted
   (:func:`filter_detections`, which also counts every rejection by reason);
3. *relation extraction*: within one keyframe group every object pair keeps
   its most frequent relation, all of them on a tie (:func:`vote_relations`),
   and a relation survives only if the relation prior gives it a probability
   of at least the threshold (0.5 in the paper), eqs. 18-19
   (:class:`RelationPrior`).

The prior is a JSON file (:func:`load_prior`, :func:`save_prior`); the
package ships a default for common indoor classes (:func:`default_prior`)
and :func:`build_prior_from_vg` counts one from Visual Genome's
``relationships.json`` (+ ``objects.json``).

Pixel distance. The paper stores the pixel distance ``d_pixel`` of a pair
as a Gaussian but does not say how it is measured. Here ``d_pixel`` is the
distance between the two box centres divided by the diagonal of the boxes'
union (:func:`pixel_distance`): a number in [0, 1) that does not change
when an image is resized, so a prior counted on Visual Genome's ~500-pixel
photos applies to ScanNet's 1296x968 frames.

Examples
--------
>>> vote_relations([("a", "on", "b", 1.0), ("a", "on", "b", 1.0), ("a", "near", "b", 1.0)])
[('a', 'on', 'b', 1.0)]
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.boxes import nms
from tsm_kg.errors import FormatError
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.resources import package_file

__all__ = [
    "DEFAULT_IGNORE",
    "DEFAULT_PRIOR_PATH",
    "PredicateStats",
    "RelationPrior",
    "filter_detections",
    "vote_relations",
    "prior_filter",
    "pixel_distance",
    "gaussian",
    "normalize_label",
    "normalize_predicate",
    "load_prior",
    "save_prior",
    "default_prior",
    "build_prior_from_vg",
]

#: Classes SDR deletes by default: the structure of a room (floor, wall,
#: ceiling), the paper's outdoor classes (road, sky, building) and moving
#: things (people and animals), under the names Visual Genome and ScanNet use.
DEFAULT_IGNORE: frozenset[str] = frozenset(
    {
        # room structure (ScanNet names them; they are not objects of a scene graph)
        "floor", "wall", "ceiling", "floor mat",
        # outdoor classes of the paper
        "road", "sky", "building", "street", "sidewalk", "tree", "grass", "cloud",
        # people
        "person", "people", "man", "woman", "boy", "girl", "child", "kid", "lady", "guy", "player", "men",
        # animals
        "animal", "dog", "cat", "bird", "horse", "cow", "sheep", "elephant", "bear", "zebra", "giraffe",
    }
)  # fmt: skip

#: The prior shipped with the package (see ``docs/perception-graphs.md``).
DEFAULT_PRIOR_PATH = package_file("relation_prior.json", must_exist=False)

PRIOR_FORMAT = "tsm-kg-relation-prior"


def normalize_label(name: str) -> str:
    """Lower-case a class name and collapse its white space: ``" Coffee  Table"`` -> ``"coffee table"``."""
    return " ".join(str(name).lower().replace("_", " ").split())


def normalize_predicate(name: str) -> str:
    """Lower-case a predicate and join its words with ``_``: ``"Next to"`` -> ``"next_to"``."""
    return "_".join(str(name).lower().replace("_", " ").split())


def filter_detections(
    dets: FrameDetections,
    *,
    score_threshold: float = 0.25,
    ignore: Iterable[str] = DEFAULT_IGNORE,
    nms_iou: float = 0.5,
    class_agnostic_nms: bool = False,
    min_box_size: float = 0.0,
) -> tuple[FrameDetections, Counter]:
    """Object-level SDR: drop low scores, ignored classes, tiny boxes and duplicates (NMS).

    Parameters
    ----------
    dets : FrameDetections
    score_threshold : float
        The object detection threshold of Table 2: a detection whose best
        score is below it is rejected (``"low_score"``).
    ignore : iterable of str
        Class names to delete (``"ignored_label"``), compared after
        :func:`normalize_label`.
    nms_iou : float
        IoU above which the lower-scored of two boxes is deleted (``"nms"``);
        per class unless ``class_agnostic_nms``.
    min_box_size : float
        Boxes whose shorter side is below this many pixels are deleted
        (``"too_small"``).

    Returns
    -------
    kept : FrameDetections
        The surviving detections in their original order, with the relations
        among them re-indexed (relations touching a deleted detection go).
    rejected : collections.Counter
        Number of deleted detections by reason.

    Examples
    --------
    >>> d = lambda box, lab, s: Detection(box, ((lab, s),))
    >>> fd = FrameDetections(0, (d((0, 0, 9, 9), "cup", 0.9), d((0, 0, 9, 9), "wall", 0.9),
    ...                          d((1, 0, 9, 9), "cup", 0.8), d((20, 0, 29, 9), "cup", 0.1)))
    >>> kept, rejected = filter_detections(fd)
    >>> [k.box for k in kept.detections], sorted(rejected.items())
    ([(0, 0, 9, 9)], [('ignored_label', 1), ('low_score', 1), ('nms', 1)])
    """
    ignored = {normalize_label(x) for x in ignore}
    rejected: Counter = Counter()
    candidates: list[int] = []
    for i, d in enumerate(dets.detections):
        x0, y0, x1, y1 = d.box
        if d.score < score_threshold:
            rejected["low_score"] += 1
        elif normalize_label(d.label) in ignored:
            rejected["ignored_label"] += 1
        elif min(x1 - x0, y1 - y0) < min_box_size:
            rejected["too_small"] += 1
        else:
            candidates.append(i)
    keep: set[int] = set()
    groups: dict[str, list[int]] = defaultdict(list)
    for i in candidates:
        groups["" if class_agnostic_nms else normalize_label(dets.detections[i].label)].append(i)
    for members in groups.values():
        boxes = np.array([dets.detections[i].box for i in members], dtype=np.float64)
        scores = np.array([dets.detections[i].score for i in members], dtype=np.float64)
        kept_local = nms(boxes, scores, nms_iou)
        keep.update(members[k] for k in kept_local)
        rejected["nms"] += len(members) - len(kept_local)
    if not rejected["nms"]:
        del rejected["nms"]
    order = sorted(keep)
    new_index = {old: new for new, old in enumerate(order)}
    relations = tuple(
        (new_index[i], p, new_index[j], s) for i, p, j, s in dets.relations if i in new_index and j in new_index
    )
    return FrameDetections(dets.frame_index, tuple(dets.detections[i] for i in order), relations), rejected


# --------------------------------------------------------------------------- relation voting


def vote_relations(votes: Iterable[tuple[Any, str, Any, float]]) -> list[tuple[Any, str, Any, float]]:
    """Keep the most frequent predicate of every ordered object pair; on a tie keep them all.

    ``votes`` are ``(subject, predicate, object, score)`` from all frames of
    one keyframe group. The result holds one ``(subject, predicate, object,
    mean score)`` per kept relation, sorted by pair then predicate.

    >>> vote_relations([(1, "on", 2, 0.6), (1, "near", 2, 0.8), (2, "under", 1, 1.0)])
    [(1, 'near', 2, 0.8), (1, 'on', 2, 0.6), (2, 'under', 1, 1.0)]
    """
    tally: dict[tuple[Any, Any], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for subject, predicate, obj, score in votes:
        tally[(subject, obj)][predicate].append(float(score))
    out: list[tuple[Any, str, Any, float]] = []
    for (subject, obj), by_predicate in sorted(tally.items(), key=lambda kv: (str(kv[0][0]), str(kv[0][1]))):
        most = max(len(v) for v in by_predicate.values())
        for predicate in sorted(by_predicate):
            scores = by_predicate[predicate]
            if len(scores) == most:
                out.append((subject, predicate, obj, sum(scores) / len(scores)))
    return out


# --------------------------------------------------------------------------- the prior (eqs. 18-19)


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


def prior_filter(
    dets: FrameDetections,
    prior: RelationPrior,
    threshold: float = 0.5,
    *,
    unknown_pairs: str = "keep",
) -> tuple[list[tuple[int, str, int, float]], int]:
    """Relation-level SDR on one frame: keep relations whose eq. 18 probability reaches ``threshold``.

    Each relation ``(i, predicate, j, score)`` of ``dets`` is looked up by the
    best labels of detections ``i`` and ``j`` and the :func:`pixel_distance`
    of their boxes. ``unknown_pairs`` says what happens to a class pair the
    prior has never seen: ``"keep"`` it with the detector's score (the prior
    cannot judge it) or ``"reject"`` it.

    Returns
    -------
    kept : list of (i, predicate, j, probability)
        Predicates normalised (:func:`normalize_predicate`).
    rejected : int
        How many relations fell below the threshold or were unknown and rejected.

    Examples
    --------
    >>> prior = RelationPrior({("cup", "table"): {"on": PredicateStats(0.8, 0.3, 0.1)}})
    >>> d = lambda box, lab: Detection(box, ((lab, 1.0),))
    >>> fd = FrameDetections(0, (d((4, 0, 6, 2), "cup"), d((0, 1, 10, 8), "table")),
    ...                      ((0, "on", 1, 0.9), (0, "near", 1, 0.9)))
    >>> kept, rejected = prior_filter(fd, prior)
    >>> [(i, p, j, round(s, 3)) for i, p, j, s in kept], rejected
    ([(0, 'on', 1, 0.772)], 1)
    """
    if unknown_pairs not in ("keep", "reject"):
        raise ValueError(f"unknown_pairs must be 'keep' or 'reject', not {unknown_pairs!r}")
    kept: list[tuple[int, str, int, float]] = []
    rejected = 0
    for i, predicate, j, score in dets.relations:
        a, b = dets.detections[i], dets.detections[j]
        predicate = normalize_predicate(predicate)
        pr = prior.probability(a.label, predicate, b.label, pixel_distance(a.box, b.box))
        if pr is None:
            if unknown_pairs == "keep":
                kept.append((i, predicate, j, float(score)))
            else:
                rejected += 1
        elif pr >= threshold:
            kept.append((i, predicate, j, pr))
        else:
            rejected += 1
    return kept, rejected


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


def _vg_name(obj: Mapping[str, Any]) -> str | None:
    if "name" in obj:
        return str(obj["name"])
    names = obj.get("names")
    if names:
        return str(names[0])
    return None


def _vg_box(obj: Mapping[str, Any]) -> tuple[float, float, float, float] | None:
    try:
        x, y, w, h = (float(obj[k]) for k in ("x", "y", "w", "h"))
    except (KeyError, TypeError, ValueError):
        return None
    return (x, y, x + max(w, 1.0), y + max(h, 1.0))


def build_prior_from_vg(
    directory: str | os.PathLike[str],
    *,
    min_count: int = 1,
    sigma_min: float = 0.05,
    classes: Iterable[str] | None = None,
) -> RelationPrior:
    """Count a relation prior from a Visual Genome folder.

    Reads ``relationships.json`` (a list of images, each with
    ``relationships``: ``{"predicate", "subject", "object"}``, the two ends
    carrying ``name`` or ``names`` and the box ``x, y, w, h``). An end that
    gives only its ``object_id`` is resolved from another relationship that
    gives that object in full, else from ``objects.json`` (images with
    ``objects`` carrying ``object_id``, names and box).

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
    directory = Path(directory)
    rel_path = directory / "relationships.json"
    obj_path = directory / "objects.json"
    if not rel_path.is_file():
        raise FormatError(f"Visual Genome folder {directory} has no relationships.json")
    images = _read_json_list(rel_path)
    # Ends given in full anywhere in relationships.json resolve bare object_id references too.
    inline: dict[int, Mapping[str, Any]] = {}
    for image in images:
        for rel in image.get("relationships", ()) if isinstance(image, dict) else ():
            for end in (rel.get("subject"), rel.get("object")) if isinstance(rel, dict) else ():
                if isinstance(end, dict) and "object_id" in end and _vg_name(end) and _vg_box(end):
                    inline.setdefault(int(end["object_id"]), end)
    index: dict[int, Mapping[str, Any]] | None = None
    keep = None if classes is None else {normalize_label(c) for c in classes}
    samples: dict[tuple[str, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for n_img, image in enumerate(images):
        try:
            rels = image["relationships"]
        except (KeyError, TypeError):
            raise FormatError(f"{rel_path}: image entry {n_img} has no 'relationships'") from None
        for n_rel, rel in enumerate(rels):
            where = f"{rel_path}: image {image.get('image_id', n_img)} relationship {n_rel}"
            try:
                predicate = normalize_predicate(rel["predicate"])
                ends = [rel["subject"], rel["object"]]
            except (KeyError, TypeError):
                raise FormatError(f"{where} needs 'predicate', 'subject' and 'object'") from None
            resolved = []
            for end in ends:
                if _vg_name(end) is None or _vg_box(end) is None:
                    key = int(end.get("object_id", -1))
                    if key in inline:
                        end = inline[key]
                    else:
                        if index is None:
                            index = _vg_object_index(obj_path)
                        end = index.get(key, end)
                name, box = _vg_name(end), _vg_box(end)
                if name is None or box is None:
                    raise FormatError(f"{where}: an end has no name or box, and objects.json does not resolve it")
                resolved.append((normalize_label(name), box))
            (s_name, s_box), (o_name, o_box) = resolved
            if not predicate or (keep is not None and (s_name not in keep or o_name not in keep)):
                continue
            samples[(s_name, o_name)][predicate].append(pixel_distance(s_box, o_box))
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


def _read_json_list(path: Path) -> list[Any]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise FormatError(f"{path} is not readable JSON: {exc}") from None
    if not isinstance(doc, list):
        raise FormatError(f"{path} must hold a JSON list of images, not {type(doc).__name__}")
    return doc


def _vg_object_index(path: Path) -> dict[int, Mapping[str, Any]]:
    if not path.is_file():
        return {}
    index: dict[int, Mapping[str, Any]] = {}
    for image in _read_json_list(path):
        for obj in image.get("objects", ()) if isinstance(image, dict) else ():
            if "object_id" in obj:
                index[int(obj["object_id"])] = obj
    return index
