"""Shared fixtures for the top-level tests, and the rule for missing parts.

``@pytest.mark.needs_format("ora")`` / ``@pytest.mark.needs_module("igl")``: a test needing a
plugin or library that is not installed is skipped on a developer's machine, and FAILS under
``CI=true`` (``.ci/run``), where ``./dev test`` installs everything: a missing part in CI is a
broken set-up, never a silent skip (the Krita and GIMP conftests follow the same rule).
"""
from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

from helpers import SAMPLES


def pytest_configure(config):
    config.addinivalue_line("markers", "needs_format(name): needs a registered image format (fails under CI)")
    config.addinivalue_line("markers", "needs_module(name): needs an importable module (fails under CI)")


def missing_parts(item) -> list[str]:
    missing = []
    for mark in item.iter_markers("needs_format"):
        from posecore.plugins import registry
        for name in mark.args:
            if name not in registry().families["image_formats"]:
                missing.append(f"the {name!r} image format is not registered (plugins/{name} not installed)")
    for mark in item.iter_markers("needs_module"):
        for name in mark.args:
            if importlib.util.find_spec(name) is None:
                missing.append(f"module {name!r} is not installed (./dev test installs it)")
    return missing


def pytest_runtest_setup(item):
    missing = missing_parts(item)
    if not missing:
        return
    if os.environ.get("CI"):
        pytest.fail("CI=true and " + "; ".join(missing), pytrace=False)
    pytest.skip("; ".join(missing))


@pytest.fixture
def samples() -> Path:
    return SAMPLES
