"""Ground-truth fill benchmark: does the fill restore what the moved part covered?

``python -m posecore_bench --only fill`` (or ``posecore bench --only fill``).

Inputs (:mod:`.fill_art`): figures drawn with and without an arm in several styles
(flat + ink, cel, soft gradients, textured, in front of a patterned wallpaper, and
over real painted art), a seeded randomised family.  Each case is run through the
engine: a lasso around the arm, :func:`posecore.build_rig`, :func:`posecore.pose_part`
to a target pose and :func:`posecore.pipeline.compose`, whose vacated area is the hole;
the arm's rest footprint is ``avoid``.  Every method fills the same hole.

Metrics on the evaluated area ``E`` (the hole where the posed arm does not cover it,
i.e. where the filled pixels show), against the figure drawn without the arm:

restored
    Share of ``E`` within 24/255 of the truth on every premultiplied RGBA channel.
body
    The same on the truth's body pixels (truth alpha >= 0.5) of ``E``.
ssim, psnr
    ``skimage.metrics.structural_similarity`` (mean of the SSIM map over ``E``; the
    compared images are the truth with ``E`` replaced by the fill) and
    ``peak_signal_noise_ratio`` over ``E``, data range 1, premultiplied RGBA.
lines
    Ink-line continuity: the share of the truth's edge pixels in ``E``
    (``skimage.feature.canny``, sigma 1.5, on the picture over white) that have an
    edge pixel of the filled picture within 2 px.
lines_drawn
    The same recall counted only on the truth's edge pixels within 2 px of a line or region
    boundary the generator drew (:attr:`.fill_art.Case.lines`: outlines, silhouettes, cel
    shadow edges, the wallpaper's pattern edges), leaving out the edges Canny finds in
    texture grain and brush streaks, which no filler can restore.  NaN on the painted
    cases (the generator did not draw their truth), so they are not in its median.

Methods: every registered hole-filler (``opencv-*`` come from ``plugins/opencv``) and
scikit-image's ``inpaint_biharmonic`` (given the hole's bounding box plus the same
context margin as the OpenCV plugin).  Summary per method: min / p10 / median over
the report seed's cases.  The family is tuned on :data:`TUNE_SEED` and reported on
:data:`REPORT_SEED`.

A second part times the fillers against ``inpaint_biharmonic`` on the 20k-pixel hole
in a 512² layer (interleaved medians), the speed target.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .common import interleaved, record, texture

TUNE_SEED = 1
#: looked at too while tuning (never the reported seed)
EXTRA_TUNE_SEED = 3
REPORT_SEED = 2
OUT_DIR = Path(__file__).resolve().parent.parent / "fill"
#: methods left out of the quality runs: too slow on the family (minutes per case)
SLOW = ("opencv-fsr-best",)
TOL = 24.0 / 255.0
QUALITY = ("restored", "body", "ssim", "psnr", "lines", "lines_drawn")


# --------------------------------------------------------------------------- engine

def engine_hole(case):
    """Pose the case's arm with the engine: (remaining layer, hole, avoid, posed arm RGBA).

    ``avoid`` is what the pipeline gives the filler: the arm's rest footprint and its root seam
    (:func:`posecore.compose.unread_seams`)."""
    import posecore
    from posecore.document import place
    from posecore.pipeline import compose
    spec = posecore.load_spec({"version": 1, "parts": [{
        "name": "arm", "selection": [{"op": "add", "polygon": case.lasso.tolist()}],
        "bones": case.bones.tolist(), "pose": case.target.tolist()}]})
    h, w = case.image.shape[:2]
    rig = posecore.build_rig(case.image, spec.parts[0], spec)
    posed = posecore.pose_part(rig, case.target, "natural", canvas=(h, w))
    remaining = (case.image * (1.0 - rig.selection.coverage[..., None])).astype(np.float32)
    _, _, hole = compose(case.image, remaining, [posed], "none")
    avoid = (case.image[..., 3] - remaining[..., 3]) > 0
    if rig.seam is not None:  # the root seam is not context either, as in the pipeline
        avoid |= rig.seam
    arm = place(posed.patch.pixels, posed.patch.x, posed.patch.y, w, h)
    return remaining, hole, avoid, arm


def margin_box(hole, margin=32):
    rows = np.flatnonzero(hole.any(axis=1))
    cols = np.flatnonzero(hole.any(axis=0))
    pad = max(margin, (rows[-1] - rows[0] + 1) // 2, (cols[-1] - cols[0] + 1) // 2)
    h, w = hole.shape
    return (slice(max(rows[0] - pad, 0), min(rows[-1] + pad + 1, h)),
            slice(max(cols[0] - pad, 0), min(cols[-1] + pad + 1, w)))


def biharmonic_fill(layer, hole, avoid):
    """scikit-image's inpaint_biharmonic on the hole's box + margin (avoid unknown)."""
    from skimage.restoration import inpaint_biharmonic
    out = np.array(layer, np.float32, copy=True)
    box = margin_box(hole)
    missing = (avoid | hole)[box]
    crop = np.where(missing[..., None], 0.0, out[box].astype(np.float64))
    res = inpaint_biharmonic(crop, missing, channel_axis=-1)
    res = np.clip(res, 0.0, 1.0)
    res[..., :3] = np.minimum(res[..., :3], res[..., 3:])
    sub = out[box]
    sub[hole[box]] = res[hole[box]]
    return out


def methods():
    """(name, fill(layer, hole, avoid)) of every method benchmarked, plus notes."""
    from posecore import plugins
    out = [("inpaint-biharmonic", biharmonic_fill)]
    notes = []
    names = plugins.registry().names("hole_fillers")
    for name in names:
        if name in SLOW:
            notes.append(f"{name} left out of the quality runs (too slow)")
            continue
        out.append((name, plugins.get("hole_fillers", name).fill))
    if not any(n.startswith("opencv-") for n in names):
        notes.append("OpenCV baselines missing: install plugins/opencv")
    return out, notes


# --------------------------------------------------------------------------- metrics

def over_white(img):
    return img[..., :3] + (1.0 - img[..., 3:4])


def edges(img, sigma=1.5):
    from skimage.color import rgb2gray
    from skimage.feature import canny
    return canny(rgb2gray(np.clip(over_white(img), 0, 1)), sigma=sigma)


def bbox(mask, pad):
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    return (slice(max(rows[0] - pad, 0), min(rows[-1] + pad + 1, h)),
            slice(max(cols[0] - pad, 0), min(cols[-1] + pad + 1, w)))


def quality(filled, truth, area, drawn=None):
    """The metrics (see the module docstring) of ``filled`` against ``truth`` on ``area``."""
    from scipy import ndimage
    from skimage.metrics import peak_signal_noise_ratio, structural_similarity
    box = bbox(area, 12)
    e = area[box]
    t = truth[box].astype(np.float64)
    f = t.copy()
    f[e] = filled[box][e]
    err = np.abs(f - t).max(axis=-1)[e]
    body = t[..., 3][e] >= 0.5
    _, smap = structural_similarity(t, f, channel_axis=-1, data_range=1.0, full=True)
    mse = float(np.mean((f[e] - t[e]) ** 2))
    psnr = 100.0 if mse == 0 else float(peak_signal_noise_ratio(t[e], f[e], data_range=1.0))
    te, fe = edges(t), edges(f)
    truth_lines = te & e
    near = ndimage.distance_transform_edt(~fe) <= 2.0
    lines = float(near[truth_lines].mean()) if truth_lines.sum() >= 10 else float("nan")
    lines_drawn = float("nan")
    if drawn is not None:
        drawn_lines = truth_lines & (ndimage.distance_transform_edt(~drawn[box]) <= 2.0)
        if drawn_lines.sum() >= 10:
            lines_drawn = float(near[drawn_lines].mean())
    return {"restored": float((err <= TOL).mean()),
            "body": float((err[body] <= TOL).mean()) if body.any() else float("nan"),
            "ssim": float(smap.mean(axis=-1)[e].mean()), "psnr": psnr, "lines": lines,
            "lines_drawn": lines_drawn}


# --------------------------------------------------------------------------- runs

def _warm_up(meths, case) -> None:
    """One untimed call of every method on ``case``: compiled kernels (numba's, on the first run
    after a source change) are built before any time is taken."""
    remaining, hole, avoid, _ = engine_hole(case)
    for _, fn in meths:
        try:
            fn(remaining.copy(), hole.copy(), avoid.copy())
        except Exception:  # a failing method fails again below, where it becomes a record
            pass


def run_family(seed, quick=False, keep=()):
    """Records of every method on every case of the family ``seed``; pictures of ``keep``."""
    from . import fill_art
    if quick:
        cases = fill_art.family(seed, styles=("flat", "textured"), poses=("elbow",), shape=(200, 200))
    else:
        cases = fill_art.family(seed)
    meths, notes = methods()
    recs, shots = [], {}
    _warm_up(meths, cases[0])
    for case in cases:
        remaining, hole, avoid, arm = engine_hole(case)
        area = hole & (arm[..., 3] <= 1.0 / 255.0)
        if area.sum() < 50:
            notes.append(f"{case.name}: vacated area too small ({int(area.sum())} px), skipped")
            continue
        case_id = "fill-" + case.name.replace("/", "-").replace("+", "-")
        base_t = None
        for name, fn in meths:  # inpaint-biharmonic first: its time is every record's baseline
            t = time.perf_counter()
            try:
                out = fn(remaining.copy(), hole.copy(), avoid.copy())
            except Exception as exc:  # a failing method is a record, not a crash
                recs.append(record(case_id, "inpaint-biharmonic", None, None, kind="fill", method=name,
                                   seed=seed, note=f"failed: {type(exc).__name__}: {exc}"))
                continue
            dt = time.perf_counter() - t
            base_t = dt if name == "inpaint-biharmonic" else base_t
            q = quality(out, case.truth, area, case.lines)
            recs.append(record(case_id, "inpaint-biharmonic", dt, base_t, kind="fill", method=name,
                               seed=seed, style=case.style, pose=case.pose,
                               vacated_px=int(area.sum()), **q, time_s=dt))
            if case.name in keep:
                shots.setdefault(case.name, {"case": case, "hole": hole, "remaining": remaining,
                                             "arm": arm})[name] = out
    return recs, shots, notes


def summarise(recs):
    """Per method: min / p10 / median of each metric (and median time) over the cases."""
    by = {}
    for r in recs:
        if "restored" in r:
            by.setdefault(r["method"], []).append(r)
    out = []
    for name, rs in by.items():
        row = record(f"fill-summary-{name}", "inpaint-biharmonic",
                     float(np.median([r["time_s"] for r in rs])),
                     float(np.median([r["baseline_s"] for r in rs])), kind="fill-summary",
                     method=name, cases=len(rs))
        for m in QUALITY:
            v = np.array([r[m] for r in rs], float)
            v = v[np.isfinite(v)]
            if v.size:
                row[f"{m}_min"] = float(v.min())
                row[f"{m}_p10"] = float(np.percentile(v, 10))
                row[f"{m}_median"] = float(np.median(v))
        row["time_median_s"] = float(np.median([r["time_s"] for r in rs]))
        out.append(row)
    out.sort(key=lambda r: -r.get("ssim_median", 0))
    return out


def bench_speed(quick):
    """Every filler against inpaint_biharmonic on a 20k-pixel hole in a 512² layer."""
    from skimage.restoration import inpaint_biharmonic
    from posecore import plugins
    n, r = (128, 20) if quick else (512, 80)
    layer = texture(n, n, seed=3)
    yy, xx = np.mgrid[0:n, 0:n]
    hole = ((yy + 0.5 - n / 2) ** 2 + (xx + 0.5 - n / 2) ** 2) < r * r
    layer[hole] = 0.0
    out = []

    def baseline():
        return inpaint_biharmonic(layer, hole, channel_axis=-1)

    for name in plugins.registry().names("hole_fillers"):
        if name in SLOW or name == "none":
            continue
        filler = plugins.get("hole_fillers", name)
        ours = lambda f=filler: f.fill(layer.copy(), hole.copy(), hole.copy())  # noqa: E731
        t_o, t_b = interleaved(ours, baseline, 3 if quick else 5)
        target = "≥ 1× (default)" if name == "auto" else ""
        out.append(record(f"fill-speed-{name}", "inpaint-biharmonic", t_o, t_b, target,
                          (t_b / t_o >= 1.0) if name == "auto" else None,
                          hole_pixels=int(hole.sum()), layer=f"{n}x{n}"))
    return out


def bench_fill(quick: bool) -> list[dict]:
    """The whole fill benchmark; a full run also draws the pictures of benchmarks/fill/.

    The records carry everything benchmarks/fill/README.md shows (``python -m
    posecore_bench.tables`` writes it): per case and method (``kind: "fill"``), the summary
    (``fill-summary``), the speed rows, the pictures (``fill-picture``) and the seeds and notes
    (``fill-about``)."""
    from . import fill_report
    keep = () if quick else fill_report.PICTURED
    recs, shots, notes = run_family(REPORT_SEED, quick, keep)
    summary = summarise(recs)
    speed = bench_speed(quick)
    pictures = []
    if not quick:
        OUT_DIR.mkdir(exist_ok=True)
        pictures = fill_report.write_pictures(OUT_DIR, shots)
    about = record("fill-about", "", None, None, kind="fill-about", seed=REPORT_SEED, tune_seed=TUNE_SEED,
                   extra_tune_seed=EXTRA_TUNE_SEED, quick=quick, notes=notes)
    return summary + speed + recs + pictures + [about]


#: (section name, function(quick) -> records), run in this order by `posecore bench`
SECTIONS = (("fill", bench_fill),)


if __name__ == "__main__":  # the tuning loop: python -m posecore_bench.fill [seed]
    import sys
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else TUNE_SEED
    only = sys.argv[2].split(",") if len(sys.argv) > 2 else None
    recs, _, notes = run_family(seed)
    for r in recs:
        if only and r["method"] not in only:
            continue
        if "restored" in r:
            print(f"{r['case']:28s} {r['method']:18s} rest {r['restored']:.3f} body {r['body']:.3f} "
                  f"ssim {r['ssim']:.3f} psnr {r['psnr']:5.1f} lines {r['lines']:.3f} "
                  f"drawn {r['lines_drawn']:.3f} {r['time_s']:.2f}s")
    for s in summarise(recs):
        print(s["method"], {k: round(v, 3) for k, v in s.items() if k.endswith("median") or k.endswith("_p10")})
    print("\n".join(notes))
