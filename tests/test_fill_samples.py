"""Acceptance of the hole-fillers on the sample man_01 (the arm is raised away from the body).

The arm hung beside the jacket: part of its lasso footprint lay over the jacket, part over
empty background.  After the arm is raised, the vacated area must be opaque next to the
jacket and transparent where it borders the empty background, for ``diffusion`` and
``exemplar`` alike; ``none`` leaves all of it clear.
"""
from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
import pytest
from scipy import ndimage

import posecore

from helpers import SAMPLES

FILLERS = ["none", "diffusion", "exemplar", "illustration", "auto"]


@lru_cache(maxsize=None)
def run(fill):
    spec = posecore.load_spec(SAMPLES / "man_01.pose.json")
    doc = posecore.read_document(SAMPLES / "man_01.png")
    return doc, posecore.apply_spec(doc, dataclasses.replace(spec, fill=fill))


def placed_alpha(layer, h, w):
    """The alpha of a part layer placed on the (h, w) canvas."""
    out = np.zeros((h, w), np.float32)
    ph, pw = layer.pixels.shape[:2]
    y0, x0 = max(layer.y, 0), max(layer.x, 0)
    y1, x1 = min(layer.y + ph, h), min(layer.x + pw, w)
    if y1 > y0 and x1 > x0:
        out[y0:y1, x0:x1] = layer.pixels[y0 - layer.y:y1 - layer.y, x0 - layer.x:x1 - layer.x, 3]
    return out


@lru_cache(maxsize=None)
def regions():
    """(input, vacated and uncovered, next to the body, next to empty ground, arm footprint)."""
    doc, comp = run("none")
    source = doc.canvas_pixels(next(doc.layers())[0])
    h, w = source.shape[:2]
    cov = comp.rigs[0].selection.coverage
    footprint = (source[..., 3] * cov) > 0
    arm_now = placed_alpha(comp.parts[0], h, w)
    vacated = footprint & (arm_now == 0)  # the arm left and nothing covers it now
    known = ~footprint
    opaque = known & (source[..., 3] >= 0.5)
    clear = known & (source[..., 3] < 0.5)
    d_opaque = ndimage.distance_transform_edt(~opaque)
    d_clear = ndimage.distance_transform_edt(~clear)
    # inside the body's silhouette: close to the jacket, far from the background
    body_side = vacated & (d_opaque <= 8) & (d_clear >= 16)
    # the arm's old place outside the silhouette: close to the background, far from the jacket
    ground_side = vacated & (d_clear <= 6) & (d_opaque >= 16)
    return source, footprint, vacated, body_side, ground_side


def test_the_scene_is_what_the_acceptance_needs():
    source, footprint, vacated, body_side, ground_side = regions()
    assert vacated.sum() > 5000
    assert body_side.sum() > 500
    assert ground_side.sum() > 200
    # the arm really was opaque there, so a filler that smears body colour would be caught
    assert np.mean(source[ground_side, 3] > 0.5) > 0.8


@pytest.mark.parametrize("fill", FILLERS)
def test_every_filler_runs_and_touches_only_the_vacated_area(fill):
    doc, comp = run(fill)
    source, footprint, vacated, _, _ = regions()
    filled = comp.filled[0].pixels
    assert filled.shape == source.shape and np.all(np.isfinite(filled))
    # away from the arm's footprint (and from where the posed arm now lies) nothing changed
    h, w = source.shape[:2]
    arm_now = placed_alpha(comp.parts[0], h, w) > 0
    away = ~footprint & ~arm_now
    assert np.array_equal(filled[away].view(np.uint32), source[away].view(np.uint32))
    # the composite shows the filled layer where the raised arm is absent
    np.testing.assert_allclose(comp.composite[vacated], filled[vacated], atol=1e-6)


def test_none_leaves_the_vacated_area_clear():
    _, comp = run("none")
    _, _, vacated, _, _ = regions()
    assert np.all(comp.filled[0].pixels[vacated, 3] < 1e-3)


@pytest.mark.parametrize("fill", ["diffusion", "exemplar", "illustration", "auto"])
def test_body_stays_solid_and_old_arm_place_over_ground_is_clear(fill):
    _, comp = run(fill)
    source, footprint, vacated, body_side, ground_side = regions()
    filled = comp.filled[0].pixels
    # no transparent pixel inside the body's silhouette
    silhouette = ndimage.binary_erosion((source[..., 3] > 0.5) & ~footprint, iterations=2)
    assert np.all(filled[silhouette, 3] > 0.5)
    assert np.all(filled[body_side, 3] == 1.0), f"{fill}: holes inside the body"
    # the arm's old footprint outside the silhouette is transparent again
    assert np.all(filled[ground_side, 3] == 0.0), f"{fill}: arm's old place smeared"
    assert np.all(filled[ground_side, :3] == 0.0)
    # overall the vacated area is split, not all opaque nor all clear
    frac = (filled[vacated, 3] > 0.5).mean()
    assert 0.2 < frac < 0.9
    # the opaque fill takes jacket colours, not the arm's old skin (its hand)
    straight = filled[body_side, :3] / filled[body_side, 3:]
    skin = np.array([1.0, 0.8, 0.6])
    assert np.mean(np.linalg.norm(straight - skin, axis=1) < 0.15) < 0.01
