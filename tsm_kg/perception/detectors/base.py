"""The detector interface: a frame in; boxes, optional masks, top-k labels and relations out.

Every backend turns one :class:`~tsm_kg.perception.geometry.Frame` into one
:class:`FrameDetections`. Backends are looked up by name, like rdflib's
plugins: :func:`get_detector` imports a backend's module only when that
backend is asked for, so choosing ``scannet-labels`` never imports torch.

A backend registers itself with the :func:`register` decorator; the
built-in ones are also listed in ``_BUILTIN`` (name -> module) so that they
can be found before their module is imported.

Examples
--------
>>> @register("always-empty")
... class Empty:
...     name = "always-empty"
...     def detect(self, frame):
...         return FrameDetections(frame.index, ())
>>> get_detector("always-empty").detect(type("F", (), {"index": 7})()).frame_index
7
>>> get_detector("no-such")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
tsm_kg.errors.ConfigError: unknown detector 'no-such'; known detectors: always-empty, depthseg+classifier, fnet, scannet-labels, torch-rcnn
>>> _REGISTRY.pop("always-empty") is Empty
True
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from tsm_kg.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover - typing only
    from tsm_kg.model.frame import Frame

__all__ = ["Detection", "FrameDetections", "Detector", "register", "get_detector", "known_detectors"]

Box = tuple[float, float, float, float]


@dataclass(frozen=True, eq=False)
class Detection:
    """One detected object in one frame.

    Attributes
    ----------
    box : tuple of 4 floats
        ``(x0, y0, x1, y1)`` in colour pixels; ``x1, y1`` are exclusive, so a
        box covering exactly pixel column 3 is ``(3, ., 4, .)``.
    labels : tuple of (str, float)
        The top-k ``(label, score)`` pairs, best first; never empty.
    mask : ndarray, shape (H, W), bool, or None
        The object's pixels at colour resolution, where the backend knows them.
    instance : int or None
        An id the backend keeps for the same physical object across frames
        (ScanNet's ``instance-filt`` id); ``None`` for learned detectors. The
        pipeline never merges on it: it is ground truth for evaluation.
    """

    box: Box
    labels: tuple[tuple[str, float], ...]
    mask: np.ndarray | None = None
    instance: int | None = None

    def __post_init__(self) -> None:
        if not self.labels:
            raise ValueError(f"detection at box {self.box} has no labels")
        x0, y0, x1, y1 = self.box
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"detection box {self.box} is empty (expected x0 < x1 and y0 < y1)")

    @property
    def label(self) -> str:
        """The best label."""
        return self.labels[0][0]

    @property
    def score(self) -> float:
        """The score of the best label."""
        return float(self.labels[0][1])


@dataclass(frozen=True, eq=False)
class FrameDetections:
    """The detections of one frame and the relations a backend predicts among them.

    ``relations`` holds ``(i, predicate, j, score)``: detection ``i`` (subject)
    stands in ``predicate`` to detection ``j`` (object), indices into
    ``detections``. Backends without a relation head leave it empty.
    """

    frame_index: int
    detections: tuple[Detection, ...]
    relations: tuple[tuple[int, str, int, float], ...] = ()

    def __post_init__(self) -> None:
        n = len(self.detections)
        for i, predicate, j, _score in self.relations:
            if not (0 <= i < n and 0 <= j < n) or i == j:
                raise ValueError(
                    f"frame {self.frame_index} relation ({i}, {predicate!r}, {j}) does not join two of its {n} detections"
                )


@runtime_checkable
class Detector(Protocol):
    """What the pipeline needs from a detector backend.

    A backend may also define ``prepare(sequence)``: the pipeline calls it
    once before the first frame of each sequence (``scannet-labels`` reads
    the sequence's ``labels.tsv`` names there).
    """

    name: str

    def detect(self, frame: Frame) -> FrameDetections:  # pragma: no cover - protocol
        ...


#: Built-in backends: name -> module that registers it when imported.
_BUILTIN: dict[str, str] = {
    "fnet": "tsm_kg.perception.detectors.fnet",
    "scannet-labels": "tsm_kg.perception.detectors.scannet_labels",
    "torch-rcnn": "tsm_kg.perception.detectors.torchvision_model",
    "depthseg+classifier": "tsm_kg.perception.detectors.depthseg",
}

#: Registered backends: name -> factory (a class or function taking the options).
_REGISTRY: dict[str, Callable[..., Detector]] = {}


def register(name: str) -> Callable[[Callable[..., Detector]], Callable[..., Detector]]:
    """Class decorator: make a backend available to :func:`get_detector` as ``name``."""

    def decorate(factory: Callable[..., Detector]) -> Callable[..., Detector]:
        _REGISTRY[name] = factory
        return factory

    return decorate


def known_detectors() -> list[str]:
    """Names :func:`get_detector` accepts, sorted."""
    return sorted(set(_REGISTRY) | set(_BUILTIN))


def get_detector(name: str, **options: Any) -> Detector:
    """Build the detector registered as ``name`` with backend ``options``.

    Raises
    ------
    ConfigError
        If no backend has that name (the message lists the known ones), or the
        backend rejects an option.
    """
    if name not in _REGISTRY and name in _BUILTIN:
        importlib.import_module(_BUILTIN[name])
    if name not in _REGISTRY:
        raise ConfigError(f"unknown detector {name!r}; known detectors: {', '.join(known_detectors())}")
    factory = _REGISTRY[name]
    try:
        inspect.signature(factory).bind(**options)
    except TypeError as exc:
        raise ConfigError(f"detector {name!r} does not accept options {sorted(options)}: {exc}") from exc
    return factory(**options)
