"""The fill benchmark's README and pictures (benchmarks/fill/), written by a full run."""
from __future__ import annotations

import numpy as np

#: synthetic cases pictured in the README
PICTURED = ("flat/raise", "cel/shoulder+elbow", "pattern/shoulder+elbow", "textured/lower", "soft/lower")
#: methods shown beside the default in the pictures
SHOWN = ("auto", "diffusion", "inpaint-biharmonic", "opencv-telea", "opencv-fsr")
#: the real pose of the thug's arm (on the committed crop): lasso, rest joints, angles
THUG_LASSO = [[62, 58], [100, 62], [106, 95], [62, 158], [100, 215], [115, 228], [150, 245],
              [155, 288], [122, 306], [82, 276], [36, 228], [12, 178], [10, 140], [38, 95], [48, 68]]
THUG_BONES = [[80.0, 80.0], [25.0, 150.0], [90.0, 235.0], [140.0, 270.0]]
THUG_ANGLES = [20.0, 50.0, 0.0]
#: the main commit whose default fill made the pictures in benchmarks/fill/before/
BEFORE_COMMIT = "51479d1"


def over_white(img):
    img = np.asarray(img, np.float64)
    return np.clip(img[..., :3] + (1.0 - img[..., 3:4]), 0, 1)


def save(path, rgb, scale=1):
    import OpenImageIO as oiio
    rgb = np.asarray(rgb, np.float64)
    if scale > 1:
        rgb = np.repeat(np.repeat(rgb, scale, 0), scale, 1)
    buf = oiio.ImageBuf(oiio.ImageSpec(rgb.shape[1], rgb.shape[0], 3, oiio.UINT8))
    buf.set_pixels(oiio.ROI(), np.ascontiguousarray(np.rint(rgb * 255).astype(np.uint8)))
    buf.write(str(path))


def strip(panels, gap=4):
    h = max(p.shape[0] for p in panels)
    out = []
    for p in panels:
        out.append(np.pad(p, ((0, h - p.shape[0]), (0, gap), (0, 0)), constant_values=1.0))
    return np.concatenate(out, 1)


def box_of(mask, pad, shape):
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    return (slice(max(rows[0] - pad, 0), min(rows[-1] + pad + 1, shape[0])),
            slice(max(cols[0] - pad, 0), min(cols[-1] + pad + 1, shape[1])))


def vacated(remaining, hole):
    v = over_white(remaining)
    v[hole] = (1.0, 0.0, 1.0)
    return v


def case_picture(path, shot):
    """Rest | vacated (magenta) | truth | each shown method's fill (the posed arm over it)."""
    from posecore.pixels import over
    case, hole, rem, arm = shot["case"], shot["hole"], shot["remaining"], shot["arm"]
    box = box_of(hole, 24, hole.shape)
    truth = over(arm, case.truth)
    panels = [over_white(case.image)[box], vacated(rem, hole)[box], over_white(truth)[box]]
    names = [m for m in SHOWN if m in shot]
    panels += [over_white(over(arm, shot[m]))[box] for m in names]
    save(path, strip(panels), 2)
    return ["rest", "vacated", "truth"] + names


def real_picture(path, image, spec, fills, crop=None):
    """Before | vacated | each fill's posed result, for a real picture and a real pose."""
    import dataclasses
    import posecore
    from posecore.document import Document
    doc = Document.single(image)
    panels, names, hole_box = None, [], None
    for fill in fills:
        comp = posecore.apply_spec(doc, dataclasses.replace(spec, fill=fill))
        if panels is None:
            none = posecore.apply_spec(doc, dataclasses.replace(spec, fill="none"))
            filled = none.filled[0].pixels
            hole = (image[..., 3] - filled[..., 3]) > 1.0 / 512
            hole_box = crop or box_of(hole, 24, hole.shape)
            panels = [over_white(image)[hole_box], vacated(filled, hole)[hole_box]]
            names = ["before", "vacated"]
        panels.append(over_white(comp.composite)[hole_box])
        names.append(fill)
    save(path, strip(panels))
    return names


def thug_spec():
    import posecore
    from .fill_art import fk
    target = fk(np.array(THUG_BONES), THUG_ANGLES)
    return posecore.load_spec({"version": 1, "parts": [{
        "name": "left arm", "selection": [{"op": "add", "polygon": THUG_LASSO}],
        "bones": THUG_BONES, "pose": target.tolist()}]})


def fmt(v, digits=3):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{v:.{digits}f}"


def summary_table(summary):
    lines = ["| method | cases | restored min / p10 / median | body median | SSIM min / p10 / median "
             "| PSNR median (dB) | lines min / p10 / median | time median |",
             "|---|---:|---|---:|---|---:|---|---:|"]
    for s in summary:
        def three(m):
            return " / ".join(fmt(s.get(f"{m}_{k}")) for k in ("min", "p10", "median"))
        name = f"**{s['method']}**" if s["method"] == "auto" else s["method"]
        lines.append(f"| {name} | {s['cases']} | {three('restored')} | {fmt(s.get('body_median'))} "
                     f"| {three('ssim')} | {fmt(s.get('psnr_median'), 1)} | {three('lines')} "
                     f"| {s['time_median_s'] * 1e3:.0f} ms |")
    return "\n".join(lines)


def style_table(recs, metric):
    methods = []
    for r in recs:
        if "restored" in r and r["method"] not in methods:
            methods.append(r["method"])
    styles = []
    for r in recs:
        if "style" in r and r["style"] not in styles:
            styles.append(r["style"])
    lines = ["| style | " + " | ".join(methods) + " |", "|---|" + "---:|" * len(methods)]
    for st in styles:
        row = []
        vals = {}
        for m in methods:
            v = [r[metric] for r in recs if r.get("style") == st and r["method"] == m and np.isfinite(r[metric])]
            vals[m] = float(np.median(v)) if v else float("nan")
        best = max((v for v in vals.values() if np.isfinite(v)), default=None)
        for m in methods:
            cell = fmt(vals[m])
            row.append(f"**{cell}**" if best is not None and vals[m] == best else cell)
        lines.append(f"| {st} | " + " | ".join(row) + " |")
    return "\n".join(lines)


BASELINES = ("inpaint-biharmonic", "opencv-telea", "opencv-ns", "opencv-fsr", "opencv-shiftmap")


def targets_table(recs, summary, speed):
    """The issue's targets for the default fill, each with its measured figure in this run."""
    def med(method, metric, style=None):
        v = [r[metric] for r in recs if r["method"] == method and "restored" in r
             and (style is None or r["style"] == style) and np.isfinite(r[metric])]
        return float(np.median(v)) if v else float("nan")

    by = {s["method"]: s for s in summary}
    rows = ["| target | measured | met |", "|---|---|---|"]

    def row(what, value, ok):
        rows.append(f"| {what} | {value} | {'yes' if ok else '**no**'} |")

    body = med("auto", "body", "flat")
    row("flat-colour art: body share (median) ≥ 0.80", fmt(body), body >= 0.8)
    lines_flat, lines_all = med("auto", "lines", "flat"), by.get("auto", {}).get("lines_median", float("nan"))
    row("line recall (median) ≥ 0.8: flat art / all cases", f"{fmt(lines_flat)} / {fmt(lines_all)}",
        lines_flat >= 0.8 and lines_all >= 0.8)
    for metric, label in (("ssim", "median SSIM"), ("restored", "median restored share")):
        ours = by.get("auto", {}).get(f"{metric}_median", float("nan"))
        others = {b: by[b][f"{metric}_median"] for b in BASELINES if b in by}
        best = max(others, key=others.get) if others else None
        row(f"ahead of every baseline on {label}", f"auto {fmt(ours)}; best baseline "
            f"{best} {fmt(others.get(best))}", best is not None and ours > others[best])
    sp = [r for r in speed if r["case"] == "fill-speed-auto"]
    if sp:
        row("speed ≤ 1× inpaint_biharmonic (20k-pixel hole, 512²)",
            f"{sp[0]['ours_s'] * 1e3:.0f} ms vs {sp[0]['baseline_s'] * 1e3:.0f} ms "
            f"({sp[0]['ours_s'] / sp[0]['baseline_s']:.2f}× its time)", sp[0]["ours_s"] <= sp[0]["baseline_s"])
    return "\n".join(rows)


def write(out_dir, recs, summary, speed, shots, notes):
    """benchmarks/fill/README.md and its pictures."""
    from pathlib import Path
    import posecore
    from . import fill as fb
    from .fill_art import read_art
    pics = []
    for name in PICTURED:
        if name in shots:
            fname = "case-" + name.replace("/", "-").replace("+", "-") + ".png"
            cols = case_picture(out_dir / fname, shots[name])
            pics.append((name, fname, cols))
    fills = ["auto", "diffusion", "exemplar", "opencv-telea", "opencv-fsr"]
    fills = [f for f in fills if f in posecore.plugins.registry().names("hole_fillers")]
    samples = Path(posecore.__file__).parent / "samples"
    man = posecore.read_document(samples / "man_01.png")
    man_spec = posecore.load_spec(samples / "man_01.pose.json")
    man_cols = real_picture(out_dir / "man_01.png", man.canvas_pixels(man.top_visible_layer()),
                            man_spec, fills)
    thug = read_art("thug.png").astype(np.float32)
    thug_cols = real_picture(out_dir / "thug.png", thug, thug_spec(), fills,
                             crop=(slice(40, 310), slice(0, 200)))
    # after: the default fill alone, framed as the committed before/ pictures (made by main
    # at BEFORE_COMMIT with this same function)
    (out_dir / "after").mkdir(exist_ok=True)
    real_picture(out_dir / "after" / "man_01.png", man.canvas_pixels(man.top_visible_layer()),
                 man_spec, ["auto"])
    real_picture(out_dir / "after" / "thug.png", thug, thug_spec(), ["auto"],
                 crop=(slice(40, 310), slice(0, 200)))
    speed_rows = ["| filler | ours | inpaint_biharmonic | ratio (biharmonic / ours) | target |",
                  "|---|---:|---:|---:|---|"]
    for r in speed:
        speed_rows.append(f"| {r['case'].removeprefix('fill-speed-')} | {r['ours_s'] * 1e3:.0f} ms "
                          f"| {r['baseline_s'] * 1e3:.0f} ms | {r['ratio']:.2f}× | {r.get('target', '')} |")
    text = [
        "# Fill against ground truth",
        "",
        "Generated by `python -m posecore_bench --only fill` (module `benchmarks/posecore_bench/fill.py`;",
        "raw records in `results.json`). Do not edit by hand.",
        "",
        f"The family of test figures is tuned on seed {fb.TUNE_SEED} (seed 3 was looked at too) and reported here on seed "
        f"{fb.REPORT_SEED}: {len({r['case'] for r in recs})} cases (6 styles × 4 poses; see "
        "`fill_art.py`). Each case: a figure drawn with an arm in front of its torso's upper-right "
        "corner and the same figure without the arm (the truth); a lasso around the arm, the "
        "engine's own `build_rig` / `pose_part` / `compose` give the vacated area, and every method "
        "fills the same hole without reading the arm's footprint. Metrics on the vacated pixels the "
        "posed arm leaves visible: **restored** = share within 24/255 on every premultiplied RGBA "
        "channel, **body** = the same on the truth's opaque pixels, **SSIM** (mean of "
        "`skimage.metrics.structural_similarity`'s map there), **PSNR**, **lines** = recall of the "
        "truth's Canny edges (σ 1.5) within 2 px.",
        "",
        "## Targets (issue 12), this run",
        "",
        targets_table(recs, summary, speed),
        "",
        "## Summary (min / p10 / median over the cases)",
        "",
        summary_table(summary),
        "",
        "`auto` is the default (exactly the `illustration` filler). `inpaint-biharmonic` is scikit-image's, "
        "`opencv-*` come from the plugin in `plugins/opencv` (Telea, Navier–Stokes, xphoto FSR fast, "
        "ShiftMap), all given the hole's bounding box plus a context margin.",
        "",
        "## Median SSIM per style",
        "",
        style_table(recs, "ssim"),
        "",
        "## Median restored share per style",
        "",
        style_table(recs, "restored"),
        "",
        "## Median body share per style",
        "",
        style_table(recs, "body"),
        "",
        "## Median line recall per style",
        "",
        style_table(recs, "lines"),
        "",
        "## Speed: 20k-pixel hole in a 512² layer (interleaved medians, same run)",
        "",
        "\n".join(speed_rows),
        "",
        "## Pictures",
        "",
    ]
    for name, fname, cols in pics:
        text += [f"**{name}** — " + " · ".join(cols), "", f"![{name}]({fname})", ""]
    text += ["**man_01** (`posecore/samples`, the left arm raised with the sample's pose) — "
             + " · ".join(man_cols), "", "![man_01](man_01.png)", "",
             "**Painted portrait** (Wesnoth's thug, GPL-2+, crop in `art/`, see `art/SOURCES.txt`; "
             "the arm on the hip swung out) — " + " · ".join(thug_cols), "", "![thug](thug.png)", ""]
    if (out_dir / "before").is_dir():
        text += ["## Before / after this round (issue 12)", "",
                 f"Before: main at {BEFORE_COMMIT} (`before/`, committed); after: this run "
                 "(`after/`). Each: before posing · vacated · `auto`. The thug's lasso was widened "
                 "in between to take in the whole hand (before, a finger and the bracer's edge lay "
                 "outside it and were read as body).", ""]
        for name, what in (("man_01", "man_01"), ("thug", "painted portrait")):
            text += [f"**{what}** — before:", "", f"![{name} before](before/{name}.png)", "",
                     "after:", "", f"![{name} after](after/{name}.png)", ""]
    if notes:
        text += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    (out_dir / "README.md").write_text("\n".join(text))
