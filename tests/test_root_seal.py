"""Sealing the root (posecore.root_seal): a narrow notch between a posed part and the body's kept
rim takes the body's colour; wide gaps, pixels far from the root and the backdrop stay as filled."""
from __future__ import annotations

import numpy as np

from posecore import root_seal

BODY = np.array([0.6, 0.3, 0.1, 0.9], np.float32)  # premultiplied, a soft-alpha body edge
H, W = 60, 60


def scene(gap: int, hole_everywhere: bool = True):
    """A body (x >= 30, kept) and a posed part (x < 30 - gap) over a vacated band between them."""
    filled = np.zeros((H, W, 4), np.float32)
    filled[20:, 30:] = BODY
    parts_alpha = np.zeros((H, W), np.float32)
    parts_alpha[20:, :30 - gap] = 1.0
    hole = np.zeros((H, W), bool)
    if hole_everywhere:
        hole[20:, :30] = True  # the part's art was all over the band at rest
    kept = filled[..., 3] >= root_seal.OPAQUE
    return filled, parts_alpha, hole, kept


def test_a_narrow_gap_at_the_root_takes_the_body_pixel():
    filled, parts_alpha, hole, kept = scene(gap=5)
    before = filled.copy()
    n = root_seal.seal_root(filled, parts_alpha, hole, kept)
    gap = np.zeros((H, W), bool)
    gap[21:59, 25:30] = True  # (the top row and the bottom: not between opaque on both sides)
    assert n >= gap.sum()
    assert np.array_equal(filled[gap], np.broadcast_to(BODY, (gap.sum(), 4)))  # exactly the body's pixel
    changed = np.any(filled != before, axis=-1)
    assert not (changed & ~hole).any()  # only vacated pixels
    assert not changed[:20].any()  # the backdrop above the figure stays clear


def test_a_gap_wider_than_a_notch_stays_open():
    filled, parts_alpha, hole, kept = scene(gap=root_seal.GAP + 4)
    before = filled.copy()
    assert root_seal.seal_root(filled, parts_alpha, hole, kept) == 0
    assert np.array_equal(filled, before)


def test_only_vacated_pixels_near_the_root_are_sealed():
    filled, parts_alpha, hole, kept = scene(gap=5)
    # a notch in the part far from the body: bridged, vacated, but not at the root
    parts_alpha[40:44, :6] = 0.0
    parts_alpha[40:44, :2] = 1.0
    root_seal.seal_root(filled, parts_alpha, hole, kept)
    assert filled[40:44, 2:6, 3].max() == 0.0
    # the same narrow gap where nothing was vacated (backdrop between drawn art) stays clear
    filled, parts_alpha, hole, kept = scene(gap=5, hole_everywhere=False)
    assert root_seal.seal_root(filled, parts_alpha, hole, kept) == 0


def test_nothing_vacated_nothing_changes():
    filled, parts_alpha, hole, kept = scene(gap=5)
    hole[:] = False
    before = filled.copy()
    assert root_seal.seal_root(filled, parts_alpha, hole, kept) == 0
    assert np.array_equal(filled, before)
