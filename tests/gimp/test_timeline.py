"""Pose Animation's keys from the image's paths and its frame names (pure logic, no GIMP needed)."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "plugins" / "gimp" / "posecore_pose"))
from pathpick import PathInfo, UserError  # noqa: E402
from timeline import frame_name, key_chains, key_times, keys_for  # noqa: E402

ARM = ((10, 10), (50, 10), (90, 10))
UP = ((10, 10), (50, 10), (50, -30))
DOWN = ((10, 10), (50, 10), (50, 50))


def path(ident, name, *strokes, tattoo=None, closed=None):
    return PathInfo(ident, ident if tattoo is None else tattoo, name, tuple(strokes),
                    tuple(closed or [False] * len(strokes)))


def test_keys_are_the_paths_drawn_after_the_rest_in_drawing_order_not_list_order():
    rest, up, down = path(2, "bones", ARM), path(5, "Unnamed", UP, tattoo=9), path(7, "Unnamed #1", DOWN, tattoo=6)
    other = path(1, "older", DOWN)       # drawn before the rest: not a key
    short = path(8, "two joints", ARM[:2])  # another chain: not a key
    for listed in ([up, down, rest, other, short], [short, other, rest, down, up]):
        assert key_chains(listed, 2) == [list(ARM), list(DOWN), list(UP)]


def test_further_strokes_of_the_rest_path_are_the_keys_when_no_path_follows():
    assert key_chains([path(3, "bones", ARM, UP, DOWN)], 3) == [list(ARM), list(UP), list(DOWN)]


def test_no_key_pose_is_a_one_line_error():
    with pytest.raises(UserError, match="no key pose") as err:
        key_chains([path(3, "bones", ARM)], 3)
    assert "\n" not in str(err.value)
    with pytest.raises(UserError, match="closed"):
        key_chains([path(3, "bones", ARM, closed=[True])], 3)


@pytest.mark.parametrize("loop", [True, False])
def test_keys_are_evenly_spaced_and_a_loop_ends_on_the_rest_pose(loop):
    chains = [[list(j) for j in c] for c in (ARM, UP, DOWN)]
    keys = keys_for(chains, 3.0, loop, "natural", "linear")
    times = [k["t"] for k in keys]
    assert times[0] == 0.0 and times[-1] == 3.0
    assert all(b - a == pytest.approx(3.0 / (len(times) - 1)) for a, b in zip(times, times[1:]))
    assert keys[-1]["joints"] == (chains[0] if loop else chains[-1])
    assert len(keys) == len(chains) + loop
    with pytest.raises(UserError):
        key_times(1, 2.0, loop=False)


def test_frame_names_follow_gimps_animation_convention():
    name = frame_name(2, 83)
    assert name == "Frame 3 (83ms) (replace)"
    # what GIMP's playback and GIF export parse: a number of ms in parentheses, and the disposal
    assert re.search(r"\((\d+)\s*ms\)", name).group(1) == "83" and "(replace)" in name
