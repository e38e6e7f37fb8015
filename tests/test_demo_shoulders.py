"""The README demo (kid_01, its pose spec): the shirt stays whole where the lassos cross it.

Measured on the demo's own result (default fill): shirt pixels (alpha >= 0.5 before posing)
within 12 px of a lasso's root end (the edge of the polygon that cuts through the shirt at the
shoulder) that come out transparent, i.e. a light notch or spike over a white page.

The turned left arm's root stub opens a wedge against the body's kept rim (37 px with fill
``none``); the root seal (:mod:`posecore.root_seal`) closes its notch.  What stays clear there is
the rest outline's soft top row (alpha 0.55-0.9 at rest), 9-12 px from the cut, above the straight
line from the turned stub's corner to the body's rim: the outline lies half a pixel lower, which
no seal of a notch restores.  So the left shoulder is held on the shirt inside its outline.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

import posecore
from posecore.demo import sample_paths

REACH = 12.0


@pytest.fixture(scope="module")
def demo():
    png, spec_path = sample_paths()
    doc = posecore.read_document(png)
    spec = posecore.load_spec(spec_path)
    before = np.asarray(doc.composite())
    after = np.asarray(posecore.apply_spec(doc, spec).composite)
    return spec, before, after


def lost_at_root(spec, before, after, part: int, inside: bool = False) -> int:
    """Shirt pixels near part ``part``'s lasso root end left transparent after posing
    (``inside``: only those whose eight neighbours were shirt too, not the outline's rim)."""
    poly = np.asarray(spec.parts[part].selection[0].params, np.float64)
    root = np.asarray(spec.parts[part].bones[0], np.float64)
    # the root end: the polygon edge nearest the chain's root joint
    mids = (poly + np.roll(poly, -1, axis=0)) / 2
    i = int(np.argmin(np.linalg.norm(mids - root, axis=1)))
    a, b = poly[i], poly[(i + 1) % len(poly)]
    line = np.zeros(before.shape[:2], bool)
    for t in np.linspace(0.0, 1.0, 200):
        x, y = a + t * (b - a)
        line[int(y), int(x)] = True
    near = ndimage.distance_transform_edt(~line) <= REACH
    shirt = before[..., 3] >= 0.5
    if inside:
        shirt = ndimage.binary_erosion(shirt, np.ones((3, 3), bool))
    return int((near & shirt & (after[..., 3] < 0.5)).sum())


def test_no_light_spike_at_the_right_shoulder(demo):
    assert lost_at_root(*demo, part=1) == 0


def test_no_notch_at_the_left_shoulder(demo):
    """(7 such pixels before the root seal: the notch's V, and the armpit's apex)"""
    assert lost_at_root(*demo, part=0, inside=True) == 0


@pytest.mark.xfail(strict=True, reason="issue 11: 4 px of the rest outline's soft top row stay clear "
                                       "9-12 px from the cut (16 before the root seal): the turned "
                                       "stub's outline lies half a pixel below the rest one")
def test_no_light_spike_at_the_left_shoulder(demo):
    assert lost_at_root(*demo, part=0) == 0
