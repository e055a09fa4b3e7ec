"""Object words -> labels of one map, and purposes -> what serves them. Place words are resolved by
:mod:`tsm_kg.topology.names`, the resolver that routes, the API and the command line share.

Object words (:class:`ObjectIndex`) are tried in this order:

1. a label of the map, case, ``_`` and ``-`` aside (``"tv stand"`` is ``tv_stand``);
2. a plural (``chairs`` -> ``chair``, ``shelves`` -> ``shelf``) or a synonym of
   :data:`~tsm_kg.qa.lexicon.SYNONYMS` (``fridge`` -> ``refrigerator``);
3. a room used as a modifier: ``"kitchen table"``, ``"dining table"``, ``"the
   bedroom lamp"``, ``"the table outside"``: the label, only in the rooms that
   the place words name (every room of a category);
4. a typo of a label, plural or synonym, by the rule of
   :func:`~tsm_kg.topology.names.typo_match` (``"armchiar"``);
5. a name of :data:`~tsm_kg.qa.lexicon.THINGS` that the map lacks (``"computer"``):
   status ``"absent"``, never replaced by another label; the nearest label in
   meaning is only offered ("did you mean the laptop?");
6. for unfamiliar words only, the label nearest in meaning by the sentence model
   (all-MiniLM-L6-v2 through :func:`tsm_kg.textmodel.encoder`), at a cosine
   similarity of at least :data:`SIMILARITY_THRESHOLD`, or of
   :data:`SIMILARITY_FLOOR` with a lead of :data:`SIMILARITY_MARGIN` over the
   next label (``"greenery"`` -> ``plant``).

``TSM_KG_EMBEDDINGS=0`` in the environment turns the model off (steps 5 and
6 then use spelling alone). Purposes (:meth:`ObjectIndex.purpose`) are
looked up in :mod:`tsm_kg.qa.purpose`'s table first, then by meaning.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject
>>> def objects(room, *labels):
...     return SceneGraph(tuple(SceneObject(f"{l}_{room}", l, (0.0, 0.0, 0.4)) for l in labels))
>>> tsm = TSM(TopoMap({
...     "room_1": Room("room_1", "kitchen_1", (0.0, 0.0), objects(1, "table", "refrigerator")),
...     "room_2": Room("room_2", "outdoor_1", (5.0, 0.0), objects(2, "table", "bench")),
... }, {}))
>>> idx = ObjectIndex(tsm)
>>> m = idx.resolve("fridges", similarity=False); (m.label, m.how)
('refrigerator', 'synonym')
>>> m = idx.resolve("the table outside", similarity=False); (m.label, m.rooms, m.how)
('table', ('room_2',), 'modifier')
>>> m = idx.resolve("computer", similarity=False); (m.status, m.label)
('absent', None)
>>> idx.purpose("sit down").labels
('chair', 'sofa', 'armchair', 'bench', 'stool')
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from tsm_kg.model import TSM
from tsm_kg.qa import purpose as purposes
from tsm_kg.qa.lexicon import SYNONYMS, THINGS, synonym_table
from tsm_kg.topology.names import PlaceMatch, PlaceNames, TypoIndex, compact, key, singular_forms

__all__ = ["PURPOSE_THRESHOLD", "SIMILARITY_THRESHOLD", "ObjectIndex", "ObjectMatch", "PurposeMatch", "Semantics",
           "similarity_enabled"]

#: Cosine similarity at which an unfamiliar object word is read as the nearest label of the map by meaning;
#: below it, down to SIMILARITY_FLOOR, only when the nearest label leads the next by SIMILARITY_MARGIN.
#: Measured on the word table of tests/qa/test_meanings.py (docs/questions.md): 28 of 34 words that name a
#: label of the demo house found, 1 wrong label, none of 19 unrelated words taken.
SIMILARITY_THRESHOLD = 0.55
SIMILARITY_FLOOR = 0.40
SIMILARITY_MARGIN = 0.12

#: Cosine similarity a purpose the table lacks needs to be read as a purpose of the table or a label
#: (measured on the purpose table of tests/qa/test_meanings.py, docs/questions.md).
PURPOSE_THRESHOLD = 0.6

#: Cosine similarity below the cut-off at which a label is still offered ("did you mean the laptop?").
SUGGEST_THRESHOLD = 0.35

_SYNONYM_OF = synonym_table()


def similarity_enabled() -> bool:
    """Whether the sentence model may run (``TSM_KG_EMBEDDINGS`` is not ``0``/``off``/``false``/``no``)."""
    return os.environ.get("TSM_KG_EMBEDDINGS", "1").strip().lower() not in ("0", "off", "false", "no")


class Semantics:
    """The sentence model for one map's words: loaded on first use, vectors of the map's labels kept.

    Without the model (not installed, or switched off) every method answers
    ``None``, so callers fall back to spelling.
    """

    def __init__(self) -> None:
        self._vectors: dict[tuple[str, ...], Any] = {}

    @staticmethod
    def enabled() -> bool:
        from tsm_kg import textmodel

        return similarity_enabled() and textmodel.encoder_available()

    def encode(self, texts: Sequence[str]) -> Any:
        """Unit vectors of ``texts``, or ``None`` without the model."""
        if not self.enabled():
            return None
        from tsm_kg import textmodel

        return textmodel.encoder().encode(texts)

    def nearest(self, words: str, candidates: Sequence[str]) -> tuple[str, float] | None:
        """The candidate nearest in meaning to ``words`` and its cosine similarity; ``None`` without the model."""
        ranked = self.ranked(words, candidates)
        return ranked[0] if ranked else None

    def ranked(self, words: str, candidates: Sequence[str]) -> list[tuple[str, float]]:
        """Candidates by cosine similarity to ``words``, best first (empty without the model)."""
        if not candidates or not self.enabled():
            return []
        group = tuple(candidates)
        vectors = self._vectors.get(group)
        if vectors is None:
            vectors = self._vectors[group] = self.encode(list(group))
        query = self.encode([words])[0]
        scores = vectors @ query
        order = scores.argsort()[::-1]
        return [(group[i], float(scores[i])) for i in order]


@dataclass(frozen=True, slots=True)
class ObjectMatch:
    """What object words name in one map.

    ``status`` is ``"found"`` (``label`` is set; ``rooms``, when set, restricts
    it to those rooms), ``"absent"`` (a known kind of thing, or a modifier
    naming a kind of place, that the map lacks; ``place`` holds the modifier's
    match then) or ``"unknown"`` (unfamiliar words). ``how`` says which rule
    matched (``"exact"``, ``"plural"``, ``"synonym"``, ``"modifier"``,
    ``"typo"``, ``"similar"``); ``took`` is the known name a typo or a
    meaning was read as, ``score`` the cosine similarity of a meaning, and
    ``suggest`` the labels to offer when nothing was found.
    """

    words: str
    status: str
    label: str | None = None
    how: str | None = None
    rooms: tuple[str, ...] | None = None
    place: PlaceMatch | None = None
    took: str | None = None
    score: float | None = None
    suggest: tuple[str, ...] = ()

    @property
    def found(self) -> bool:
        return self.status == "found"


@dataclass(frozen=True, slots=True)
class PurposeMatch:
    """A purpose read from words: the affordance, how (``"table"`` or ``"similar"``) and the similarity."""

    words: str
    affordance: purposes.Affordance
    how: str
    score: float | None = None


class ObjectIndex:
    """The distinct object labels of one map, for resolving object words (rules in the module docstring).

    Parameters
    ----------
    tsm : TSM
    names : PlaceNames, optional
        The map's place names, for room modifiers (built from ``tsm`` if not given).
    semantics : Semantics, optional
        The sentence model for this map's words (one is made if not given).
    """

    def __init__(self, tsm: TSM, names: PlaceNames | None = None, semantics: Semantics | None = None) -> None:
        self.tsm = tsm
        self.names = names if names is not None else PlaceNames(tsm)
        self.semantics = semantics if semantics is not None else Semantics()
        self.labels: tuple[str, ...] = tuple(
            dict.fromkeys(o.label for room in tsm.rooms.values() for o in room.scene_graph.objects))
        self._by_key: dict[str, str] = {}
        for lbl in self.labels:
            k = key(lbl)
            self._by_key.setdefault(k, lbl)
            self._by_key.setdefault(compact(k), lbl)
        self._typo_index: TypoIndex | None = None

    # ------------------------------------------------------------------ the rules without a model

    def _lookup(self, k: str) -> str | None:
        return self._by_key.get(k) or self._by_key.get(compact(k))

    def direct(self, words: str) -> ObjectMatch | None:
        """Rules 1 and 2: a label, a plural or a synonym; ``None`` if none matches."""
        k = _strip_determiners(key(words))
        if not k:
            return None
        found = self._lookup(k)
        if found is not None:
            return ObjectMatch(words, "found", found, "exact")
        forms = singular_forms(k)
        for form in forms:
            found = self._lookup(form)
            if found is not None:
                return ObjectMatch(words, "found", found, "plural")
        for form in (k, *forms):
            for synonym in _SYNONYM_OF.get(form, ()):
                found = self._lookup(synonym)
                if found is not None:
                    return ObjectMatch(words, "found", found, "synonym")
        return None

    def _modified(self, words: str, here: str | None) -> ObjectMatch | None:
        """Rule 3: place words before or after object words ("kitchen table", "table outside")."""
        parts = _strip_determiners(key(words)).split()
        if len(parts) < 2:
            return None
        splits = [(parts[:i], parts[i:]) for i in range(1, len(parts))]  # place first
        splits += [(parts[i:], parts[:i]) for i in range(len(parts) - 1, 0, -1)]  # place last
        for place_words, object_words in splits:
            obj = self.direct(" ".join(object_words)) or self._typo(" ".join(object_words))
            if obj is None:
                continue
            place = self.names.resolve(" ".join(place_words), here)
            if place.status == "found" and place.node in self.tsm.rooms:
                rooms: tuple[str, ...] = (place.node,)
            elif place.status == "ambiguous":
                rooms = place.candidates
            elif place.status == "absent":
                return ObjectMatch(words, "absent", obj.label, "modifier", place=place)
            else:
                continue
            return ObjectMatch(words, "found", obj.label, "modifier", rooms=rooms, place=place,
                               took=obj.took)
        return None

    def _typos(self) -> TypoIndex:
        if self._typo_index is None:
            names: dict[str, str] = {}
            for lbl in self.labels:
                k = key(lbl)
                for form in (k, *singular_forms(k)):
                    names.setdefault(form, lbl)
            for group in SYNONYMS:
                target = next((self._lookup(key(w)) for w in group if self._lookup(key(w))), None)
                if target is not None:
                    for w in group:
                        names.setdefault(w, target)
            self._typo_index = TypoIndex(names)
        return self._typo_index

    def _typo(self, words: str) -> ObjectMatch | None:
        k = _strip_determiners(key(words))
        if k in THINGS or (singular_forms(k) and singular_forms(k)[0] in THINGS):
            return None  # a real word for another thing is no typo
        hit = self._typos().match(k)
        if hit is None:
            return None
        name, label, _ = hit
        return ObjectMatch(words, "found", str(label), "typo", took=name)

    # ------------------------------------------------------------------ resolving

    def resolve(self, words: str, here: str | None = None, *, similarity: bool = True) -> ObjectMatch:
        """Match object words (rules in the module docstring); never raises.

        ``here`` is the current room, for "the lamp here"; ``similarity=False``
        skips the sentence model (routes never use it).
        """
        k = _strip_determiners(key(words))
        if not k or len(k) > 200:
            return ObjectMatch(words, "unknown", suggest=self.nearest(words))
        m = self.direct(words) or self._modified(words, here) or self._typo(words)
        if m is not None:
            return m
        use_model = similarity and self.semantics.enabled() and bool(self.labels)
        if _is_thing(k):
            suggest: tuple[str, ...] = ()
            if use_model:
                suggest = tuple(lbl for lbl, s in self.semantics.ranked(k, self.labels)[:1] if s >= SUGGEST_THRESHOLD)
            return ObjectMatch(words, "absent", suggest=suggest)  # spelling says nothing about another thing
        if use_model:
            ranked = self.semantics.ranked(k, self.labels)
            if ranked and _close_enough(ranked):
                label, score = ranked[0]
                return ObjectMatch(words, "found", label, "similar", took=label, score=score)
            if ranked and ranked[0][1] >= SUGGEST_THRESHOLD:
                return ObjectMatch(words, "unknown", suggest=(ranked[0][0],))
        return ObjectMatch(words, "unknown", suggest=self.nearest(words))

    def nearest(self, words: str, n: int = 3) -> tuple[str, ...]:
        """The labels closest in spelling to ``words``, best first."""
        if len(words) > 100 or not self.labels:
            return ()
        from rapidfuzz import fuzz, process

        by_key = {key(lbl): lbl for lbl in self.labels}
        hits = process.extract(key(words), list(by_key), scorer=fuzz.ratio, limit=n, score_cutoff=50)
        return tuple(by_key[h[0]] for h in hits)

    def purpose(self, words: str, *, similarity: bool = True) -> purposes.Affordance | None:
        """The affordance that ``words`` ask for (the table, then by meaning), or ``None``."""
        m = self.purpose_match(words, similarity=similarity)
        return m.affordance if m is not None else None

    def purpose_match(self, words: str, *, similarity: bool = True) -> PurposeMatch | None:
        """The affordance that ``words`` ask for with how it was found, or ``None``.

        By meaning, the words are compared with every affordance's name,
        words and phrases and with the map's labels; the nearest wins at a
        similarity of at least :data:`PURPOSE_THRESHOLD`. A label that wins
        stands for a purpose of its own ("throw away rubbish" -> trash_can).
        """
        a = purposes.match(words)
        if a is not None:
            return PurposeMatch(words, a, "table")
        if not (similarity and self.semantics.enabled()):
            return None
        k = key(words)
        if not k:
            return None
        phrases: dict[str, purposes.Affordance] = {}
        for aff in purposes.AFFORDANCES:
            for p in (aff.purpose, *aff.words, *aff.phrases):
                phrases.setdefault(p, aff)
        for lbl in self.labels:
            phrases.setdefault(key(lbl), purposes.Affordance(key(lbl), (), (lbl,)))
        best = self.semantics.nearest(k, list(phrases))
        if best is None or best[1] < PURPOSE_THRESHOLD:
            return None
        return PurposeMatch(words, phrases[best[0]], "similar", best[1])

    def with_rooms(self, m: ObjectMatch, rooms: Iterable[str] | None) -> ObjectMatch:
        """``m`` restricted further to ``rooms`` (the intersection with its own restriction)."""
        if rooms is None:
            return m
        rooms = tuple(rooms)
        if m.rooms is None:
            return replace(m, rooms=rooms)
        return replace(m, rooms=tuple(r for r in m.rooms if r in rooms))


_DETERMINERS = frozenset("the a an my our your this that some any".split())


def _strip_determiners(k: str) -> str:
    parts = k.split()
    while len(parts) > 1 and parts[0] in _DETERMINERS:
        parts = parts[1:]
    return " ".join(parts)


def _close_enough(ranked: list[tuple[str, float]]) -> bool:
    best = ranked[0][1]
    lead = best - ranked[1][1] if len(ranked) > 1 else best
    return best >= SIMILARITY_THRESHOLD or (best >= SIMILARITY_FLOOR and lead >= SIMILARITY_MARGIN)


def _is_thing(k: str) -> bool:
    """Whether ``k`` names a known kind of thing (:data:`THINGS` or a synonym), singular or plural."""
    for form in (k, *singular_forms(k)):
        if form in THINGS or form in _SYNONYM_OF:
            return True
    return False
