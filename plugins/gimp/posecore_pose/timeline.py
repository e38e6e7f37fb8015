"""Keys of an animation from the image's paths, and the frame layers' names (pure logic).

Filters > Animation > Pose Animation... animates the selected part through key poses drawn as
paths: the rest bones (chosen as for Filters > Distorts > Pose..., see :mod:`pathpick`), then one
path per key pose with as many anchors, drawn in the order they play (GIMP's creation order,
the paths' tattoos, decides - never the list order); or, in one path, the rest as its first
stroke and the key poses as further strokes.  The rest pose is the first key; with *loop* the
animation ends on the rest pose again, so it cycles.  Keys are spaced evenly over the duration.

Frames come out as layers named as GIMP's animation playback and GIF export read them:
``Frame 3 (83ms) (replace)``.
"""
from __future__ import annotations

from pathpick import UserError, _count, _open


def key_chains(paths, rest_id) -> list[list]:
    """The joints of every key, the rest pose first (image pixels); UserError when none fit."""
    by_id = {p.ident: p for p in paths}
    rest = by_id.get(rest_id)
    if rest is None or not rest.strokes:
        raise UserError("posecore: error: choose the path of the rest bones (draw it with the Paths "
                        "tool: one anchor per joint, root first)")
    _open(rest.name, rest.closed[0])
    n = _count(rest)
    if n < 2:
        raise UserError(f"posecore: error: the rest bones {rest.name!r} have {n} anchor; a bone chain "
                        f"needs at least 2 (root first)")
    later = sorted((p for p in paths if p.ident != rest.ident and p.is_bones and _count(p) == n
                    and p.age > rest.age), key=lambda p: p.age)
    if later:
        keys = [list(p.strokes[0]) for p in later]
    else:
        strokes = [(s, c) for s, c in zip(rest.strokes[1:], rest.closed[1:]) if len(s) == n]
        for i, (_, closed) in enumerate(strokes):
            _open(f"{rest.name} (stroke {i + 2})", closed)
        keys = [list(s) for s, _ in strokes]
    if not keys:
        raise UserError(f"posecore: error: no key pose: draw one path per key pose after {rest.name!r}, "
                        f"each with its {n} joints in the same order (or add them as further strokes)")
    return [list(rest.strokes[0])] + keys


def key_times(count: int, duration: float, loop: bool) -> list[float]:
    """Evenly spaced times of ``count`` keys over ``duration`` seconds (plus the rest pose at
    the end when looping)."""
    if not duration > 0:
        raise UserError(f"posecore: error: the duration must be positive, got {duration:g} s")
    steps = count if loop else count - 1
    if steps < 1:
        raise UserError("posecore: error: an animation needs at least one key pose besides the rest")
    return [duration * i / steps for i in range(steps + 1)]


def keys_for(chains, duration: float, loop: bool, mode: str, ease: str) -> list[dict]:
    """The keys to send to posecore: ``[{"t", "joints", "mode", "ease"}]`` (image pixels)."""
    poses = list(chains) + ([chains[0]] if loop else [])
    times = key_times(len(chains), duration, loop)
    return [{"t": t, "joints": [list(j) for j in pose], "mode": mode, "ease": ease}
            for t, pose in zip(times, poses)]


def frame_name(index: int, duration_ms: int) -> str:
    """GIMP's animation convention: the frame's duration and that it replaces the one before."""
    return f"Frame {index + 1} ({int(duration_ms)}ms) (replace)"
