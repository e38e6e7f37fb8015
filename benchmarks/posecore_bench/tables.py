"""Every benchmark figure of README.md and benchmarks/RESULTS.md, from one run's records.

    posecore bench --json benchmarks/results.json        # one run (add --quick for seconds)
    python -m posecore_bench.tables benchmarks/results.json

writes ``benchmarks/RESULTS.md`` (every row: medians with the min-max of the interleaved
runs, each solver's accuracy, targets) and replaces the part of ``README.md`` between
``<!-- bench:begin -->`` and ``<!-- bench:end -->`` (per case the ratio against the
strongest baseline first, then the others).  Nothing is typed in by hand: a figure that is
not in the records is not in the tables.  ``--check`` exits 1 when a file would change.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"
#: extra fields shown in the notes column of RESULTS.md
NOTE_KEYS = ("max_abs_diff", "exponent", "peak_mb", "mesh_vertices", "baseline_mesh_vertices", "grid_unknowns",
             "reference_triangles", "output_pixels", "hole_pixels", "load")


def seconds(s) -> str:
    if s is None:
        return "-"
    return f"{s * 1e3:.3g} ms" if s < 1 else f"{s:.3g} s"


def spread(r: dict, who: str) -> str:
    """``median (min-max, n runs)`` of ``ours`` or ``baseline``."""
    med = r.get(f"{who}_s")
    if med is None:
        return "-"
    lo, hi, n = r.get(f"{who}_min_s"), r.get(f"{who}_max_s"), r.get(f"{who}_runs")
    if lo is None or n is None:
        return seconds(med)
    if n == 1:
        return f"{seconds(med)} (1 run)"
    return f"{seconds(med)} ({seconds(lo)}–{seconds(hi)}, {n} runs)"


def ratio_range(r: dict) -> tuple[float, float] | None:
    """The ratio's range over the runs: slowest baseline run / fastest of ours and back."""
    keys = ("baseline_min_s", "baseline_max_s", "ours_min_s", "ours_max_s")
    if any(r.get(k) is None for k in keys) or not r["ours_min_s"] or not r["ours_max_s"]:
        return None
    return r["baseline_min_s"] / r["ours_max_s"], r["baseline_max_s"] / r["ours_min_s"]


def ratio(r: dict, with_range: bool = True) -> str:
    if r.get("ratio") is None:
        return "-"
    text = f"{r['ratio']:.3g}×"
    rng = ratio_range(r) if with_range else None
    if rng and (rng[1] - rng[0]) > 1e-3 * r["ratio"]:
        text += f" ({rng[0]:.3g}–{rng[1]:.3g})"
    return text


def accuracy(r: dict, who: str) -> str:
    v = r.get(f"{who}_max_dw")
    return "" if v is None else f"{v:.2g}"


def met(r: dict) -> str:
    return {True: "yes", False: "**no**", None: ""}[r.get("met")]


def notes(r: dict) -> str:
    extra = [f"{k}={r[k]:.3g}" if isinstance(r[k], float) else f"{k}={r[k]}"
             for k in NOTE_KEYS if r.get(k) is not None]
    if r.get("note"):
        extra.append(str(r["note"]))
    return esc("; ".join(extra))


def esc(text) -> str:
    """A markdown table cell: ``|`` escaped."""
    return str(text).replace("|", "\\|")


def speed_table(records: list[dict]) -> str:
    lines = ["| case | baseline | ours: median (min–max) | baseline: median (min–max) | ratio (range) "
             "| ours max\\|Δw\\| | baseline max\\|Δw\\| | target | met | notes |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        lines.append(f"| {r['case']} | {r['baseline']} | {spread(r, 'ours')} | {spread(r, 'baseline')} "
                     f"| {ratio(r)} | {accuracy(r, 'ours')} | {accuracy(r, 'baseline')} "
                     f"| {esc(r.get('target', ''))} | {met(r)} | {notes(r)} |")
    return "\n".join(lines)


def kind_table(records: list[dict]) -> str:
    """Records of one ``kind`` as a markdown table of their own fields."""
    skip = {"baseline", "ours_s", "baseline_s", "ratio", "kind"}
    keys: list[str] = []
    for r in records:
        keys += [k for k in r if k not in skip and k not in keys and not k.endswith(("_min_s", "_max_s", "_runs"))]
    fmt = lambda v: f"{v:.3g}" if isinstance(v, float) else ("" if v is None else str(v))  # noqa: E731
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r.get(k)) for k in keys) + " |" for r in records]
    return "\n".join(lines)


def by_case(records: list[dict]) -> dict[str, list[dict]]:
    """Timed rows grouped by case, in run order; within a case the strongest baseline first
    (the lowest ratio: the peer that comes closest to ours)."""
    cases: dict[str, list[dict]] = {}
    for r in records:
        if r.get("ratio") is not None:
            cases.setdefault(r["case"], []).append(r)
    return {c: sorted(rows, key=lambda r: r["ratio"]) for c, rows in cases.items()}


def readme_table(records: list[dict]) -> str:
    """Per case: the ratio against the strongest baseline, then every other baseline."""
    lines = ["| case | strongest baseline | ours | baseline | ratio (range) | other baselines (ratio) "
             "| max\\|Δw\\| ours / strongest | target |",
             "|---|---|---:|---:|---:|---|---|---|"]
    for case, rows in by_case(records).items():
        best, rest = rows[0], rows[1:]
        others = ", ".join(f"{r['baseline']} {ratio(r, False)}" for r in rest)
        acc = f"{accuracy(best, 'ours')} / {accuracy(best, 'baseline')}" if best.get("ours_max_dw") is not None else ""
        targets = "; ".join(f"{r['baseline']}: {r['target']} ({'met' if r.get('met') else 'NOT met'})"
                            for r in rows if r.get("target"))
        lines.append(f"| {case} | {best['baseline']} | {seconds(best['ours_s'])} | {seconds(best['baseline_s'])} "
                     f"| **{ratio(best)}** | {others} | {acc} | {esc(targets)} |")
    fits = [r for r in records if r.get("ratio") is None and not r.get("kind") and r.get("met") is not None]
    for r in fits:
        value = r.get("exponent", r.get("peak_mb"))
        value = "" if value is None else f"{value:.3g}"
        target = esc(f"{r['target']} ({'met' if r['met'] else 'NOT met'})")
        lines.append(f"| {r['case']} | {r['baseline']} | | | {value} | | | {target} |")
    return "\n".join(lines)


def header(meta: dict | None, source: str) -> str:
    if not meta:
        return f"Records: `{source}` (no run metadata in the file)."
    run = "A quick run, small inputs, not the targets' sizes" if meta.get("quick") else "A full run"
    return (f"{run}: `{meta.get('command', 'posecore bench')}`, {meta.get('date', '?')}, load average "
            f"{meta.get('load', '?')} at the start; records: `{source}`.\n\nMachine: {meta.get('machine', '?')}.")


def split(records: list[dict]) -> tuple[dict | None, list[dict]]:
    meta = next((r for r in records if r.get("kind") == "meta"), None)
    return meta, [r for r in records if r.get("kind") != "meta"]


def results_md(records: list[dict], source: str) -> str:
    meta, rows = split(records)
    parts = ["# Latest `posecore bench` results", "",
             "Generated by `python -m posecore_bench.tables` from one run; do not edit by hand.", "",
             header(meta, source), "",
             "Timings are medians of interleaved runs (ours, baseline, ours, ...) in one process, with the "
             "min–max of the runs; the ratio's range is slowest/fastest run of one side over the other's. "
             "max|Δw|: the largest difference of a solver's weights from a fine reference (an independent FEM "
             "solve on a finer mesh: `reference_triangles` in the notes, ~16× ours in a full run, ~2× in a quick "
             "one) at the pixel centres inside the cage.", "",
             speed_table([r for r in rows if not r.get("kind")])]
    for kind in sorted({r["kind"] for r in rows if r.get("kind")}):
        parts += ["", f"## {kind} records", "", kind_table([r for r in rows if r.get("kind") == kind])]
    return "\n".join(parts) + "\n"


def readme_section(records: list[dict], source: str) -> str:
    meta, rows = split(records)
    return "\n".join([
        BEGIN,
        f"Generated by `python -m posecore_bench.tables {source}`. {header(meta, source).splitlines()[0]} "
        "Ratio = baseline time / ours, median of interleaved runs (range over the runs); per case the "
        "strongest baseline (the one closest to ours) comes first. All rows, spreads and notes: "
        "[benchmarks/RESULTS.md](benchmarks/RESULTS.md).", "",
        readme_table([r for r in rows if not r.get("kind")]),
        END])


def replace_section(text: str, section: str) -> str:
    if BEGIN not in text or END not in text:
        raise SystemExit(f"README.md has no {BEGIN} ... {END} section")
    a, b = text.index(BEGIN), text.index(END) + len(END)
    return text[:a] + section + text[b:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m posecore_bench.tables", description=__doc__.splitlines()[0])
    ap.add_argument("records", nargs="?", default="benchmarks/results.json")
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "RESULTS.md"))
    ap.add_argument("--readme", default=str(ROOT / "README.md"))
    ap.add_argument("--check", action="store_true", help="exit 1 if a file is not what the records give")
    args = ap.parse_args(argv)
    records = json.loads(Path(args.records).read_text())
    source = Path(args.records).resolve()
    source = str(source.relative_to(ROOT)) if source.is_relative_to(ROOT) else str(source)
    outputs = {Path(args.results): results_md(records, source),
               Path(args.readme): replace_section(Path(args.readme).read_text(), readme_section(records, source))}
    stale = [p for p, text in outputs.items() if not p.exists() or p.read_text() != text]
    if args.check:
        for p in stale:
            print(f"{p}: not generated from {source}", file=sys.stderr)
        return 1 if stale else 0
    for p, text in outputs.items():
        p.write_text(text)
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
