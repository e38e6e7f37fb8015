"""The dialog's choice of rest and target paths (pure logic, no GIMP needed)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "plugins" / "gimp" / "posecore_pose"))
import pathpick  # noqa: E402
from pathpick import DRAG, SECOND_STROKE, PathInfo, UserError, chains, preselect  # noqa: E402

ARM = ((10, 10), (50, 10), (90, 10))
BENT = ((10, 10), (50, 10), (50, 50))


def path(ident, name, *strokes, tattoo=None, closed=None):
    return PathInfo(ident, ident if tattoo is None else tattoo, name, tuple(strokes),
                    tuple(closed or [False] * len(strokes)))


@pytest.mark.parametrize("order", ["rest first", "target first"])
def test_the_older_path_is_the_rest_whatever_the_list_order(order):
    first, second = path(3, "Unnamed", ARM), path(7, "Unnamed #1", BENT)
    # GIMP lists the newest path on top and selects it: neither list order nor selection decides
    listed = [second, first] if order == "rest first" else [first, second]
    got = preselect(listed)
    assert (got.rest, got.target) == (3, 7)


def test_tattoo_decides_age_before_item_id():
    # an XCF reload renumbers item ids, tattoos keep the creation order
    a, b = path(20, "A", ARM, tattoo=5), path(10, "B", BENT, tattoo=9)
    got = preselect([a, b])
    assert (got.rest, got.target) == (20, 10)


def test_names_win_over_age():
    target = path(1, "target", BENT)
    rest = path(2, "bones", ARM)
    got = preselect([target, rest])
    assert (got.rest, got.target) == (2, 1)
    assert "named" in got.why
    # only the target named: the rest is the other bone path
    got = preselect([path(1, "Unnamed", ARM), path(2, "Pose", BENT)])
    assert (got.rest, got.target) == (1, 2)
    got = preselect([path(1, "my pose", BENT), path(2, "Unnamed", ARM)])
    assert (got.rest, got.target) == (2, 1)


def test_unrelated_and_empty_paths_are_not_preselected():
    outline = path(1, "outline", ((0, 0), (5, 0), (5, 5), (0, 5)), closed=[True])
    other = path(2, "stray", ((0, 0), (3, 3)))          # 2 anchors: not the arm's count
    rest, target = path(3, "Unnamed", ARM), path(4, "Unnamed #1", BENT)
    empty = path(5, "Unnamed #2")                       # Paths tool > New path, then nothing
    got = preselect([empty, target, rest, other, outline])
    assert (got.rest, got.target) == (3, 4)
    assert empty.label() == "Unnamed #2 (empty)" and outline.label() == "outline (closed)"
    assert rest.label() == "Unnamed (3 joints)"


def test_one_path_two_strokes_and_one_path_alone():
    both = path(1, "Unnamed", ARM, BENT)
    assert preselect([both]) == pathpick.Choice(1, SECOND_STROKE, preselect([both]).why)
    alone = preselect([path(1, "Unnamed", ARM)])
    assert (alone.rest, alone.target) == (1, DRAG)
    nothing = preselect([path(1, "Unnamed")])
    assert (nothing.rest, nothing.target) == (None, DRAG)


def test_remembered_choice_wins_when_its_paths_are_there():
    a, b = path(1, "Unnamed", ARM), path(2, "Unnamed #1", BENT)
    assert (preselect([a, b], ("Unnamed #1", "Unnamed")).rest) == 2
    assert preselect([a, b], ("Unnamed", DRAG)).target == DRAG
    # a remembered name that is gone falls back to the rule
    assert (preselect([a, b], ("gone", "Unnamed")).rest) == 1


def test_chains_and_their_errors():
    rest, target = path(1, "bones", ARM), path(2, "pose", BENT)
    paths = [rest, target]
    assert chains(paths, 1, 2) == (list(ARM), list(BENT))
    assert chains(paths, 1, DRAG, dragged=BENT) == (list(ARM), list(BENT))
    assert chains(paths, 1, DRAG) == (list(ARM), list(ARM))
    two = path(3, "both", ARM, BENT)
    assert chains([two], 3, SECOND_STROKE) == (list(ARM), list(BENT))
    cases = [
        ([rest, target], None, 2, "choose the path of the rest bones"),
        ([path(1, "Unnamed #1"), target], 1, 2, "'Unnamed #1' is empty"),
        ([rest, path(2, "pose")], 1, 2, "target path 'pose' is empty"),
        ([rest, path(2, "short", ARM[:2])], 1, 2, "has 2 anchors but the rest bones 'bones' have 3"),
        ([rest], 1, SECOND_STROKE, "no target pose"),
        ([rest], 1, 1, "are the same path"),
        ([path(1, "ring", ARM, closed=[True])], 1, DRAG, "is closed"),
    ]
    for ps, r, t, text in cases:
        with pytest.raises(UserError) as err:
            chains(ps, r, t)
        msg = str(err.value)
        assert msg.startswith("posecore: error:") and text in msg and "\n" not in msg, msg
