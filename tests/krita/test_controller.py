"""Fast tests of the docker's pure-Python parts (no Krita, no Qt): chain dragging and the
controller driving posecore.  The proof that the docker works is test_krita_docker.py."""
from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from krita_harness import REPO

sys.path.insert(0, str(REPO / "plugins" / "krita"))

from posecore_krita import chain  # noqa: E402
from posecore_krita.controller import Controller, UserError  # noqa: E402

ARM = [(20.0, 40.0), (60.0, 40.0), (100.0, 40.0)]


def lengths(pts):
    return [math.dist(a, b) for a, b in zip(pts, pts[1:])]


def test_fk_rotates_the_bone_about_its_parent_and_carries_the_chain():
    out = chain.drag(ARM, 1, (20.0, 0.0), "fk")  # straight up from the root
    assert out[0] == ARM[0]
    assert out[1] == pytest.approx((20.0, 0.0))
    assert out[2] == pytest.approx((20.0, -40.0))
    assert lengths(out) == pytest.approx(lengths(ARM))


def test_fk_on_the_root_translates_everything():
    out = chain.drag(ARM, 0, (25.0, 45.0), "fk")
    np.testing.assert_allclose(out, [(25, 45), (65, 45), (105, 45)])


def test_free_moves_only_that_joint():
    out = chain.drag(ARM, 1, (61.0, 70.0), "free")
    assert out == [ARM[0], (61.0, 70.0), ARM[2]]


def test_ik_reaches_a_reachable_target_keeping_bone_lengths_and_the_root():
    chain4 = ARM + [(120.0, 40.0)]
    target = (70.0, 80.0)
    out = chain.drag(chain4, 2, target, "ik")
    assert out[0] == chain4[0]
    assert out[2] == pytest.approx(target, abs=1e-6)
    assert lengths(out) == pytest.approx(lengths(chain4))


def test_ik_stretches_towards_an_unreachable_target():
    out = chain.drag(ARM, 2, (300.0, 40.0), "ik")
    assert out[2] == pytest.approx((100.0, 40.0), abs=1e-3)
    assert lengths(out) == pytest.approx(lengths(ARM))


def test_ik_to_where_the_tip_already_is_changes_nothing():
    bent = [(20.0, 40.0), (60.0, 60.0), (100.0, 40.0)]
    np.testing.assert_allclose(chain.drag(bent, 2, bent[2], "ik"), bent, atol=1e-6)


def test_nearest_respects_the_radius():
    assert chain.nearest(ARM, (62, 41), 5) == 1
    assert chain.nearest(ARM, (80, 40), 5) is None


# -------------------------------------------------------------------- controller

def picture():
    """A grey 'arm' bar on a transparent 140x80 canvas."""
    h, w = 80, 140
    px = np.zeros((h, w, 4), np.float32)
    px[30:50, 15:110] = (0.5, 0.3, 0.2, 1.0)
    px[0:80, 0:15] = (0.1, 0.6, 0.1, 1.0)  # a 'body' not selected
    sel = np.zeros((h, w), np.float32)
    sel[26:54, 15:114] = 1.0
    return px, sel


@pytest.fixture
def ctl():
    c = Controller(background=False)
    yield c
    c.close()


def test_controller_needs_a_selection_and_two_joints(ctl):
    px, sel = picture()
    with pytest.raises(UserError):
        ctl.use_selection(sel)  # no layer yet
    ctl.set_source(px, "ink")
    with pytest.raises(UserError, match="empty"):
        ctl.use_selection(np.zeros_like(sel))
    ctl.use_selection(sel)
    ctl.add_joint(20, 40)
    with pytest.raises(UserError, match="at least 2"):
        ctl.rig()
    with pytest.raises(UserError, match="repeat"):
        ctl.add_joint(20.2, 40)


def test_controller_rigs_poses_previews_and_applies_through_posecore(ctl):
    import posecore
    px, sel = picture()
    ctl.set_source(px, "ink")
    ctl.use_selection(sel, name="arm")
    for x, y in ARM:
        ctl.add_joint(x, y)
    ctl.rig()
    ctl.wait()
    part = ctl.part
    assert part.ready, ctl.message
    rest_cage = ctl.cage(0)
    assert rest_cage.shape[1] == 2 and len(rest_cage) >= 6
    ctl.set_drag_mode("fk")
    ctl.begin_drag(2)
    ctl.drag_to(100.0, 60.0)
    ctl.end_drag()
    ctl.wait()
    moved_cage = ctl.cage(0)
    assert np.abs(moved_cage - rest_cage).max() > 3  # the cage follows the bones
    preview = ctl.preview()
    assert preview is not None and preview.shape == px.shape
    assert np.abs(preview - px).max() > 0.1  # the preview shows the pose
    np.testing.assert_array_equal(preview[:, :10], px[:, :10])  # pixels far from the part untouched

    comp = ctl.apply()
    spec = ctl.spec()
    direct = posecore.apply_spec(posecore.Document.single(px, name="ink"), spec)
    np.testing.assert_allclose(comp.composite, direct.composite, atol=1e-6)
    assert [l.name for l in comp.parts] == ["arm"]


def test_spec_order_is_bottom_first_and_z_order_buttons_change_it(ctl):
    px, sel = picture()
    ctl.set_source(px, "ink")
    for name in ("lower", "upper"):
        ctl.use_selection(sel, name=name)
        ctl.add_joint(20, 40)
        ctl.add_joint(60, 40)
    assert [p.name for p in ctl.parts] == ["upper", "lower"]  # top first
    assert [p["name"] for p in ctl.spec_json()["parts"]] == ["lower", "upper"]
    ctl.move_part(0, +1)
    assert [p["name"] for p in ctl.spec_json()["parts"]] == ["upper", "lower"]


def test_rig_round_trips_through_json(ctl):
    px, sel = picture()
    ctl.set_source(px, "ink", "id-1")
    ctl.use_selection(sel * 0.5, name="arm")
    for x, y in ARM:
        ctl.add_joint(x, y)
    ctl.rig()
    ctl.wait()
    ctl.set_pose(0, [(20, 40), (60, 50), (95, 70)])
    ctl.set_mode("translate")
    data = ctl.to_json()
    other = Controller(background=False)
    try:
        other.set_source(px, "ink", "id-1")
        other.load_json(data)
        other.wait()
        assert other.to_json()["parts"] == data["parts"]
        assert other.part.ready and other.part.mode == "translate"
        np.testing.assert_allclose(other.part.coverage, ctl.part.coverage, atol=1 / 255)
        small = Controller(background=False)
        small.set_source(px[:40], "ink")
        with pytest.raises(UserError, match="size"):
            small.load_json(data)
        small.close()
    finally:
        other.close()


def test_background_rig_does_not_block(ctl):
    c = Controller(background=True)
    try:
        px, sel = picture()
        c.set_source(px, "ink")
        c.use_selection(sel)
        for x, y in ARM:
            c.add_joint(x, y)
        fut = c.rig()
        assert c.part.status == "building"
        fut.result(300)
        assert c.poll() and c.part.ready
    finally:
        c.close()


# --------------------------------------------------------------------- installer

def test_installer_copies_the_plugin_and_enables_it_keeping_kritarc(tmp_path):
    import json
    from posecore.install_krita import install
    rc = tmp_path / "kritarc"
    rc.write_text("[General]\nfoo=bar\n\n[python]\nenable_other=true\nenable_posecore_krita=false\n\n[X]\ny=1\n")
    report = install(str(tmp_path / "res"), str(rc))
    assert "pykrita" in report
    text = rc.read_text()
    assert "foo=bar" in text and "enable_other=true" in text and "[X]\ny=1" in text
    assert text.count("enable_posecore_krita") == 1 and "enable_posecore_krita=true" in text
    pk = tmp_path / "res" / "pykrita"
    assert (pk / "posecore_krita.desktop").read_text().count("X-KDE-Library=posecore_krita") == 1
    for f in ("__init__.py", "qt.py", "controller.py", "docker.py", "env.py", "kritadoc.py"):
        assert (pk / "posecore_krita" / f).is_file(), f
    config = json.loads((pk / "posecore_krita" / "config.json").read_text())
    assert config["python_version"] == f"{sys.version_info[0]}.{sys.version_info[1]}"
    install(str(tmp_path / "res"), str(rc))  # again: idempotent
    assert rc.read_text() == text


def test_only_qt_py_imports_qt():
    src = REPO / "plugins" / "krita" / "posecore_krita"
    offenders = [p.name for p in src.glob("*.py") if p.name != "qt.py"
                 and any(q in p.read_text() for q in ("PyQt5", "PyQt6"))]
    assert offenders == []
