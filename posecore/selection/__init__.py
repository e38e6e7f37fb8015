"""Selection sources and how their results combine.

A selection entry ``{"op": "add", "<source>": params}`` names its source by its
key; the sources are registered strategies (``posecore plugins`` lists them).
Entries apply in order on soft coverage: ``add`` takes the maximum,
``subtract`` removes (``a * (1 - b)``), ``intersect`` takes the minimum.
"""
from __future__ import annotations

import numpy as np

from .. import plugins
from ..data import Selection
from ..errors import PosecoreError


def select(layer: np.ndarray, steps, where: str = "selection") -> Selection:
    """Run a part's selection steps on a canvas-sized premultiplied RGBA layer."""
    h, w = layer.shape[:2]
    coverage = np.zeros((h, w), np.float32)
    for i, step in enumerate(steps):
        source = plugins.get("selection_sources", step.source)
        cov = np.clip(np.asarray(source.coverage(step.params, layer, f"{where}[{i}].{step.source}"),
                                 np.float32), 0.0, 1.0)
        if cov.shape != (h, w):
            raise PosecoreError(f"{where}[{i}].{step.source}: selection source returned {cov.shape}, expected {(h, w)}")
        if step.op == "add":
            coverage = np.maximum(coverage, cov)
        elif step.op == "subtract":
            coverage = coverage * (1.0 - cov)
        else:
            coverage = np.minimum(coverage, cov)
    coverage[coverage < 1.0 / 1024] = 0.0
    return Selection(coverage)
