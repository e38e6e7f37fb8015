"""Where another run's figures fall: the ranges the tables print, and the check of one run against another.

    python -m posecore_bench.tables --reproduce A.json B.json

lists every figure the tables print from run ``A`` (timings, ratios, memory, fits; quality
figures, counts) and whether run ``B`` reproduces it, and exits 1 on a miss:

* **measured figures** (:func:`noisy`: times, ratios, peak memory, fitted exponents) must fall
  inside ``A``'s range as the tables print it (:func:`figure_range`);
* **deterministic figures** (IoU, fill metrics, accuracies, counts, targets, ...) must print the
  same: ``A``'s tables are rendered a second time with ``B``'s deterministic fields and must
  come out identical, character for character;
* **run facts** (date, load average, how long each section took) are shown, not compared.

The ranges.  A row timed by :func:`.common.interleaved` records its runs in order
(``ours_samples``, ``baseline_samples``): run *i* of ours and run *i* of the baseline ran back
to back, so machine noise hits both alike; the ratio's range is the min-max of the per-pair
ratios ``baseline_i / ours_i``, and a time's range the min-max of its runs.  Both are widened
by :data:`FACTORS`, how far one run's figures were measured to move against another's beyond
their own repetitions.  A figure measured once (or recorded as the fastest of n runs, or a
median over cases without its runs) gets its own, wider factor, a fitted exponent
``value ± EXPONENT``.  The factors are data, measured with
``--reproduce ... --needed`` (the widening each figure would need) on the runs listed in
benchmarks/README.md ("Reproducing the figures").
"""
from __future__ import annotations

import difflib
import math
import re

#: How far one run's figures were measured to move against another's, beyond their own spread: the
#: largest widening a figure needed (``--reproduce ... --needed``, both ways) between two quick runs of
#: this 2-core machine shared with five other jobs, per kind of range (:func:`spread`).
MEASURED = {
    "runs": ("2026-12-22 05:57 and 06:00 UTC", "2.2 and 5.8"),
    "pairs": 1.49,        # a ratio from back-to-back pairs
    "runs-time": 5.44,    # a time's min-max over its runs
    "single-time": 3.46,  # a time measured once, kept as the fastest of n, or a median over cases
    "single-ratio": 4.67,  # a ratio of two such times (separate processes, not interleaved)
    "memory": 1.04,       # a peak memory (RSS of a process, measured once)
    "exponent": 0.52,     # a fitted exponent (±)
}
#: the widenings used: the measured ones times :data:`MARGIN`, rounded up to a half (memory and exponents: a tenth)
MARGIN = 1.25
FACTORS = {"pairs": math.ceil(MEASURED["pairs"] * MARGIN * 2) / 2,
           "runs": math.ceil(MEASURED["runs-time"] * MARGIN * 2) / 2,
           "single-time": math.ceil(MEASURED["single-time"] * MARGIN * 2) / 2,
           "single-ratio": math.ceil(MEASURED["single-ratio"] * MARGIN * 2) / 2,
           "memory": math.ceil(MEASURED["memory"] * MARGIN * 10) / 10}
#: a fitted exponent: value - EXPONENT .. value + EXPONENT
EXPONENT = math.ceil(MEASURED["exponent"] * MARGIN * 10) / 10


def factors_section() -> str:
    """benchmarks/README.md: the factors, what they were measured on, and what is not a run-to-run figure."""
    when, load = MEASURED["runs"]
    rows = [("ratio of back-to-back pairs", "pairs", "pairs"), ("time, min–max of its runs", "runs-time", "runs"),
            ("time without runs (measured once, fastest of n, median over cases)", "single-time", "single-time"),
            ("ratio of two times without runs", "single-ratio", "single-ratio"),
            ("peak memory (measured once)", "memory", "memory")]
    lines = [f"Measured between two `posecore bench --quick` runs ({when}, load average {load} at their starts, "
             f"the machine shared with other jobs); widening = the largest a figure needed, ×{MARGIN:g}, "
             "rounded up (one figure left out: the first run's `exemplar` fill times, which included numba "
             "compiling its kernels; see above):", "", "| range | needed | widening |", "|---|---:|---:|"]
    lines += [f"| {what} | ×{MEASURED[m]:.2f} | ×{FACTORS[f]:g} |" for what, m, f in rows]
    lines.append(f"| fitted exponent | ±{MEASURED['exponent']:.2f} | ±{EXPONENT:g} |")
    return "\n".join(lines)


#: fields that tell records apart (a record of A is compared with the record of B that has the same ones)
IDENTITY = ("kind", "case", "baseline", "method", "config", "mode", "style", "pose", "lasso", "figure", "name",
            "seed", "solver")
#: the state of the machine and the run, not a result: shown, never compared
FACTS = ("load", "date", "total_s")
#: a range's own data (the runs), compared through the figure they belong to
RANGE_DATA = re.compile(r"_(min|max)_s$|_samples$")
NOISY = re.compile(r"(^|_)(s|cpu|wall|time|seconds|exponent|growth|estimate|ratio|peak)(_|$)")


def noisy(key: str) -> bool:
    """Whether ``key`` is a measured figure (a time, a ratio of times, peak memory, a fit of those)."""
    return bool(NOISY.search(key)) and not key.endswith("_runs") and key not in FACTS and not RANGE_DATA.search(key)


def _pairs(r: dict) -> list[float]:
    """``baseline_i / ours_i`` of the back-to-back runs (as many pairs as both sides ran)."""
    o, b = r.get("ours_samples") or [], r.get("baseline_samples") or []
    return [bi / oi for oi, bi in zip(o, b) if oi > 0]


def spread(r: dict, key: str) -> tuple[float, float, str] | None:
    """What figure ``key`` of record ``r`` varied over in its run, before any widening:
    ``(lo, hi, how)``, ``how`` one of ``pairs`` (per-pair ratios), ``runs`` (the runs' min-max),
    ``single`` (one value) or ``exponent``.  None: not a number."""
    v = r.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return None
    if "exponent" in key or "growth" in key:
        return v, v, "exponent"
    if key == "ratio" and not r.get("kind"):
        pairs = _pairs(r)
        if len(pairs) >= 2:
            return min(pairs), max(pairs), "pairs"
        ends = [r.get(k) for k in ("baseline_min_s", "ours_max_s", "baseline_max_s", "ours_min_s")]
        if all(ends) and r.get("ours_runs", 1) > 1 and r.get("baseline_runs", 1) > 1:
            return ends[0] / ends[1], ends[2] / ends[3], "runs"
    who = key[:-2] if key.endswith("_s") else None
    if who and r.get(f"{who}_runs", 1) > 1 and r.get(f"{who}_min_s") is not None:
        return r[f"{who}_min_s"], r[f"{who}_max_s"], "runs"
    return v, v, "single"


def range_kind(how: str, key: str) -> str:
    """The :data:`FACTORS` entry of field ``key`` whose range is of kind ``how`` (:func:`spread`)."""
    if how != "single":
        return how
    if "peak" in key or key.endswith("_mb"):
        return "memory"
    return "single-ratio" if key == "ratio" else "single-time"


def factor(how: str, key: str) -> float:
    """The widening of a range of kind ``how`` (see :data:`FACTORS`) for field ``key``."""
    return FACTORS[range_kind(how, key)]


def widen(lo: float, hi: float, how: str, key: str) -> tuple[float, float]:
    if how == "exponent":
        return lo - EXPONENT, hi + EXPONENT
    f = factor(how, key)
    return (lo / f, hi * f) if lo > 0 else (lo * f, hi / f) if hi < 0 else (lo * f, hi * f)


def raw_range(r: dict, key: str) -> tuple[float, float] | None:
    """The range of figure ``key`` of record ``r`` before rounding (None: not a number)."""
    s = spread(r, key)
    return None if s is None else widen(*s, key)


def widening(r: dict, key: str, vb: float) -> str:
    """The widening A's range would need to hold ``vb`` (beside the one it has)."""
    lo, hi, how = spread(r, key)
    if how == "exponent":
        return f"±{max(lo - vb, vb - hi, 0):.2g} (have ±{EXPONENT})"
    if lo <= 0 or vb <= 0:
        return "?"
    return f"×{max(lo / vb, vb / hi, 1.0):.2f} (have ×{factor(how, key):g}, {how})"


def _round(x: float, digits: int, up: bool) -> float:
    """``x`` rounded outward to ``digits`` significant digits (up or down)."""
    if x == 0 or not math.isfinite(x):
        return x
    step = 10 ** (math.floor(math.log10(abs(x))) - digits + 1)
    return float(f"{(math.ceil if up else math.floor)(x / step) * step:.{digits}g}")


def figure_range(r: dict, key: str) -> tuple[float, float] | None:
    """The range the tables print for figure ``key`` of record ``r``: :func:`raw_range` rounded
    outward to 2 significant digits (so the printed range holds every value it claims)."""
    rng = raw_range(r, key)
    if rng is None:
        return None
    return _round(rng[0], 2, False), _round(rng[1], 2, True)


def sig_digits(value: float, rng: tuple[float, float] | None, most: int = 3) -> int:
    """Significant digits ``value`` is printed with: none finer than a tenth of its range, 2 to ``most``."""
    if not rng or value == 0 or not math.isfinite(value):
        return most
    width = rng[1] - rng[0]
    if width <= 0:
        return most
    digits = math.floor(math.log10(abs(value))) - math.floor(math.log10(width / 10)) + 1
    return max(2, min(most, digits))


def sig(value: float, digits: int) -> str:
    """``value`` to ``digits`` significant digits, in plain notation (``1200``, ``0.0031``)."""
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    text = f"{float(f'{value:.{digits}g}'):.{max(0, digits - 1 - math.floor(math.log10(abs(value))))}f}"
    return text


def fmt(value: float, rng: tuple[float, float] | None = None, most: int = 3) -> str:
    """``value`` with the significant digits its range supports."""
    return sig(value, sig_digits(value, rng, most))


def fmt_range(rng: tuple[float, float]) -> str:
    return f"{sig(rng[0], 2)}–{sig(rng[1], 2)}"


# --------------------------------------------------------------------------- the check

def key_of(r: dict) -> tuple:
    return tuple(str(r.get(k)) for k in IDENTITY)


def index(records: list[dict]) -> dict[tuple, dict]:
    """Records by identity (a repeated identity gets its occurrence number)."""
    out: dict[tuple, dict] = {}
    for r in records:
        k = key_of(r)
        n = 0
        while (*k, n) in out:
            n += 1
        out[(*k, n)] = r
    return out


def printed_noisy(render, records: list[dict]) -> set[tuple[str | None, str]]:
    """(kind, field) of the measured fields some table prints: changing the field in every record of
    that kind changes the text."""
    base = render(records)
    names = sorted({(r.get("kind") or "", k) for r in records if r.get("kind") != "meta" for k in r if noisy(k)})
    out = set()
    for kind, name in names:
        bumped = [{**r, name: _bump(r[name])} if name in r and (r.get("kind") or "") == kind else r for r in records]
        if render(bumped) != base:
            out.add((kind, name))
    return out


def _bump(v):
    if isinstance(v, bool) or v is None:
        return v
    if isinstance(v, (int, float)):
        return v * 1.37 + 0.37
    if isinstance(v, list):
        return [_bump(x) for x in v]
    return v


def check(render, a: list[dict], b: list[dict], needed: bool = False) -> tuple[list[str], list[str]]:
    """(every line of the report, the misses) of run ``b`` against run ``a``'s printed figures.

    ``render(records)`` gives the tables' texts (``{file: text}``) of a run.
    """
    lines, misses = [], []
    meta_a = next((r for r in a if r.get("kind") == "meta"), {})
    meta_b = next((r for r in b if r.get("kind") == "meta"), {})
    lines.append(f"A: {meta_a.get('command', '?')}, {meta_a.get('date', '?')}, load {meta_a.get('load', '?')}, "
                 f"{meta_a.get('total_s', '?')} s")
    lines.append(f"B: {meta_b.get('command', '?')}, {meta_b.get('date', '?')}, load {meta_b.get('load', '?')}, "
                 f"{meta_b.get('total_s', '?')} s")
    if meta_a.get("command") != meta_b.get("command"):
        misses.append(f"runs of different commands: {meta_a.get('command')!r} vs {meta_b.get('command')!r}")
    ia, ib = index([r for r in a if r.get("kind") != "meta"]), index([r for r in b if r.get("kind") != "meta"])
    misses += [f"{k[1]} / {k[2]} ({k[0]}): in A, not in B" for k in ia if k not in ib]
    misses += [f"{k[1]} / {k[2]} ({k[0]}): in B, not in A" for k in ib if k not in ia]
    shown = printed_noisy(render, a)
    # measured figures: B's value inside A's printed range
    inside = total = 0
    for k, ra in ia.items():
        rb = ib.get(k)
        if rb is None:
            continue
        for name in sorted(n for n in ra if ((ra.get("kind") or ""), n) in shown):
            for label, one_a, vb in _figures(ra, rb, name):
                rng = figure_range(one_a, name)
                if rng is None or not isinstance(vb, (int, float)) or isinstance(vb, bool):
                    if one_a.get(name) != vb:
                        misses.append(f"MISS {label}: A {one_a.get(name)!r}, B {vb!r}")
                    continue
                total += 1
                ok = rng[0] <= vb <= rng[1]
                inside += ok
                row = f"{'ok  ' if ok else 'MISS'} {label}: A {fmt(one_a[name], rng)} ({fmt_range(rng)}), B {vb:.4g}"
                if needed or not ok:
                    row += f"; needs {widening(one_a, name, vb)}"
                lines.append(row)
                if not ok:
                    misses.append(row)
    lines.append(f"measured figures: {inside} of {total} inside A's range")
    # deterministic figures: A's tables with B's deterministic fields must not change
    mixed = [meta_a] if meta_a else []
    for k, ra in ia.items():
        rb = ib.get(k, ra)
        mine = {n: ra[n] if _measured(n, ra) else rb[n] for n in ra if _measured(n, ra) or n in rb}
        mixed.append({**mine, **{n: v for n, v in rb.items() if n not in ra and not _measured(n, ra)}})
    ta, tm = render([meta_a, *ia.values()] if meta_a else list(ia.values())), render(mixed)
    changed = 0
    for path in ta:
        if ta[path] != tm[path]:
            diff = [d for d in difflib.unified_diff(ta[path].splitlines(), tm[path].splitlines(), lineterm="", n=0)
                    if d[:1] in "+-" and not d.startswith(("+++", "---"))]
            changed += sum(d.startswith("-") for d in diff)
            misses += [f"{path}: deterministic figure differs (- A, + B): {d}" for d in diff]
    lines.append(f"deterministic figures: {'identical' if not changed else f'{changed} lines differ'} "
                 f"in {len(ta)} files")
    if meta_a.get("machine") != meta_b.get("machine"):
        lines.append(f"run fact: machine A {meta_a.get('machine')!r}, B {meta_b.get('machine')!r}")
    for k, ra in ia.items():  # a target met in one run and not the other: its figure's range holds the threshold
        rb = ib.get(k)
        if rb is not None and _measured("met", ra) and ra.get("met") != rb.get("met"):
            lines.append(f"run fact: {ra['case']} / {ra['baseline']} target {ra.get('target')!r}: met in A "
                         f"{ra.get('met')}, in B {rb.get('met')} (its figures are compared above)")
    sa = {s["name"]: s for s in meta_a.get("sections", [])}
    for s in meta_b.get("sections", []):
        if s["name"] in sa:
            lines.append(f"run fact: section {s['name']}: A {sa[s['name']]['seconds']} s, B {s['seconds']} s")
            if s["records"] != sa[s["name"]]["records"]:
                misses.append(f"section {s['name']}: A wrote {sa[s['name']]['records']} records, B {s['records']}")
    listed = set(lines)
    return lines + [m for m in misses if m not in listed] + [f"{len(misses)} misses"], misses


def _figures(ra: dict, rb: dict, name: str):
    """(label, A's record, B's value) of figure ``name``: one per element of a list of figures."""
    what = " ".join(str(ra[k]) for k in IDENTITY[1:] if ra.get(k) not in (None, "") and k != "seed")
    va, vb = ra.get(name), rb.get(name)
    if isinstance(va, list):
        vb = vb if isinstance(vb, list) and len(vb) == len(va) else [None] * len(va)
        return [(f"{what} {name}[{i}]", {name: x}, y) for i, (x, y) in enumerate(zip(va, vb))]
    return [(f"{what} {name}", ra, vb)]


def _measured(name: str, ra: dict) -> bool:
    """Fields taken from A when checking the deterministic ones: measured figures, their runs, the
    run's facts and what follows from them (``met`` of a timed row, the ``note`` of a timed row)."""
    timed = any(noisy(n) and isinstance(ra.get(n), (int, float)) for n in ra)
    return noisy(name) or bool(RANGE_DATA.search(name)) or name in FACTS or (timed and name in ("met", "note"))


