"""Every benchmark figure of the READMEs and benchmarks/RESULTS.md, from one run's records.

    posecore bench --json benchmarks/results.json        # one run (add --quick for seconds)
    python -m posecore_bench.tables benchmarks/results.json

writes ``benchmarks/RESULTS.md`` (every row: medians with the min-max of the interleaved
runs, each solver's accuracy, targets) and ``benchmarks/fill/README.md`` whole, and the
generated sections (``<!-- bench:NAME:begin -->`` ... ``<!-- bench:NAME:end -->``, see
:mod:`.figures`) of ``README.md``, ``benchmarks/README.md`` and ``benchmarks/pose/README.md``
(:data:`SECTIONS`).  Nothing is typed in by hand: a figure that is not in the records is
not in the tables.  ``--check`` writes nothing and exits 1 when a file is not what the
records give, or when one of those READMEs has a figure outside its generated sections.

    python -m posecore_bench.tables A.json --reproduce B.json [--needed]

writes nothing: it lists every figure these tables print from run ``A`` and whether run ``B``
reproduces it (inside ``A``'s printed range, or printed identically for a deterministic figure;
:mod:`.reproduce`), and exits 1 on a miss.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from . import figures, report
from .reproduce import EXPONENT, FACTORS, factors_section, figure_range, fmt, fmt_range, noisy

ROOT = Path(__file__).resolve().parents[2]
#: extra fields shown in the notes column of RESULTS.md
NOTE_KEYS = ("max_abs_diff", "exponent", "peak_mb", "mesh_vertices", "baseline_mesh_vertices", "grid_unknowns",
             "reference_triangles", "output_pixels", "hole_pixels", "load")


def seconds(s, rng: tuple[float, float] | None = None) -> str:
    """A time in ms or s, with the significant digits its range supports (3 without one)."""
    if s is None:
        return "-"
    return f"{fmt(s * 1e3, rng and (rng[0] * 1e3, rng[1] * 1e3))} ms" if s < 1 else f"{fmt(s, rng)} s"


def seconds_range(rng: tuple[float, float]) -> str:
    lo, hi = rng
    return f"{fmt_range((lo * 1e3, hi * 1e3))} ms" if hi < 1 else f"{fmt_range(rng)} s"


def spread(r: dict, who: str) -> str:
    """``median (range, n runs)`` of ``ours`` or ``baseline``: the range another run's median falls in
    (:func:`.reproduce.figure_range`: the runs' min-max widened by the run-to-run factor)."""
    med = r.get(f"{who}_s")
    if med is None:
        return "-"
    rng, n = figure_range(r, f"{who}_s"), r.get(f"{who}_runs")
    runs = f", {n} run{'s' if n > 1 else ''}" if n else ""
    return f"{seconds(med, rng)} ({seconds_range(rng)}{runs})"


def ratio_range(r: dict) -> tuple[float, float] | None:
    """The ratio's range: where another run's ratio falls (:func:`.reproduce.figure_range`: the
    back-to-back pairs' ratios' min-max, widened by the measured run-to-run factor)."""
    return figure_range(r, "ratio") if r.get("ratio") is not None else None


def ratio(r: dict, with_range: bool = True) -> str:
    if r.get("ratio") is None:
        return "-"
    rng = ratio_range(r)
    text = f"{fmt(r['ratio'], rng)}×"
    return text + f" ({fmt_range(rng)})" if with_range and rng else text


def measured(r: dict, key: str) -> str:
    """A measured figure other than a time (peak MB, an exponent) with its range."""
    rng = figure_range(r, key)
    return f"{fmt(r[key], rng)} ({fmt_range(rng)})" if rng else str(r[key])


def accuracy(r: dict, who: str) -> str:
    v = r.get(f"{who}_max_dw")
    return "" if v is None else f"{v:.2g}"


def met(r: dict) -> str:
    """yes / no, and "(borderline)" when the ratio's range holds the ``ratio >= X`` target's X."""
    text = {True: "yes", False: "**no**", None: ""}[r.get("met")]
    return text + " (borderline)" if text and borderline(r) else text


def borderline(r: dict) -> bool:
    """Whether another run may meet a ``ratio >= X`` target this one did not, or the other way."""
    m = re.search(r"(?:ratio\s*>=|≥)\s*([\d.]+)(?:\s*/\s*([\d.]+))?", str(r.get("target", "")))
    rng = ratio_range(r)
    if not m or not rng:
        return False
    x = float(m.group(1)) / (float(m.group(2)) if m.group(2) else 1.0)
    return rng[0] < x <= rng[1]


def notes(r: dict) -> str:
    extra = [f"{k}={measured(r, k)}" if noisy(k) else f"{k}={r[k]:.3g}" if isinstance(r[k], float) else f"{k}={r[k]}"
             for k in NOTE_KEYS if r.get(k) is not None]
    if r.get("note"):
        extra.append(str(r["note"]))
    return esc("; ".join(extra))


def esc(text) -> str:
    """A markdown table cell: ``|`` escaped."""
    return str(text).replace("|", "\\|")


def speed_table(records: list[dict]) -> str:
    lines = ["| case | baseline | ours: median (range) | baseline: median (range) | ratio (range) "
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
        keys += [k for k in r if k not in skip and k not in keys
                 and not k.endswith(("_min_s", "_max_s", "_runs", "_samples"))]

    def cell(r, k):
        v = r.get(k)
        if noisy(k) and isinstance(v, (int, float)) and not isinstance(v, bool):
            return measured(r, k)
        return f"{v:.3g}" if isinstance(v, float) else ("" if v is None else str(v))
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(cell(r, k) for k in keys) + " |" for r in records]
    return "\n".join(lines)


#: rows that are physical floors, not peers (one ``np.copyto`` of the output): never "strongest"
FLOORS = frozenset({"copyto"})


def by_case(records: list[dict]) -> dict[str, list[dict]]:
    """Timed rows grouped by case, in run order; within a case the strongest baseline first
    (the lowest ratio: the peer that comes closest to ours), the floors (:data:`FLOORS`) last."""
    cases: dict[str, list[dict]] = {}
    for r in records:
        if r.get("ratio") is not None:
            cases.setdefault(r["case"], []).append(r)
    return {c: sorted(rows, key=lambda r: (r["baseline"] in FLOORS, r["ratio"])) for c, rows in cases.items()}


def readme_table(records: list[dict]) -> str:
    """Per case: the ratio against the strongest baseline, then every other baseline."""
    lines = ["| case | strongest baseline | ours | baseline | ratio (range) | other baselines (ratio) "
             "| max\\|Δw\\| ours / strongest | target |",
             "|---|---|---:|---:|---:|---|---|---|"]
    for case, rows in by_case(records).items():
        best, rest = rows[0], rows[1:]
        others = ", ".join(f"{r['baseline']} {ratio(r, False)}" for r in rest)
        acc = f"{accuracy(best, 'ours')} / {accuracy(best, 'baseline')}" if best.get("ours_max_dw") is not None else ""
        targets = "; ".join(f"{r['baseline']}: {r['target']} ({'met' if r.get('met') else 'NOT met'}"
                            f"{', borderline' if borderline(r) else ''})" for r in rows if r.get("target"))
        lines.append(f"| {case} | {best['baseline']} | {seconds(best['ours_s'], figure_range(best, 'ours_s'))} "
                     f"| {seconds(best['baseline_s'], figure_range(best, 'baseline_s'))} "
                     f"| **{ratio(best)}** | {others} | {acc} | {esc(targets)} |")
    fits = [r for r in records if r.get("ratio") is None and not r.get("kind") and r.get("met") is not None]
    for r in fits:
        key = "exponent" if r.get("exponent") is not None else "peak_mb"
        value = "" if r.get(key) is None else measured(r, key)
        target = esc(f"{r['target']} ({'met' if r['met'] else 'NOT met'})")
        lines.append(f"| {r['case']} | {r['baseline']} | | | {value} | | | {target} |")
    return "\n".join(lines)


def header(meta: dict | None, source: str) -> str:
    if not meta:
        return f"Records: `{source}` (no run metadata in the file)."
    kind = report.run_kind(meta)
    run = "A quick run, small inputs, not the targets' sizes" if kind == "quick" else f"A {kind} run"
    return (f"{run}: `{meta.get('command', 'posecore bench')}`, {meta.get('date', '?')}, load average "
            f"{meta.get('load', '?')} at the start; records: `{source}`.\n\nMachine: {meta.get('machine', '?')}.")


def one_run(records: list[dict]) -> list[str]:
    """Why ``records`` are not what one ``posecore bench`` run writes (empty when they are): the meta
    record first, and each section's records, in run order, as many as the meta record counts."""
    meta, rows = split(records)
    if not meta or records[0] is not meta:
        return ["the first record is not the run's meta record"]
    if "sections" not in meta:
        return []  # written before runs counted their sections: nothing to compare
    counted = sum(s["records"] for s in meta["sections"])
    if counted != len(rows):
        return [f"{len(rows)} records, but the run's sections wrote {counted} (records added or removed by hand?)"]
    return []


def split(records: list[dict]) -> tuple[dict | None, list[dict]]:
    meta = next((r for r in records if r.get("kind") == "meta"), None)
    return meta, [r for r in records if r.get("kind") != "meta"]


def results_md(records: list[dict], source: str) -> str:
    meta, rows = split(records)
    parts = ["# Latest `posecore bench` results", "",
             "Generated by `python -m posecore_bench.tables` from one run; do not edit by hand.", "",
             header(meta, source), "",
             "Timings are medians of interleaved runs (ours, baseline, ours, ...) in one process. " + RANGES + " "
             "max|Δw|: the largest difference of a solver's weights from a fine reference (an independent FEM "
             "solve on a finer mesh: `reference_triangles` in the notes, ~16× ours in a full run, ~2× in a quick "
             "one) at the pixel centres inside the cage.", "",
             speed_table([r for r in rows if not r.get("kind")])]
    for kind in sorted({r["kind"] for r in rows if r.get("kind")}):
        mine = [r for r in rows if r.get("kind") == kind]
        if kind in ELSEWHERE:
            parts += ["", f"## {kind} records", "",
                      f"{len(mine)} records, shown in [{ELSEWHERE[kind]}]({ELSEWHERE[kind]})."]
        else:
            parts += ["", f"## {kind} records", "", kind_table(mine)]
    return "\n".join(parts) + "\n"


#: what a printed range is (README.md and RESULTS.md say it beside the tables)
RANGES = (f"Every range is where another run's figure falls on this machine (the check: `python -m "
          f"posecore_bench.tables --reproduce A.json B.json`, see benchmarks/README.md): a ratio's is the min–max "
          f"of the ratios of its back-to-back pairs (ours run i, baseline run i) widened ×{FACTORS['pairs']:g}, "
          f"a time's the min–max of its runs widened ×{FACTORS['runs']:g}; a figure without runs (`1 run`, "
          f"the fastest of n, a median over cases) ×{FACTORS['single-time']:g} (a ratio of two such "
          f"×{FACTORS['single-ratio']:g}), a peak memory ×{FACTORS['memory']:g}, a fitted exponent ±{EXPONENT:g}: the run-to-run movement measured "
          f"between two runs on this 2-core machine while shared with other jobs (load 2–6). Times move with "
          f"the machine's load (the load average at the start is in the header); ratios of back-to-back pairs "
          f"much less. Figures are printed to the digits their range supports.")


def speed_section(records: list[dict], source: str) -> str:
    meta, rows = split(records)
    return "\n".join([
        f"Generated by `python -m posecore_bench.tables {source}`. {header(meta, source).splitlines()[0]} "
        "Ratio = baseline time / ours, median of interleaved runs; per case the "
        "strongest baseline (the one closest to ours) comes first. All rows, spreads and notes: "
        "[benchmarks/RESULTS.md](benchmarks/RESULTS.md). " + RANGES, "",
        readme_table([r for r in rows if not r.get("kind")])])


#: kinds shown in full in another file: RESULTS.md points there
ELSEWHERE = {"fill": "fill/README.md", "fill-picture": "fill/README.md", "fill-about": "fill/README.md",
             "pose": "pose/README.md", "pose-family-case": "pose/README.md"}

#: the generated sections: file (relative to the checkout) -> section name -> body(records, meta, source)
SECTIONS = {
    "README.md": {
        "mesh": lambda rows, meta, source: report.mesh_size(rows),
        "run-length": lambda rows, meta, source: report.run_length(meta),
        "speed": lambda rows, meta, source: speed_section([meta, *rows] if meta else rows, source),
        "fill": lambda rows, meta, source: report.fill_summary(rows),
        "pose": lambda rows, meta, source: report.pose_summary(rows),
    },
    "benchmarks/README.md": {"run-time": lambda rows, meta, source: report.run_time(meta),
                             "reproduce": lambda rows, meta, source: factors_section()},
    "benchmarks/pose/README.md": {
        "pose-table": lambda rows, meta, source: report.pose_table(rows),
        "pose-family": lambda rows, meta, source: report.pose_family(rows),
    },
}
#: files written whole: file -> text(records, source)
WHOLE = {
    "benchmarks/RESULTS.md": lambda records, source: results_md(records, source),
    "benchmarks/fill/README.md": lambda records, source: fill_readme(records, source),
}


def fill_readme(records: list[dict], source: str) -> str:
    from .fill_report import readme
    return readme(records, source)


def render(root: Path, records: list[dict], source: str) -> dict[Path, str]:
    """Every file's new text (generated sections replaced, whole files written)."""
    meta, rows = split(records)
    out = {root / rel: fn(records, source) for rel, fn in WHOLE.items()}
    for rel, sections in SECTIONS.items():
        path = root / rel
        if not path.exists():
            raise SystemExit(f"{path}: missing (it holds the sections {', '.join(sections)})")
        text = path.read_text()
        for name, fn in sections.items():
            text = figures.replace(text, name, fn(rows, meta, source), where=str(path))
        extra = set(figures.names(text)) - set(sections)
        if extra:
            raise SystemExit(f"{path}: unknown generated section(s) {', '.join(sorted(extra))}")
        out[path] = text
    return out


def stray(root: Path, texts: dict[Path, str]) -> list[str]:
    """``file:line: figure`` of every figure outside a generated section (whole files aside)."""
    out = []
    for rel in SECTIONS:
        path = root / rel
        out += [f"{path}:{line}: {fig!r} outside a generated section"
                for line, fig in figures.stray_figures(texts[path])]
    return out


def reproduce_main(root: Path, a: list[dict], b: list[dict], needed: bool) -> int:
    """``--reproduce``: run B against run A's printed figures (see :mod:`.reproduce`)."""
    from .reproduce import check
    for why in one_run(a) + one_run(b):
        print(f"warning: {why}", file=sys.stderr)
    lines, misses = check(lambda recs: {str(p.relative_to(root)): t for p, t in render(root, recs, "A").items()},
                          a, b, needed)
    print("\n".join(lines))
    return 1 if misses else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m posecore_bench.tables", description=__doc__.splitlines()[0])
    ap.add_argument("records", nargs="?", default="benchmarks/results.json")
    ap.add_argument("--root", default=str(ROOT), help="the checkout whose files are written (default: this one)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a file is not what the records give or a README figure "
                         "lies outside the generated sections")
    ap.add_argument("--reproduce", metavar="B.json",
                    help="write nothing; list every figure the tables print from RECORDS (run A) and whether run "
                         "B reproduces it (inside A's printed range; deterministic figures identical); exit 1 on "
                         "a miss")
    ap.add_argument("--needed", action="store_true", help="with --reproduce: the widening every figure needs")
    args = ap.parse_args(argv)
    root = Path(args.root)
    records = json.loads(Path(args.records).read_text())
    if args.reproduce:
        return reproduce_main(root, records, json.loads(Path(args.reproduce).read_text()), args.needed)
    source = Path(args.records).resolve()
    source = str(source.relative_to(root.resolve())) if source.is_relative_to(root.resolve()) else str(source)
    outputs = render(root, records, source)
    spliced = [f"{source}: {why}" for why in one_run(records)]
    if args.check:
        problems = spliced + [f"{p}: not generated from {source}" for p, text in outputs.items()
                              if not p.exists() or p.read_text() != text]
        problems += stray(root, {p: p.read_text() for p in outputs if p.exists()})
        for line in problems:
            print(line, file=sys.stderr)
        return 1 if problems else 0
    for p, text in outputs.items():
        if not p.exists() or p.read_text() != text:
            tmp = p.with_name(p.name + ".tmp")
            tmp.write_text(text)
            tmp.replace(p)
            print(p)
    problems = spliced + stray(root, outputs)
    for line in problems:
        print(line, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
