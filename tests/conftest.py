"""Shared fixtures for the top-level tests."""
from __future__ import annotations

from pathlib import Path

import pytest

from helpers import SAMPLES


@pytest.fixture
def samples() -> Path:
    return SAMPLES
