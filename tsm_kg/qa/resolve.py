"""Words -> things of one map: place words to node ids, object words to the map's object labels.

Places (:class:`PlaceIndex`) are matched, in this order, by

1. ``here``: the current room, when one is given;
2. node id (``room_8``, ``door_3``) or room label (``bedroom_2``), ignoring
   case, spaces, underscores and hyphens (``"Bedroom 2"``, ``"bedroom-2"``),
   with number words read as digits (``"bedroom two"``);
3. room category alone (``"kitchen"``, ``"bedrooms"``, or a synonym such as
   ``"lounge"``), which names a room only when the map has one room of that
   category; with several, the result lists them as candidates.

Object words (:class:`ObjectIndex`) match the map's object labels

1. exactly (case, underscores and hyphens aside: ``"tv stand"`` is ``tv_stand``);
2. by plural rules (``chairs`` -> ``chair``, ``shelves`` -> ``shelf``) and
   the synonym table :data:`SYNONYMS` (``fridge`` -> ``refrigerator``);
3. only then by sentence-embedding similarity (all-MiniLM-L6-v2, loaded
   lazily and offline) above :data:`SIMILARITY_THRESHOLD`. Routes never take
   this step, and ``TSM_KG_EMBEDDINGS=0`` in the environment turns it off.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject
>>> sofa = SceneObject("obj_1", "sofa", (0.0, 0.0, 0.4))
>>> tsm = TSM(TopoMap({
...     "room_1": Room("room_1", "bedroom_1", (0.0, 0.0)),
...     "room_2": Room("room_2", "bedroom_2", (5.0, 0.0)),
...     "room_3": Room("room_3", "living_room_1", (9.0, 0.0), SceneGraph((sofa,))),
... }, {}))
>>> places = PlaceIndex(tsm)
>>> places.resolve("Bedroom two").node
'room_2'
>>> places.resolve("lounge").node
'room_3'
>>> places.resolve("bedroom").candidates
('room_1', 'room_2')
>>> ObjectIndex(tsm).resolve("couches", similarity=False).label
'sofa'
"""

from __future__ import annotations

import difflib
import os
import re
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

from tsm_kg.errors import UnknownNodeError
from tsm_kg.model import TSM

#: Groups of words that name the same kind of object. A word of a group
#: matches whichever member of its group the map uses as a label.
SYNONYMS: tuple[tuple[str, ...], ...] = (
    ("refrigerator", "fridge", "freezer"),
    ("sofa", "couch", "settee"),
    ("tv", "television", "telly", "tv set", "television set"),
    ("nightstand", "night stand", "bedside table", "nightstand table", "night table"),
    ("wardrobe", "closet", "armoire"),
    ("cabinet", "cupboard"),
    ("kitchen cabinet", "kitchen cupboard"),
    ("trash can", "trash bin", "bin", "garbage can", "garbage bin", "wastebasket", "waste bin", "dustbin"),
    ("bookshelf", "bookcase", "book shelf"),
    ("shelf", "shelves", "rack"),
    ("oven", "stove", "cooker"),
    ("microwave", "microwave oven"),
    ("toilet", "loo", "wc", "lavatory"),
    ("bathtub", "bath tub", "tub", "bath"),
    ("plant", "potted plant", "houseplant", "house plant", "flower pot"),
    ("armchair", "arm chair", "easy chair"),
    ("coffee table", "tea table", "cocktail table"),
    ("tv stand", "tv cabinet", "tv table", "media console"),
    ("counter", "countertop", "worktop", "kitchen counter"),
    ("desk", "writing desk"),
    ("lamp", "light", "table lamp", "floor lamp"),
    ("picture", "painting", "photo", "poster"),
    ("monitor", "screen", "computer screen"),
    ("laptop", "notebook computer"),
    ("pillow", "cushion"),
    ("rug", "carpet", "mat"),
    ("curtain", "curtains", "drape", "drapes"),
    ("cup", "mug"),
    ("bed", "double bed", "single bed"),
    ("dresser", "chest of drawers"),
    ("sink", "basin", "washbasin"),
)

#: Words that name a room category, by the category they mean.
ROOM_SYNONYMS: dict[str, tuple[str, ...]] = {
    "living room": ("lounge", "sitting room", "family room", "living area", "livingroom"),
    "corridor": ("hall", "hallway", "passage", "passageway", "hall way"),
    "outdoor": ("outside", "outdoors", "garden", "balcony", "yard", "terrace", "patio", "porch"),
    "dining room": ("dining", "dining area", "diningroom"),
    "bedroom": ("bed room", "sleeping room"),
    "bathroom": ("restroom", "washroom", "bath room"),
    "office": ("study", "workroom"),
    "kitchen": ("kitchenette",),
}

#: Words that mean the whole map rather than one room.
WHOLE_MAP = frozenset("house home map apartment flat building everywhere anywhere".split())

#: Plain room words: "how many rooms" counts every room.
ROOM_WORDS = frozenset("room rooms place places space spaces area areas".split())

#: Cosine similarity an object word needs to match a label by embedding
#: (all-MiniLM-L6-v2: couch/sofa 0.86, sofa/toilet 0.41).
SIMILARITY_THRESHOLD = 0.6

_NUMBERS = {
    w: str(i)
    for i, w in enumerate("zero one two three four five six seven eight nine ten eleven twelve".split())
}

_IRREGULAR = {
    "shelves": "shelf", "knives": "knife", "leaves": "leaf", "people": "person", "children": "child",
    "mice": "mouse", "feet": "foot", "teeth": "tooth", "men": "man", "women": "woman", "loaves": "loaf",
    "halves": "half", "wolves": "wolf", "scarves": "scarf", "dishes": "dish", "boxes": "box",
}


def key(text: str) -> str:
    """Normalise a name for matching: lower case, ``_``/``-``/punctuation as spaces, number words as digits.

    >>> key("Living-Room_Two")
    'living room 2'
    """
    text = unicodedata.normalize("NFKD", text)
    text = "".join(c for c in text if not unicodedata.combining(c)).lower()
    words = re.sub(r"[^a-z0-9]+", " ", text).split()
    return " ".join(_NUMBERS.get(w, w) for w in words)


def _compact(k: str) -> str:
    return k.replace(" ", "")


def singular_forms(word: str) -> list[str]:
    """Candidate singulars (and plurals) of the last word of ``word``, most likely first.

    Only candidates that are labels of the map are ever used, so listing a
    wrong one costs nothing.

    >>> singular_forms("chairs")[0]
    'chair'
    >>> singular_forms("coffee tables")[0]
    'coffee table'
    """
    head, _, last = word.rpartition(" ")
    prefix = f"{head} " if head else ""
    forms: list[str] = []
    if last in _IRREGULAR:
        forms.append(_IRREGULAR[last])
    if last.endswith("ies") and len(last) > 3:
        forms.append(last[:-3] + "y")
    if last.endswith("ves"):
        forms += [last[:-3] + "f", last[:-3] + "fe"]
    if last.endswith(("ches", "shes", "sses", "xes", "zes")):
        forms.append(last[:-2])
    if last.endswith("s") and not last.endswith("ss"):
        forms.append(last[:-1])
    if last.endswith("es"):
        forms.append(last[:-2])
    forms += [last + "s", last + "es"]
    return [prefix + f for f in dict.fromkeys(forms) if f and f != last]


# --------------------------------------------------------------------------- places


@dataclass(frozen=True, slots=True)
class PlaceMatch:
    """The outcome of resolving place words.

    ``status`` is ``"found"`` (``node`` is set), ``"ambiguous"``
    (``candidates`` are the room ids it may mean), ``"map"`` (the words mean
    the whole map), ``"no_here"`` (``here`` without a current room) or
    ``"unknown"`` (``nearest`` are the closest room labels).
    """

    words: str
    status: str
    node: str | None = None
    candidates: tuple[str, ...] = ()
    nearest: tuple[str, ...] = ()
    category: str | None = None


class PlaceIndex:
    """Room and door names of one map, for resolving place words."""

    def __init__(self, tsm: TSM) -> None:
        self.tsm = tsm
        self._label_keys: dict[str, str] | None = None
        self._names: dict[str, str] = {}
        for node_id in tsm.topo.node_ids():
            self._add(node_id, node_id)
        for room in tsm.rooms.values():
            self._add(room.label, room.id)
        self._categories: dict[str, list[str]] = {}
        for room in tsm.rooms.values():
            self._categories.setdefault(key(room.category), []).append(room.id)
        self._category_words: dict[str, str] = {}
        for cat in self._categories:
            for form in (cat, *singular_forms(cat)):
                self._category_words.setdefault(form, cat)
                self._category_words.setdefault(_compact(form), cat)
        for cat, words in ROOM_SYNONYMS.items():
            if cat in self._categories:
                for w in words:
                    for form in (w, *singular_forms(w)):
                        self._category_words.setdefault(form, cat)

    def _add(self, name: str, node_id: str) -> None:
        k = key(name)
        self._names.setdefault(k, node_id)
        self._names.setdefault(_compact(k), node_id)

    def label(self, node_id: str) -> str:
        """The room label of a room id, or the id itself for a door."""
        room = self.tsm.rooms.get(node_id)
        return room.label if room is not None else node_id

    def category(self, words: str) -> str | None:
        """The map's category key (``"living room"``) that ``words`` name, plural or synonym, or ``None``."""
        k = key(words)
        return self._category_words.get(k) or self._category_words.get(_compact(k))

    def rooms_of_category(self, category_key: str) -> list[str]:
        """Room ids of a category key as :meth:`category` returns it."""
        return list(self._categories.get(category_key, ()))

    def resolve(self, words: str, here: str | None = None) -> PlaceMatch:
        """Resolve place words; never raises (see :class:`PlaceMatch`)."""
        k = key(words)
        if k == "here":
            if here is None:
                return PlaceMatch(words, "no_here")
            return PlaceMatch(words, "found", node=here)
        node = self._names.get(k) or self._names.get(_compact(k))
        if node is not None:
            return PlaceMatch(words, "found", node=node)
        if k in WHOLE_MAP:
            return PlaceMatch(words, "map")
        cat = self.category(words)
        if cat is not None:
            rooms = self._categories[cat]
            if len(rooms) == 1:
                return PlaceMatch(words, "found", node=rooms[0], category=cat)
            return PlaceMatch(words, "ambiguous", candidates=tuple(rooms), category=cat)
        return PlaceMatch(words, "unknown", nearest=self.nearest(words))

    def nearest(self, words: str, n: int = 3) -> tuple[str, ...]:
        """The room labels closest in spelling to ``words`` (difflib ratio), best first."""
        if len(words) > 100:  # no label is that long; spare difflib the work
            return ()
        if self._label_keys is None:
            self._label_keys = {key(r.label): r.label for r in self.tsm.rooms.values()}
        close = difflib.get_close_matches(key(words), list(self._label_keys), n=n, cutoff=0.4)
        return tuple(self._label_keys[c] for c in close)

    def require(self, words: str, what: str = "room") -> str:
        """Resolve words that must name one room or door, else raise :class:`UnknownNodeError`."""
        m = self.resolve(words)
        if m.status == "found":
            assert m.node is not None
            return m.node
        if m.status == "ambiguous":
            options = ", ".join(f"{self.label(c)} ({c})" for c in m.candidates)
            raise UnknownNodeError(f"{what} {words!r} is ambiguous: it may be {options}")
        known = ", ".join(sorted(r.label for r in self.tsm.rooms.values()))
        hint = f"; nearest: {', '.join(m.nearest)}" if m.nearest else ""
        raise UnknownNodeError(f"{what} {words!r} names no room of the map{hint} (rooms: {known})")


# --------------------------------------------------------------------------- objects


@dataclass(frozen=True, slots=True)
class ObjectMatch:
    """The outcome of resolving object words.

    ``how`` says which rule matched: ``"exact"``, ``"plural"``,
    ``"synonym"`` or ``"similar"`` (then ``score`` is the cosine
    similarity); ``label`` is ``None`` when nothing matched and ``nearest``
    holds the closest labels in spelling.
    """

    words: str
    label: str | None
    how: str | None = None
    score: float | None = None
    nearest: tuple[str, ...] = ()


def _synonym_table() -> dict[str, tuple[str, ...]]:
    table: dict[str, tuple[str, ...]] = {}
    for group in SYNONYMS:
        for word in group:
            table[word] = table.get(word, ()) + tuple(w for w in group if w != word)
    return table


_SYNONYM_OF = _synonym_table()


def similarity_enabled() -> bool:
    """Whether the embedding step may run (``TSM_KG_EMBEDDINGS`` is not ``0``/``off``/``false``)."""
    return os.environ.get("TSM_KG_EMBEDDINGS", "1").strip().lower() not in ("0", "off", "false", "no")


class ObjectIndex:
    """The distinct object labels of one map, for resolving object words."""

    def __init__(self, tsm: TSM | None = None, labels: Iterable[str] | None = None) -> None:
        if labels is None:
            assert tsm is not None
            labels = (o.label for room in tsm.rooms.values() for o in room.scene_graph.objects)
        self.labels: tuple[str, ...] = tuple(dict.fromkeys(labels))
        self._by_key: dict[str, str] = {}
        for lbl in self.labels:
            k = key(lbl)
            self._by_key.setdefault(k, lbl)
            self._by_key.setdefault(_compact(k), lbl)

    def _lookup(self, k: str) -> str | None:
        return self._by_key.get(k) or self._by_key.get(_compact(k))

    def resolve(self, words: str, *, similarity: bool = True) -> ObjectMatch:
        """Match object words to a label of the map (rules in the module docstring); never raises."""
        k = key(words)
        if not k:
            return ObjectMatch(words, None)
        found = self._lookup(k)
        if found is not None:
            return ObjectMatch(words, found, "exact")
        forms = singular_forms(k)
        for form in forms:
            found = self._lookup(form)
            if found is not None:
                return ObjectMatch(words, found, "plural")
        for form in (k, *forms):
            for synonym in _SYNONYM_OF.get(form, ()):
                found = self._lookup(synonym)
                if found is not None:
                    return ObjectMatch(words, found, "synonym")
        if similarity and self.labels and similarity_enabled():
            best = most_similar(k, self.labels)
            if best is not None and best[1] >= SIMILARITY_THRESHOLD:
                return ObjectMatch(words, best[0], "similar", score=best[1])
        return ObjectMatch(words, None, nearest=self.nearest(words))

    def nearest(self, words: str, n: int = 3) -> tuple[str, ...]:
        """The labels closest in spelling to ``words`` (difflib ratio), best first."""
        if len(words) > 100:
            return ()
        by_key = {key(lbl): lbl for lbl in self.labels}  # a few dozen labels: cheap
        close = difflib.get_close_matches(key(words), list(by_key), n=n, cutoff=0.4)
        return tuple(by_key[c] for c in close)


# --------------------------------------------------------------------------- embeddings


def _model() -> Any:
    """The shared offline sentence model (:mod:`tsm_kg.textmodel`); ``None`` where it is not installed."""
    from tsm_kg import textmodel

    return textmodel.sentence_model() if textmodel.available() else None


@cache
def _label_vectors(labels: tuple[str, ...]) -> Any:
    return _model().encode([key(lbl) for lbl in labels], normalize_embeddings=True)


def most_similar(words: str, labels: Sequence[str]) -> tuple[str, float] | None:
    """The label most similar in meaning to ``words`` and its cosine similarity; ``None`` without the model.

    The model loads on first use (about 9 s, most of it importing
    sentence-transformers) and stays loaded; label vectors are cached per
    label set.
    """
    if _model() is None or not labels:
        return None
    labels = tuple(labels)
    vectors = _label_vectors(labels)
    query = _model().encode([key(words)], normalize_embeddings=True)[0]
    scores = vectors @ query
    best = int(scores.argmax())
    return labels[best], float(scores[best])
