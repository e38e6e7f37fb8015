"""The posecore pipeline, top to bottom.

    selection -> cage -> weights        build_rig()   (once per part: the expensive part)
    joints -> posed cage -> posed mesh   pose_part()   (every drag: cheap)
    posed mesh -> posed pixels           pose_part()   (the warper)
    vacated area -> filled               compose()     (the hole-filler; posecore.compose)
    parts over the filled layer          compose()     (on the parts' window: compose_window)

:func:`apply_spec` runs all of it for a document and a spec.  Each stage is a
registered strategy looked up by name (``posecore plugins`` lists them).
"""
from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from . import __version__, plugins
from .compose import FILL_MARGIN, VACATED, compose, compose_window, unread_seams, work_window  # noqa: F401
from .data import Patch, Rig, Selection
from .document import Document, Group, Layer
from .errors import PosecoreError, PosecoreWarning
from .pixels import TakenCanvas, window_of
from .selection import art_within, capture_fringe, capture_severed, cut_art, leave_root_seam, select
from .spec import PartSpec, Spec, check_against_image

Progress = Callable[[float, str], None]
RIG_ATTACHMENT = "rig.json"  # ORA: the member posecore/rig.json; PSD: in its plug-in resource
LEGACY_RIG_ATTACHMENTS = ("posecore/rig.json",)  # where earlier versions kept it (ORA: doubled prefix)


@dataclass(frozen=True)
class PosedPart:
    """One pose of a rig: the posed cage, the posed mesh and the posed pixels."""

    cage: np.ndarray
    points: np.ndarray
    patch: Patch
    folded: bool = False


@dataclass(frozen=True)
class Composition:
    """The result of posing a document.

    Attributes
    ----------
    document : the output layer stack: per source layer, the posed parts
        (topmost first), the filled layer, and the untouched original (hidden).
    composite : (H, W, 4) the flattened result (what flat outputs store).
    parts : the posed part layers, in spec order.
    filled : the filled layers (one per source layer), in order of first use.
    rigs : the rigs, in spec order (reuse them to pose again cheaply).
    warnings : messages about surprising but accepted input (e.g. a folded cage).
    """

    document: Document
    composite: np.ndarray
    parts: tuple
    filled: tuple
    rigs: tuple
    warnings: tuple = ()

    def flat_document(self) -> Document:
        return Document.single(self.composite, self.document.pixel_format, name="composite")


# --------------------------------------------------------------------------- rig

def build_rig(layer: np.ndarray, part: PartSpec, spec: Spec, *, selection: Selection | None = None,
              where: str = "part", windowed: bool = True) -> Rig:
    """Selection -> cage -> weights for one part of a canvas-sized layer.

    Parameters
    ----------
    layer : (H, W, 4) premultiplied pixels the part is taken from (an array or a
        :class:`~posecore.pixels.CanvasView`, of which only the part's windows are converted).
    part : the part's spec (selection steps, rest bones).
    spec : the whole spec (names of the cage generator and weight solver).
    selection : a ready selection (e.g. from an application); overrides ``part.selection``.
    windowed : capture the selection's fringe and severed pieces, build the cage and solve the
        weights on the selection's window (:func:`selection_window`); False: on the whole layer.
    """
    if selection is None:
        selection = select(layer, part.selection, f"{where}.selection")
    h, w = layer.shape[:2]
    box = selection_window(selection) if windowed else (0, 0, w, h)
    if box is None:
        raise PosecoreError(f"{where} ({part.name}): the selection is empty (nothing selected on the image)")
    # the captures, the root seam, the cage and the weights see the selection's window (the same
    # result: nothing is selected outside it); the canvas-sized coverage is never copied
    bx0, by0, bx1, by1 = box
    bones = np.asarray(part.bones, np.float64)
    origin = np.array([bx0, by0], np.float64)
    near = window_of(layer, by0, by1, bx0, bx1)
    drawn = np.array(selection.coverage[by0:by1, bx0:bx1], np.float32)
    taken = capture_severed(near, capture_fringe(near, drawn.copy()))
    local = leave_root_seam(near, taken, bones - origin, drawn=drawn)
    seam = None  # what the body keeps of the cut that a filler must not read
    if (kept := cut_art(near, (taken > 0) & (local <= 0), drawn)).any():
        seam = np.zeros((h, w), bool)
        seam[by0:by1, bx0:bx1] = kept
    selection = Selection.placed(local, bx0, by0, (h, w))
    if selection.bbox() is None:
        raise PosecoreError(f"{where} ({part.name}): the selection is empty (nothing selected on the image)")
    generator = plugins.get("cage_generators", spec.cage_generator)
    try:
        # the art, not the lasso, shapes the rig
        cage = generator.build(bones - origin, art_within(near, Selection(np.ascontiguousarray(local))))
    except PosecoreError as exc:
        raise PosecoreError(f"{where} ({part.name}): {exc}") from None
    weights = plugins.get("weight_solvers", spec.solver).solve(cage)
    cage = replace(cage, vertices=cage.vertices + origin)  # back on the canvas
    weights = replace(weights, points=weights.points + origin)
    x0 = max(int(np.floor(cage.vertices[:, 0].min())), 0)
    y0 = max(int(np.floor(cage.vertices[:, 1].min())), 0)
    x1 = min(int(np.ceil(cage.vertices[:, 0].max())) + 1, w)
    y1 = min(int(np.ceil(cage.vertices[:, 1].max())) + 1, h)
    y1, x1 = max(y1, y0), max(x1, x0)
    if bx0 <= x0 and by0 <= y0 and x1 <= bx1 and y1 <= by1:  # inside the window already converted
        pixels = near[y0 - by0:y1 - by0, x0 - bx0:x1 - bx0]
    else:
        pixels = window_of(layer, y0, y1, x0, x1)
    pixels = pixels * selection.coverage[y0:y1, x0:x1, None]
    return Rig(name=part.name, bones=bones, selection=selection,
               part=Patch(pixels.astype(np.float32), x0, y0), cage=cage, weights=weights,
               generator=generator, joint_rule=spec.joint_rule,
               draw_order=draw_order(weights, bones), seam=seam)


def selection_window(selection: Selection) -> tuple[int, int, int, int] | None:
    """``(x0, y0, x1, y1)``: the selection's box grown by all its fringe and severed-piece captures
    can look at (:func:`~posecore.selection.capture_severed`), clipped; None when empty."""
    box = selection.bbox()
    if box is None:
        return None
    x0, y0, x1, y1 = box
    limit = max(int(0.05 * int((selection.coverage[y0:y1, x0:x1] >= 0.5).sum())), 1)
    pad = 4 * int(np.sqrt(limit)) + 12
    h, w = selection.shape[:2]
    return max(x0 - pad, 0), max(y0 - pad, 0), min(x1 + pad, w), min(y1 + pad, h)


def draw_order(weights, bones: np.ndarray) -> np.ndarray:
    """Triangles sorted by their rest centroid's position along the chain (root first)."""
    from .geometry import distance_to_segments
    centroids = weights.points[weights.triangles].mean(axis=1)
    _, seg, t = distance_to_segments(centroids, bones[:-1], bones[1:])
    return np.argsort(seg + t, kind="stable")


# --------------------------------------------------------------------------- pose

def pose_part(rig: Rig, joints, mode: str = "natural", cage=None, warper: str = "mesh",
              canvas: tuple[int, int] | None = None, where: str | None = None) -> PosedPart:
    """New joint positions -> posed pixels, reusing the rig (the drag loop).

    Parameters
    ----------
    rig : from :func:`build_rig`.
    joints : (n, 2) target joints (same count as the rig's bones).
    mode : ``natural``, ``translate`` or ``cage``.
    cage : target cage vertices, mode ``cage`` only.
    warper : a registered warper's name.
    canvas : (H, W) of the output; defaults to the selection's canvas.
    where : names the part in errors (default: the rig's name).
    """
    joints = np.asarray(joints, np.float64)
    if mode != "cage" and joints.shape != rig.bones.shape:
        raise PosecoreError(f"{rig.name}: {len(joints)} joints given, the rig has {len(rig.bones)}")
    posed_cage = rig.pose_cage(joints, mode, None if cage is None else np.asarray(cage, np.float64), where)
    points = rig.weights.deform(posed_cage)
    folded = is_folded(rig.weights.points, points, rig.weights.triangles)
    canvas = canvas or rig.selection.shape
    patch = plugins.get("warpers", warper).warp(rig.part, rig.weights.points, points,
                                                 rig.weights.triangles, rig.draw_order, canvas)
    return PosedPart(cage=posed_cage, points=points, patch=patch, folded=folded)


def is_folded(rest: np.ndarray, posed: np.ndarray, triangles: np.ndarray) -> bool:
    """True when some triangle flips orientation (the posed cage folds over itself)."""
    def signed(p):
        a, b, c = p[triangles[:, 0]], p[triangles[:, 1]], p[triangles[:, 2]]
        return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    r, q = signed(rest), signed(posed)
    return bool(np.any(np.sign(r) * q < -1e-9))


# --------------------------------------------------------------------------- whole spec

def apply_spec(document: Document, spec: Spec, rigs: Sequence[Rig] | None = None,
               progress: Progress | None = None,
               selections: Sequence[Selection | None] | None = None, windows: bool = True) -> Composition:
    """Pose every part of ``spec`` on ``document``.

    Parts apply in spec order (later parts on top).  A part takes its pixels from
    its ``layer`` (default: the topmost visible paint layer); parts on one layer
    take pixels one after another, so overlapping selections never duplicate a pixel.

    Parameters
    ----------
    document : the input (see :func:`posecore.read_document`).
    spec : from :func:`posecore.load_spec`.
    rigs : rigs from an earlier call for the same document and spec (skips
        selection, cage and weights).
    progress : called with (fraction done, message).
    selections : ready selections, one per part or None (e.g. from an application, each of
        the canvas's size); a part's ready selection replaces its ``selection`` steps.
    windows : work on the window each layer's parts need and paste it once (the default);
        False runs every stage on whole float canvases (the reference the windows are tested
        against).  The pixels are the same.
    """
    def report(f, msg):
        if progress:
            progress(f, msg)

    messages: list[str] = []
    document = restore_original(document)
    check_against_image(spec, document.width, document.height)
    W, H = document.width, document.height
    n = len(spec.parts)
    by_layer: dict[int, list[int]] = {}
    layer_of: dict[int, Layer] = {}
    for i, layer in enumerate(part_sources(document, spec, messages)):
        layer_of[id(layer)] = layer
        by_layer.setdefault(id(layer), []).append(i)

    built: list[Rig | None] = list(rigs) if rigs is not None else [None] * n
    posed: list[PosedPart | None] = [None] * n
    per_layer = {}
    for key, indices in by_layer.items():
        src = layer_of[key]
        canvas = source_canvas(document, src) if windows else np.asarray(shown_pixels(document, src))
        remaining = canvas if windows else canvas.copy()
        for i in indices:
            part = spec.parts[i]
            where = f"spec parts[{i}]"
            if built[i] is None:
                report(i / n, f"{part.name}: selection, cage, weights")
                ready = selections[i] if selections is not None else None
                built[i] = build_rig(remaining, part, spec, where=where, selection=ready, windowed=windows)
            rig = built[i]
            if windows:
                remaining = TakenCanvas(remaining, rig.selection.coverage)
            else:
                remaining = (remaining * (1.0 - rig.selection.coverage[..., None])).astype(np.float32)
            report((i + 0.5) / n, f"{part.name}: pose")
            p = pose_part(rig, part.pose, part.mode, part.cage, spec.warper, (H, W), f"{where}.cage")
            if p.folded:
                msg = f"{where} ({part.name}): the pose folds the cage over itself; where the part overlaps itself the part nearer the chain's tip is shown"
                messages.append(msg)
                warnings.warn(msg, PosecoreWarning, stacklevel=2)
            posed[i] = p
        report(0.95, f"{src.name}: fill and compose")
        if windows:
            composite_l, under, *_ = compose_window(canvas, [built[i] for i in indices],
                                                    [posed[i] for i in indices], spec.fill)
        else:
            composite_l, under, _ = compose(canvas, remaining, [posed[i] for i in indices], spec.fill,
                                            unread_seams([built[i] for i in indices]))
        per_layer[key] = (src, indices, composite_l, under)

    part_layers = [None] * n
    filled_layers = []
    replacements = {}
    for key, (src, indices, composite_l, under) in per_layer.items():
        filled = Layer(f"{src.name} (filled)", under, visible=src.visible)
        filled_layers.append(filled)
        new = []
        for i in reversed(indices):  # topmost first
            p = posed[i]
            lay = Layer(spec.parts[i].name, p.patch.pixels, p.patch.x, p.patch.y, visible=src.visible)
            part_layers[i] = lay
            new.append(lay)
        new.append(filled)
        if needs_group(src, document.root):  # blending, opacity, clipping: for the posed layer as a whole
            new = [Group(posed_group_name(src), tuple(new), opacity=src.opacity, visible=src.visible,
                         composite_op=src.composite_op, clipping=src.clipping)]
        replacements[key] = (new, replace(src, visible=False))
    root = _replace_layers(document.root, replacements, offset=(0, 0))
    out_doc = replace(document, root=root, attachments={
        **document.attachments,
        RIG_ATTACHMENT: rig_record(spec, built, per_layer, document.root).encode("utf-8")})
    composite = out_doc.composite() if len(per_layer) > 1 or len(list(document.layers())) > 1 else \
        next(iter(per_layer.values()))[2]
    report(1.0, "done")
    return Composition(document=out_doc, composite=composite, parts=tuple(part_layers),
                       filled=tuple(filled_layers), rigs=tuple(built), warnings=tuple(messages))


def part_sources(document: Document, spec: Spec, messages: list | None = None) -> list[Layer]:
    """The layer each part takes its pixels from: its ``layer``, or the topmost visible one.

    A named hidden layer is posed too; its posed layers stay hidden (a warning says so,
    added to ``messages``)."""
    return [part_layer(document, part, f"spec parts[{i}]", messages if messages is not None else [])
            for i, part in enumerate(spec.parts)]


def _replace_layers(group: Group, replacements: dict, offset) -> Group:
    children = []
    ox, oy = offset[0] + group.x, offset[1] + group.y
    for child in group.children:
        if isinstance(child, Group):
            children.append(_replace_layers(child, replacements, (ox, oy)))
        elif id(child) in replacements:
            new, original = replacements[id(child)]
            # new layers are placed on the canvas: undo the enclosing groups' offset
            children.extend(replace(lay, x=lay.x - ox, y=lay.y - oy) for lay in new)
            children.append(original)
        else:
            children.append(child)
    return replace(group, children=tuple(children))


def rig_record(spec: Spec, rigs, per_layer, root: Group | None = None) -> str:
    """The private rig file stored in layered outputs (re-editable poses)."""
    layers = []
    for src, indices, *_ in per_layer.values():
        entry = {"source": src.name, "filled": f"{src.name} (filled)",
                 "parts": [spec.parts[i].name for i in indices]}
        if needs_group(src, root):
            entry["group"] = posed_group_name(src)
        layers.append(entry)
    return json.dumps({
        "posecore": __version__,
        "spec": spec.to_json(),
        "layers": layers,
        "rest_cages": [r.cage.vertices.tolist() for r in rigs],
    }, indent=1)


def part_layer(document: Document, part: PartSpec, where: str, messages: list) -> Layer:
    """The layer a part is taken from: the one it names, else the topmost visible paint layer."""
    if part.layer is None:
        layer = document.top_visible_layer()
        if layer is None:
            raise PosecoreError("the image has no visible layer to pose")
        return layer
    found = [(l, visible) for l, _, _, visible in document.layers() if l.name == part.layer]
    if not found:
        names = ", ".join(repr(l.name) for l, *_ in document.layers())
        raise PosecoreError(f"{where}.layer: no layer named {part.layer!r} (layers: {names})")
    layer, visible = found[0]
    if not visible:
        msg = (f"{where}.layer: layer {part.layer!r} is hidden in the file; its posed layers are "
               f"hidden too, so the composite does not show them")
        if msg not in messages:
            messages.append(msg)
            warnings.warn(msg, PosecoreWarning, stacklevel=3)
    return layer


def shown_pixels(document: Document, layer: Layer) -> np.ndarray:
    """The layer on the canvas as it shows: its mask (if enabled) applied."""
    canvas = document.canvas_pixels(layer)
    if layer.mask is not None and layer.mask.enabled:
        canvas = (canvas * layer.mask.canvas(document.width, document.height)).astype(np.float32)
    return canvas


def source_canvas(document: Document, layer: Layer):
    """The layer on the canvas as it shows, without copying: its own pixels (an array or a
    :class:`~posecore.pixels.CanvasView`) when they cover the canvas at (0, 0) without a mask,
    else :func:`shown_pixels`."""
    for node, ox, oy, _ in document.layers():
        if node is layer:
            if (ox, oy) == (0, 0) and layer.pixels.shape[:2] == (document.height, document.width) \
                    and (layer.mask is None or not layer.mask.enabled):
                return layer.pixels
            break
    return shown_pixels(document, layer)


def needs_group(src: Layer, root: Group | None = None) -> bool:
    """Whether the posed layers must sit in a group that carries the source's blending: a blend
    mode, an opacity, clipping, or layers clipped to the source (they must clip to all of it)."""
    if src.composite_op != "svg:src-over" or src.opacity < 1.0 or src.clipping:
        return True
    return root is not None and _is_clip_base(root, src)


def _is_clip_base(group: Group, layer: Layer) -> bool:
    for i, child in enumerate(group.children):  # topmost first: what is above comes before
        if child is layer:
            return i > 0 and group.children[i - 1].clipping
        if isinstance(child, Group) and _is_clip_base(child, layer):
            return True
    return False


def posed_group_name(src: Layer) -> str:
    return f"{src.name} (posed)"


def restore_original(document: Document) -> Document:
    """If ``document`` is a posecore output, the document as it was before posing.

    posecore's layered outputs keep the untouched original layer (hidden) and a
    private rig record naming the layers posecore made; this drops those and shows
    the original again, so a new pose starts from the original pixels.
    """
    keys = (RIG_ATTACHMENT, *LEGACY_RIG_ATTACHMENTS)
    raw = next((document.attachments[k] for k in keys if k in document.attachments), None)
    if raw is None:
        return document
    try:
        record = json.loads(raw)
        made = set()
        sources = set()
        groups = set()
        for entry in record["layers"]:
            made.add(entry["filled"])
            made.update(entry["parts"])
            sources.add(entry["source"])
            if entry.get("group"):
                groups.add(entry["group"])
    except RecursionError:
        raise PosecoreError("the posecore rig record inside the file is malformed: nested too deeply") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise PosecoreError(f"the posecore rig record inside the file is malformed: {exc}") from None

    def clean(group: Group) -> Group:
        children = []
        for child in group.children:
            if isinstance(child, Group):
                inner = clean(child)
                if not (child.name in groups and not inner.children):
                    children.append(inner)  # (a group posecore made is dropped once emptied)
            elif child.name in made and child.name not in sources:
                continue
            elif child.name in sources:
                children.append(replace(child, visible=True))
            else:
                children.append(child)
        return replace(group, children=tuple(children))

    attachments = {k: v for k, v in document.attachments.items() if k not in keys}
    return replace(document, root=clean(document.root), attachments=attachments)
