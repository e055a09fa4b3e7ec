"""Object detectors behind one interface, registered by name (see :mod:`.base`).

>>> from tsm_kg.perception.detectors import known_detectors
>>> "scannet-labels" in known_detectors()
True
"""

from tsm_kg.perception.detectors.base import Detector, get_detector, known_detectors, register

__all__ = ["Detector", "get_detector", "known_detectors", "register"]
