"""The read-only SPARQL 1.1 endpoint over a TSM, with ``/ask`` and the build's report page.

It sits above :mod:`tsm_kg.qa` (``/ask`` answers questions) and below the
command line (``tsm-kg serve``).
"""
