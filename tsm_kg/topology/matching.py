"""One-to-one matching of predicted and true points within a tolerance, by least total distance.

Doors are matched this way by the build scorer (:mod:`tsm_kg.evaluate`) and
the segmentation scorer (:mod:`tsm_kg.topology.evaluate_segmentation`) alike:
the Hungarian assignment over midpoint distances (scipy's
``linear_sum_assignment``), then pairs farther apart than the tolerance are
dropped.

>>> match_points([(0.0, 0.0), (5.0, 0.0)], [(0.1, 0.0), (0.3, 0.0)], 0.5)
[(0, 0, 0.1)]
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["match_points"]


def match_points(pred: Sequence[Sequence[float]], true: Sequence[Sequence[float]],
                 tolerance: float) -> list[tuple[int, int, float]]:
    """``(pred index, true index, distance)`` of the optimal one-to-one matches within ``tolerance``."""
    if not pred or not true:
        return []
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    cost = np.array([[math.dist(p, t) for t in true] for p in pred], dtype=float)
    rows, cols = linear_sum_assignment(cost)
    return [(int(r), int(c), round(float(cost[r, c]), 12)) for r, c in zip(rows, cols) if cost[r, c] <= tolerance]
