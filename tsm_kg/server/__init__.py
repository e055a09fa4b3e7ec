"""The read-only SPARQL 1.1 endpoint over a TSM, with ``/ask`` and the build's report page.

It sits above :mod:`tsm_kg.api` (``/ask`` answers questions with a
:class:`~tsm_kg.api.KnowledgeMap`) and below the command line (``tsm-kg
serve``). Four modules:

* :mod:`~tsm_kg.server.negotiate`: which media type answers a request;
* :mod:`~tsm_kg.server.results`: a query run and its answer written by pyoxigraph;
  :mod:`~tsm_kg.server.policy`: which query texts are refused (updates, SERVICE);
* :mod:`~tsm_kg.server.workers`: the processes that run queries and questions under
  time and memory limits;
* :mod:`~tsm_kg.server.http`: connections, requests, routes and the server object.
"""

from tsm_kg.server.http import MAX_BODY_BYTES, MAX_RESULTS, MAX_WORKERS, SparqlServer, make_server, serve
from tsm_kg.server.negotiate import GRAPH_TYPES, SOLUTION_TYPES

__all__ = ["SparqlServer", "make_server", "serve", "SOLUTION_TYPES", "GRAPH_TYPES", "MAX_BODY_BYTES",
           "MAX_WORKERS", "MAX_RESULTS"]
