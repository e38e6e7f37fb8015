"""Animate a finished illustration: a spec's keyframes -> frames, top to bottom.

    part keys -> joints at time t        pose_at()     (FK interpolation, eased)
    document + spec -> Animation         prepare()     (rigs built once per part; with
                                                        fill "union" the vacated area of
                                                        every frame filled once)
    Animation -> frames                  Animation.frame(i), Animation.frames()
    all of it                            render_frames()

Between two keys every bone's angle about its parent bone (the first bone's about the
x axis) and its length are interpolated, and the root joint moves in a straight line
(forward kinematics), so a bone keeps its length mid-way and a limb swings instead of
shrinking; angles turn the short way.  The earlier key's ``ease`` shapes the motion and
its ``mode`` poses the part until the next key.  Before the first key a part holds it,
after the last it holds the last; parts without keys hold their ``pose``.

Frame ``i`` is at ``t = i / fps``.  A looping animation (the default) has
``round(duration * fps)`` frames over ``[0, duration)`` — its last key, usually equal to
the first, is where the loop starts again; one played once ends on its last key.

The engine API the application adapters call::

    anim = posecore.animate.prepare(document, spec, fps=24)     # the expensive part
    for frame in anim.frames():                                 # cheap per frame
        frame.composite        # (H, W, 4) float32 premultiplied: the whole picture
        frame.layers           # ((source layer name, (H, W, 4) that layer posed), ...)
        frame.parts            # posed part pixels (Patch), spec order
        frame.t, frame.duration_ms
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, replace
from typing import Callable, Iterator, Sequence

import numpy as np

from . import plugins
from .data import Patch, Rig
from .document import Document, Layer, place
from .errors import PosecoreError
from .pipeline import (VACATED, _replace_layers, build_rig, compose, part_sources, pose_part,
                       restore_original, shown_pixels, unread_seams)
from .pixels import disjoint_over
from .spec import PartSpec, Spec, check_against_image

Progress = Callable[[float, str], None]
#: how the vacated area is filled: once for every frame (no flicker) or in each frame
FILLS = ("union", "frame")
#: frames per animation (a typo in a key's time should not mean a million frames)
MAX_FRAMES = 10_000

#: easing curves on [0, 1]: each is monotone, 0 at 0 and 1 at 1
EASING: dict[str, Callable[[float], float]] = {
    "linear": lambda u: u,
    "ease-in": lambda u: u * u,
    "ease-out": lambda u: u * (2.0 - u),
    "ease-in-out": lambda u: u * u * (3.0 - 2.0 * u),
    "step": lambda u: 0.0 if u < 1.0 else 1.0,
}


# --------------------------------------------------------------------------- keys -> joints

def chain_angles(joints) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A chain as forward kinematics: root joint, each bone's angle about its parent, lengths.

    The first bone's angle is about the x axis; angles are radians, y down (as pixels).
    """
    joints = np.asarray(joints, np.float64)
    d = np.diff(joints, axis=0)
    absolute = np.arctan2(d[:, 1], d[:, 0])
    return joints[0].copy(), np.diff(absolute, prepend=0.0), np.hypot(d[:, 0], d[:, 1])


def chain_from_angles(root, relative, lengths) -> np.ndarray:
    """The joints of a chain from :func:`chain_angles`' root, relative angles and lengths."""
    absolute = np.cumsum(relative)
    steps = np.column_stack([np.cos(absolute), np.sin(absolute)]) * np.asarray(lengths)[:, None]
    return np.vstack([root, root + np.cumsum(steps, axis=0)])


def interpolate_chain(a, b, s: float) -> np.ndarray:
    """The chain a fraction ``s`` of the way from joints ``a`` to joints ``b`` (FK, short way)."""
    ra, pa, la = chain_angles(a)
    rb, pb, lb = chain_angles(b)
    turn = np.mod(pb - pa + math.pi, 2.0 * math.pi) - math.pi
    return chain_from_angles(ra + s * (rb - ra), pa + s * turn, la + s * (lb - la))


def pose_at(part: PartSpec, t: float) -> tuple[np.ndarray, str]:
    """A part's joints and mode at time ``t`` (seconds); a key's own time gives its pose exactly."""
    keys = part.keys
    if not keys:
        return np.asarray(part.pose, np.float64), part.mode
    i = bisect.bisect_right([k.t for k in keys], t) - 1
    if i < 0:
        return np.asarray(keys[0].pose, np.float64), keys[0].mode
    a = keys[i]
    if i == len(keys) - 1 or t == a.t:
        return np.asarray(a.pose, np.float64), a.mode
    b = keys[i + 1]
    s = EASING[a.ease]((t - a.t) / (b.t - a.t))
    if s == 0.0:
        return np.asarray(a.pose, np.float64), a.mode
    return interpolate_chain(a.pose, b.pose, s), a.mode


def spec_at(spec: Spec, t: float) -> Spec:
    """The still spec of time ``t``: every part's pose and mode then, keys dropped."""
    parts = []
    for part in spec.parts:
        joints, mode = pose_at(part, t)
        parts.append(replace(part, pose=tuple(map(tuple, joints.tolist())), mode=mode, keys=()))
    return replace(spec, parts=tuple(parts))


# --------------------------------------------------------------------------- timing

def duration_of(spec: Spec) -> float:
    """The time of the latest key of any part (seconds)."""
    times = [k.t for p in spec.parts for k in p.keys]
    if not times:
        raise PosecoreError("spec: no part has keys, so there is nothing to animate "
                            "(give a part \"keys\": [{\"t\": seconds, \"pose\": [[x, y], ...]}, ...])")
    return max(times)


def frame_times(duration: float, fps: float, loop: bool = True) -> tuple[float, ...]:
    """Frame times ``i / fps``: over ``[0, duration)`` for a loop, ``[0, duration]`` once."""
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= 1000):
        raise PosecoreError(f"fps must be a number in (0, 1000], got {fps}")
    if loop:
        n = max(1, round(duration * fps))
    else:
        n = math.ceil(duration * fps - 1e-9) + 1
    if n > MAX_FRAMES:
        raise PosecoreError(f"the animation is {n} frames ({duration:g} s at {fps:g} fps), "
                            f"over the cap of {MAX_FRAMES} frames")
    return tuple(min(i / fps, duration) for i in range(n))


def _seams(rigs, shape):
    """The rigs' root seams (:func:`~posecore.compose.unread_seams`) when they were cut on a
    canvas of ``shape``; None otherwise (rigs an application built on another window)."""
    seams = unread_seams(rigs)
    return seams if seams is not None and seams.shape == tuple(shape) else None


def frame_durations(count: int, fps: float, unit: int = 1000) -> list[int]:
    """Per-frame durations in ``1/unit`` s (1000: ms, 100: GIF's centiseconds) that add up
    to ``count / fps`` as closely as whole units can (e.g. 42, 41, 42 ms at 24 fps)."""
    edges = [round(i * unit / fps) for i in range(count + 1)]
    return [max(1, b - a) for a, b in zip(edges[:-1], edges[1:])]


# --------------------------------------------------------------------------- frames

@dataclass(frozen=True)
class Frame:
    """One rendered frame.

    Attributes
    ----------
    index, t : frame number (from 0) and its time in seconds.
    duration_ms : how long it shows (whole milliseconds; they add up to the animation's length).
    composite : (H, W, 4) float32 premultiplied, the whole picture.
    layers : ((name, (H, W, 4) pixels), ...) each source layer as posed in this frame.
    parts : the posed part pixels (:class:`~posecore.data.Patch`), in spec order.
    poses : the joints of every part, in spec order.
    folded : per part, whether its pose folds the cage over itself in this frame.
    """

    index: int
    t: float
    duration_ms: int
    composite: np.ndarray
    layers: tuple
    parts: tuple
    poses: tuple
    folded: tuple


@dataclass(frozen=True)
class Source:
    """One layer parts are taken from: its place in the document, its parts, its pixels."""

    index: int                       # position in ``document.layers()``
    parts: tuple[int, ...]
    canvas: np.ndarray | None        # the layer on the canvas (fill "frame")
    remaining: np.ndarray | None     # the layer with its parts taken off (fill "frame")
    background: np.ndarray | None    # the remaining layer filled once (fill "union")


@dataclass(frozen=True)
class Animation:
    """A prepared animation (:func:`prepare`): rigs built, background filled; frames are cheap.

    It pickles (Dask ships it to the workers that render its frames).
    """

    document: Document
    spec: Spec
    fps: float
    times: tuple[float, ...]
    fill: str
    rigs: tuple[Rig, ...]
    sources: tuple[Source, ...]
    messages: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.times)

    @property
    def size(self) -> tuple[int, int]:
        return self.document.width, self.document.height

    def durations(self, unit: int = 1000) -> list[int]:
        """Every frame's duration in ``1/unit`` seconds."""
        return frame_durations(len(self.times), self.fps, unit)

    def frame(self, index: int) -> Frame:
        """Render frame ``index`` (poses every part, puts it back over its layer)."""
        t = self.times[index]
        W, H = self.size
        poses = [pose_at(part, t) for part in self.spec.parts]
        posed = [None] * len(poses)
        layers = []
        for src in self.sources:
            for j in src.parts:
                posed[j] = pose_part(self.rigs[j], poses[j][0], poses[j][1], None, self.spec.warper, (H, W))
            mine = [posed[j] for j in src.parts]
            if self.fill == "frame":
                pixels, _, _ = compose(src.canvas, src.remaining, mine, self.spec.fill,
                                       _seams([self.rigs[j] for j in src.parts], src.canvas.shape[:2]))
            else:
                pixels = put_back(src.background, [p.patch for p in mine])
            layers.append((self._layer(src).name, pixels))
        return Frame(index=index, t=t, duration_ms=self.durations()[index],
                     composite=self._flatten(layers), layers=tuple(layers),
                     parts=tuple(p.patch for p in posed), poses=tuple(j for j, _ in poses),
                     folded=tuple(p.folded for p in posed))

    def frames(self, indices: Sequence[int] | None = None) -> Iterator[Frame]:
        """Render the frames (all of them, in order, by default) one after another."""
        for i in range(len(self)) if indices is None else indices:
            yield self.frame(i)

    def _layer(self, src: Source) -> Layer:
        return [layer for layer, *_ in self.document.layers()][src.index]

    def _flatten(self, layers: list) -> np.ndarray:
        if len(list(self.document.layers())) == 1:
            return layers[0][1]
        replacements = {}
        for src, (_, pixels) in zip(self.sources, layers):
            layer = self._layer(src)
            new = Layer(layer.name, pixels, composite_op=layer.composite_op, opacity=layer.opacity,
                        clipping=layer.clipping)
            replacements[id(layer)] = ([new], replace(layer, visible=False))
        return replace(self.document, root=_replace_layers(self.document.root, replacements, (0, 0))).composite()


def prepare(document: Document, spec: Spec, fps: float = 24.0, *, loop: bool = True,
            fill: str = "union", rigs: Sequence[Rig] | None = None,
            progress: Progress | None = None) -> Animation:
    """Build what every frame of the animation shares.

    Parameters
    ----------
    document : the input (see :func:`posecore.read_document`); a posecore output is
        animated from its original pixels.
    spec : a spec whose parts have ``keys`` (see :mod:`posecore.spec`).
    fps : frames per second.
    loop : frames over ``[0, duration)`` (loops seamlessly when the last key equals the
        first); ``False``: over ``[0, duration]``, ending on the last key.
    fill : ``"union"`` fills the union of every frame's vacated area once (the
        background does not flicker); ``"frame"`` fills each frame's own (each frame then
        equals ``posecore pose`` of that instant).  The hole-filler is the spec's ``fill``.
    rigs : rigs from an earlier call (:func:`posecore.apply_spec`'s or an application's),
        one per part, to skip selection, cage and weights.
    progress : called with (fraction done, message).
    """
    if fill not in FILLS:
        raise PosecoreError(f"fill must be one of {', '.join(FILLS)}, got {fill!r}")
    times = frame_times(duration_of(spec), fps, loop)
    messages: list[str] = []
    document = restore_original(document)
    check_against_image(spec, document.width, document.height)
    report = progress or (lambda f, m: None)
    W, H = document.width, document.height
    built: list[Rig | None] = list(rigs) if rigs is not None else [None] * len(spec.parts)
    order = [layer for layer, *_ in document.layers()]
    by_layer: dict[int, list[int]] = {}
    for i, layer in enumerate(part_sources(document, spec, messages)):
        by_layer.setdefault(next(k for k, l in enumerate(order) if l is layer), []).append(i)
    sources = []
    for index, parts in by_layer.items():
        canvas = shown_pixels(document, order[index])  # its mask applied
        remaining = canvas.copy()
        for i in parts:
            if built[i] is None:
                report(0.2 * i / len(spec.parts), f"{spec.parts[i].name}: selection, cage, weights")
                built[i] = build_rig(remaining, spec.parts[i], spec, where=f"spec parts[{i}]")
            remaining = (remaining * (1.0 - built[i].selection.coverage[..., None])).astype(np.float32)
        if fill == "frame":
            sources.append(Source(index, tuple(parts), canvas, remaining, None))
            continue
        hole = np.zeros((H, W), bool)
        rest_alpha = canvas[..., 3] - remaining[..., 3]
        footprint = rest_alpha > 0
        seams = _seams([built[i] for i in parts], footprint.shape)
        avoid = footprint if seams is None else footprint | seams
        for f, t in enumerate(times):
            report(0.2 + 0.3 * f / len(times), "vacated area of every frame")
            patches = [pose_part(built[i], *pose_at(spec.parts[i], t), None, spec.warper, (H, W)).patch
                       for i in parts]
            hole |= footprint & (rest_alpha - parts_alpha(patches, H, W) > VACATED)
        background = remaining
        if hole.any():
            report(0.5, "fill the vacated area")
            result = plugins.get("hole_fillers", spec.fill).fill(remaining.copy(), hole.copy(), avoid.copy())
            background = remaining.copy()
            background[hole] = np.asarray(result, np.float32)[hole]
        sources.append(Source(index, tuple(parts), None, None, np.clip(background, 0.0, 1.0).astype(np.float32)))
    return Animation(document=document, spec=spec, fps=float(fps), times=times, fill=fill,
                     rigs=tuple(built), sources=tuple(sources), messages=tuple(messages))


def render_frames(document: Document, spec: Spec, fps: float = 24.0, **options) -> Iterator[Frame]:
    """Every frame of the animation, in order (:func:`prepare`'s options)."""
    yield from prepare(document, spec, fps, **options).frames()


def parts_alpha(patches: Sequence[Patch], height: int, width: int) -> np.ndarray:
    """The alpha of the patches stacked (src-over) on a transparent canvas."""
    alpha = np.zeros((height, width), np.float32)
    for p in patches:
        ph, pw = p.pixels.shape[:2]
        x0, y0, x1, y1 = max(p.x, 0), max(p.y, 0), min(p.x + pw, width), min(p.y + ph, height)
        if x1 > x0 and y1 > y0:
            a = p.pixels[y0 - p.y:y1 - p.y, x0 - p.x:x1 - p.x, 3]
            region = alpha[y0:y1, x0:x1]
            region[...] = a + region * (1.0 - a)
    return alpha


def put_back(background: np.ndarray, patches: Sequence[Patch]) -> np.ndarray:
    """The posed parts over their filled layer (disjoint-over, as :func:`posecore.compose`).

    ``background`` must hold values in [0, 1]; only the parts' boxes are computed (outside
    them disjoint-over of nothing is the background itself).
    """
    h, w = background.shape[:2]
    out = background.copy()
    for p in patches:
        ph, pw = p.pixels.shape[:2]
        x0, y0, x1, y1 = max(p.x, 0), max(p.y, 0), min(p.x + pw, w), min(p.y + ph, h)
        if x1 > x0 and y1 > y0:
            region = out[y0:y1, x0:x1]
            region[...] = np.clip(disjoint_over(p.pixels[y0 - p.y:y1 - p.y, x0 - p.x:x1 - p.x], region), 0.0, 1.0)
    return out


def fold_messages(spec: Spec, folded_frames) -> list[str]:
    """One warning per part whose pose folds its cage in some frame (frames' ``folded``)."""
    out = []
    for i, part in enumerate(spec.parts):
        hits = [f for f, folded in folded_frames if folded[i]]
        if hits:
            out.append(f"spec parts[{i}] ({part.name}): the pose folds the cage over itself in "
                       f"{len(hits)} frame{'s' if len(hits) > 1 else ''} (first: frame {hits[0]}); where "
                       f"the part overlaps itself the part nearer the chain's tip is shown")
    return out
