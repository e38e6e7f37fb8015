"""Selection sources and how their results combine.

A selection entry ``{"op": "add", "<source>": params}`` names its source by its
key; the sources are registered strategies (``posecore plugins`` lists them).
Entries apply in order on soft coverage: ``add`` takes the maximum,
``subtract`` removes (``a * (1 - b)``), ``intersect`` takes the minimum.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from .. import plugins
from ..data import Selection
from ..errors import PosecoreError
from .art import art_within, cut_art, dilate8, leave_root_seam, severed_pieces  # noqa: F401 - public here


def select(layer: np.ndarray, steps, where: str = "selection") -> Selection:
    """Run a part's selection steps on a canvas-sized premultiplied RGBA layer.

    The steps run on the window they can select (:func:`steps_box`): a source with a
    ``bounds(params, layer, where)`` method (the lasso) says which box it can select in (None: anywhere),
    one with ``coverage_in(params, layer, box, where)`` gives its coverage of that window alone
    (else its canvas-sized ``coverage`` is cropped).  The result is a :meth:`Selection.placed`.
    """
    h, w = layer.shape[:2]
    x0, y0, x1, y1 = box = steps_box(layer, steps, where)
    coverage = np.zeros((y1 - y0, x1 - x0), np.float32)
    for i, step in enumerate(steps):
        source = plugins.get("selection_sources", step.source)
        name = f"{where}[{i}].{step.source}"
        if hasattr(source, "coverage_in"):
            cov, expected = source.coverage_in(step.params, layer, box, name), coverage.shape
        else:
            cov, expected = source.coverage(step.params, layer, name), (h, w)
        cov = np.asarray(cov, np.float32)
        if cov.shape != expected:
            raise PosecoreError(f"{name}: selection source returned {cov.shape}, expected {expected}")
        cov = np.clip(cov if expected == coverage.shape else cov[y0:y1, x0:x1], 0.0, 1.0)
        if step.op == "add":
            coverage = np.maximum(coverage, cov)
        elif step.op == "subtract":
            coverage = coverage * (1.0 - cov)
        else:
            coverage = np.minimum(coverage, cov)
    coverage[coverage < 1.0 / 1024] = 0.0
    return Selection.placed(coverage, x0, y0, (h, w))


def steps_box(layer: np.ndarray, steps, where: str = "selection") -> tuple[int, int, int, int]:
    """``(x0, y0, x1, y1)``: the window selection ``steps`` can select in (``add`` joins a
    source's ``bounds``, ``intersect`` narrows to them; a source without bounds: the canvas)."""
    h, w = layer.shape[:2]
    box = None  # nothing selected yet
    for i, step in enumerate(steps):
        source = plugins.get("selection_sources", step.source)
        name = f"{where}[{i}].{step.source}"
        bounds = source.bounds(step.params, layer, name) if hasattr(source, "bounds") else None
        bounds = (0, 0, w, h) if bounds is None else tuple(int(v) for v in bounds)
        if step.op == "add":
            box = bounds if box is None else (min(box[0], bounds[0]), min(box[1], bounds[1]),
                                              max(box[2], bounds[2]), max(box[3], bounds[3]))
        elif step.op == "intersect" and box is not None:
            box = (max(box[0], bounds[0]), max(box[1], bounds[1]),
                   min(box[2], bounds[2]), min(box[3], bounds[3]))
    if box is None:
        return 0, 0, 0, 0
    x0, y0 = min(max(box[0], 0), w), min(max(box[1], 0), h)
    return x0, y0, max(min(box[2], w), x0), max(min(box[3], h), y0)


def capture_fringe(layer: np.ndarray, coverage: np.ndarray, reach: float = 4.0) -> np.ndarray:
    """Let a part's antialiased edge travel with it.

    A hand-drawn lasso often runs just inside the art's outline, between the
    part and empty background; the outline's soft pixels there would stay
    behind as a faint copy of the part.  Pixels with some alpha that lie within
    ``reach`` px of the selection's core (coverage >= 0.5) *and* on the way to
    clear background (the two distances add up to at most ``reach + 1``) are
    taken into the selection.  Pixels toward the rest of the body are not.
    """
    core_full = coverage >= 0.5
    rows = np.flatnonzero(core_full.any(axis=1))
    if rows.size == 0:
        return coverage
    cols = np.flatnonzero(core_full.any(axis=0))
    pad = int(np.ceil(2 * reach)) + 2  # everything that can matter lies this close to the core
    h, w = coverage.shape
    y0, y1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, h)
    x0, x1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, w)
    a = layer[y0:y1, x0:x1, 3]
    cov = coverage[y0:y1, x0:x1]
    core = core_full[y0:y1, x0:x1]
    clear = a <= 1 / 255
    if not clear.any():
        return coverage
    d_core = ndimage.distance_transform_edt(~core)
    d_clear = ndimage.distance_transform_edt(~clear)
    take = (cov < 1) & (a > 1 / 255) & (d_core <= reach) & (d_core + d_clear <= reach + 1)
    out = coverage.copy()
    out[y0:y1, x0:x1][take] = 1.0
    return out


def capture_severed(layer: np.ndarray, coverage: np.ndarray, fraction: float = 0.05) -> np.ndarray:
    """Take in small pieces of the art that the lasso cut off the part.

    A lasso that clips a fingertip would leave the tip behind when the hand
    moves.  A connected piece of non-transparent art outside the selection
    (8-connected, alpha > 1/255) is taken into the selection when it touches
    the selection, is smaller than ``fraction`` of the selection's area, lies
    wholly near the selection (not continuing beyond the search box) and has
    a tip's shape (:func:`posecore.selection.art.severed_pieces`: it sticks out
    of the selection through a short cut).  The rest of the body, which the
    lasso also touches at the shoulder, is far larger; a strip of its
    antialiased edge the lasso ran along is thin and long: both stay.
    """
    core = coverage >= 0.5
    area = int(core.sum())
    if area == 0:
        return coverage
    rows = np.flatnonzero(core.any(axis=1))
    cols = np.flatnonzero(core.any(axis=0))
    limit = max(int(fraction * area), 1)
    pad = 4 * int(np.sqrt(limit)) + 2  # room for a severed piece of up to `limit` pixels
    h, w = coverage.shape
    y0, y1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, h)
    x0, x1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, w)
    box_core = core[y0:y1, x0:x1]
    art = (layer[y0:y1, x0:x1, 3] > 1 / 255) & ~box_core
    labels, n = ndimage.label(art, structure=np.ones((3, 3), bool))
    if n == 0:
        return coverage
    touching = np.unique(labels[dilate8(box_core)])
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    # a piece that reaches the edge of the search box may continue beyond it: not severed
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    keep = np.zeros(n + 1, bool)
    keep[touching] = True
    keep[edge] = False
    keep[0] = False
    keep &= sizes <= limit
    keep = severed_pieces(labels, keep, box_core)
    if not keep.any():
        return coverage
    out = coverage.copy()
    out[y0:y1, x0:x1][keep[labels]] = 1.0
    return out
