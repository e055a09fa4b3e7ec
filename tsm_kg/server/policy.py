"""What a query sent to the endpoint may do: read the loaded map, nothing else.

Two kinds of query text are refused before they run:

* a SPARQL Update (``INSERT``, ``DELETE``, ``LOAD``, ``CLEAR``, ...): the
  endpoint is read-only (403);
* a federated query (``SERVICE``, ``SERVICE SILENT``): pyoxigraph would open
  an HTTP connection to the IRI it names, so a client could make the server
  call any address it can reach, server-side request forgery (400).

``SERVICE`` is found as a keyword by the SPARQL tokenizer
(:mod:`tsm_kg.kg.sparqltok`), so the word inside a literal, an IRI or a
comment is no reason to refuse. The text is read with its ``\\u`` and ``\\U``
escapes both as sent and decoded, since SPARQL 1.1 (19.2) lets a parser
decode them before it reads keywords.

``FROM``, ``FROM NAMED`` and the protocol's ``default-graph-uri`` and
``named-graph-uri`` need no refusal: pyoxigraph reads them as names of
graphs already in the store and never fetches them. A test listens on the
named address and checks that nothing connects.

Examples
--------
>>> refusal('SELECT * { ?s ?p "SERVICE <http://x/>" }') is None
True
>>> refusal("SELECT * { service silent <http://10.0.0.1/sparql> { ?s ?p ?o } }")[0]
400
>>> refusal("PREFIX ex: <http://ex/> # a comment\\nLOAD <http://ex/data>")[0]
403
>>> outer_limit("SELECT * { { SELECT * { ?s ?p ?o } LIMIT 900 } } LIMIT 20 # LIMIT 5")
20
>>> outer_limit("SELECT * { ?s ?p ?o } ORDER BY ?s") is None
True
"""

from __future__ import annotations

import re

from tsm_kg.kg import sparqltok

__all__ = ["READ_ONLY_MESSAGE", "refusal", "is_update", "has_dataset_clause", "outer_limit"]

READ_ONLY_MESSAGE = "this endpoint is read-only: SPARQL Update is refused"
SERVICE_MESSAGE = ("SERVICE is refused: this endpoint never opens connections to other servers "
                   "(a federated query would let any client make it call any address)")

_UPDATE_KEYWORDS = frozenset({"INSERT", "DELETE", "LOAD", "CLEAR", "CREATE", "DROP", "COPY", "MOVE", "ADD", "WITH"})
# The prologue (blanks, comments, BASE and PREFIX declarations) and the word after it, anchored at the start.
_HEAD = re.compile(r"(?:\s+|\#[^\n]*|BASE\s*<[^>]*>|PREFIX\s+[\w.\-]*:\s*<[^>]*>)*([A-Za-z]+)", re.IGNORECASE)
_ESCAPE = re.compile(r"\\u([0-9A-Fa-f]{4})|\\U([0-9A-Fa-f]{8})")
# String literals (long forms first), IRIs and comments: what can hide a keyword-like word.
_NOISE = re.compile(r'''"""(?:[^"\\]|\\.|"(?!""))*"""|\'\'\'(?:[^'\\]|\\.|'(?!''))*\'\'\''''
                    r'''|"(?:[^"\\\n]|\\.)*"|'(?:[^'\\\n]|\\.)*'|<[^<>"{}|^`\\\s]*>|\#[^\n]*''', re.DOTALL)
_LIMIT = re.compile(r"(?<![?$\w:.])LIMIT\s+(\d+)", re.IGNORECASE)


def _decoded(text: str) -> str:
    def char(m: re.Match[str]) -> str:
        code = int(m.group(1) or m.group(2), 16)
        return chr(code) if code <= 0x10FFFF and not 0xD800 <= code <= 0xDFFF else m.group(0)

    return _ESCAPE.sub(char, text)


def _readings(text: str) -> tuple[str, ...]:
    return (text, _decoded(text)) if "\\u" in text or "\\U" in text else (text,)


def is_update(text: str) -> bool:
    """Whether ``text`` reads as a SPARQL Update: its first word after the prologue is an update keyword."""
    for reading in _readings(text):
        m = _HEAD.match(reading)
        if m is not None and m.group(1).upper() in _UPDATE_KEYWORDS:
            return True
    return False


def _has_service(text: str) -> bool:
    for reading in _readings(text):
        # Every SERVICE keyword holds the letters "service", so text without them needs no tokenizing.
        if "service" in reading.lower() and any(
            kind == "word" and value.upper() == "SERVICE" for kind, value, _, _ in sparqltok.tokens(reading)
        ):
            return True
    return False


def has_dataset_clause(text: str) -> bool:
    """Whether the query names its own dataset (``FROM`` or ``FROM NAMED``), which then wins over the server's."""
    return "from" in text.lower() and any(
        kind == "word" and value.upper() == "FROM" for kind, value, _, _ in sparqltok.tokens(text))


def refusal(text: str) -> tuple[int, str] | None:
    """``(status, message)`` if the query text must not run, else ``None``."""
    if is_update(text):
        return 403, READ_ONLY_MESSAGE
    if _has_service(text):
        return 400, SERVICE_MESSAGE
    return None


def outer_limit(text: str) -> int | None:
    """The query's own top-level ``LIMIT``, or ``None`` when it has none this reading can be sure of.

    Literals, IRIs and comments are blanked first; a ``LIMIT`` after the last
    closing brace is then outside every group and subquery. A query whose
    limit this does not find (one ending in a ``VALUES`` block, say) is only
    answered the slower way, never wrongly.
    """
    if "limit" not in text.lower():
        return None
    plain = _NOISE.sub(" ", text)
    m = _LIMIT.search(plain, plain.rfind("}") + 1)
    return int(m.group(1)) if m else None
