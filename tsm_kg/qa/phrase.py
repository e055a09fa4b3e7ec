"""English for answers: plurals, lists, counts and the sentences that say what was not found.

Nothing here looks at a map or runs a query: functions take words and ids
and give text, so that the wording of answers is in one place.

Examples
--------
>>> plural("shelf", 2), plural("sofa", 2), plural("tv", 1)
('shelves', 'sofas', 'tv')
>>> counted(["chair", "chair", "table"])
'2 chairs and table'
>>> join(["a", "b", "c"], "or")
'a, b or c'
>>> be(1), be(3)
('is', 'are')
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence

from tsm_kg.topology.names import key

#: Plain words for each relation predicate.
PREDICATE_WORDS = {
    "on": "on",
    "in": "in",
    "next_to": "next to",
    "near": "near",
    "under": "under",
    "below": "below",
    "above": "above",
    "behind": "behind",
    "in_front_of": "in front of",
    "has_part": "part of",
}

_IRREGULAR_PLURALS = {"shelf": "shelves", "person": "people", "knife": "knives", "leaf": "leaves"}

#: Questions that the help text offers.
EXAMPLES = (
    "how do I get to bedroom_2",
    "what is on the table",
    "where is the tv",
    "how many chairs are in dining_room_1",
    "where can I sleep",
    "describe the kitchen",
)


def word(label: str) -> str:
    """A label as a word: ``coffee_table`` -> ``coffee table``."""
    return key(label) or label


def plural(label: str, n: int) -> str:
    """The label as a word, plural unless ``n`` is 1."""
    w = word(label)
    if n == 1:
        return w
    head, _, last = w.rpartition(" ")
    prefix = f"{head} " if head else ""
    if last in _IRREGULAR_PLURALS:
        return prefix + _IRREGULAR_PLURALS[last]
    if last.endswith(("s", "x", "ch", "sh")):
        return w + "es"
    if last.endswith("y") and last[-2:-1] not in "aeiou":
        return w[:-1] + "ies"
    return w + "s"


def be(n: int) -> str:
    return "is" if n == 1 else "are"


def join(parts: Sequence[str], conjunction: str = "and") -> str:
    """``a, b and c``."""
    parts = list(parts)
    if not parts:
        return ""
    if len(parts) == 1:
        return parts[0]
    return ", ".join(parts[:-1]) + f" {conjunction} " + parts[-1]


def counted(labels: Iterable[str]) -> str:
    """``"2 chairs and table"``, in first-seen order."""
    counts = Counter(labels)
    return join([(plural(lbl, n) if n == 1 else f"{n} {plural(lbl, n)}") for lbl, n in counts.items()])


def number(n: int, label: str) -> str:
    """``"no chairs"``, ``"1 chair"``, ``"3 chairs"``."""
    return f"{n if n else 'no'} {plural(label, n)}"


def predicate_words(predicate: str) -> str:
    return PREDICATE_WORDS.get(predicate, predicate.replace("_", " "))


def quoted(text: str, limit: int = 60) -> str:
    """``'text'``, cut to ``limit`` characters."""
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


def took(said: str, meant: str) -> str:
    """``I took 'kitchn' as kitchen_1.``: what a loose reading understood, said before the answer."""
    return f"I took {quoted(said)} as {meant}."


def did_you_mean(options: Sequence[str]) -> str:
    return f" Did you mean the {join([word(o) for o in options], 'or the')}?" if options else ""


def no_such_object(words: str, suggest: Sequence[str] = ()) -> str:
    """``I know of no computer in this map. Did you mean the laptop?``"""
    return f"I know of no {word(words)} in this map.{did_you_mean(suggest)}"


def no_such_place(words: str) -> str:
    """``There is no bathroom in this map.``"""
    return f"There is no {word(words)} in this map."


def unknown_place(words: str, nearest: Sequence[str], reason: str | None = None) -> str:
    why = f": {reason}" if reason else ""
    hint = f" Nearest room labels: {', '.join(nearest)}." if nearest else ""
    return f"I do not know a place called {quoted(words)}{why}.{hint}"


def which_one(words: str, options: Sequence[str]) -> str:
    """``Which bedroom do you mean: bedroom_1 (room_6) or bedroom_2 (room_8)?``"""
    return f"Which {word(words)} do you mean: {join(list(options), 'or')}?"


NO_HERE = ("I do not know where you are: say where from (\"from kitchen_1\"), "
           "or give the current room (tsm-ask --here ROOM, or here= in Python).")


def summary(room_labels: Sequence[str], object_labels: Sequence[str]) -> str:
    """``The map knows 8 rooms (...) and objects such as ...``."""
    room_text = ", ".join(room_labels[:12]) + (" and more" if len(room_labels) > 12 else "")
    labels = sorted(object_labels)
    label_text = ", ".join(labels[:15]) + (" and more" if len(labels) > 15 else "")
    text = f"The map knows {len(room_labels)} rooms ({room_text})"
    if labels:
        text += f" and objects such as {label_text}"
    return text + "."


def not_understood(reason: str, near: Sequence[str]) -> str:
    hint = f" Did you mean {join([repr(n) for n in near][:4], 'or')}?" if near else ""
    examples = "; ".join(f"'{e}'" for e in EXAMPLES)
    return f"Sorry, I did not understand: {reason}.{hint} I can answer questions such as {examples}."


def restate(intent: object) -> str:
    """A question read loosely, said back plainly: ``where is the cup``, ``the way from kitchn to bedroom 2``."""
    get = lambda name: getattr(intent, name, None)  # noqa: E731 - a short accessor
    room = f" in {get('room')}" if get("room") else ""
    source = f" from {get('source')}" if get("source") else ""
    thing = get("object") or get("purpose") or ""
    name = getattr(intent, "name", "unknown")
    if name == "route":
        return f"the way to {get('target') or 'somewhere to ' + (get('purpose') or '')}{source}"
    if name == "distance":
        return f"the distance to {get('target')}{source}"
    if name == "objects_on":
        return f"what is on the {thing}{room}"
    if name == "objects_in":
        return f"what is in {get('room')}"
    if name == "relation":
        if get("subject") and not get("object"):
            return f"what the {get('subject')} is {predicate_words(get('predicate') or 'on')}{room}"
        if get("subject"):
            return f"how the {get('subject')} and the {get('object')} are related{room}"
        return f"what is {predicate_words(get('predicate') or 'near')} the {thing}{room}"
    if name == "where":
        return f"where one can {thing}" if get("purpose") else f"where the {thing} is"
    if name == "rooms_with":
        return f"which rooms have {'somewhere to ' if get('purpose') else ''}{thing}"
    if name == "count":
        return f"how many {thing}{room}"
    if name == "exists":
        if get("purpose"):
            return f"is there somewhere to {thing}{room}"
        return f"{'are' if thing.endswith('s') else 'is'} there {thing}{room}"
    if name == "list_rooms":
        return f"which {get('category') or 'rooms'} there are"
    if name == "describe":
        return f"what {get('room')} is like"
    if name == "changes":
        kind = {"moved": "moved", "added": "is new", "removed": "is gone"}.get(get("change") or "", "changed")
        since = f" since {get('since')}" if get("since") else ""
        return f"whether the {thing} {kind}{since}" if thing else f"what {kind}{room}{since}"
    if name == "last_seen":
        return f"where and when the {thing} was last seen"
    return name
