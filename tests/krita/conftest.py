"""Fixtures for the real-Krita tests (the machinery is in krita_harness.py)."""
from __future__ import annotations

import os

import pytest

from krita_harness import ARTIFACTS, KRITARUNNER, KritaRun


def pytest_collection_modifyitems(config, items):
    if KRITARUNNER or os.environ.get("CI"):
        return  # in CI a missing Krita must fail loudly (.ci/setup-krita.sh installs it)
    skip = pytest.mark.skip(reason="kritarunner not installed (run .ci/setup-krita.sh as root)")
    for item in items:
        if item.get_closest_marker("krita"):
            item.add_marker(skip)


@pytest.fixture
def krita(tmp_path):
    return KritaRun(tmp_path)


@pytest.fixture(scope="session")
def artifacts():
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


