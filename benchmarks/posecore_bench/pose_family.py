"""A seeded, randomised family of pose cases: figures, lassos and poses the defaults were not tuned on.

Each figure is drawn procedurally twice from known joints (rest and target pose):
a torso (rounded box) and one limb, an arm leaving the torso's right edge or a
leg leaving its bottom, as a chain of capsules (upper limb, lower limb, hand or
foot), each bone drawn over the one before, so the lower limb's round cap lies
over the upper limb's at the joint and the root cap over the torso's edge.
Figure styles vary per figure (seeded):

* limb widths 10-40 px, outline 0-4 px (dark, on torso and limb alike),
* fill flat, striped (bands across the bone) or textured (smooth noise in the
  bone's frame), two sleeve colours and, on some, a cuff at the wrist.

Every figure is lassoed three ways, each a polygon around the rest chain whose
root end crosses into the torso:

* ``hugging``: 4 px outside the art, root end 5-12 px into the torso,
* ``loose``: 1.5-2.2 x the limb's width, root end 5-30 px in, vertices jittered,
* ``wide``: 2.2-3 x the width, root end 15-30 px in, vertices jittered.

Poses (3 per figure): elbow / knee 20-100 degrees, shoulder / hip up to 60,
both, and translate mode (the hand dragged 10-25 px).

Per case and configuration
--------------------------
iou
    Limb IoU: the limb's own pixels, moved by the method's map, (alpha >= 0.5)
    against the limb of the target drawing (coverage >= 0.5).
tear_px
    Holes enclosed by the posed part (alpha >= 0.5) that it leaves uncovered.
seam_px
    Pixels of the visible rest body (torso, alpha >= 0.5) within 3 px of the lasso
    line where it runs through the body (torso on the line's outer side), transparent
    after posing, fill aside (the posed part over what the selection left of the layer).

Configurations: ``default`` (posecore's default cage generator and joint rule),
``paper`` (``bones``/``moved``: the paper's cage, offsets from the art), ``arap``
(libigl ARAP on a mesh of the art inside the selection, a pin at every joint;
when libigl is installed) and ``ceiling``: the drawn limb cut at each inner
joint's bisector, every piece moved exactly by its bone (rotation, and stretch
along the bone in translate mode): what a perfect joint could score with this
drawing.

``python -m posecore_bench.pose_family [--seed N] [--quick] [--cases] [--json FILE]`` (a tuning run;
benchmarks/pose/README.md is written by ``python -m posecore_bench.tables`` from ``posecore bench``'s records).
Tune on seed :data:`TUNE_SEED`, report :data:`REPORT_SEED`.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from .pose import ArapPeer, Case, fk, have_arap, tear_pixels

TUNE_SEED = 1
REPORT_SEED = 2
CANVAS = (560, 480)
#: torso: centre, half sizes, corner radius
TORSO = ((120.0, 220.0), (40.0, 95.0), 20.0)
FIGURES = 8              # 8 figures x 3 lassos x 3 poses = 72 cases
QUICK_FIGURES = 1
LASSOS = ("hugging", "loose", "wide")
SEAM_REACH = 3.0


# --------------------------------------------------------------------------- figures

@dataclass(frozen=True)
class Figure:
    """One randomised figure: its limb chain at rest and its drawing style."""

    name: str
    limb: str              # "arm" or "leg"
    joints: np.ndarray     # (4, 2) rest chain, root first
    radii: np.ndarray      # (3,) outer capsule radius per bone (outline included)
    outline: float
    fill: str              # "flat", "striped", "textured"
    colours: np.ndarray    # (3, 3) per bone
    cuff: bool
    phase: np.ndarray      # texture phases


def make_figure(rng: np.random.Generator, index: int, limb: str) -> Figure:
    (cx, cy), (hx, hy), _ = TORSO
    r0 = rng.uniform(5.0, 20.0)
    radii = np.array([r0, r0 * rng.uniform(0.75, 1.0), 0.0])
    radii[2] = max(0.6 * radii[1], 4.0)
    if limb == "arm":
        root = np.array([cx + hx - 0.3 * r0, cy - 45.0 + rng.uniform(-15, 15)])
        angle = rng.uniform(-15.0, 15.0)
        lengths = [rng.uniform(60, 85), rng.uniform(55, 80), rng.uniform(18, 30)]
    else:
        root = np.array([cx + rng.uniform(-15, 15), cy + hy - 0.3 * r0])
        angle = 90.0 + rng.uniform(-10.0, 10.0)
        lengths = [rng.uniform(70, 95), rng.uniform(65, 90), rng.uniform(20, 30)]
    d = np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    joints = [root]
    for length in lengths:
        joints.append(joints[-1] + length * d)
    colours = rng.uniform(0.25, 0.95, (3, 3))
    colours[2] = [0.95, 0.78, 0.68]   # skin
    return Figure(name=f"{limb}{index}", limb=limb, joints=np.array(joints), radii=radii,
                  outline=float(rng.uniform(0.0, 4.0)), fill=str(rng.choice(["flat", "striped", "textured"])),
                  colours=colours, cuff=bool(rng.random() < 0.5), phase=rng.uniform(0, 2 * np.pi, 4))


def _grid(shape):
    ys, xs = np.mgrid[0:shape[0], 0:shape[1]]
    return np.stack([xs + 0.5, ys + 0.5], axis=-1).astype(np.float64)


def _paint(image, coverage, colour):
    """``image`` with a straight-colour layer of ``coverage`` painted over it (premultiplied)."""
    layer = np.concatenate([colour * coverage[..., None], coverage[..., None]], axis=-1)
    return layer + image * (1.0 - coverage[..., None])


def _outlined(sdf, fill_colour, outline):
    """Coverage and colour of a shape of signed distance ``sdf`` with a dark outline."""
    cov = np.clip(0.5 - sdf, 0.0, 1.0)
    inner = np.clip(-sdf - outline + 0.5, 0.0, 1.0)[..., None] if outline > 0 else 1.0
    dark = np.array([0.12, 0.1, 0.1])
    return cov, fill_colour * inner + dark * (1.0 - inner)


def draw_torso(fig: Figure, shape=CANVAS) -> np.ndarray:
    (cx, cy), (hx, hy), rad = TORSO
    p = _grid(shape)
    qx = np.maximum(np.abs(p[..., 0] - cx) - (hx - rad), 0.0)
    qy = np.maximum(np.abs(p[..., 1] - cy) - (hy - rad), 0.0)
    sdf = np.hypot(qx, qy) - rad
    stripes = (np.floor(p[..., 1] / 14.0) % 2 == 0)[..., None]
    colour = np.where(stripes, [0.62, 0.62, 0.66], [0.72, 0.7, 0.6])
    cov, col = _outlined(sdf, colour, fig.outline)
    return _paint(np.zeros(shape + (4,)), cov, col)


def draw_limb(fig: Figure, joints: np.ndarray, shape=CANVAS) -> np.ndarray:
    """The limb alone (premultiplied RGBA), one outlined capsule per bone, root first."""
    p = _grid(shape)
    image = np.zeros(shape + (4,))
    for k in range(3):
        a, b = joints[k], joints[k + 1]
        length = float(np.linalg.norm(b - a))
        t = (b - a) / length
        rel = p - a
        s = rel @ t
        n = rel @ np.array([-t[1], t[0]])
        sdf = np.hypot(n, s - np.clip(s, 0.0, length)) - fig.radii[k]
        base = np.broadcast_to(fig.colours[k], shape + (3,))
        if k < 2 and fig.fill == "striped":
            band = (np.floor(s / 8.0) % 2 == 1)[..., None]
            base = np.where(band, base * 0.6, base)
        elif k < 2 and fig.fill == "textured":
            tex = 0.5 + 0.25 * (np.sin(s / 5.0 + fig.phase[0]) * np.cos(n / 4.0 + fig.phase[1])
                                + np.sin((s + n) / 7.0 + fig.phase[2]))
            base = base * (0.6 + 0.4 * tex[..., None])
        if k == 1 and fig.cuff:
            cuff = ((s > length - 0.3 * length) & (s <= length))[..., None]
            base = np.where(cuff, [0.95, 0.95, 0.92], base)
        cov, col = _outlined(sdf, base, fig.outline)
        image = _paint(image, cov, col)
    return image


def draw(fig: Figure, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The whole figure (float32 premultiplied), the limb layer alone and the torso layer."""
    torso = draw_torso(fig)
    limb = draw_limb(fig, np.asarray(joints, np.float64))
    return (limb + torso * (1.0 - limb[..., 3:4])).astype(np.float32), limb.astype(np.float32), torso


# --------------------------------------------------------------------------- lassos

def lasso(fig: Figure, style: str, rng: np.random.Generator) -> np.ndarray:
    """A closed lasso polygon of ``style`` around the figure's rest limb."""
    j = fig.joints
    t = (j[-1] - j[0]) / np.linalg.norm(j[-1] - j[0])
    nrm = np.array([-t[1], t[0]])
    r = np.array([fig.radii[0], max(fig.radii[0], fig.radii[1]), max(fig.radii[1], fig.radii[2]), fig.radii[2]])
    if style == "hugging":
        half, cross, jitter = r + 4.0, rng.uniform(5, 12), 1.0
    elif style == "loose":
        half, cross, jitter = r * rng.uniform(1.5, 2.2), rng.uniform(5, 30), 2.0
    else:
        half, cross, jitter = r * rng.uniform(2.2, 3.0), rng.uniform(15, 30), 2.5
    half = np.maximum(half, r + 4.0)
    tip = j[-1] + t * (fig.radii[2] + 4.0 + (half[-1] - r[-1]) * 0.5)
    root = j[0] - t * (fig.radii[0] + cross)
    left = [root + half[0] * nrm] + [q + h * nrm for q, h in zip(j, half)]
    right = [q - h * nrm for q, h in zip(j, half)][::-1] + [root - half[0] * nrm]
    ring = np.array(left + [tip + 0.6 * half[-1] * nrm, tip, tip - 0.6 * half[-1] * nrm] + right)
    # hand-drawn: vertices every ~8 px, each nudged
    dense = []
    for a, b in zip(ring, np.roll(ring, -1, axis=0)):
        m = max(int(np.linalg.norm(b - a) / 8.0), 1)
        dense.extend(a + (b - a) * (i / m) for i in range(m))
    dense = np.array(dense)
    return dense + rng.normal(0.0, jitter / 2.0, dense.shape).clip(-jitter, jitter)


# --------------------------------------------------------------------------- poses

def poses(fig: Figure, rng: np.random.Generator, which: int) -> list[Case]:
    """Three pose cases for a figure (kinds rotate with ``which``)."""
    j = fig.joints
    sign = lambda: float(rng.choice([-1.0, 1.0]))  # noqa: E731
    bend = lambda: sign() * rng.uniform(20, 100)   # noqa: E731
    swing = lambda: sign() * rng.uniform(15, 60)   # noqa: E731
    elbow = "knee" if fig.limb == "leg" else "elbow"
    root = "hip" if fig.limb == "leg" else "shoulder"
    out = []
    e = bend()
    out.append(Case(f"{fig.name}-{elbow}{e:+.0f}", fig.limb, fk(j, [0, e, 0])))
    a, b = swing(), sign() * rng.uniform(20, 90)
    out.append(Case(f"{fig.name}-{root}{a:+.0f}-{elbow}{b:+.0f}", fig.limb, fk(j, [a, b, 0])))
    if which % 2 == 0 or fig.limb == "leg":
        a = swing()
        out.append(Case(f"{fig.name}-{root}{a:+.0f}", fig.limb, fk(j, [a, 0, 0])))
    else:
        ang = rng.uniform(0, 2 * np.pi)
        pose = j.copy()
        pose[2:] += rng.uniform(10, 25) * np.array([math.cos(ang), math.sin(ang)])
        out.append(Case(f"{fig.name}-translate-hand", fig.limb, pose, mode="translate", bend=False))
    return out


def family(seed: int, quick: bool = False) -> list[tuple[Figure, list[tuple[str, np.ndarray]], list[Case]]]:
    """The seeded family: per figure, its lassos (style, polygon) and its pose cases."""
    rng = np.random.default_rng(seed)
    out = []
    count = QUICK_FIGURES if quick else FIGURES
    for i in range(count):
        limb = "leg" if i % 3 == 2 else "arm"
        fig = make_figure(rng, i, limb)
        out.append((fig, [(s, lasso(fig, s, rng)) for s in LASSOS], poses(fig, rng, i)))
    return out


# --------------------------------------------------------------------------- ceiling

def ceiling_alpha(fig: Figure, limb_part: np.ndarray, case: Case) -> np.ndarray:
    """Alpha of the drawn limb cut at the inner joints' bisectors, each piece moved by its bone."""
    from posecore.cages.frames import joint_tangents
    rest, pose = fig.joints, np.asarray(case.pose, np.float64)
    tangents = joint_tangents(rest)
    q = _grid(CANVAS)
    alpha = np.zeros(CANVAS)
    src = limb_part[..., 3]
    for k in range(3):
        a, b, pa, pb = rest[k], rest[k + 1], pose[k], pose[k + 1]
        L, PL = np.linalg.norm(b - a), np.linalg.norm(pb - pa)
        t, pt = (b - a) / L, (pb - pa) / PL
        s = (q - pa) @ pt * (L / PL)
        n = (q - pa) @ np.array([-pt[1], pt[0]])
        p = a + s[..., None] * t + n[..., None] * np.array([-t[1], t[0]])
        inside = np.ones(CANVAS, bool)
        if k > 0:
            inside &= (p - rest[k]) @ tangents[k] >= 0
        if k + 1 < 3:
            inside &= (p - rest[k + 1]) @ tangents[k + 1] < 0
        piece = ndimage.map_coordinates(src, [p[..., 1] - 0.5, p[..., 0] - 0.5], order=1, cval=0.0)
        piece = np.where(inside, piece, 0.0)
        alpha = piece + alpha * (1.0 - piece)
    return alpha


# --------------------------------------------------------------------------- methods

def seam_pixels(body: np.ndarray, near_line: np.ndarray, part_alpha: np.ndarray, remaining_alpha) -> int:
    """Visible rest body near the lasso line left transparent by the posed part over the rest."""
    out = part_alpha + remaining_alpha * (1.0 - part_alpha)
    return int((body & near_line & (out < 0.5)).sum())


def iou(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a >= 0.5, b >= 0.5
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 1.0


def posecore_method(image, limb, fig, polygon, generator, rule):
    """A posecore rig of the lassoed limb: a function case -> (limb alpha, part alpha, coverage)."""
    from posecore.data import Patch, Selection
    from posecore.document import place
    from posecore.pipeline import build_rig, pose_part
    from posecore.selection.lasso import rasterize_polygon
    from posecore.spec import PartSpec, Spec
    bones = tuple(map(tuple, fig.joints))
    part = PartSpec(name=fig.limb, selection=(), bones=bones, pose=bones)
    spec = Spec(parts=(part,), cage_generator=generator, joint_rule=rule)
    rig = build_rig(image, part, spec, selection=Selection(rasterize_polygon(polygon, *CANVAS)))
    cov = rig.selection.coverage
    p = rig.part
    h, w = p.pixels.shape[:2]
    limb_rig = replace(rig, part=Patch((limb * cov[..., None])[p.y:p.y + h, p.x:p.x + w].astype(np.float32),
                                       p.x, p.y))

    def run(case):
        H, W = CANVAS
        whole = pose_part(rig, case.pose, case.mode, canvas=CANVAS).patch
        only = pose_part(limb_rig, case.pose, case.mode, canvas=CANVAS).patch
        return (place(only.pixels, only.x, only.y, W, H)[..., 3],
                place(whole.pixels, whole.x, whole.y, W, H)[..., 3])
    return run, cov


def arap_method(image, limb, fig, polygon):
    from posecore.data import Selection
    from posecore.selection import art_within
    from posecore.selection.lasso import rasterize_polygon
    cov = art_within(image, Selection(rasterize_polygon(polygon, *CANVAS))).coverage
    peer = ArapPeer(joints=fig.joints, image=image, mask=cov, canvas=CANVAS)

    def run(case):
        return peer.result(case, layer=limb)[0], peer.result(case)[0]
    return run, cov


def family_records(seed: int = REPORT_SEED, quick: bool = False, arap: bool = True) -> list[dict]:
    """One record per case (figure x lasso x pose) and configuration."""
    from posecore.selection.lasso import rasterize_polygon
    from posecore.spec import DEFAULTS
    configs = {"default": (DEFAULTS["cage_generator"], DEFAULTS["joint_rule"]), "paper": ("bones", "moved")}
    records = []
    for fig, lassos, cases_ in family(seed, quick):
        image, limb, torso = draw(fig, fig.joints)
        targets = {c.name: draw_limb(fig, np.asarray(c.pose))[..., 3] for c in cases_}
        body = (torso[..., 3] >= 0.5) & (limb[..., 3] < 0.5)
        for style, polygon in lassos:
            inside = rasterize_polygon(polygon, *CANVAS) >= 0.5
            # the lasso line where it runs through the body (body on its outer side too: a lasso
            # grazing the torso's outline from outside does not cut it), and what lies within SEAM_REACH px
            line = ~inside & (ndimage.distance_transform_edt(~inside) <= 1.0) & (torso[..., 3] >= 0.5)
            near = ndimage.distance_transform_edt(~line) <= SEAM_REACH if line.any() else line
            methods = {name: posecore_method(image, limb, fig, polygon, g, r) for name, (g, r) in configs.items()}
            if arap and have_arap():
                methods["arap"] = arap_method(image, limb, fig, polygon)
            ceiling_part = limb * methods["default"][1][..., None]
            for case in cases_:
                base = {"case": f"{case.name}/{style}", "figure": fig.name, "pose": case.name, "lasso": style,
                        "mode": case.mode, "bend": case.bend}
                for name, (run, cov) in methods.items():
                    limb_a, part_a = run(case)
                    remaining = image[..., 3] * (1.0 - cov)
                    records.append({**base, "config": name, "iou": iou(limb_a, targets[case.name]),
                                    "tear_px": tear_pixels(part_a),
                                    "seam_px": seam_pixels(body, near, part_a, remaining)})
                records.append({**base, "config": "ceiling",
                                "iou": iou(ceiling_alpha(fig, ceiling_part, case), targets[case.name]),
                                "tear_px": None, "seam_px": None})
    return records


# --------------------------------------------------------------------------- summary

def summary(records: list[dict]) -> list[dict]:
    """Per configuration: IoU min / p10 / median, worst lasso spread, tears, seams, bends won."""
    configs = list(dict.fromkeys(r["config"] for r in records))
    by = {(r["case"], r["config"]): r for r in records}
    ceil_med = float(np.median([r["iou"] for r in records if r["config"] == "ceiling"]))
    out = []
    for c in configs:
        mine = [r for r in records if r["config"] == c]
        ious = np.array([r["iou"] for r in mine])
        spread = {}
        for r in mine:
            spread.setdefault((r["figure"], r["pose"]), []).append(r["iou"])
        row = {"config": c, "cases": len(mine), "iou_min": float(ious.min()),
               "iou_p10": float(np.percentile(ious, 10)), "iou_median": float(np.median(ious)),
               "lasso_spread_max": float(max(max(v) - min(v) for v in spread.values())),
               "below_ceiling_median": ceil_med - float(np.median(ious))}
        if c != "ceiling":
            row["tear_px_max"] = max(r["tear_px"] for r in mine)
            row["seam_px_max"] = max(r["seam_px"] for r in mine)
            row["cases_with_seam"] = sum(r["seam_px"] > 0 for r in mine)
        if c == "default":
            for other in ("paper", "arap"):
                bends = [r for r in mine if r["bend"] and (r["case"], other) in by]
                if bends:
                    row[f"bends_ahead_of_{other}"] = (
                        f"{sum(r['iou'] > by[(r['case'], other)]['iou'] for r in bends)}/{len(bends)}")
        out.append(row)
    return out


def markdown(rows: list[dict]) -> str:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    fmt = lambda v: f"{v:.3f}" if isinstance(v, float) else ("" if v is None else str(v))  # noqa: E731
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r.get(k)) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def case_table(records: list[dict]) -> str:
    """Per case: IoU of each configuration side by side, and the default's tear / seam pixels."""
    configs = list(dict.fromkeys(r["config"] for r in records))
    by = {(r["case"], r["config"]): r for r in records}
    lines = ["| case | " + " | ".join(configs) + " | tear px | seam px |", "|---|" + "---:|" * (len(configs) + 2)]
    for case in dict.fromkeys(r["case"] for r in records):
        d = by[(case, "default")]
        lines.append(f"| {case} | " + " | ".join(f"{by[(case, c)]['iou']:.3f}" for c in configs)
                     + f" | {d['tear_px']} | {d['seam_px']} |")
    return "\n".join(lines)


def bench_family(quick: bool) -> list[dict]:
    """The family in the common record layout: one summary row per configuration
    (``kind: "pose-family"``) and every per-case record (``kind: "pose-family-case"``)."""
    records = family_records(REPORT_SEED, quick)
    untimed = {"ours_s": None, "baseline_s": None, "ratio": None, "seed": REPORT_SEED, "quick": quick}
    return ([{"case": f"pose-family-{r['config']}", "baseline": r["config"], **untimed, "kind": "pose-family", **r}
             for r in summary(records)]
            + [{**r, "baseline": r["config"], **untimed, "kind": "pose-family-case"} for r in records])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m posecore_bench.pose_family", description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=REPORT_SEED)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", help="write the per-case records here")
    parser.add_argument("--cases", action="store_true", help="also print the per-case table")
    args = parser.parse_args(argv)
    records = family_records(args.seed, args.quick)
    head = (f"Seed {args.seed}{' (quick)' if args.quick else ''}: {len({r['case'] for r in records})} cases "
            f"(`python -m posecore_bench.pose_family --seed {args.seed}{' --quick' if args.quick else ''}`).")
    print(head)
    print(markdown(summary(records)))
    if args.cases:
        print()
        print(case_table(records))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(records, fh, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
