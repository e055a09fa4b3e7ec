"""A small SPARQL tokenizer: what the reasoning rules and the endpoint need to read query text safely.

It splits a query into IRIs, literals, variables, prefixed names, keywords,
numbers and punctuation, dropping blanks and comments, so that a keyword
inside a string literal, an IRI or a comment is never mistaken for one
(``SERVICE`` in ``"a SERVICE b"`` is a literal, not a federated call).

Examples
--------
>>> [t[1] for t in tokens('SELECT * { ?s <x:p> "SERVICE" } # SERVICE')]
['SELECT', '*', '{', '?s', '<x:p>', '"SERVICE"', '}']
>>> keywords("select * { service <http://h/> { ?s ?p ?o } }") & {"SERVICE"}
{'SERVICE'}
"""

from __future__ import annotations

import re

__all__ = ["tokens", "keywords", "RDF_TYPE_IRI"]

_TOKEN = re.compile(r"""
    (?P<ws>\s+|\#[^\n]*)
  | (?P<iri><[^<>"{}|^`\\\s]*>)
  | (?P<lit>(?:"(?:[^"\\\n]|\\.)*"|'(?:[^'\\\n]|\\.)*')(?:\^\^(?:<[^<>"{}|^`\\\s]*>|[A-Za-z][\w.-]*:[\w-]*)|@[A-Za-z-]+)?)
  | (?P<var>[?$]\w+)
  | (?P<pname>(?:[A-Za-z][\w.-]*)?:(?:[\w-]+(?:\.+[\w-]+)*)?)
  | (?P<word>[A-Za-z_]\w*)
  | (?P<num>[+-]?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?)
  | (?P<punct>.)
""", re.VERBOSE | re.DOTALL)
RDF_TYPE_IRI = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"


def tokens(text: str) -> list[tuple[str, str, int, int]]:
    """(kind, text, start, end) of each token of a SPARQL text, blanks and comments left out."""
    return [(m.lastgroup, m.group(), m.start(), m.end()) for m in _TOKEN.finditer(text) if m.lastgroup != "ws"]




def keywords(text: str) -> set[str]:
    """The upper-cased bare words of a SPARQL text (keywords and function names), literals and IRIs left out."""
    return {value.upper() for kind, value, _, _ in tokens(text) if kind == "word"}
