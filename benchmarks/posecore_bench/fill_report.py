"""The fill benchmark's pictures (benchmarks/fill/, written by a full run) and its README
(written by ``python -m posecore_bench.tables`` from the run's records)."""
from __future__ import annotations

from pathlib import Path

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
             "| PSNR median (dB) | lines min / p10 / median | drawn lines min / p10 / median | time median |",
             "|---|---:|---|---:|---|---:|---|---|---:|"]
    for s in summary:
        def three(m):
            return " / ".join(fmt(s.get(f"{m}_{k}")) for k in ("min", "p10", "median"))
        name = f"**{s['method']}**" if s["method"] == "auto" else s["method"]
        lines.append(f"| {name} | {s['cases']} | {three('restored')} | {fmt(s.get('body_median'))} "
                     f"| {three('ssim')} | {fmt(s.get('psnr_median'), 1)} | {three('lines')} "
                     f"| {three('lines_drawn')} | {s['time_median_s'] * 1e3:.0f} ms |")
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
            v = [r[metric] for r in recs if r.get("style") == st and r["method"] == m and np.isfinite(r.get(metric, np.nan))]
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
             and (style is None or r["style"] == style) and np.isfinite(r.get(metric, np.nan))]
        return float(np.median(v)) if v else float("nan")

    by = {s["method"]: s for s in summary}
    rows = ["| target | measured | met |", "|---|---|---|"]

    def row(what, value, ok):
        rows.append(f"| {what} | {value} | {'yes' if ok else '**no**'} |")

    body = med("auto", "body", "flat")
    row("flat-colour art: body share (median) ≥ 0.80", fmt(body), body >= 0.8)
    lines_flat, lines_all = med("auto", "lines", "flat"), by.get("auto", {}).get("lines_median", float("nan"))
    row("line recall (median, Canny) ≥ 0.8: flat art / all cases", f"{fmt(lines_flat)} / {fmt(lines_all)}",
        lines_flat >= 0.8 and lines_all >= 0.8)
    drawn_all = by.get("auto", {}).get("lines_drawn_median", float("nan"))
    row("drawn-line recall (median over the cases with drawn lines: all but painted) ≥ 0.8",
        f"{fmt(med('auto', 'lines_drawn', 'flat'))} flat / {fmt(drawn_all)} all", drawn_all >= 0.8)
    for metric, label in (("ssim", "median SSIM"), ("restored", "median restored share")):
        ours = by.get("auto", {}).get(f"{metric}_median", float("nan"))
        others = {b: by[b][f"{metric}_median"] for b in BASELINES if b in by}
        best = max(others, key=others.get) if others else None
        row(f"ahead of every baseline on {label}", f"auto {fmt(ours)}; best baseline "
            f"{best} {fmt(others.get(best))}", best is not None and ours > others[best])
    sp = [r for r in speed if r["case"] == "fill-speed-auto"]
    if sp:
        row(f"speed ≤ 1× inpaint_biharmonic ({sp[0].get('hole_pixels', '?')}-pixel hole, "
            f"{sp[0].get('layer', '?')} layer)",
            f"{sp[0]['ours_s'] * 1e3:.0f} ms vs {sp[0]['baseline_s'] * 1e3:.0f} ms "
            f"({sp[0]['ours_s'] / sp[0]['baseline_s']:.2f}× its time)", sp[0]["ours_s"] <= sp[0]["baseline_s"])
    return "\n".join(rows)


def write_pictures(out_dir, shots) -> list[dict]:
    """The pictures of benchmarks/fill/ (a full run), as records (``kind: "fill-picture"``):
    ``file`` (in ``out_dir``), ``columns`` and a ``caption``; the README lists them."""
    import posecore
    from .fill_art import read_art
    out = []

    def rec(name, fname, cols, caption):
        out.append({"case": f"fill-picture-{fname.removesuffix('.png')}", "baseline": "", "ours_s": None,
                    "baseline_s": None, "ratio": None, "kind": "fill-picture", "name": name, "file": fname,
                    "columns": cols, "caption": caption})
    for name in PICTURED:
        if name in shots:
            fname = "case-" + name.replace("/", "-").replace("+", "-") + ".png"
            rec(name, fname, case_picture(out_dir / fname, shots[name]), f"**{name}**")
    fills = ["auto", "diffusion", "exemplar", "opencv-telea", "opencv-fsr"]
    fills = [f for f in fills if f in posecore.plugins.registry().names("hole_fillers")]
    samples = Path(posecore.__file__).parent / "samples"
    man = posecore.read_document(samples / "man_01.png")
    man_spec = posecore.load_spec(samples / "man_01.pose.json")
    rec("man_01", "man_01.png", real_picture(out_dir / "man_01.png", man.canvas_pixels(man.top_visible_layer()),
                                             man_spec, fills),
        "**man_01** (`posecore/samples`, the left arm raised with the sample's pose)")
    thug = read_art("thug.png").astype(np.float32)
    rec("thug", "thug.png", real_picture(out_dir / "thug.png", thug, thug_spec(), fills,
                                         crop=(slice(40, 310), slice(0, 200))),
        "**Painted portrait** (Wesnoth's thug, GPL-2+, crop in `art/`, see `art/SOURCES.txt`; "
        "the arm on the hip swung out)")
    # after: the default fill alone, framed as the committed before/ pictures (made by main
    # at BEFORE_COMMIT with this same function)
    (out_dir / "after").mkdir(exist_ok=True)
    real_picture(out_dir / "after" / "man_01.png", man.canvas_pixels(man.top_visible_layer()),
                 man_spec, ["auto"])
    real_picture(out_dir / "after" / "thug.png", thug, thug_spec(), ["auto"],
                 crop=(slice(40, 310), slice(0, 200)))
    return out


def readme(records: list[dict], source: str) -> str:
    """benchmarks/fill/README.md from one run's records (``python -m posecore_bench.tables``)."""
    recs = [r for r in records if r.get("kind") == "fill"]
    summary = [r for r in records if r.get("kind") == "fill-summary"]
    speed = [r for r in records if not r.get("kind") and r["case"].startswith("fill-speed-")]
    pics = [r for r in records if r.get("kind") == "fill-picture"]
    about = next((r for r in records if r.get("kind") == "fill-about"), {"seed": recs[0].get("seed")} if recs else {})
    if not recs:
        return ("# Fill against ground truth\n\nNo fill records in this run (`posecore bench --only fill`); "
                f"generated by `python -m posecore_bench.tables {source}`.\n")
    speed_rows = ["| filler | ours | inpaint_biharmonic | ratio (biharmonic / ours) | target |",
                  "|---|---:|---:|---:|---|"]
    for r in speed:
        speed_rows.append(f"| {r['case'].removeprefix('fill-speed-')} | {r['ours_s'] * 1e3:.0f} ms "
                          f"| {r['baseline_s'] * 1e3:.0f} ms | {r['ratio']:.2f}× | {r.get('target', '')} |")
    styles = list(dict.fromkeys(r["style"] for r in recs))
    poses = list(dict.fromkeys(r["pose"] for r in recs))
    layer = speed[0].get("layer", "?") if speed else "?"
    holes = speed[0].get("hole_pixels", "?") if speed else "?"
    text = [
        "# Fill against ground truth",
        "",
        f"Generated by `python -m posecore_bench.tables {source}` from the `fill` section of one "
        "`posecore bench` run (module `benchmarks/posecore_bench/fill.py`, pictures written by that run). "
        "Do not edit by hand.",
        "",
        f"The family of test figures is tuned on seed {about.get('tune_seed', '?')} (seed "
        f"{about.get('extra_tune_seed', '?')} was looked at too) and reported here on seed "
        f"{about.get('seed', '?')}: {len({r['case'] for r in recs})} cases ({len(styles)} styles × "
        f"{len(poses)} poses; see `fill_art.py`). Each case: a figure drawn with an arm in front of its torso's "
        "upper-right corner and the same figure without the arm (the truth); a lasso around the arm, the "
        "engine's own `build_rig` / `pose_part` / `compose` give the vacated area, and every method "
        "fills the same hole without reading the arm's footprint. Metrics on the vacated pixels the "
        "posed arm leaves visible: **restored** = share within 24/255 on every premultiplied RGBA "
        "channel, **body** = the same on the truth's opaque pixels, **SSIM** (mean of "
        "`skimage.metrics.structural_similarity`'s map there), **PSNR**, **lines** = recall of the "
        "truth's Canny edges (σ 1.5) within 2 px; **drawn lines** = the same recall counted only on "
        "the truth's Canny edges within 2 px of a line or region boundary `fill_art.py` drew "
        "(outlines, silhouettes, cel shadow edges, the wallpaper's pattern edges), leaving out the "
        "edges Canny finds in texture grain and brush streaks; the painted cases have no drawn "
        "lines (their truth is a real painting), so that median is over the other 20 cases. Both "
        "are reported; the issue's target is stated on the Canny one.",
        "",
        "## Targets (issue 12), this run",
        "",
        targets_table(recs, summary, speed),
        "",
        "## Summary (min / p10 / median over the cases)",
        "",
        summary_table(summary),
        "",
        "`auto` is the default (the `illustration` filler). `inpaint-biharmonic` is scikit-image's, "
        "`opencv-*` come from the plugin in `plugins/opencv` (Telea, Navier–Stokes, xphoto FSR fast, "
        "ShiftMap), all given the hole's bounding box plus a context margin.",
        "",
    ]
    for metric, label in (("ssim", "SSIM"), ("restored", "restored share"), ("body", "body share"),
                          ("lines", "line recall (Canny)"), ("lines_drawn", "drawn-line recall")):
        text += [f"## Median {label} per style", "", style_table(recs, metric), ""]
    text += [f"## Speed: {holes}-pixel hole in a {layer} layer (interleaved medians, same run)", "",
             "\n".join(speed_rows), "", "## Pictures", ""]
    for p in pics:
        text += [f"{p['caption']} — " + " · ".join(p["columns"]), "", f"![{p['name']}]({p['file']})", ""]
    if not pics:
        text += ["None in this run (a quick run draws no pictures).", ""]
    if pics:
        text += ["## Before / after this round (issue 12)", "",
                 f"Before: main at {BEFORE_COMMIT} (`before/`, committed); after: this run "
                 "(`after/`). Each: before posing · vacated · `auto`. The thug's lasso was widened "
                 "in between to take in the whole hand (before, a finger and the bracer's edge lay "
                 "outside it and were read as body).", ""]
        for name, what in (("man_01", "man_01"), ("thug", "painted portrait")):
            text += [f"**{what}** — before:", "", f"![{name} before](before/{name}.png)", "",
                     "after:", "", f"![{name} after](after/{name}.png)", ""]
    if about.get("notes"):
        text += ["## Notes", ""] + [f"- {n}" for n in about["notes"]] + [""]
    return "\n".join(text)
