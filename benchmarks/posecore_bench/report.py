"""The README sections of the pose, pose-family, fill and run-time records (see :mod:`.tables`).

Each function takes one run's records (without the meta record unless named) and returns
markdown; a kind missing from the run gives a one-line "not in this run" instead of figures.
"""
from __future__ import annotations

import numpy as np

#: the records' fields that are plumbing, not figures
PLUMBING = {"case", "baseline", "ours_s", "baseline_s", "ratio", "kind", "seed", "quick"}


def of_kind(records: list[dict], kind: str) -> list[dict]:
    return [r for r in records if r.get("kind") == kind]


def missing(what: str, section: str) -> str:
    return f"No {what} records in this run (`posecore bench --only {section}`)."


def default_config() -> str:
    from posecore.spec import DEFAULTS
    return f"{DEFAULTS['cage_generator']}/{DEFAULTS['joint_rule']}"


# --------------------------------------------------------------------------- pose

def pose_table(records: list[dict]) -> str:
    """benchmarks/pose/README.md's ``pose`` table: every case and configuration."""
    from .pose import table
    rows = of_kind(records, "pose")
    return table(rows) if rows else missing("pose", "pose")


def pose_family(records: list[dict]) -> str:
    """benchmarks/pose/README.md's ``pose-family`` section: the summary and every case."""
    from .pose_family import case_table, markdown
    rows, cases = of_kind(records, "pose-family"), of_kind(records, "pose-family-case")
    if not rows:
        return missing("pose-family", "pose-family")
    seed = rows[0].get("seed", "?")
    quick = " (quick)" if rows[0].get("quick") else ""
    head = f"Seed {seed}{quick}: {rows[0]['cases']} cases per configuration."
    parts = [head, markdown([{k: v for k, v in r.items() if k not in PLUMBING} for r in rows])]
    if cases:
        parts += ["Per case (IoU; tear / seam px of the default):", case_table(cases)]
    return "\n\n".join(parts)


def pose_summary(records: list[dict]) -> str:
    """README.md's pose section: limb IoU per case, the default beside the paper's and ARAP."""
    rows = of_kind(records, "pose")
    if not rows:
        return missing("pose", "pose")
    default = default_config()
    configs = list(dict.fromkeys(r["config"] for r in rows))
    by = {(r["case"], r["config"]): r for r in rows}
    cases = list(dict.fromkeys(r["case"] for r in rows))
    mine = [by[(c, default)] for c in cases if (c, default) in by]
    wins = sum(all(by[(c, default)]["iou"] >= by[(c, o)]["iou"] for o in configs if (c, o) in by)
               for c in cases if (c, default) in by)
    others = ", ".join(f"`{c}`" for c in configs if c != default)
    head = (f"The default, `{default}`, has the highest (or equal) limb IoU on {wins} of {len(mine)} cases "
            f"against {others}; its worst tear: {max(r['tear_px'] for r in mine)} px, its worst band length "
            f"change: {max(r['band_length_pct'] for r in mine):.1f} %.")
    lines = ["| case | " + " | ".join(f"**`{c}`**" if c == default else f"`{c}`" for c in configs) + " |",
             "|---|" + "---:|" * len(configs)]
    for case in cases:
        cells = []
        for c in configs:
            r = by.get((case, c))
            cell = "" if r is None else f"{r['iou']:.3f}" + (f" ({r['tear_px']} tear px)" if r["tear_px"] else "")
            cells.append(f"**{cell}**" if c == default and cell else cell)
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    return head + "\n\n" + "\n".join(lines)


# --------------------------------------------------------------------------- fill

def fill_summary(records: list[dict]) -> str:
    """README.md's fill section: median (p10) per method over the report seed's cases."""
    rows = of_kind(records, "fill-summary")
    if not rows:
        return missing("fill", "fill")
    cases = of_kind(records, "fill")
    about = next(iter(of_kind(records, "fill-about")), {"seed": cases[0].get("seed")} if cases else {})
    cases = {r["case"] for r in cases}
    head = (f"Tuned on seed {about.get('tune_seed', '?')} (and {about.get('extra_tune_seed', '?')}), reported on "
            f"seed {about.get('seed', '?')}{' (quick)' if about.get('quick') else ''}, {len(cases)} cases, "
            "median (p10) per method; `auto` is the default (`illustration`):")

    def cell(r, m, p10=True):
        v, lo = r.get(f"{m}_median"), r.get(f"{m}_p10")
        if v is None:
            return "–"
        return f"{v:.3f}" + (f" ({lo:.3f})" if p10 and lo is not None else "")
    lines = ["| method | restored ≤ 24/255 | body pixels | SSIM | PSNR (dB) | line recall |",
             "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        name = f"**{r['method']}**" if r["method"] == "auto" else r["method"]
        psnr = r.get("psnr_median")
        lines.append(f"| {name} | {cell(r, 'restored')} | {cell(r, 'body', False)} | {cell(r, 'ssim')} "
                     f"| {'–' if psnr is None else f'{psnr:.1f}'} | {cell(r, 'lines', False)} |")
    return head + "\n\n" + "\n".join(lines)


# --------------------------------------------------------------------------- run

def minutes(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 600 else f"{seconds / 60:.0f} min"


def run_kind(meta: dict) -> str:
    """``quick``, ``full`` or ``partial (--only ...)``: what the run covered."""
    partial = f"partial (`--only {' '.join(meta['only'])}`)" if meta.get("only") else ""
    if meta.get("quick"):
        return f"quick {partial}".strip()
    return partial or "full"


def run_time(meta: dict | None) -> str:
    """How long the run took, per section (benchmarks/README.md)."""
    if not meta or not meta.get("sections"):
        return "The records do not say how long the run took."
    lines = [f"This {run_kind(meta)} run (`{meta.get('command', 'posecore bench')}`, {meta.get('date', '?')}, "
             f"load average {meta.get('load', '?')} at the start) took {minutes(meta['total_s'])}:", "",
             "| section | records | time |", "|---|---:|---:|"]
    lines += [f"| {s['name']} | {s['records']} | {minutes(s['seconds'])} |" for s in meta["sections"]]
    return "\n".join(lines)


def run_length(meta: dict | None) -> str:
    """README.md, inline: how long this run took."""
    if not meta or meta.get("total_s") is None:
        return "an unrecorded time"
    return f"{minutes(meta['total_s'])} ({run_kind(meta)} run, {meta.get('date', '?')})"


def mesh_size(records: list[dict]) -> str:
    """README.md, inline: the mesh sizes of the weights cases (triangles, or vertices in older records)."""
    rows = [r for r in records if r["case"].startswith("weights-") and not r["case"].startswith("weights-mesh-")
            and not r.get("kind")]
    for key, what in (("mesh_triangles", "triangles"), ("mesh_vertices", "mesh vertices")):
        values = [r[key] for r in rows if r.get(key) is not None]
        if values:
            lo, hi = int(np.min(values)), int(np.max(values))
            return f"{lo:,} {what}" if lo == hi else f"{lo:,}–{hi:,} {what}"
    return "(no weights records in this run)"
