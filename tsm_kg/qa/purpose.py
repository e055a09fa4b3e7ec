"""What things are for: the affordance table that turns a purpose ("where can I sleep") into objects and rooms.

Each :class:`Affordance` names a purpose, the words that say it, the object
labels that serve it and the room categories that serve it by themselves:

==============  ============================================  ===================================
purpose         words (any inflection)                        served by
==============  ============================================  ===================================
sleep           sleep                                         bed
cook            cook                                          oven, stove; a kitchen
sit             sit, seat                                     chair, sofa, armchair, bench, stool
wash dishes     wash dishes, do the dishes, washing up        sink
hang clothes    hang clothes                                  wardrobe
read            read, books                                   shelf, bookshelf
eat             eat, hungry                                   a table in a dining room or kitchen
work            work                                          desk
watch tv        watch tv, watch television                    tv (with a sofa in the answer)
==============  ============================================  ===================================

A purpose question keeps an intent that exists: "where can I sleep" is
``where`` over the beds, "which rooms have somewhere to hang clothes"
``rooms_with``, "is there somewhere to sit in the corridor" ``exists``, "how
many people can sit at the table" ``count`` (the seats around the table),
"take me somewhere to eat" ``route`` (to the nearest room that serves it).

:func:`match` finds a purpose by its words. A purpose the table lacks
("have a rest") is matched by meaning in :mod:`tsm_kg.qa.resolve`, against
the :attr:`Affordance.phrases` and the map's labels, above a measured
cut-off.

Examples
--------
>>> match("wash the dishes").purpose
'wash dishes'
>>> match("sitting down").labels
('chair', 'sofa', 'armchair', 'bench', 'stool')
>>> match("fly a kite") is None
True
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from tsm_kg.topology.names import key


@dataclass(frozen=True, slots=True)
class Affordance:
    """One purpose and what serves it.

    Parameters
    ----------
    purpose : str
        Its name, as answers say it ("sleep", "wash dishes").
    words : tuple of str
        The phrases that say it; a phrase matches when each of its words
        appears, in any inflection, among the words of the question.
    labels : tuple of str
        Object labels that serve it (any one of them does).
    rooms : tuple of str
        Room categories that serve it by themselves (a kitchen for cooking).
    within : tuple of str
        When given, the labels serve it only in rooms of these categories (a
        table for eating, in a dining room or a kitchen).
    also : tuple of str
        Labels that the answer names beside them (the sofa to watch tv from).
    phrases : tuple of str
        Other ways of saying it, for matching by meaning.
    """

    purpose: str
    words: tuple[str, ...]
    labels: tuple[str, ...]
    rooms: tuple[str, ...] = ()
    within: tuple[str, ...] = ()
    also: tuple[str, ...] = ()
    phrases: tuple[str, ...] = ()


#: The affordance table (see the module docstring).
AFFORDANCES: tuple[Affordance, ...] = (
    Affordance("sleep", ("sleep",), ("bed",), phrases=("go to bed", "get some rest")),
    Affordance("cook", ("cook",), ("oven", "stove"), rooms=("kitchen",), phrases=("make food", "prepare a meal")),
    Affordance("sit", ("sit", "seat"), ("chair", "sofa", "armchair", "bench", "stool"),
               phrases=("sit down", "take a seat")),
    Affordance("wash dishes", ("wash dishes", "do dishes", "washing up"), ("sink",),
               phrases=("do the washing up", "clean the plates")),
    Affordance("hang clothes", ("hang clothes",), ("wardrobe",), phrases=("put clothes away", "store clothes")),
    Affordance("read", ("read", "books"), ("shelf", "bookshelf"), phrases=("find a book",)),
    Affordance("eat", ("eat", "hungry"), ("table",), within=("dining room", "kitchen"), phrases=("have a meal",)),
    Affordance("work", ("work",), ("desk",), phrases=("use a computer", "do homework")),
    Affordance("watch tv", ("watch tv", "watch television"), ("tv",), also=("sofa",), phrases=("watch television",)),
)


def stem(word: str) -> str:
    """A crude stem, enough to meet inflections of the table's words: ``sitting`` -> ``sit``.

    >>> [stem(w) for w in ("sitting", "sleeps", "cooked", "dishes", "washing", "ate")]
    ['sit', 'sleep', 'cook', 'dish', 'wash', 'eat']
    """
    irregular = {"ate": "eat", "eaten": "eat", "slept": "sleep", "sat": "sit", "hung": "hang", "read": "read"}
    if word in irregular:
        return irregular[word]
    for suffix in ("ing", "ed"):
        if word.endswith(suffix) and len(word) > len(suffix) + 2:
            base = word[: -len(suffix)]
            if len(base) > 2 and base[-1] == base[-2]:  # sitting -> sitt -> sit
                base = base[:-1]
            return base
    if word.endswith(("shes", "ches", "xes", "sses")):
        return word[:-2]
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        return word[:-1]
    return word


def _stems(text: str) -> list[str]:
    return [stem(w) for w in re.findall(r"[a-z0-9]+", key(text))]


def match(words: str) -> Affordance | None:
    """The affordance whose words appear in ``words`` (the longest phrase wins), or ``None``."""
    have = set(_stems(words))
    best: tuple[int, Affordance] | None = None
    for a in AFFORDANCES:
        for phrase in a.words:
            need = _stems(phrase)
            if all(n in have for n in need) and (best is None or len(need) > best[0]):
                best = (len(need), a)
    return best[1] if best else None


def by_name(purpose: str) -> Affordance:
    """The affordance of a purpose name; ``KeyError`` if the table has none."""
    for a in AFFORDANCES:
        if a.purpose == purpose:
            return a
    raise KeyError(purpose)
