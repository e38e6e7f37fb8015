"""``posecore demo``: the whole method on an embedded sample, as pictures.

Writes to the output folder:

* ``before.png`` / ``after.png`` — the sample and the posed result;
* ``cage.png`` — the rest cage and bones over the original (left) and the posed
  cage and bones over the result (right);
* ``weights.png`` — the harmonic coordinate of one cage vertex as a heat map
  over the part (as in the paper's Fig. 4b), that vertex circled;
* ``posed.ora`` — the layered result (when an ``.ora`` format is installed).
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
from skimage.draw import disk, line_aa

from . import apply_spec, load_spec, read_document, write_document
from .document import Document
from .errors import PosecoreError
from .warpers.raster import rasterize

SAMPLE = "kid_01"


def sample_paths(name: str = SAMPLE) -> tuple[Path, Path]:
    base = resources.files("posecore") / "samples"
    return Path(str(base / f"{name}.png")), Path(str(base / f"{name}.pose.json"))


def on_white(pixels: np.ndarray) -> np.ndarray:
    """Premultiplied RGBA -> opaque RGBA over white (for looking at)."""
    out = pixels.copy()
    out[..., :3] = pixels[..., :3] + (1.0 - pixels[..., 3:4])
    out[..., 3] = 1.0
    return out


def draw_polyline(img: np.ndarray, pts: np.ndarray, colour, closed: bool) -> None:
    h, w = img.shape[:2]
    seq = np.vstack([pts, pts[:1]]) if closed else pts
    for (x0, y0), (x1, y1) in zip(seq[:-1], seq[1:]):
        rr, cc, val = line_aa(int(round(y0 - 0.5)), int(round(x0 - 0.5)), int(round(y1 - 0.5)), int(round(x1 - 0.5)))
        ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        rr, cc, val = rr[ok], cc[ok], val[ok, None]
        img[rr, cc, :3] = img[rr, cc, :3] * (1 - val) + np.asarray(colour)[None] * val


def draw_dots(img: np.ndarray, pts: np.ndarray, colour, radius: float = 4.0) -> None:
    for x, y in pts:
        rr, cc = disk((y - 0.5, x - 0.5), radius, shape=img.shape[:2])
        img[rr, cc, :3] = colour


def heat(v: np.ndarray) -> np.ndarray:
    """A perceptual-ish dark-blue -> red -> yellow colour map for values in [0, 1]."""
    stops = np.array([[0.05, 0.03, 0.25], [0.45, 0.05, 0.55], [0.85, 0.2, 0.3],
                      [0.98, 0.6, 0.1], [1.0, 1.0, 0.6]])
    x = np.clip(v, 0, 1) * (len(stops) - 1)
    i = np.minimum(x.astype(int), len(stops) - 2)
    f = (x - i)[..., None]
    return stops[i] * (1 - f) + stops[i + 1] * f


def tip_vertex(rig) -> int:
    """The cage vertex on the extension beyond the chain's tip (the paper's Fig. 4b shows one)."""
    cage = rig.cage
    far = np.linalg.norm(cage.vertices - rig.bones[-1], axis=1)
    tip = (cage.owners == len(rig.bones) - 1) & (cage.frames == 0) & (cage.local[:, 0] > 0)
    return int(np.flatnonzero(tip)[0]) if tip.any() else int(np.argmin(far))


def run_demo(out_dir: Path) -> list[Path]:
    """Run the embedded sample; return the written files."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PosecoreError(f"cannot create the demo folder {out_dir}: {exc}") from None
    image_path, spec_path = sample_paths()
    document = read_document(image_path)
    spec = load_spec(spec_path)
    result = apply_spec(document, spec)
    written = []

    def save(name, pixels):
        path = out_dir / name
        write_document(path, Document.single(pixels.astype(np.float32)))
        written.append(path)

    before = document.composite()
    save("before.png", before)
    write_document(out_dir / "after.png", result.flat_document())
    written.append(out_dir / "after.png")

    left = on_white(before)
    right = on_white(result.composite)
    for rig, part in zip(result.rigs, spec.parts):
        draw_polyline(left, rig.cage.vertices, (0.1, 0.4, 1.0), closed=True)
        draw_polyline(left, rig.bones, (0.9, 0.1, 0.1), closed=False)
        draw_dots(left, rig.cage.vertices, (0.1, 0.4, 1.0), 3.5)
        draw_dots(left, rig.bones, (0.9, 0.1, 0.1), 4.5)
        posed_cage = rig.pose_cage(np.asarray(part.pose), part.mode,
                                   None if part.cage is None else np.asarray(part.cage))
        draw_polyline(right, posed_cage, (0.1, 0.4, 1.0), closed=True)
        draw_polyline(right, np.asarray(part.pose), (0.9, 0.1, 0.1), closed=False)
        draw_dots(right, posed_cage, (0.1, 0.4, 1.0), 3.5)
        draw_dots(right, np.asarray(part.pose), (0.9, 0.1, 0.1), 4.5)
    save("cage.png", np.concatenate([left, right], axis=1))

    rig = result.rigs[0]
    vertex = tip_vertex(rig)
    w = rig.weights
    h_, w_ = before.shape[:2]
    g, hit = rasterize(w.points, w.triangles, np.arange(len(w.triangles)), w.values[:, vertex:vertex + 1],
                       (0, 0, w_, h_))
    grey = on_white(before)[..., :3].mean(axis=2, keepdims=True) * 0.6 + 0.4
    img = np.concatenate([np.repeat(grey, 3, axis=2), np.ones((h_, w_, 1))], axis=2)
    colour = heat(g[..., 0] ** 0.5)
    mix = np.where(hit[..., None], 0.75, 0.0)
    img[..., :3] = img[..., :3] * (1 - mix) + colour * mix
    draw_polyline(img, rig.cage.vertices, (1.0, 1.0, 1.0), closed=True)
    rr, cc = disk((rig.cage.vertices[vertex, 1] - 0.5, rig.cage.vertices[vertex, 0] - 0.5), 7, shape=(h_, w_))
    img[rr, cc, :3] = (0.2, 1.0, 0.3)
    save("weights.png", img)

    try:
        write_document(out_dir / "posed.ora", result.document)
        written.append(out_dir / "posed.ora")
    except PosecoreError:
        pass  # no layered format installed
    return written
