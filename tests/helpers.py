"""Helpers shared by the top-level tests (import as ``from helpers import SAMPLES``)."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "posecore" / "samples"
