"""Shared fixtures: the samples kept in the repo, and small synthetic pictures."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "posecore" / "samples"


@pytest.fixture
def samples() -> Path:
    return SAMPLES


def sample_spec(name: str) -> dict:
    return json.loads((SAMPLES / f"{name}.pose.json").read_text())


def disc_layer(h=200, w=300, colour=(0.8, 0.3, 0.1)) -> np.ndarray:
    """An opaque bar across a transparent canvas (premultiplied)."""
    layer = np.zeros((h, w, 4), np.float32)
    layer[h // 2 - 15:h // 2 + 15, 40:w - 40, :3] = colour
    layer[h // 2 - 15:h // 2 + 15, 40:w - 40, 3] = 1.0
    return layer
