"""Ground-truth pose benchmark: does a posed limb match the limb drawn in that pose?

A procedural figure (torso, head, an arm and a leg) is drawn twice from known
joints: once in the rest pose and once in the target pose.  Limbs are capsules
(one per bone, round ends) textured with bands across them, so rotation,
bending and stretching are all visible.  The rest drawing is posed with each
configuration; the posed limb is compared with the limb of the target drawing.

Metrics per case and configuration
-----------------------------------
iou
    Intersection over union of the posed limb (alpha >= 0.5) and the target
    limb (coverage >= 0.5).
band_length_pct
    Worst change, in %, of a limb segment's length away from the joints: the
    distance between the first and the last band centre of the segment's
    middle part (more than :data:`JOINT_ZONE` limb radii from an inner joint
    or the root), tracked through the deformation, against the same distance
    in the target drawing.  A limb bent into a banana, squashed or stretched
    scores high.
band_width_pct
    Worst change, in %, of a band's width (the limb's width there), same zone.
band_err_px
    Worst distance between a tracked band centre and where the target drawing
    has it (how far the bone strays from the straight target bone).
tear_px
    Pixels enclosed by the posed limb that it leaves uncovered (holes).

Configurations
--------------
``<generator>/<joint rule>`` for posecore's cage generators (``bones/moved`` is
the paper), and ``arap``: a Puppet-Warp-like peer, libigl's as-rigid-as-possible
deformation (``igl.arap_precomputation`` / ``igl.arap_solve``) of a mesh of the
same selection with a pin at every joint, warped by the same mesh warper.
libigl is a benchmark-only dependency (extra ``bench``); without it the
``arap`` rows are left out.

Bands are tracked through each method's own mesh map (rest mesh -> posed mesh,
barycentric), which is exactly where the warper puts those band pixels.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass

import numpy as np

#: canvas of the figure (height, width)
CANVAS = (560, 440)
#: limb chains at rest (root first): joints, and the capsule radius of each bone
ARM = np.array([[122.0, 200.0], [202.0, 200.0], [277.0, 200.0], [307.0, 200.0]])
ARM_RADII = np.array([13.0, 11.0, 9.0])
LEG = np.array([[100.0, 322.0], [100.0, 410.0], [100.0, 492.0], [112.0, 522.0]])
LEG_RADII = np.array([15.0, 12.0, 9.0])
#: period of the bands across a limb, px (half dark, half light)
BAND_PERIOD = 10.0
#: the middle of a segment starts this many limb radii away from an inner joint or the root
JOINT_ZONE = 1.5
#: configurations benchmarked besides ARAP: (cage generator, joint rule)
CONFIGS = (("bones", "moved"), ("bones", "neighbours"),
           ("bones-rigid", "moved"), ("bones-rigid", "neighbours"))
PAPER = "bones/moved"


# --------------------------------------------------------------------------- figure

def rotate_about(points: np.ndarray, centre: np.ndarray, degrees: float) -> np.ndarray:
    """Points rotated about ``centre`` by ``degrees`` (positive turns +x towards +y, i.e. clockwise on screen)."""
    a = math.radians(degrees)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return (np.asarray(points, np.float64) - centre) @ rot.T + centre


def fk(rest: np.ndarray, angles) -> np.ndarray:
    """Forward kinematics: joint ``k`` rotates everything after it by ``angles[k]`` degrees."""
    out = np.asarray(rest, np.float64).copy()
    for k, ang in enumerate(angles):
        if ang:
            out[k + 1:] = rotate_about(out[k + 1:], out[k], ang)
    return out


def limb_field(joints: np.ndarray, radii: np.ndarray, colours: np.ndarray, shape) -> tuple[np.ndarray, np.ndarray]:
    """Coverage and straight colour of a capsule chain with bands across each bone.

    Parameters
    ----------
    joints : (n, 2) chain.
    radii : (n-1,) capsule radius per bone.
    colours : (n-1, 3) base colour per bone.
    shape : (H, W) of the canvas.

    Returns
    -------
    coverage : (H, W) float32 in [0, 1], antialiased by a 1 px ramp on the distance.
    colour : (H, W, 3) float32 straight colour (bands dark/light across the bone,
        round caps plain).
    """
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w]
    p = np.stack([xs + 0.5, ys + 0.5], axis=-1).astype(np.float64)
    best = np.full((h, w), np.inf)
    colour = np.zeros((h, w, 3))
    for k in range(len(joints) - 1):
        a, b = joints[k], joints[k + 1]
        d = b - a
        length = float(np.linalg.norm(d))
        t = d / length
        rel = p - a
        s = rel @ t
        sc = np.clip(s, 0.0, length)
        dist = np.linalg.norm(rel - sc[..., None] * t, axis=-1)
        sdf = dist - radii[k]
        nearer = sdf < best
        best = np.where(nearer, sdf, best)
        band = (np.floor(s / (BAND_PERIOD / 2)) % 2 == 1) & (s > 0) & (s < length)
        c = np.where(band[..., None], colours[k] * 0.55, colours[k])
        colour = np.where(nearer[..., None], c, colour)
    coverage = np.clip(0.5 - best, 0.0, 1.0).astype(np.float32)
    return coverage, colour.astype(np.float32)


ARM_COLOURS = np.array([[0.95, 0.55, 0.35], [0.35, 0.65, 0.95], [0.95, 0.85, 0.3]])
LEG_COLOURS = np.array([[0.45, 0.8, 0.45], [0.8, 0.45, 0.8], [0.55, 0.4, 0.3]])


def draw_figure(arm: np.ndarray = ARM, leg: np.ndarray = LEG, shape=CANVAS) -> tuple[np.ndarray, dict]:
    """The figure with the given arm and leg joints.

    Returns
    -------
    image : (H, W, 4) float32 premultiplied RGBA (transparent background;
        torso and head under the leg, the arm on top).
    masks : ``{"arm": coverage, "leg": coverage}`` of each limb alone.
    """
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w]
    px, py = xs + 0.5, ys + 0.5
    # torso: a rounded box; head: a disc
    qx = np.maximum(np.abs(px - 97.0) - 22.0, 0.0)
    qy = np.maximum(np.abs(py - 255.0) - 68.0, 0.0)
    torso = np.clip(0.5 - (np.hypot(qx, qy) - 16.0), 0.0, 1.0)
    head = np.clip(0.5 - (np.hypot(px - 97.0, py - 140.0) - 30.0), 0.0, 1.0)
    body_a = np.maximum(torso, head).astype(np.float32)
    stripes = (np.floor(py / 16.0) % 2 == 0)
    body_c = np.where(stripes[..., None], [0.6, 0.6, 0.62], [0.7, 0.68, 0.6]).astype(np.float32)
    image = np.zeros((h, w, 4), np.float32)
    image[..., :3] = body_c * body_a[..., None]
    image[..., 3] = body_a
    masks = {}
    for name, joints, radii, colours in (("leg", leg, LEG_RADII, LEG_COLOURS),
                                         ("arm", arm, ARM_RADII, ARM_COLOURS)):
        cov, col = limb_field(np.asarray(joints, np.float64), radii, colours, shape)
        layer = np.concatenate([col * cov[..., None], cov[..., None]], axis=-1)
        image = layer + image * (1.0 - cov[..., None])
        masks[name] = cov
    return image.astype(np.float32), masks


@dataclass(frozen=True)
class Case:
    """One benchmark case: a limb, its target joints and the posing mode."""

    name: str
    limb: str
    pose: np.ndarray
    mode: str = "natural"
    bend: bool = True      # counts for the "ahead of ARAP on every bend" target


def cases(quick: bool = False) -> list[Case]:
    """The benchmark cases (``quick``: a subset that still covers every kind)."""
    out = []
    for deg in (30, 60, 90):
        out.append(Case(f"pose-elbow-{deg}", "arm", fk(ARM, [0, deg, 0])))
    for deg in (40, -40):
        out.append(Case(f"pose-shoulder{deg:+d}", "arm", fk(ARM, [deg, 0, 0])))
    out.append(Case("pose-shoulder+30-elbow+45", "arm", fk(ARM, [30, 45, 0])))
    out.append(Case("pose-leg-hip-20-knee+50", "leg", fk(LEG, [-20, 50, 0])))
    for name, d in (("pose-translate-hand-down", (0.0, 24.0)), ("pose-translate-hand-back", (-18.0, -14.0))):
        pose = ARM.copy()
        pose[2:] += d
        out.append(Case(name, "arm", pose, mode="translate", bend=False))
    if quick:
        keep = {"pose-elbow-30", "pose-elbow-60", "pose-shoulder-40", "pose-shoulder+30-elbow+45",
                "pose-translate-hand-down"}
        out = [c for c in out if c.name in keep]
    return out


# --------------------------------------------------------------------------- metrics

def map_points(rest: np.ndarray, triangles: np.ndarray, posed: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Where a piecewise-linear mesh map (rest -> posed) sends ``queries``.

    Each query is located in the rest triangle that contains it (the nearest by
    barycentric slack when none does) and mapped barycentrically.
    """
    a, b, c = (rest[triangles[:, i]] for i in range(3))
    out = np.empty((len(queries), 2))
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    det = np.where(np.abs(det) > 1e-12, det, 1e-12)
    for i, q in enumerate(np.asarray(queries, np.float64)):
        l1 = ((q[0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (q[1] - a[:, 1]) * (c[:, 0] - a[:, 0])) / det
        l2 = ((b[:, 0] - a[:, 0]) * (q[1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (q[0] - a[:, 0])) / det
        l0 = 1.0 - l1 - l2
        slack = np.minimum(np.minimum(l0, l1), l2)
        t = int(np.argmax(slack))
        tri = triangles[t]
        out[i] = l0[t] * posed[tri[0]] + l1[t] * posed[tri[1]] + l2[t] * posed[tri[2]]
    return out


def band_probes(joints: np.ndarray, radii: np.ndarray) -> list[dict]:
    """Band centres and band edge points of each segment's middle part, at rest.

    Returns one dict per bone: ``s`` (distances from the bone's start joint),
    ``centre``, ``left``, ``right`` ((m, 2) points; edges 2 px inside the outline).
    """
    out = []
    n = len(joints)
    for k in range(n - 1):
        a, b = joints[k], joints[k + 1]
        length = float(np.linalg.norm(b - a))
        t = (b - a) / length
        nrm = np.array([-t[1], t[0]])
        zone_lo = JOINT_ZONE * radii[k]
        zone_hi = length - JOINT_ZONE * radii[k] if k + 1 < n - 1 else length - 1.0
        if zone_hi <= zone_lo:
            zone_hi = zone_lo = 0.5 * length
        s = np.linspace(zone_lo, zone_hi, 7)
        centre = a + s[:, None] * t
        half = radii[k] - 2.0
        out.append({"s": s, "fraction": s / length, "centre": centre,
                    "left": centre + half * nrm, "right": centre - half * nrm, "half": half})
    return out


def band_metrics(rest_joints, target_joints, radii, mapper) -> dict:
    """Length/width change and position error of the bands, tracked by ``mapper`` (rest -> posed points)."""
    probes = band_probes(rest_joints, radii)
    length_pct, width_pct, err = 0.0, 0.0, 0.0
    for k, pr in enumerate(probes):
        a, b = target_joints[k], target_joints[k + 1]
        t_len = float(np.linalg.norm(b - a))
        target_c = a + pr["fraction"][:, None] * (b - a)
        c = mapper(pr["centre"])
        l, r = mapper(pr["left"]), mapper(pr["right"])
        want = np.linalg.norm(target_c[-1] - target_c[0])
        got = np.linalg.norm(c[-1] - c[0])
        if want > 1e-6:
            length_pct = max(length_pct, abs(got / want - 1.0) * 100.0)
        widths = np.linalg.norm(l - r, axis=1)
        width_pct = max(width_pct, float(np.abs(widths / (2 * pr["half"]) - 1.0).max() * 100.0))
        err = max(err, float(np.linalg.norm(c - target_c, axis=1).max()))
        del t_len
    return {"band_length_pct": length_pct, "band_width_pct": width_pct, "band_err_px": err}


def tear_pixels(alpha: np.ndarray) -> int:
    """Pixels enclosed by the (alpha >= 0.5) limb that it leaves uncovered."""
    from scipy import ndimage
    solid = alpha >= 0.5
    return int((ndimage.binary_fill_holes(solid) & ~solid).sum())


def iou(alpha: np.ndarray, target: np.ndarray) -> float:
    a, b = alpha >= 0.5, target >= 0.5
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 1.0


# --------------------------------------------------------------------------- methods

def limb_setup(limb: str):
    """Rest joints, radii and the rest drawing's layer and selection of ``limb``."""
    joints, radii = (ARM, ARM_RADII) if limb == "arm" else (LEG, LEG_RADII)
    image, masks = draw_figure()
    return joints, radii, image, masks[limb]


def posecore_rig(limb: str, generator: str, joint_rule: str):
    """A posecore rig of ``limb`` built with the given cage generator and joint rule."""
    from posecore.data import Selection
    from posecore.pipeline import build_rig
    from posecore.spec import PartSpec, Spec
    joints, _, image, mask = limb_setup(limb)
    bones = tuple(map(tuple, joints))
    part = PartSpec(name=limb, selection=(), bones=bones, pose=bones)
    spec = Spec(parts=(part,), cage_generator=generator, joint_rule=joint_rule)
    return build_rig(image, part, spec, selection=Selection(mask))


def posecore_result(rig, case: Case):
    """Posed canvas alpha and the rest -> posed point map of a posecore rig."""
    from posecore.document import place
    from posecore.pipeline import pose_part
    posed = pose_part(rig, case.pose, case.mode, canvas=CANVAS)
    h, w = CANVAS
    alpha = place(posed.patch.pixels, posed.patch.x, posed.patch.y, w, h)[..., 3]
    pts, tris = rig.weights.points, rig.weights.triangles

    def mapper(q):
        return map_points(pts, tris, posed.points, q)
    return alpha, mapper


class ArapPeer:
    """Puppet-Warp-like peer: ARAP on a mesh of the selection, a pin at every joint."""

    def __init__(self, limb: str | None = None, *, joints=None, image=None, mask=None, canvas=CANVAS):
        """ARAP rig of ``limb`` of the standard figure, or of ``mask`` on ``image`` with ``joints``."""
        import igl
        import triangle as tr
        from skimage import measure
        from posecore.data import Patch
        from posecore.pipeline import draw_order
        if limb is not None:
            joints, _, image, mask = limb_setup(limb)
        self.joints, self.canvas, self.mask = np.asarray(joints, np.float64), canvas, mask
        # outline of the selection, 1 px outside its soft edge, simplified
        padded = np.pad(mask > 0, 2)
        from scipy import ndimage
        grown = ndimage.binary_dilation(padded, iterations=1)
        contour = max(measure.find_contours(grown.astype(float), 0.5), key=len)
        contour = measure.approximate_polygon(contour, 0.4)[:-1]
        poly = np.column_stack([contour[:, 1] - 2 + 0.5, contour[:, 0] - 2 + 0.5])
        k = len(poly)
        segs = np.column_stack([np.arange(k), (np.arange(k) + 1) % k])
        verts = np.vstack([poly, self.joints])
        area = max(abs(_area(poly)) / 2500.0, 1.0)
        mesh = tr.triangulate({"vertices": verts, "segments": segs}, f"pq30a{area:.4f}Q")
        self.V = np.asarray(mesh["vertices"], np.float64)
        self.F = np.asarray(mesh["triangles"], np.int64)
        self.pins = np.array([int(np.argmin(np.linalg.norm(self.V - j, axis=1))) for j in self.joints],
                             np.int32)
        self.data = igl.ARAPData()
        self.data.max_iter = 50
        igl.arap_precomputation(self.V, self.F, 2, self.pins, self.data)
        x0, y0 = np.floor(self.V.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(self.V.max(axis=0)).astype(int) + 2
        x0, y0 = max(x0, 0), max(y0, 0)
        self.box = (int(x0), int(y0), int(x1), int(y1))
        self.part = Patch((image * mask[..., None])[y0:y1, x0:x1].astype(np.float32), int(x0), int(y0))

        class _W:  # draw_order only needs points and triangles
            points, triangles = self.V, self.F
        self.order = draw_order(_W, self.joints)

    def result(self, case: Case, layer: np.ndarray | None = None):
        """Posed canvas alpha and point map; ``layer``: move these pixels (x the mask) instead."""
        import igl
        from posecore.data import Patch
        from posecore.document import place
        from posecore.warpers.mesh import MeshWarper
        U = igl.arap_solve(np.asarray(case.pose, np.float64), self.data, self.V.copy())
        part = self.part
        if layer is not None:
            x0, y0, x1, y1 = self.box
            part = Patch((layer * self.mask[..., None])[y0:y1, x0:x1].astype(np.float32), x0, y0)
        patch = MeshWarper().warp(part, self.V, U, self.F.astype(np.int32), self.order, self.canvas)
        h, w = self.canvas
        alpha = place(patch.pixels, patch.x, patch.y, w, h)[..., 3]

        def mapper(q):
            return map_points(self.V, self.F, U, q)
        return alpha, mapper


def _area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def have_arap() -> bool:
    try:
        import igl  # noqa: F401
    except ImportError:
        return False
    return hasattr(igl, "arap_solve")


# --------------------------------------------------------------------------- records

def measure(case: Case, alpha: np.ndarray, mapper) -> dict:
    """All metrics of one posed limb against the target drawing."""
    joints, radii = (ARM, ARM_RADII) if case.limb == "arm" else (LEG, LEG_RADII)
    target_arm = case.pose if case.limb == "arm" else ARM
    target_leg = case.pose if case.limb == "leg" else LEG
    _, masks = draw_figure(target_arm, target_leg)
    out = {"iou": iou(alpha, masks[case.limb]), "tear_px": tear_pixels(alpha)}
    out.update(band_metrics(joints, np.asarray(case.pose, np.float64), radii, mapper))
    return out


def pose_records(quick: bool = False, configs=CONFIGS, arap: bool = True) -> list[dict]:
    """Benchmark records, one per case and configuration.

    Parameters
    ----------
    quick : a subset of the cases (every kind of case, fewer angles).
    configs : (cage generator, joint rule) pairs to run.
    arap : include the ARAP peer (when libigl is installed).

    Returns
    -------
    list of dict with keys ``case``, ``config``, ``mode``, ``iou``,
    ``band_length_pct``, ``band_width_pct``, ``band_err_px``, ``tear_px``.
    """
    from posecore import plugins
    known = set(plugins.registry().names("cage_generators"))
    todo = cases(quick)
    records = []
    for limb in sorted({c.limb for c in todo}):
        mine = [c for c in todo if c.limb == limb]
        for generator, rule in configs:
            if generator not in known:
                continue
            rig = posecore_rig(limb, generator, rule)
            for case in mine:
                alpha, mapper = posecore_result(rig, case)
                records.append({"case": case.name, "config": f"{generator}/{rule}", "mode": case.mode,
                                **measure(case, alpha, mapper)})
        if arap and have_arap():
            peer = ArapPeer(limb)
            for case in mine:
                alpha, mapper = peer.result(case)
                records.append({"case": case.name, "config": "arap", "mode": case.mode,
                                **measure(case, alpha, mapper)})
    order = {c.name: i for i, c in enumerate(todo)}
    records.sort(key=lambda r: order[r["case"]])
    return records


def table(records: list[dict]) -> str:
    """The records as a markdown table."""
    head = "| case | config | IoU | band length % | band width % | band error px | tear px |"
    lines = [head, "|---|---|---:|---:|---:|---:|---:|"]
    for r in records:
        lines.append(f"| {r['case']} | {r['config']} | {r['iou']:.3f} | {r['band_length_pct']:.1f} | "
                     f"{r['band_width_pct']:.1f} | {r['band_err_px']:.1f} | {r['tear_px']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m posecore_bench.pose [--quick] [--json FILE]``: print the table (benchmarks/pose/README.md
    is written by ``python -m posecore_bench.tables`` from ``posecore bench``'s records)."""
    parser = argparse.ArgumentParser(prog="python -m posecore_bench.pose", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a subset of the cases")
    parser.add_argument("--json", help="also write the records to this file")
    args = parser.parse_args(argv)
    records = pose_records(quick=args.quick)
    print(table(records))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(records, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())


def bench_pose(quick: bool) -> list[dict]:
    """The pose records in the common record layout (``kind: "pose"``, no timings)."""
    return [{"baseline": r.get("config"), "ours_s": None, "baseline_s": None, "ratio": None,
             "kind": "pose", **r} for r in pose_records(quick)]


def bench_pose_family(quick: bool) -> list[dict]:
    """The randomised pose family's summary (:mod:`posecore_bench.pose_family`, report seed)."""
    from .pose_family import bench_family
    return bench_family(quick)


#: (section name, function(quick) -> records), run in this order by `posecore bench`
SECTIONS = (("pose", bench_pose), ("pose-family", bench_pose_family))
