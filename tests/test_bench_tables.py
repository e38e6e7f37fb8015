"""``python -m posecore_bench.tables`` on a small synthetic run: every generated section of every
benchmark README is rewritten from the records, a second run changes nothing, and a figure typed
outside the generated sections is caught (no benchmark runs here)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from posecore_bench import figures, reproduce, tables

REPO = Path(__file__).resolve().parents[1]
FILES = [*tables.SECTIONS, *tables.WHOLE]


def timed(case, baseline, ours, base, **extra):
    rec = {"case": case, "baseline": baseline, "ours_s": ours, "baseline_s": base, "ratio": base / ours,
           "target": "", "met": None, "ours_min_s": ours * 0.9, "ours_max_s": ours * 1.1, "ours_runs": 3,
           "baseline_min_s": base * 0.9, "baseline_max_s": base * 1.1, "baseline_runs": 3}
    rec.update(extra)
    return rec


def untimed(kind, case, baseline="", **extra):
    return {"case": case, "baseline": baseline, "ours_s": None, "baseline_s": None, "ratio": None,
            "kind": kind, **extra}


def synthetic_run() -> list[dict]:
    """One record of every kind the READMEs show, with figures no real run gives."""
    meta = untimed("meta", "meta", command="posecore bench", quick=False, only=[], machine="test machine",
                   date="2031-01-02 03:04 UTC", load=0.5, total_s=754.0,
                   sections=[{"name": "weights", "records": 1, "seconds": 612.0},
                             {"name": "fill", "records": 9, "seconds": 142.0},
                             {"name": "pose", "records": 12, "seconds": 1.0}])
    recs = [meta,
            timed("weights-512-20", "paper-grid", 0.0125, 0.0125 * 777, mesh_vertices=3300, mesh_triangles=6543,
                  ours_max_dw=0.0123, baseline_max_dw=0.0456),
            timed("fill-speed-auto", "inpaint-biharmonic", 0.5, 0.5 * 1.37, target="≥ 1× (default)", met=True,
                  hole_pixels=20096, layer="512x512")]
    for method, ssim in (("auto", 0.7771), ("inpaint-biharmonic", 0.4441)):
        recs.append(untimed("fill-summary", f"fill-summary-{method}", "inpaint-biharmonic", method=method,
                            cases=2, time_median_s=0.25,
                            **{f"{m}_{s}": ssim for m in fills for s in ("min", "p10", "median")}))
        for style in ("flat", "cel"):
            recs.append(untimed("fill", f"fill-{style}-raise", "inpaint-biharmonic", method=method, seed=7,
                                style=style, pose="raise", time_s=0.25, **{m: ssim for m in fills}))
    recs.append(untimed("fill-picture", "fill-picture-case-flat-raise", name="flat/raise",
                        file="case-flat-raise.png", columns=["rest", "auto"], caption="**flat/raise**"))
    recs.append(untimed("fill-about", "fill-about", seed=7, tune_seed=5, extra_tune_seed=6, quick=False,
                        notes=["a synthetic note"]))
    for case in ("pose-elbow-30", "pose-elbow-60"):
        for config, iou in (("bones/moved", 0.8011), ("bones-rigid/neighbours", 0.9122), ("arap", 0.7033)):
            recs.append(untimed("pose", case, config, config=config, mode="natural", iou=iou, tear_px=0,
                                band_length_pct=1.25, band_width_pct=2.5, band_err_px=0.5))
    for config, iou in (("default", 0.9455), ("paper", 0.8566), ("ceiling", 0.9677)):
        recs.append(untimed("pose-family", f"pose-family-{config}", config, config=config, cases=1, seed=9,
                            iou_min=iou, iou_p10=iou, iou_median=iou))
        recs.append(untimed("pose-family-case", "arm0-elbow+57/hugging", config, config=config, seed=9,
                            figure="arm0", pose="arm0-elbow+57", lasso="hugging", mode="natural", bend=True,
                            iou=iou, tear_px=None if config == "ceiling" else 0,
                            seam_px=None if config == "ceiling" else 3))
    return recs


fills = ("restored", "body", "ssim", "psnr", "lines")
#: a figure of every section above, as the tables print it
EXPECTED = {
    "README.md": ["780×", "6,543 triangles", "13 min (full run, 2031-01-02 03:04 UTC)", "0.777 (0.777)",
                  "**0.912**"],
    "benchmarks/README.md": ["| weights | 1 | 10 min |", "| fill | 9 | 2.4 min |", "took 13 min"],
    "benchmarks/pose/README.md": ["| pose-elbow-60 | bones-rigid/neighbours | 0.912 |", "Seed 9",
                                  "| arm0-elbow+57/hugging | 0.946 | 0.857 | 0.968 | 0 | 3 |"],
    "benchmarks/RESULTS.md": ["780×", "2031-01-02 03:04 UTC"],
    "benchmarks/fill/README.md": ["reported here on seed 7", "0.777 / 0.777 / 0.777", "1.37×",
                                  "![flat/raise](case-flat-raise.png)", "a synthetic note"],
}


@pytest.fixture()
def checkout(tmp_path):
    """A copy of this checkout's benchmark READMEs and a synthetic results.json."""
    for rel in FILES:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(REPO / rel, tmp_path / rel)
    (tmp_path / "benchmarks" / "results.json").write_text(json.dumps(synthetic_run()))
    return tmp_path


def run(root: Path, *extra) -> int:
    return tables.main([str(root / "benchmarks" / "results.json"), "--root", str(root), *extra])


def test_every_section_is_rewritten_from_the_records(checkout):
    before = {}
    for rel, sections in tables.SECTIONS.items():  # a stale figure in every section
        text = (checkout / rel).read_text()
        for name in sections:
            text = figures.replace(text, name, f"STALE-{name} 9.876")
        (checkout / rel).write_text(text)
        before[rel] = text
    assert run(checkout) == 0
    for rel in FILES:
        text = (checkout / rel).read_text()
        for figure in EXPECTED[rel]:
            assert figure in text, (rel, figure)
        assert "STALE" not in text and "9.876" not in text, rel
        if rel in tables.SECTIONS:
            assert sorted(figures.names(text)) == sorted(tables.SECTIONS[rel])
            # the prose around the sections is kept as it was
            assert figures.prose(text).split() == figures.prose(before[rel]).split()


def section(text: str, name: str) -> str:
    begin, end = figures.markers(name)
    return text[text.index(begin) + len(begin):text.index(end)]


def test_a_second_run_changes_nothing_and_check_passes(checkout):
    assert run(checkout) == 0
    first = {rel: (checkout / rel).read_text() for rel in FILES}
    assert run(checkout) == 0
    assert {rel: (checkout / rel).read_text() for rel in FILES} == first
    assert run(checkout, "--check") == 0


def test_check_fails_on_a_hand_edited_section(checkout, capsys):
    assert run(checkout) == 0
    readme = checkout / "benchmarks" / "pose" / "README.md"
    readme.write_text(readme.read_text().replace("| 0.912 |", "| 0.999 |", 1))
    assert run(checkout, "--check") == 1
    assert "not generated from" in capsys.readouterr().err


@pytest.mark.parametrize("typed", ["the full run takes 25 min.", "about 2575× faster", "IoU 0.983 on average",
                                   "~40 % slower", "it took 1.5 s"])
def test_check_catches_a_figure_typed_outside_the_sections(checkout, capsys, typed):
    assert run(checkout) == 0
    readme = checkout / "README.md"
    readme.write_text(readme.read_text().replace("## Layout\n", f"## Layout\n\nBy hand: {typed}\n", 1))
    assert run(checkout, "--check") == 1
    err = capsys.readouterr().err
    assert "outside a generated section" in err and "README.md:" in err, err
    # writing the tables does not hide it either
    assert run(checkout) == 1


def test_what_is_not_a_measured_figure():
    text = "\n".join([
        "target ≥ 10×, peak < 2048 MB, ratio >= 0.5",     # thresholds
        "run `posecore bench --only fill` in 5 min",      # inline code (the 5 min is after the span)
        "Python 3.13 and numpy 2.4",                      # versions
        "```", "took 12.5 s", "```",                      # fenced code
        "", "    posecore animate --size 50%",            # indented code
        f"{figures.markers('x')[0]}0.983 and 40 %{figures.markers('x')[1]}",  # a generated section
    ])
    assert figures.stray_figures(text) == [(2, "5 min")]


def test_the_checkouts_readmes_have_no_figure_outside_their_sections():
    """Every figure of the benchmark READMEs is inside a section the table tool writes."""
    for rel, sections in tables.SECTIONS.items():
        text = (REPO / rel).read_text()
        assert sorted(figures.names(text)) == sorted(sections), rel
        assert figures.stray_figures(text) == [], rel


def test_missing_kinds_say_so_instead_of_keeping_old_figures(checkout):
    only_meta = [{**r, "sections": []} for r in synthetic_run() if r.get("kind") == "meta"]
    (checkout / "benchmarks" / "results.json").write_text(json.dumps(only_meta))
    assert run(checkout) == 0
    pose = (checkout / "benchmarks" / "pose" / "README.md").read_text()
    assert "No pose records in this run" in pose and "No pose-family records in this run" in pose
    assert "0.986" not in section(pose, "pose-table")
    assert "No fill records in this run" in (checkout / "benchmarks" / "fill" / "README.md").read_text()


def test_a_missing_or_doubled_marker_is_one_clear_error(checkout):
    readme = checkout / "benchmarks" / "README.md"
    readme.write_text(readme.read_text().replace(figures.markers("run-time")[1], ""))
    with pytest.raises(SystemExit, match="run-time"):
        run(checkout)


def test_check_fails_on_records_not_from_one_run(checkout, capsys):
    """A results.json with rows added or dropped by hand (e.g. a re-run's rows pasted in) is refused."""
    records = synthetic_run()
    assert run(checkout) == 0
    (checkout / "benchmarks" / "results.json").write_text(json.dumps(records + [records[1]]))
    assert run(checkout, "--check") == 1
    assert "records added or removed by hand" in capsys.readouterr().err


def test_a_partial_run_is_called_partial(checkout):
    records = synthetic_run()
    records[0]["only"] = ["weights", "fill"]
    (checkout / "benchmarks" / "results.json").write_text(json.dumps(records))
    assert run(checkout) == 0
    readme = (checkout / "README.md").read_text()
    assert "A partial (`--only weights fill`) run" in readme and "A full run" not in readme


# --------------------------------------------------------------------------- --reproduce

def paired(case, baseline, ours, ratios, **extra):
    """A timed row whose runs ran back to back: ours_i, then baseline_i = ours_i * ratios[i]."""
    o = [ours * (1 + 0.2 * i) for i in range(len(ratios))]  # the machine slows down, both sides alike
    b = [x * q for x, q in zip(o, ratios)]
    rec = timed(case, baseline, float(sorted(o)[len(o) // 2]), float(sorted(b)[len(b) // 2]), **extra)
    rec.update(ours_min_s=min(o), ours_max_s=max(o), ours_samples=o,
               baseline_min_s=min(b), baseline_max_s=max(b), baseline_samples=b)
    rec["ratio"] = rec["baseline_s"] / rec["ours_s"]
    return rec


def test_the_ratio_range_pairs_the_back_to_back_runs():
    """Pairs 9, 10, 11: the range is 9/f .. 11*f (to 2 digits, outward), not the cross range of
    the slowest and fastest runs (which the drifting machine makes ~1.7 times wider each way)."""
    f = reproduce.FACTORS["pairs"]
    r = paired("weights-512-20", "paper-grid", 0.01, [9.0, 10.0, 11.0])
    lo, hi = tables.ratio_range(r)
    assert (lo, hi) == (pytest.approx(9 / f, rel=0.05), pytest.approx(11 * f, rel=0.05))
    assert lo <= 9 / f and hi >= 11 * f  # rounded outward
    cross = r["baseline_min_s"] / r["ours_max_s"], r["baseline_max_s"] / r["ours_min_s"]
    assert cross[0] < 9 / 1.3 and cross[1] > 11 * 1.3
    assert tables.ratio(r).startswith("10× (")  # two digits: the range does not support a third


def two_runs(checkout):
    a = synthetic_run()
    a[1] = paired("weights-512-20", "paper-grid", 0.0125, [700.0, 777.0, 820.0], mesh_vertices=3300,
                  mesh_triangles=6543, ours_max_dw=0.0123, baseline_max_dw=0.0456)
    b = json.loads(json.dumps(a))
    b[0]["date"], b[0]["load"] = "2031-01-02 05:06 UTC", 1.5  # run facts: shown, not compared
    return a, b


def reproduce_rc(checkout, a, b, capsys) -> tuple[int, str]:
    pa, pb = checkout / "a.json", checkout / "b.json"
    pa.write_text(json.dumps(a))
    pb.write_text(json.dumps(b))
    rc = tables.main([str(pa), "--root", str(checkout), "--reproduce", str(pb)])
    return rc, capsys.readouterr().out


def test_reproduce_passes_a_run_inside_every_range(checkout, capsys):
    a, b = two_runs(checkout)
    lo, hi = tables.ratio_range(a[1])
    b[1]["ratio"] = hi * 0.99                 # inside, near the top
    b[1]["ours_s"] *= 1.3                     # a slower machine: inside ×1.5 of the runs
    b[2]["baseline_s"] *= 1.05
    pose = next(r for r in b if r.get("kind") == "pose")
    pose["iou"] += 1e-5                       # below the printed precision (0.801)
    rc, out = reproduce_rc(checkout, a, b, capsys)
    assert rc == 0, out
    assert "ok   weights-512-20 paper-grid ratio" in out and "0 misses" in out
    assert "deterministic figures: identical" in out


def test_reproduce_fails_a_ratio_outside_its_range(checkout, capsys):
    a, b = two_runs(checkout)
    lo, hi = tables.ratio_range(a[1])
    b[1]["ratio"] = hi * 1.1
    rc, out = reproduce_rc(checkout, a, b, capsys)
    assert rc == 1
    assert "MISS weights-512-20 paper-grid ratio" in out and "1 misses" in out, out
    need = hi * 1.1 / 820  # the widening that would hold B, beside the one the range has
    assert f"needs ×{need:.2f} (have ×{reproduce.FACTORS['pairs']:g}, pairs)" in out, out


def test_reproduce_fails_a_time_outside_its_range(checkout, capsys):
    a, b = two_runs(checkout)
    b[2]["ours_s"] = a[2]["ours_max_s"] * reproduce.FACTORS["runs"] * 1.1
    rc, out = reproduce_rc(checkout, a, b, capsys)
    assert rc == 1 and "MISS fill-speed-auto inpaint-biharmonic ours_s" in out, out


@pytest.mark.parametrize("kind, field, value", [("pose", "iou", 0.8021), ("fill-summary", "ssim_median", 0.7781),
                                                ("pose-family-case", "seam_px", 4)])
def test_reproduce_fails_a_deterministic_figure_that_prints_differently(checkout, capsys, kind, field, value):
    a, b = two_runs(checkout)
    next(r for r in b if r.get("kind") == kind and r.get(field) is not None)[field] = value
    rc, out = reproduce_rc(checkout, a, b, capsys)
    assert rc == 1 and "deterministic figure differs" in out, out
    assert "measured figures:" in out and "MISS" not in out  # the measured ones all reproduce


def test_reproduce_fails_a_record_missing_from_the_other_run(checkout, capsys):
    a, b = two_runs(checkout)
    rc, out = reproduce_rc(checkout, a, [r for r in b if r.get("case") != "fill-speed-auto"], capsys)
    assert rc == 1 and "fill-speed-auto / inpaint-biharmonic (None): in A, not in B" in out, out


def test_what_counts_as_measured():
    for key in ("ours_s", "baseline_s", "ratio", "time_median_s", "peak_mb", "exponent", "rw_cpu_s",
                "api_pose_cpu_s_without_fill", "exponent_peak_mb_beyond_rw", "cli_wall_s"):
        assert reproduce.noisy(key), key
    for key in ("iou", "ssim_median", "tear_px", "ours_max_dw", "mesh_triangles", "ours_runs", "hole_pixels",
                "output_mb", "ours_min_s", "ours_samples", "load", "max_abs_diff", "psnr_p10", "band_length_pct"):
        assert not reproduce.noisy(key), key


def test_a_target_inside_the_ratio_range_is_borderline():
    """Met at the median, but another run's ratio may fall below the target: the table says so."""
    r = paired("batch-20", "serial", 1.0, [1.6, 1.8, 2.0], target="ratio >= 1.7", met=True)
    assert tables.met(r) == "yes (borderline)"
    clear = paired("batch-20", "serial", 1.0, [9.0, 10.0, 11.0], target="ratio >= 1.7", met=True)
    assert tables.met(clear) == "yes"
    default = paired("fill-speed-auto", "inpaint-biharmonic", 0.1, [0.9, 1.1, 1.2], target="≥ 1× (default)", met=True)
    assert tables.met(default) == "yes (borderline)"
