"""The exception tree of tsm-kg.

Every error a user can cause is a :class:`TsmError`; its message names the
file, field, node or value at fault, so the command line can print it as one
line. This module imports nothing, so every other module may import it.
"""

from __future__ import annotations


class TsmError(Exception):
    """Base class of every error a user can cause."""


class FormatError(TsmError):
    """A file does not follow its format (FORMATS.md): names file and field."""


class MapError(FormatError):
    """A ROS map_server map (YAML or image) is missing, unreadable or invalid."""


class AnnotationError(FormatError):
    """A topology annotation is invalid: a bad key, a room on an obstacle, a door that does not resolve."""


class ConfigError(FormatError):
    """A build configuration is invalid."""


class SequenceError(FormatError):
    """An RGB-D sequence or exploration log cannot be read."""


class UnknownNodeError(TsmError, KeyError):
    """A node id, label or word names nothing in the map."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class NoRouteError(TsmError):
    """Two nodes are not connected (in the grid or in the topological graph)."""


class QuestionError(TsmError):
    """A question cannot be understood."""


class QueryError(TsmError):
    """A SPARQL query is malformed, unknown by name, or failed."""


class ModelError(TsmError):
    """A learned model (weights, vocabulary) cannot be loaded."""


class VGFormatError(FormatError):
    """A Visual Genome file is missing or does not follow the public format."""


class QueryTimeout(QueryError):
    """A query ran past the server's time limit and was stopped."""


class ServerError(TsmError):
    """The endpoint cannot start: a bad setting, or an address that is in use or unknown."""


class PushError(TsmError):
    """A Graph Store request failed: names the URL and the HTTP status (or the network error)."""


class BagError(FormatError):
    """A ROS bag cannot be read or lacks what an import needs: names the bag, topic, frame or message."""


class DetectionsError(FormatError):
    """A folder of detector outputs (FORMATS.md 9) is malformed: names the file, entry and field."""


class DsgError(FormatError):
    """A Spark-DSG scene graph file cannot be read or turned into a TSM: names the file and node."""


class OutputError(TsmError):
    """An output path cannot be written or must not be replaced: names the path and why."""


class UpdateError(TsmError):
    """A new recording cannot update a build (``tsm-kg update``): names the build, room, time or topology change."""
