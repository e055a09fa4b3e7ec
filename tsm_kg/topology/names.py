"""Place words -> node ids: the one resolver of place names, shared by routes, the API, the CLI and questions.

:class:`PlaceNames` holds the names of one topological map and answers
:meth:`~PlaceNames.resolve` with a :class:`PlaceMatch` (it never raises) or
:meth:`~PlaceNames.require` with a node id (it raises
:class:`~tsm_kg.errors.UnknownNodeError`). Words are tried in this order:

1. a node id or room label as written (``room_8``, ``bedroom_2``);
2. ``here``: the current room, when one is given;
3. an id or label written loosely: case, spaces, ``_`` and ``-`` aside, number
   words as digits (``"Bedroom two"``, ``"bedroom-2"``, ``"bedroom2"``);
4. a word for the whole map (``house``, ``home``): status ``"map"``;
5. an ordinal or "the other" with a room category (``"the second bedroom"``,
   ``"bedroom number 2"``, ``"the other bedroom"`` from a bedroom): the rooms of
   the category in the natural order of their labels;
6. a room category, its plural or a synonym (``"kitchen"``, ``"bedrooms"``,
   ``"lounge"``, ``"garden"``, ``"outside"``): the room when the map has one of
   that category, else the candidates (status ``"ambiguous"``: ask, never guess);
7. a kind of place this map lacks (``"bathroom"``, ``"garage"``, ``"upstairs"``):
   status ``"absent"``, so that an answer can say there is none;
8. a typo of any of the names above (:func:`typo_match`): at most one edit in a
   name of up to seven letters and two in a longer one, the same digits, and
   never when the words are that close to two different known names.
   ``PlaceMatch.took`` then holds the name that was taken.

Examples
--------
>>> from tsm_kg.model import Room, TopoMap
>>> rooms = {f"room_{i}": Room(f"room_{i}", label, (float(i), 0.0)) for i, label in
...          enumerate(["kitchen_1", "bedroom_1", "bedroom_2", "outdoor_1"], start=1)}
>>> names = PlaceNames(TopoMap(rooms, {}))
>>> names.resolve("Bedroom two").node, names.resolve("the second bedroom").node
('room_3', 'room_3')
>>> names.resolve("garden").node, names.resolve("outside").node
('room_4', 'room_4')
>>> m = names.resolve("kitchn"); (m.node, m.how, m.took)
('room_1', 'typo', 'kitchen')
>>> names.resolve("bedroom").candidates
('room_2', 'room_3')
>>> names.resolve("the other bedroom", here="room_2").node
'room_3'
>>> names.resolve("bathroom").status
'absent'
>>> names.require("bedroom 3")
Traceback (most recent call last):
...
tsm_kg.errors.UnknownNodeError: no room or door named 'bedroom 3': there are 2 bedrooms (known rooms: bedroom_1, bedroom_2, kitchen_1, outdoor_1)
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Hashable, Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache

from tsm_kg.errors import UnknownNodeError
from tsm_kg.model import TSM, TopoMap

__all__ = [
    "ABSENT_KINDS", "ORDINALS", "ROOM_SYNONYMS", "WHOLE_MAP", "PlaceMatch", "PlaceNames", "TypoIndex", "edit_budget",
    "key",
    "natural", "singular_forms", "typo_match",
]

NUMBER_WORDS: dict[str, str] = {
    w: str(i)
    for i, w in enumerate(
        "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen fifteen sixteen "
        "seventeen eighteen nineteen twenty".split()
    )
}

#: Ordinal words and their position (``last`` counts from the end).
ORDINALS: dict[str, int] = {
    **{w: i for i, w in enumerate(
        "first second third fourth fifth sixth seventh eighth ninth tenth eleventh twelfth".split(), start=1)},
    **{f"{i}{s}": i for i, s in zip(range(1, 13), ["st", "nd", "rd"] + ["th"] * 9)},
    "last": -1,
}

#: Words for a room category, by the category they mean (the key of ``Room.category``).
ROOM_SYNONYMS: dict[str, tuple[str, ...]] = {
    "living room": ("lounge", "sitting room", "family room", "living area", "livingroom", "front room", "den"),
    "corridor": ("hall", "hallway", "passage", "passageway", "hall way", "entrance", "entrance hall", "entry"),
    "outdoor": ("outside", "outdoors", "garden", "balcony", "yard", "backyard", "back yard", "terrace", "patio",
                "porch", "outdoor area", "garden area"),
    "dining room": ("dining", "dining area", "diningroom", "eating area"),
    "bedroom": ("bed room", "sleeping room"),
    "bathroom": ("restroom", "washroom", "bath room", "shower room", "lavatory"),
    "office": ("study", "workroom", "home office"),
    "kitchen": ("kitchenette", "cooking area"),
}

#: Kinds of place a house may have, for saying that this map has none ("There is no bathroom").
ABSENT_KINDS: frozenset[str] = frozenset((
    "bathroom", "restroom", "washroom", "shower room", "lavatory", "toilet room", "garage", "attic", "loft",
    "basement", "cellar", "laundry", "laundry room", "utility room", "pantry", "nursery", "playroom", "gym",
    "library", "office", "study", "workroom", "guest room", "storage room", "storeroom", "cloakroom",
    "conservatory", "workshop", "shed", "upstairs", "downstairs", "first floor", "second floor", "ground floor",
    "top floor", "stairs", "staircase", "stairway", "elevator", "lift", "roof", "rooftop", "balcony", "terrace",
    "garden", "yard", "backyard", "patio", "porch", "outside", "outdoors", "kitchen", "bedroom", "living room",
    "dining room", "corridor", "hallway", "hall", "lounge",
))

#: Words that mean the whole map rather than one place.
WHOLE_MAP = frozenset("house home map apartment flat building everywhere anywhere place".split())

#: Words that may stand between a category and its number: "bedroom number 2".
_NUMBER_MARKS = frozenset({"number", "no", "nr", "num", "#"})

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
    return " ".join(NUMBER_WORDS.get(w, w) for w in words)


def compact(k: str) -> str:
    """A key without spaces: ``bedroom2`` and ``bed room 2`` meet ``bedroom 2`` here."""
    return k.replace(" ", "")


def natural(text: str) -> tuple[tuple[int, int | str], ...]:
    """A sort key that puts ``room_2`` before ``room_10``."""
    return tuple((0, int(p)) if p.isdigit() else (1, p) for p in re.split(r"(\d+)", text) if p)


def singular_forms(word: str) -> list[str]:
    """Candidate singulars (and plurals) of the last word of ``word``, most likely first.

    Only candidates that are names of the map are ever used, so listing a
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


# --------------------------------------------------------------------------- typos


def edit_budget(name: str) -> int:
    """The edits a typo of ``name`` may have: none up to 3 letters, one up to 7, two beyond.

    >>> edit_budget("tv"), edit_budget("kitchen"), edit_budget("living room 2")
    (0, 1, 2)
    """
    n = len(compact(name))
    return 0 if n <= 3 else 1 if n <= 7 else 2


def _digits(text: str) -> list[str]:
    return re.findall(r"\d+", text)


def typo_match(words: str, names: Mapping[str, Hashable]) -> tuple[str, Hashable, int] | None:
    """The one known name that ``words`` misspell: ``(name, meaning, edits)``, or ``None``.

    ``names`` maps each known name (a :func:`key`) to what it means; several
    names may mean the same thing (a label and its plural). Edits are counted
    as optimal string alignment (a swap of two neighbours is one edit, so
    "hosue" is one edit from "house"); each name allows :func:`edit_budget`
    edits and the words must carry the same digits. When names of two
    different meanings are both within their budget the words are no typo of
    either: that would be a guess. For many look-ups in one table, keep a
    :class:`TypoIndex`.

    >>> typo_match("kitchn", {"kitchen": "room_1", "kitchen 1": "room_1"})
    ('kitchen', 'room_1', 1)
    >>> typo_match("bedroom 3", {"bedroom 1": "room_2", "bedroom 2": "room_3"}) is None
    True
    >>> typo_match("bat", {"bed": "bed", "cat": "cat"}) is None
    True
    """
    return TypoIndex(names).match(words)


class TypoIndex:
    """A table of known names prepared for :func:`typo_match` look-ups (the distances run in rapidfuzz's C loop)."""

    def __init__(self, names: Mapping[str, Hashable]) -> None:
        self._names = dict(names)
        self._choices = [n for n in self._names if edit_budget(n) > 0]

    def match(self, words: str) -> tuple[str, Hashable, int] | None:
        """As :func:`typo_match` over this table."""
        from rapidfuzz import process
        from rapidfuzz.distance import OSA

        k = key(words)
        if not k or len(k) > 60 or edit_budget(k) == 0:
            return None
        digits = _digits(k)
        found: dict[Hashable, tuple[int, str]] = {}
        for name, d, _ in process.extract(k, self._choices, scorer=OSA.distance, score_cutoff=edit_budget(k),
                                          limit=None, processor=None):
            if d == 0 or d > min(edit_budget(name), edit_budget(k)) or _digits(name) != digits:
                continue
            meaning = self._names[name]
            best = found.get(meaning)
            if best is None or d < best[0]:
                found[meaning] = (int(d), name)
        if len(found) != 1:
            return None
        meaning, (d, name) = next(iter(found.items()))
        return name, meaning, d


# --------------------------------------------------------------------------- places


@dataclass(frozen=True, slots=True)
class PlaceMatch:
    """What place words name in one map.

    ``status`` is

    - ``"found"``: ``node`` is the room or door;
    - ``"ambiguous"``: ``candidates`` are the nodes the words may mean (ask which);
    - ``"map"``: the words mean the whole map;
    - ``"no_here"``: ``here`` was said but no current room is known;
    - ``"absent"``: a kind of place the map has none of (``category`` names it);
    - ``"unknown"``: nothing matched; ``nearest`` holds the closest room labels
      and ``reason`` why an ordinal failed, if one did.

    ``how`` says which rule matched (``"id"``, ``"label"``, ``"name"``,
    ``"here"``, ``"ordinal"``, ``"other"``, ``"category"``, ``"typo"``,
    ``"map"``) and ``took`` the known name a typo was read as.
    """

    words: str
    status: str
    node: str | None = None
    candidates: tuple[str, ...] = ()
    nearest: tuple[str, ...] = ()
    category: str | None = None
    how: str | None = None
    took: str | None = None
    reason: str | None = None

    @property
    def found(self) -> bool:
        return self.status == "found"


class PlaceNames:
    """The room and door names of one topological map (see the module docstring for the rules).

    Parameters
    ----------
    topo : TopoMap or TSM
    """

    def __init__(self, topo: TopoMap | TSM) -> None:
        t = topo.topo if isinstance(topo, TSM) else topo
        self.topo = t
        self._loose: dict[str, list[str]] = {}
        for node_id in t.node_ids():
            self._add_name(node_id, node_id)
        for room in t.rooms.values():
            self._add_name(room.label, room.id)
        categories: dict[str, list[str]] = {}
        for room in t.rooms.values():
            categories.setdefault(key(room.category), []).append(room.id)
        self._categories = {c: tuple(sorted(ids, key=lambda r: natural(t.rooms[r].label))) for c, ids in categories.items()}
        # every way of saying a category of this map -> the category key
        self._category_words: dict[str, str] = {}
        for cat in self._categories:
            for form in (cat, *singular_forms(cat)):
                self._category_words.setdefault(form, cat)
                self._category_words.setdefault(compact(form), cat)
        for cat, words in ROOM_SYNONYMS.items():
            if cat in self._categories:
                for w in words:
                    for form in (w, *singular_forms(w)):
                        self._category_words.setdefault(form, cat)
        self._typo_index: TypoIndex | None = None

    def _add_name(self, name: str, node_id: str) -> None:
        k = key(name)
        for form in dict.fromkeys((k, compact(k))):
            ids = self._loose.setdefault(form, [])
            if node_id not in ids:
                ids.append(node_id)

    # ------------------------------------------------------------------ lookups

    def label(self, node_id: str) -> str:
        """The room label of a room id, or the id itself for a door."""
        room = self.topo.rooms.get(node_id)
        return room.label if room is not None else node_id

    def named(self, node_id: str) -> str:
        """``bedroom_2 (room_8)`` for a room, the id for a door."""
        lbl = self.label(node_id)
        return node_id if lbl == node_id else f"{lbl} ({node_id})"

    def category(self, words: str) -> str | None:
        """The map's category key (``"living room"``) that ``words`` name, plural or synonym, or ``None``."""
        k = key(words)
        return self._category_words.get(k) or self._category_words.get(compact(k))

    def categories(self) -> tuple[str, ...]:
        """The category keys of the map's rooms."""
        return tuple(self._categories)

    def rooms_of_category(self, category_key: str) -> tuple[str, ...]:
        """Room ids of a category key as :meth:`category` returns it, in the natural order of their labels."""
        return self._categories.get(category_key, ())

    def phrases(self) -> dict[str, tuple[str, str]]:
        """Every phrase that names a place of this map, by key: ``(kind, value)``.

        ``kind`` is ``"node"`` (value: the id), ``"category"`` (the category
        key), ``"map"`` or ``"absent"`` (the word). The question fallback looks
        for these phrases in free text.
        """
        out: dict[str, tuple[str, str]] = {}
        for name, ids in self._loose.items():
            if len(ids) == 1:
                out[name] = ("node", ids[0])
        for word, cat in self._category_words.items():
            out.setdefault(word, ("category", cat))
        for word in WHOLE_MAP - {"place", "anywhere", "everywhere"}:
            out.setdefault(word, ("map", word))
        for word in ABSENT_KINDS:
            if self.category(word) is None:
                out.setdefault(word, ("absent", word))
        return out

    # ------------------------------------------------------------------ resolving

    def resolve(self, words: str, here: str | None = None) -> PlaceMatch:
        """Resolve place words (rules in the module docstring); never raises.

        ``here`` is the id of the current room, if one is known.
        """
        t = self.topo
        if words in t.rooms or words in t.doors:
            return PlaceMatch(words, "found", node=words, how="id")
        for room in t.rooms.values():
            if room.label == words:
                return PlaceMatch(words, "found", node=room.id, how="label")
        k = _strip_determiners(key(words))
        if not k:
            return PlaceMatch(words, "unknown")
        if k == "here":
            if here is None:
                return PlaceMatch(words, "no_here")
            return PlaceMatch(words, "found", node=here, how="here")
        m = self._exact(words, k, here)
        if m is not None:
            return m
        typo = self._typos().match(k)
        if typo is not None:
            name, _, _ = typo
            m = self._exact(words, name, here)
            if m is not None and m.status in ("found", "ambiguous", "map", "absent"):
                return PlaceMatch(words, m.status, m.node, m.candidates, (), m.category, "typo", name, m.reason)
        return PlaceMatch(words, "unknown", nearest=self.nearest(words))

    def exact(self, words: str, here: str | None = None) -> PlaceMatch | None:
        """The rules of :meth:`resolve` but typos: a match, or ``None`` where only a typo could match."""
        t = self.topo
        if words in t.rooms or words in t.doors:
            return PlaceMatch(words, "found", node=words, how="id")
        k = _strip_determiners(key(words))
        if not k or k == "here":
            return None
        return self._exact(words, k, here)

    def _exact(self, words: str, k: str, here: str | None) -> PlaceMatch | None:
        """The rules that need no typo: loose names, whole map, ordinals, categories, absent kinds."""
        ids = self._loose.get(k) or self._loose.get(compact(k))
        if ids:
            if len(ids) == 1:
                return PlaceMatch(words, "found", node=ids[0], how="name")
            return PlaceMatch(words, "ambiguous", candidates=tuple(ids), how="name")
        if k in WHOLE_MAP:
            return PlaceMatch(words, "map", how="map")
        m = self._ordinal(words, k.split(), here)
        if m is not None:
            return m
        cat = self.category(k)
        if cat is not None:
            rooms = self._categories[cat]
            if len(rooms) == 1:
                return PlaceMatch(words, "found", node=rooms[0], category=cat, how="category")
            return PlaceMatch(words, "ambiguous", candidates=rooms, category=cat, how="category")
        for form in (k, *singular_forms(k)[:1]):
            if form in ABSENT_KINDS:
                return PlaceMatch(words, "absent", category=form)
        return None

    def _ordinal(self, words: str, parts: list[str], here: str | None) -> PlaceMatch | None:
        """"second bedroom", "bedroom number 2", "last bedroom", "other bedroom"; ``None`` if no such phrase."""
        if len(parts) < 2:
            return None
        position: int | None = None
        other = False
        rest: list[str] = []
        if parts[0] in ORDINALS:
            position, rest = ORDINALS[parts[0]], parts[1:]
        elif parts[0] == "other":
            other, rest = True, parts[1:]
        elif parts[-1].isdigit():
            head = parts[:-1]
            if head and head[-1] in _NUMBER_MARKS:
                head = head[:-1]
            position, rest = int(parts[-1]), head
        if not rest:
            return None
        cat = self.category(" ".join(rest))
        if cat is None:
            return None
        rooms = self._categories[cat]
        noun = cat if len(rooms) == 1 else self._plural_of(cat)
        if other:
            if here is None:
                return PlaceMatch(words, "no_here", category=cat, how="other")
            others = tuple(r for r in rooms if r != here)
            if len(others) == 1 and here in rooms:
                return PlaceMatch(words, "found", node=others[0], category=cat, how="other")
            if not others:
                return PlaceMatch(words, "unknown", category=cat, reason=f"there is only one {cat}")
            return PlaceMatch(words, "ambiguous", candidates=others, category=cat, how="other")
        assert position is not None
        index = position - 1 if position > 0 else len(rooms) + position
        if 0 <= index < len(rooms):
            return PlaceMatch(words, "found", node=rooms[index], category=cat, how="ordinal")
        return PlaceMatch(words, "unknown", category=cat, reason=f"there {'is' if len(rooms) == 1 else 'are'} "
                          f"{len(rooms)} {noun}")

    @staticmethod
    def _plural_of(cat: str) -> str:
        forms = singular_forms(cat)
        return next((f for f in forms if f.endswith("s") and len(f) > len(cat)), cat + "s")

    def _typos(self) -> TypoIndex:
        """Every name a typo may be read as -> what it means (nodes, a category, the map, an absent kind).

        A category of one room means that room, so that its label and its
        category word count as one meaning.
        """
        if self._typo_index is None:
            names: dict[str, Hashable] = {}
            for name, ids in self._loose.items():
                names.setdefault(name, ("node", tuple(ids)))
            for word, cat in self._category_words.items():
                rooms = self._categories[cat]
                names.setdefault(word, ("node", rooms) if len(rooms) == 1 else ("category", cat))
            for word in WHOLE_MAP:
                names.setdefault(word, ("map",))
            for word in ABSENT_KINDS:  # short ones are too near common words ("lift", "life") to take typos
                if self.category(word) is None and len(word) >= 6:
                    names.setdefault(word, ("absent", word))
            self._typo_index = TypoIndex(names)
        return self._typo_index

    def nearest(self, words: str, n: int = 3) -> tuple[str, ...]:
        """The room labels closest in spelling to ``words``, best first."""
        if len(words) > 100:  # no label is that long; spare the matcher the work
            return ()
        return _nearest(key(words), tuple(sorted(r.label for r in self.topo.rooms.values())), n)

    def require(self, words: str, *, here: str | None = None, role: str | None = None, rooms_only: bool = False) -> str:
        """The node id that ``words`` name, or :class:`~tsm_kg.errors.UnknownNodeError` saying why not.

        ``role`` names what the words were for in messages (``"current room"``);
        ``rooms_only`` refuses doors.
        """
        m = self.resolve(words, here)
        what = f"{role} {words!r}" if role else repr(words)
        if m.status == "found":
            assert m.node is not None
            if rooms_only and m.node not in self.topo.rooms:
                raise UnknownNodeError(f"{what} is a door, not a room")
            return m.node
        if m.status == "ambiguous" and m.how == "name":
            ids = ", ".join(m.candidates)
            labels = ", ".join(self.label(c) for c in m.candidates)
            raise UnknownNodeError(f"{what} names several nodes: {ids} ({labels}); say which")
        if m.status == "ambiguous":
            options = " or ".join(self.named(c) for c in m.candidates)
            raise UnknownNodeError(f"{what} is ambiguous: it may be {options}")
        if m.status == "map":
            raise UnknownNodeError(f"{what} is the whole map; name one room")
        if m.status == "no_here":
            raise UnknownNodeError(f"{what} needs the current room, and none is given")
        known = ", ".join(sorted(r.label for r in self.topo.rooms.values()))
        doors = ", ".join(sorted(self.topo.doors, key=natural))
        head = f"{what} names no room of the map" if role else f"no room or door named {words!r}"
        if m.reason:
            head += f": {m.reason}"
        listing = f"known rooms: {known or 'none'}" + (f"; doors: {doors}" if doors and not rooms_only else "")
        hint = f"; nearest: {', '.join(m.nearest)}" if m.nearest else ""
        raise UnknownNodeError(f"{head} ({listing}){hint}")


_DETERMINERS = frozenset("the a an my our your this that".split())


def _strip_determiners(k: str) -> str:
    parts = k.split()
    while len(parts) > 1 and parts[0] in _DETERMINERS:
        parts = parts[1:]
    return " ".join(parts)


@lru_cache(maxsize=4096)
def _nearest(k: str, labels: tuple[str, ...], n: int) -> tuple[str, ...]:
    from rapidfuzz import fuzz, process

    keyed = {key(lbl): lbl for lbl in labels}
    hits = process.extract(k, list(keyed), scorer=fuzz.ratio, limit=n, score_cutoff=50)
    return tuple(keyed[h[0]] for h in hits)

