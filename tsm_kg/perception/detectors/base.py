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
tsm_kg.errors.ConfigError: unknown detector 'no-such'; known detectors: always-empty, depthseg+classifier, detections, fnet, onnx, scannet-labels, torch-rcnn
>>> _REGISTRY.pop("always-empty") is Empty
True
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable


from tsm_kg.errors import ConfigError
from tsm_kg.perception.detection import FrameDetections

if TYPE_CHECKING:  # pragma: no cover - typing only
    from tsm_kg.model.frame import Frame

__all__ = ["Detector", "register", "get_detector", "known_detectors"]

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
    "detections": "tsm_kg.perception.detectors.detections",
    "onnx": "tsm_kg.perception.detectors.onnx_model",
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
