"""The example plugins of examples/ (docs/plugins.md): installed with pip, run through the CLI.

``posecore-hull-cage`` is the throwaway-plugin test of issue 16: a cage generator in at most
30 lines that imports nothing of posecore but its public API and writes only ``build``.
"""
import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import posecore

from helpers import ROOT, SAMPLES

EXAMPLES = ROOT / "examples"
HULL = EXAMPLES / "posecore-hull-cage" / "posecore_hull_cage.py"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """Both examples pip-installed into a folder of their own (put on PYTHONPATH)."""
    target = tmp_path_factory.mktemp("examples") / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--target", str(target),
                    str(EXAMPLES / "posecore-hull-cage"), str(EXAMPLES / "posecore-ring-fill")],
                   check=True, capture_output=True, text=True)
    return target


def run(site, *argv, cwd=None):
    env = {k: v for k, v in os.environ.items() if not k.startswith("POSECORE_")}
    env["PYTHONPATH"] = str(site)
    return subprocess.run([sys.executable, "-m", "posecore", *argv], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_the_cage_generator_is_small_and_uses_only_the_public_api():
    source = HULL.read_text(encoding="utf-8")
    assert len(source.splitlines()) <= 30
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert not (node.module or "").startswith("posecore"), ast.unparse(node)
        if isinstance(node, ast.Import):
            assert all(a.name == "posecore" or not a.name.startswith("posecore") for a in node.names)
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "posecore":
            assert node.attr in posecore.__all__, node.attr
    # it writes build only: the posing is the base class's
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef))
    assert [f.name for f in cls.body if isinstance(f, ast.FunctionDef)] == ["build"]


def test_installed_examples_are_listed(site):
    listing = run(site, "plugins")
    assert listing.returncode == 0, listing.stderr
    assert "hull" in listing.stdout and "hull-cage" in listing.stdout
    assert "ring" in listing.stdout and "ring-fill" in listing.stdout


def pose(site, tmp_path, name, **options):
    spec = json.loads((SAMPLES / "man_01.pose.json").read_text())
    spec.update(options)
    (tmp_path / f"{name}.json").write_text(json.dumps(spec))
    out = tmp_path / f"{name}.png"
    proc = run(site, "pose", str(SAMPLES / "man_01.png"), "-s", f"{name}.json", "-o", out.name, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    return posecore.read_document(out).composite()


def test_examples_pose_through_the_cli(site, tmp_path):
    source = posecore.read_document(SAMPLES / "man_01.png").composite()
    hull = pose(site, tmp_path, "hull", cage_generator="hull", fill="none")
    ring = pose(site, tmp_path, "ring", cage_generator="hull", fill="ring")
    # the hull cage posed the arm (natural mode, the base class's posing): the picture changed
    assert np.abs(hull - source).max(axis=2).__gt__(0.1).sum() > 1000
    # the ring filler painted the vacated area (transparent without a fill) in one colour
    vacated = (hull[..., 3] < 0.5) & (source[..., 3] > 0.5)
    assert vacated.sum() > 500
    painted = ring[vacated]
    assert (painted[:, 3] > 0.99).mean() > 0.9
    _, counts = np.unique(np.round(painted, 3), axis=0, return_counts=True)
    assert counts.max() > 0.5 * len(painted)   # most of it one colour: the ring's mean
