"""Questions in plain words -> :class:`Intent`: normalise the text, parse it with the grammar, read the slots.

The grammar lives in ``grammar/question.lark`` (a data file users may
extend); the alias of each of its alternatives names the intent of FORMATS.md
section 7. Parsing uses lark's LALR parser with the contextual lexer
(about 50 microseconds a question) and lark's grammar cache, so that the
question command starts fast.

Before parsing, :func:`normalise` makes the many ways of saying one thing
look alike: case, punctuation, contractions, articles and filler do not
matter. Words are kept as they were said in the slots of the
:class:`Intent` ("chairs", "bedroom 2"); judging them against a map is the
job of :mod:`tsm_kg.qa.resolve`.

Examples
--------
>>> parse("How do I get to Bedroom 2?")
Intent(name='route', target='bedroom 2', source=None, room=None, object=None, predicate=None, category=None, subject=None, purpose=None, change=None, since=None)
>>> parse("what's on the nightstand in bedroom_2").slots()
{'room': 'bedroom_2', 'object': 'nightstand'}
>>> parse("What's gone from the living room since yesterday?").slots()
{'room': 'living room', 'change': 'removed', 'since': 'yesterday'}
>>> parse("Hmm, the colour of money?").name
'unknown'
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field, fields
from functools import cache
from typing import Any

from tsm_kg.resources import data_file

#: Every intent name a question can parse to (FORMATS.md section 7).
INTENTS: tuple[str, ...] = (
    "route",
    "distance",
    "objects_on",
    "objects_in",
    "where",
    "rooms_with",
    "count",
    "exists",
    "relation",
    "list_rooms",
    "describe",
    "changes",
    "last_seen",
    "unknown",
)

#: The kinds of change a ``changes`` question may ask for (FORMATS.md 10's lists: moved, added, removed).
CHANGES: tuple[str, ...] = ("moved", "added", "removed")

#: Spatial relations the grammar can name, as scene-graph predicate names.
PREDICATES: tuple[str, ...] = ("next_to", "near", "under", "below", "above", "behind", "in_front_of")

_SLOTS = ("target", "source", "room", "object", "predicate", "category", "subject", "purpose", "change", "since")


@dataclass(frozen=True, slots=True)
class Intent:
    """What a question asks, with its slots as the words that were said.

    Parameters
    ----------
    name : str
        One of :data:`INTENTS`.
    target, source : str or None
        Place words of a route or distance (``"bedroom 2"``, ``"here"``);
        a missing ``source`` means the current room.
    room : str or None
        The room an object question is about (``objects_in``,
        ``describe``) or restricted to (``count``, ``exists``, ...).
    object : str or None
        Object words as said, plural or not (``"chairs"``).
    predicate : str or None
        A spatial relation as a scene-graph predicate name (``"next_to"``).
    category : str or None
        A room category to list (``"bedrooms"``).
    subject : str or None
        The object a relation is asked about, as said: ``"tv"`` in "how is the
        tv related to the tv stand", ``"book"`` in "what is the book on".
    purpose : str or None
        What someone wants to do, as said (``"sleep"``, ``"sit at"``), for
        :mod:`tsm_kg.qa.purpose`.
    change : str or None
        For ``changes``: the kind of change asked for, one of :data:`CHANGES`
        (``None``: every kind).
    since : str or None
        For ``changes``: since when, as said (``"yesterday"``, ``"2024_12_16"``,
        ``"last two days"``), read by :mod:`tsm_kg.qa.when`; ``None``: what the
        latest recording found.
    text : str
        The normalised question the grammar saw.
    reason : str or None
        For ``unknown``: what was not understood.
    via : str
        ``"grammar"``, or ``"fallback"`` for an intent read by
        :mod:`tsm_kg.qa.fallback`.
    """

    name: str
    target: str | None = None
    source: str | None = None
    room: str | None = None
    object: str | None = None
    predicate: str | None = None
    category: str | None = None
    subject: str | None = None
    purpose: str | None = None
    change: str | None = None
    since: str | None = None
    text: str = field(default="", repr=False, compare=False)
    reason: str | None = field(default=None, repr=False, compare=False)
    via: str = field(default="grammar", repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.name not in INTENTS:
            raise ValueError(f"unknown intent {self.name!r}; expected one of {INTENTS}")
        if self.change is not None and self.change not in CHANGES:
            raise ValueError(f"unknown change {self.change!r}; expected one of {CHANGES}")

    def slots(self) -> dict[str, str]:
        """The slots that are set, by name."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name in _SLOTS and getattr(self, f.name)}


# --------------------------------------------------------------------------- normalisation

# Contractions first, while apostrophes are still there. "'s" after a
# question word is "is"; any other "'s" is a possessive and just goes.
_IS_WORDS = r"what|where|how|there|that|it|here|who|which|this"
_CONTRACTIONS: tuple[tuple[re.Pattern[str], str], ...] = tuple(
    (re.compile(p), r)
    for p, r in (
        (r"\bcan'?t\b", "can not"),
        (r"\bcannot\b", "can not"),
        (r"\bwon'?t\b", "will not"),
        (r"n't\b", " not"),
        (rf"\b({_IS_WORDS})'s\b", r"\1 is"),
        (r"\b(whats|wheres|hows|theres)\b", lambda m: m.group(1)[:-1] + " is"),  # type: ignore[list-item]
        (r"'re\b", " are"),
        (r"\bi'm\b", "i am"),
        (r"'ve\b", " have"),
        (r"'ll\b", " will"),
        (r"'d\b", " would"),
        (r"'s\b", ""),
    )
)

# An ISO date (and time) said in a question stays one word for the grammar: "2024-12-16t09:30z" ->
# "2024_12_16t09_30z" (tsm_kg.qa.when reads it back); punctuation would split it otherwise.
_ISO = re.compile(r"\b(\d{4})-(\d{2})-(\d{2})(?:[t ](\d{2}):(\d{2})(?::(\d{2}))?(?:\.\d+)?)?(z)?\b")


def _iso_word(m: re.Match[str]) -> str:
    date = "_".join(m.group(i) for i in (1, 2, 3))
    clock = "_".join(g for g in (m.group(4), m.group(5), m.group(6)) if g)
    return date + (f"t{clock}" if clock else "") + (m.group(7) or "")


# Whole phrases that mean the current room.
_HERE = re.compile(
    r"\b(?:(?:this|current|my current) room|room (?:i am|we are) in|where (?:i am|we are)(?: now)?)\b"
)
_WHAT_IS_HERE = re.compile(r"^(what (?:is|are)(?: there)?) here$")
# "where am I" asks which room is here
_WHERE_AM_I = re.compile(r"\b(?:where am i|which room am i in|what room am i in|where are we)\b")
# "to where the fridge is" is "to the fridge"
_TO_WHERE = re.compile(r"\bto where (?:the |a |my )?(.+?) (?:is|are)\b")
# "get back to" is "get to"
_BACK = re.compile(r"\b(get|go|come|head|take me|bring me) back\b")
# chat shorthand
_SHORT = {"r": "are", "u": "you", "pls": "please", "plz": "please", "thx": "thanks"}
_SHORTHAND = re.compile(r"\b(?:r|u|pls|plz|thx)\b")

#: Words dropped wherever they occur: articles, determiners, politeness.
DROPPED_WORDS = frozenset(
    "the a an any some all every each my your our please kindly exactly actually currently".split()
)

#: Phrases dropped at the start of a question (repeatedly) and at its end.
LEADING_FILLER: tuple[tuple[str, ...], ...] = tuple(
    tuple(p.split())
    for p in (
        "hey", "hi", "hello", "ok", "okay", "so", "well", "robot", "excuse me", "sorry", "quick question",
        "can you", "could you", "would you", "will you", "can u", "do you know", "i want to know",
        "i would like to know", "i need to know", "i wonder", "let me know", "tell me", "show me",
        "give me", "find out", "now",
    )
)
TRAILING_FILLER: tuple[tuple[str, ...], ...] = tuple(
    tuple(p.split()) for p in ("thanks", "thank you", "now", "right now", "for me", "again")
)


def normalise(question: str) -> str:
    """Return the question as the grammar expects it: lower-case words separated by single spaces.

    Case, accents, punctuation, contractions, articles and filler words are
    removed or made uniform; underscores and digits stay, so ids such as
    ``bedroom_2`` survive.

    Examples
    --------
    >>> normalise("Can you tell me what's on the TV-stand, please?")
    'what is on tv stand'
    >>> normalise("Tell me about the kitchen!")
    'tell me about kitchen'
    >>> normalise("What is in this room?")
    'what is in here'
    """
    text = unicodedata.normalize("NFKD", question)
    text = "".join(c for c in text if not unicodedata.combining(c)).lower()
    text = re.sub(r"[\u2018\u2019\u02bc`\u00b4]", "'", text)
    for pattern, repl in _CONTRACTIONS:
        text = pattern.sub(repl, text)
    text = _ISO.sub(_iso_word, text)
    text = re.sub(r"[^a-z0-9_]+", " ", text)
    text = _HERE.sub("here", " ".join(text.split()))
    text = _SHORTHAND.sub(lambda m: _SHORT[m.group(0)], text)
    text = _BACK.sub(r"\1", text)
    text = _TO_WHERE.sub(r"to \1", text)
    text = _WHERE_AM_I.sub("where is here", text)
    words = [w for w in text.split() if w not in DROPPED_WORDS]
    words = _strip_leading(words)
    words = _strip_trailing(words)
    # "isn't there a lamp ...?" asks the same as "is there a lamp ...?"
    if len(words) > 2 and words[0] in ("is", "are", "does", "do") and words[1] == "not":
        del words[1]
    text = " ".join(words)
    return _WHAT_IS_HERE.sub(r"\1 in here", text)


def _strip_leading(words: list[str]) -> list[str]:
    changed = True
    while changed and words:
        changed = False
        for phrase in LEADING_FILLER:
            n = len(phrase)
            if tuple(words[:n]) == phrase and not (phrase == ("tell", "me") and words[n : n + 1] == ["about"]):
                words = words[n:]
                changed = True
                break
    return words


def _strip_trailing(words: list[str]) -> list[str]:
    changed = True
    while changed and words:
        changed = False
        for phrase in TRAILING_FILLER:
            n = len(phrase)
            if len(words) > n and tuple(words[-n:]) == phrase:
                words = words[:-n]
                changed = True
                break
    return words


# --------------------------------------------------------------------------- parsing


class _WholeWords:
    """A lark post-lexer that only asks for WORD in every parser state.

    The contextual lexer tries only the terminals a state accepts; where WORD
    is not among them a keyword matched the start of a longer word ("list0"
    read as "list" then "0", "whereis" as "where is"). With WORD always tried,
    lark's rule of keywords (a word equal to a keyword is that keyword) applies
    to whole words only.
    """

    always_accept = ("WORD",)

    def process(self, stream: Any) -> Any:
        return stream


@cache
def parser() -> Any:
    """The grammar's LALR parser (built once; lark caches the analysis on disk where it can)."""
    from lark import Lark

    path = data_file("grammar", "question.lark")
    return Lark(
        path.read_text(encoding="utf-8"),
        parser="lalr",
        lexer="contextual",
        postlex=_WholeWords(),
        cache=True,
        maybe_placeholders=False,
    )


def _slot(name: str) -> Any:
    def method(self: Any, children: list[Any]) -> tuple[str, str]:
        return (name, children[0])

    return method


def _predicate(name: str) -> Any:
    def method(self: Any, children: list[Any]) -> tuple[str, str]:
        return ("predicate", name)

    return method


def _intent(name: str) -> Any:
    def method(self: Any, children: list[Any]) -> Intent:
        return Intent(name, **dict(children))

    return method


def _change(kind: str | None) -> Any:
    def method(self: Any, children: list[Any]) -> Intent:
        return Intent("changes", change=kind, **dict(children))

    return method


def _transformer_class() -> type:
    from lark import Transformer

    namespace: dict[str, Any] = {
        "name": lambda self, words: " ".join(str(w) for w in words),
        "target": _slot("target"),
        "source": _slot("source"),
        "room": _slot("room"),
        "obj": _slot("object"),
        "category": _slot("category"),
        "subject": _slot("subject"),
        "purpose": _slot("purpose"),
        "on_support": lambda self, children: ("predicate", "on"),
        "since": _slot("since"),
        "since_last": lambda self, children: ("since", "last " + children[0]),
        "since_yesterday": lambda self, children: ("since", "yesterday"),
        "since_today": lambda self, children: ("since", "today"),
        "changes_added": _change("added"),
        "changes_removed": _change("removed"),
        "changes_moved": _change("moved"),
        "start": lambda self, children: children[0],
    }
    namespace.update({p: _predicate(p) for p in PREDICATES})
    namespace.update({i: _intent(i) for i in INTENTS if i != "unknown"})
    return type("IntentTransformer", (Transformer,), namespace)


@cache
def _transformer() -> Any:
    return _transformer_class()()


def parse(question: str) -> Intent:
    """Return the :class:`Intent` of a question; never raises for any text.

    A question the grammar does not accept is ``Intent("unknown")`` with
    ``reason`` saying where understanding stopped.
    """
    from lark.exceptions import UnexpectedInput

    text = normalise(question)
    if not text:
        return Intent("unknown", text=text, reason="the question is empty")
    try:
        tree = parser().parse(text)
    except UnexpectedInput as exc:
        return Intent("unknown", text=text, reason=_reason(text, exc))
    intent = _transformer().transform(tree)
    return _with_text(intent, text)


def _with_text(intent: Intent, text: str) -> Intent:
    values = {f.name: getattr(intent, f.name) for f in fields(intent)}
    values["text"] = text
    return Intent(**values)


def with_fields(intent: Intent, **changes: Any) -> Intent:
    """A copy of ``intent`` with some fields changed (``name``, slots, ``text``, ``reason``, ``via``)."""
    values = {f.name: getattr(intent, f.name) for f in fields(intent)}
    values.update(changes)
    return Intent(**values)


def _reason(text: str, exc: Any) -> str:
    token = getattr(exc, "token", None)
    if getattr(token, "type", None) == "$END":
        return f"the question {_quote(text)} stops before it says what it asks"
    pos = getattr(exc, "pos_in_stream", None)
    if pos is None:
        token = getattr(exc, "token", None)
        pos = getattr(token, "start_pos", None)
    if pos is None or pos >= len(text):
        return f"the question {_quote(text)} stops before it says what it asks"
    head, tail = text[:pos].strip(), text[pos:].strip()
    if not head:
        return f"the question {_quote(text)} does not start like a question I know"
    return f"I understood {_quote(head)} but not what follows: {_quote(tail)}"


def _quote(text: str, limit: int = 60) -> str:
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")
