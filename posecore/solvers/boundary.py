"""Boundary values of harmonic coordinates: piecewise linear along the cage.

On the cage edge from ``C_i`` to ``C_{i+1}`` at parameter ``t``, ``g_i = 1 - t``,
``g_{i+1} = t`` and every other ``g_j = 0``.
"""
from __future__ import annotations

import numpy as np

from ..geometry import distance_to_segments


def boundary_values(points: np.ndarray, cage: np.ndarray) -> np.ndarray:
    """(N, K) cage coordinates of points on (or projected onto) the cage polygon."""
    k = len(cage)
    _, edge, t = distance_to_segments(points, cage, np.roll(cage, -1, axis=0))
    values = np.zeros((len(points), k))
    rows = np.arange(len(points))
    values[rows, edge] = 1.0 - t
    np.add.at(values, (rows, (edge + 1) % k), t)
    return values
