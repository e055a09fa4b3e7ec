"""Questions in plain words about a TSM.

:mod:`~tsm_kg.qa.parse` turns a question into an :class:`~tsm_kg.qa.parse.Intent`
with the grammar ``grammar/question.lark``; :mod:`~tsm_kg.qa.fallback` reads
what the grammar does not take (misspelt question words, then the intent by
the nearest examples of the phrase bank, :mod:`~tsm_kg.qa.bank`). Place words
are resolved by :mod:`tsm_kg.topology.names`, object words and purposes by
:mod:`~tsm_kg.qa.resolve` (with :mod:`~tsm_kg.qa.lexicon` and the affordance
table of :mod:`~tsm_kg.qa.purpose`); :mod:`~tsm_kg.qa.answer` answers by a route
search or named SPARQL queries, in the English of :mod:`~tsm_kg.qa.phrase`, as
an :class:`~tsm_kg.qa.answer.Answer` (FORMATS.md section 7). The usual entry
point is ``tsm_kg.load(path).ask(question, here=None)``.
"""
