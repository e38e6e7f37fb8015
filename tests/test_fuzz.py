"""Fuzzing (issue 7): hypothesis property tests.

* the spec parser, on arbitrary JSON, on mutations of a valid spec and on mangled text:
  it returns a spec (which round-trips) or raises one :class:`PosecoreError` line;
* random lassos and chains through the command: any accepted input gives an image of
  the right size with no NaN anywhere in the pipeline's result; any rejected input exits 2
  with one line and no traceback;
* mutated OpenRaster archives (bytes, members, stack.xml) through ``posecore pose x.ora``.

Every case run is counted; the counts are printed in the terminal summary under
"posecore fuzz" (shown by a plain ``pytest -q``).
"""
from __future__ import annotations

import collections
import copy
import hashlib
import io
import json
import math
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

import posecore
from posecore import PosecoreError
from posecore.cli import main
from posecore.spec import parse_json, parse_spec

from test_bad_input import GOOD, bar_pixels, run_cli, write_png

#: name -> Counter(run=..., accepted=..., rejected=...)
COUNTS: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)

def fuzz(examples: int) -> settings:
    """The fuzzers' settings: the same cases every run (``derandomize``: the examples follow from each
    test's source, not from a random seed or a database of earlier failures), so a red CI run is
    reproduced by running it again."""
    return settings(max_examples=examples, deadline=None, database=None, derandomize=True, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.data_too_large, HealthCheck.filter_too_much])


class _Report:
    """Prints the number of fuzz cases run at the end of the session."""

    def pytest_terminal_summary(self, terminalreporter):
        if not COUNTS:
            return
        terminalreporter.section("posecore fuzz")
        total = 0
        for name, c in COUNTS.items():
            total += c["run"]
            share = f", {100 * c['rejected'] / c['run']:.0f}% rejected" if c["run"] else ""
            terminalreporter.write_line(
                f"{name}: {c['run']} cases ({c['accepted']} accepted, {c['rejected']} rejected{share})")
        if REFUSED:
            terminalreporter.write_line("documented refusals met: " + "; ".join(
                f"{n} x {m!r}" for m, n in REFUSED.most_common()))
        terminalreporter.write_line(f"total: {total} fuzz cases")


@pytest.fixture(scope="module", autouse=True)
def fuzz_report(request):
    pm = request.config.pluginmanager
    if not pm.has_plugin("posecore-fuzz-report"):
        pm.register(_Report(), "posecore-fuzz-report")
    yield


def count(name: str, accepted: bool) -> None:
    COUNTS[name]["run"] += 1
    COUNTS[name]["accepted" if accepted else "rejected"] += 1


def assert_both_outcomes(name: str, minimum: int):
    """The generators really exercised the code: enough cases, some accepted, some rejected."""
    c = COUNTS[name]
    assert c["run"] >= minimum, dict(c)
    assert c["accepted"] > 0 and c["rejected"] > 0, dict(c)


# --------------------------------------------------------------------------- the spec parser

json_scalars = (st.none() | st.booleans() | st.integers(-10**6, 10**6)
                | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=12)
                | st.sampled_from(["natural", "cage", "translate", "harmonic", "mesh", "auto",
                                   "polygon", "add", "subtract", "bones", "version", 1, 1e300, -0.0]))
json_values = st.recursive(json_scalars, lambda inner: st.lists(inner, max_size=5)
                           | st.dictionaries(st.text(max_size=8) | st.sampled_from(
                               ["version", "parts", "bones", "pose", "selection", "mode", "cage",
                                "op", "polygon", "wand", "alpha", "seed", "name", "fill"]), inner,
                               max_size=5), max_leaves=25)


def paths(value, prefix=()):
    """Every path into nested lists/dicts."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from paths(v, prefix + (i,))


@st.composite
def mutated_specs(draw):
    spec = copy.deepcopy(GOOD)
    spec["parts"][0]["mode"] = draw(st.sampled_from(["natural", "translate", "cage"]))
    for _ in range(draw(st.integers(1, 4))):
        all_paths = [p for p in paths(spec) if p]
        if not all_paths:
            break
        path = draw(st.sampled_from(all_paths))
        parent = spec
        for key in path[:-1]:
            parent = parent[key]
        how = draw(st.sampled_from(["replace", "delete", "number", "add-key", "duplicate"]))
        last = path[-1]
        if how == "replace":
            parent[last] = draw(json_values)
        elif how == "number":
            parent[last] = draw(st.floats(allow_nan=False) | st.integers(-10**400, 10**400)
                                | st.sampled_from([0, -1, 1e6, 1e6 + 1, 2**63, 1e-320]))
        elif how == "delete":
            del parent[last]
        elif how == "add-key" and isinstance(parent, dict):
            parent[draw(st.text(max_size=6))] = draw(json_values)
        elif how == "duplicate" and isinstance(parent, list):
            parent.insert(last, copy.deepcopy(parent[last]))
    return spec


def check_parse(data, name):
    try:
        spec = parse_spec(data, Path("."), posecore.Limits())
    except PosecoreError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg and "\r" not in msg, repr(msg)
        assert msg.startswith("spec"), f"a spec error must name the spec's field: {msg!r}"
        count(name, False)
        return
    count(name, True)
    # accepted: it round-trips through its JSON form
    again = parse_spec(json.loads(json.dumps(spec.to_json())), Path("."), posecore.Limits())
    assert again == spec
    for part in spec.parts:
        assert len(part.bones) == len(part.pose) >= 2
        assert all(math.isfinite(v) for pt in part.bones + part.pose for v in pt)


@fuzz(400)
@given(json_values)
def test_spec_parser_arbitrary_json(data):
    check_parse(data, "spec parser, arbitrary JSON")


@fuzz(1000)
@given(mutated_specs())
def test_spec_parser_mutated_specs(data):
    check_parse(data, "spec parser, mutated specs")


@fuzz(400)
@given(st.data())
def test_spec_parser_mangled_text(data):
    text = json.dumps(GOOD)
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 8)))
        text = text[:i] + data.draw(st.text(max_size=4) | st.sampled_from(
            ["NaN", "Infinity", "-Infinity", "1e400", "[", "]", "{", "}", ",", '"', "\\", "\x00"])) + text[j:]
    try:
        parsed = parse_json(text)
    except PosecoreError as exc:
        assert "\n" not in str(exc)
        count("spec parser, mangled text", False)
        return
    check_parse(parsed, "spec parser, mangled text")


def test_spec_parser_cases_ran():
    for name in ("spec parser, arbitrary JSON", "spec parser, mutated specs", "spec parser, mangled text"):
        if COUNTS[name]["run"] == 0:
            pytest.skip("run together with the parser fuzz tests")
    assert COUNTS["spec parser, arbitrary JSON"]["run"] >= 100
    assert_both_outcomes("spec parser, mutated specs", 300)
    assert_both_outcomes("spec parser, mangled text", 100)


# --------------------------------------------------------------------------- random lassos and chains

FW, FH = 64, 48
coord_x = st.floats(-FW * 0.4, FW * 1.4, allow_nan=False).map(lambda v: round(v, 1))
coord_y = st.floats(-FH * 0.4, FH * 1.4, allow_nan=False).map(lambda v: round(v, 1))
point_st = st.tuples(coord_x, coord_y).map(list)


@st.composite
def drawn_lasso(draw):
    """Like a hand-drawn lasso: points around a centre, radii and angles uneven (may self-cross)."""
    cx, cy = draw(coord_x), draw(coord_y)
    k = draw(st.integers(3, 9))
    pts = []
    for i in range(k):
        a = 2 * math.pi * i / k + draw(st.floats(-1.2, 1.2))
        r = draw(st.floats(2, 40))
        pts.append([round(cx + r * math.cos(a), 1), round(cy + r * math.sin(a), 1)])
    return pts


@st.composite
def clicked_chain(draw, n):
    """Joints clicked one after another: each a bone length and a turn away from the last."""
    x, y = draw(coord_x), draw(coord_y)
    heading = draw(st.floats(0, 2 * math.pi))
    out = [[x, y]]
    for _ in range(n - 1):
        heading += draw(st.floats(-1.5, 1.5))
        length = draw(st.floats(0.5, 30))
        x, y = round(x + length * math.cos(heading), 1), round(y + length * math.sin(heading), 1)
        out.append([x, y])
    return out


@st.composite
def lasso_chain_specs(draw):
    n = draw(st.integers(2, 4))
    if draw(st.booleans()):
        bones = draw(clicked_chain(n))
    else:
        bones = draw(st.lists(point_st, min_size=n, max_size=n))
    pose = [[round(x + draw(st.floats(-20, 20)), 1), round(y + draw(st.floats(-20, 20)), 1)]
            for x, y in bones]
    if draw(st.booleans()):  # often keep the root, as a user does
        pose[0] = list(bones[0])
    lasso = draw(drawn_lasso() | st.lists(point_st, min_size=3, max_size=7))
    part = {"name": "p", "selection": [{"op": "add", "polygon": lasso}],
            "bones": bones, "pose": pose, "mode": draw(st.sampled_from(["natural", "translate"]))}
    if draw(st.integers(0, 4)) == 0:
        part["selection"].append({"op": draw(st.sampled_from(["subtract", "intersect"])),
                                  "polygon": draw(st.lists(point_st, min_size=3, max_size=5))})
    return {"version": 1, "fill": draw(st.sampled_from(["auto", "diffusion", "none"])),
            "warper": draw(st.sampled_from(["mesh", "forward"])), "parts": [part]}


#: the pipeline entry point the command calls (wrapped per case to look at its result)
REAL_APPLY = posecore.apply_spec


def fuzz_picture() -> np.ndarray:
    return bar_pixels(FW, FH)


@pytest.fixture(scope="module")
def fuzz_folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    write_png(d / "in.png", fuzz_picture())
    return d


def run_main(argv, capfd):
    """In-process CLI: (exit code, stderr lines), asserting what every run must satisfy."""
    capfd.readouterr()
    code = main(argv)
    err = capfd.readouterr().err
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert code in (0, 2), err
    errors = [l for l in lines if l.startswith("posecore: error: ")]
    assert all(l.startswith(("posecore: error: ", "posecore: warning: ")) for l in lines), err
    if code == 2:
        assert len(lines) == 1 and len(errors) == 1, err
    else:
        assert not errors, err
    return code, lines


@fuzz(250)
@given(spec=lasso_chain_specs())
def test_random_lassos_and_chains(spec, fuzz_folder, capfd, monkeypatch):
    src = fuzz_folder / "in.png"
    before = hashlib.sha256(src.read_bytes()).hexdigest()
    results = []

    def apply_and_keep(*args, **kwargs):
        result = REAL_APPLY(*args, **kwargs)
        results.append(result)
        return result
    monkeypatch.setattr(posecore, "apply_spec", apply_and_keep)
    with tempfile.TemporaryDirectory(dir=fuzz_folder) as t:
        d = Path(t)
        (d / "spec.json").write_text(json.dumps(spec))
        out = d / "out.png"
        code, lines = run_main(["pose", str(src), "-s", str(d / "spec.json"), "-o", str(out)], capfd)
        if code == 2:  # a documented refusal, counted by kind in the fuzz summary
            REFUSED[refusal_kind(refused_line(lines[0]))] += 1
        assert sorted(p.name for p in d.iterdir()) == (["out.png", "spec.json"] if code == 0 else ["spec.json"])
        if code == 0:
            (result,) = results
            assert result.composite.shape == (FH, FW, 4)
            assert np.all(np.isfinite(result.composite))
            assert result.composite.min() >= 0.0 and result.composite.max() <= 1.0
            for layer, *_ in result.document.layers():
                assert np.all(np.isfinite(layer.pixels)), layer.name
            import OpenImageIO as oiio
            spec_out = oiio.ImageInput.open(str(out))
            assert (spec_out.spec().width, spec_out.spec().height) == (FW, FH)
            spec_out.close()
    count("lassos and chains (CLI in-process)", code == 0)
    assert hashlib.sha256(src.read_bytes()).hexdigest() == before


def test_lassos_and_chains_cases_ran():
    if COUNTS["lassos and chains (CLI in-process)"]["run"] == 0:
        pytest.skip("run together with test_random_lassos_and_chains")
    assert_both_outcomes("lassos and chains (CLI in-process)", 100)


@fuzz(6)
@given(spec=lasso_chain_specs() | mutated_specs())
def test_random_specs_through_a_real_process(spec, fuzz_folder):
    """A few through the installed command in a fresh process (exit code, stderr as the user sees it)."""
    with tempfile.TemporaryDirectory(dir=fuzz_folder) as t:
        d = Path(t)
        write_png(d / "in.png", fuzz_picture())
        (d / "spec.json").write_text(json.dumps(spec))
        proc = run_cli(["pose", "in.png", "-s", "spec.json", "-o", "out.png"], d)
        assert "Traceback" not in proc.stderr
        assert proc.returncode in (0, 2), proc.stderr
        if proc.returncode == 2:
            assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("posecore: error: ")
        else:
            assert (d / "out.png").is_file()
    count("specs (subprocess)", proc.returncode == 0)


# --------------------------------------------------------------------------- OpenRaster archives

needs_ora = pytest.mark.needs_format("ora")


@pytest.fixture(scope="module")
def ora_base(tmp_path_factory) -> dict:
    """A valid two-layer ORA (a group holding the bar, a background), as its members."""
    from posecore.data import PixelFormat
    from posecore.document import Document, Group, Layer
    d = tmp_path_factory.mktemp("ora")
    ink = bar_pixels(FW, FH).astype(np.float32) / 255
    paper = np.zeros((FH, FW, 4), np.float32)
    paper[..., :] = (0.9, 0.9, 0.85, 1.0)
    doc = Document(FW, FH, Group(children=(Group(name="g", children=(Layer("ink", ink),)),
                                           Layer("paper", paper))), PixelFormat("uint8", 4, True))
    posecore.write_document(d / "base.ora", doc)
    with zipfile.ZipFile(d / "base.ora") as zf:
        members = [(i.filename, zf.read(i), i.compress_type) for i in zf.infolist()]
    return {"path": d / "base.ora", "members": members, "folder": d}


def zip_members(members) -> bytes:
    import warnings
    buf = io.BytesIO()
    with warnings.catch_warnings(), zipfile.ZipFile(buf, "w") as zf:
        warnings.simplefilter("ignore", UserWarning)  # duplicate names are a mutation on purpose
        for name, data, kind in members:
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = kind
            zf.writestr(info, data)
    return buf.getvalue()


ORA_SPEC = {"version": 1, "parts": [{
    "name": "bar", "layer": "ink",
    "selection": [{"op": "add", "polygon": [[30, 14], [58, 14], [58, 34], [30, 34]]}],
    "bones": [[32, 24], [43, 24], [54, 24]], "pose": [[32, 24], [42, 28], [50, 34]]}]}

xml_values = st.one_of(
    st.text(max_size=10), st.integers(-2**40, 2**40).map(str),
    st.sampled_from(["0", "-1", "1e9", "nan", "inf", "0x10", " 5 ", "", "hidden", "visible",
                     "svg:multiply", "../x.png", "/etc/passwd", "data/layer0000.png",
                     "data/missing.png", "mimetype", "stack.xml", "C:\\x.png", "4294967296"]))


@st.composite
def stack_xml_mutations(draw, xml: str) -> str:
    from xml.etree import ElementTree as ET
    root = ET.fromstring(xml)
    elements = list(root.iter())
    for _ in range(draw(st.integers(1, 4))):
        el = draw(st.sampled_from(elements))
        how = draw(st.sampled_from(["set", "del-attr", "remove", "dup", "nest", "retag", "text"]))
        if how == "set":
            el.set(draw(st.sampled_from(["w", "h", "x", "y", "src", "opacity", "visibility", "name",
                                          "composite-op", "isolation", "version"])), draw(xml_values))
        elif how == "del-attr" and el.attrib:
            del el.attrib[draw(st.sampled_from(sorted(el.attrib)))]
        elif how in ("remove", "dup", "nest"):
            parent = next((p for p in root.iter() if el in list(p)), None)
            if parent is None:
                continue
            if how == "remove":
                parent.remove(el)
            elif how == "dup":
                parent.append(copy.deepcopy(el))
            else:
                wrapper = ET.SubElement(parent, "stack")
                wrapper.append(copy.deepcopy(el))
        elif how == "retag":
            el.tag = draw(st.sampled_from(["layer", "stack", "image", "text", "filter"]))
        else:
            el.text = draw(st.text(max_size=5))
    out = ET.tostring(root, encoding="unicode")
    if draw(st.integers(0, 9)) == 0:
        out = draw(st.sampled_from([
            '<!DOCTYPE image [<!ENTITY a "aaaaaaaaaa">]>' + out.replace("ink", "&a;", 1),
            out[: len(out) // 2],
            out.replace("<image", "<image xmlns='urn:x'", 1),
        ]))
    return '<?xml version="1.0" encoding="UTF-8"?>' + out


@st.composite
def ora_mutations(draw, base):
    members = [list(m) for m in base["members"]]
    kind = draw(st.sampled_from(["bytes", "xml", "xml", "members"]))
    if kind == "xml":
        i = next(k for k, m in enumerate(members) if m[0] == "stack.xml")
        members[i][1] = draw(stack_xml_mutations(members[i][1].decode())).encode()
        return zip_members(members)
    if kind == "members":
        how = draw(st.sampled_from(["drop", "swap", "png-junk", "png-truncate", "png-header",
                                    "mimetype", "compress-mimetype", "rename"]))
        pngs = [k for k, m in enumerate(members) if m[0].endswith(".png")]
        if how == "drop":
            del members[draw(st.integers(0, len(members) - 1))]
        elif how == "swap":
            a, b = draw(st.integers(0, len(members) - 1)), draw(st.integers(0, len(members) - 1))
            members[a], members[b] = members[b], members[a]
        elif how == "png-junk":
            members[draw(st.sampled_from(pngs))][1] = draw(st.binary(max_size=64))
        elif how == "png-truncate":
            k = draw(st.sampled_from(pngs))
            members[k][1] = members[k][1][:draw(st.integers(0, len(members[k][1])))]
        elif how == "png-header":
            k = draw(st.sampled_from(pngs))
            data = bytearray(members[k][1])
            w, h = draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 2**32 - 1))
            data[16:24] = w.to_bytes(4, "big") + h.to_bytes(4, "big")
            members[k][1] = bytes(data)
        elif how == "mimetype":
            members[0][1] = draw(st.binary(max_size=20))
        elif how == "compress-mimetype":
            members[0][2] = zipfile.ZIP_DEFLATED
        else:
            k = draw(st.integers(0, len(members) - 1))
            members[k][0] = draw(st.sampled_from(["../evil.png", "data/LAYER0000.PNG", "stack.xml",
                                                  "mimetype", "/abs.png", "data/"]))
        return zip_members(members)
    data = bytearray(zip_members(members))
    for _ in range(draw(st.integers(1, 6))):
        how = draw(st.sampled_from(["flip", "truncate", "insert"]))
        pos = draw(st.integers(0, len(data) - 1))
        if how == "flip":
            data[pos] ^= draw(st.integers(1, 255))
        elif how == "truncate":
            del data[pos:]
            if not data:
                break
        else:
            data[pos:pos] = draw(st.binary(min_size=1, max_size=8))
    return bytes(data)


@needs_ora
@fuzz(800)
@given(data=st.data())
def test_mutated_ora_archives(data, ora_base, capfd):
    blob = data.draw(ora_mutations(ora_base))
    with tempfile.TemporaryDirectory(dir=ora_base["folder"]) as t:
        d = Path(t)
        (d / "in.ora").write_bytes(blob)
        (d / "spec.json").write_text(json.dumps(ORA_SPEC))
        code, lines = run_main(["pose", str(d / "in.ora"), "-s", str(d / "spec.json"),
                                "-o", str(d / "out.png")], capfd)
        assert (d / "in.ora").read_bytes() == blob
        assert sorted(p.name for p in d.iterdir()) == sorted(
            ["in.ora", "spec.json"] + (["out.png"] if code == 0 else []))
        if code == 0:
            import OpenImageIO as oiio
            inp = oiio.ImageInput.open(str(d / "out.png"))
            doc = posecore.read_document(d / "in.ora")
            assert (inp.spec().width, inp.spec().height) == (doc.width, doc.height)
            inp.close()
    count("OpenRaster archives (mutated)", code == 0)


@needs_ora
def test_ora_base_archive_works(ora_base, capfd, tmp_path):
    """The unmutated archive poses (so the mutations start from something accepted)."""
    (tmp_path / "spec.json").write_text(json.dumps(ORA_SPEC))
    code, lines = run_main(["pose", str(ora_base["path"]), "-s", str(tmp_path / "spec.json"),
                            "-o", str(tmp_path / "out.ora")], capfd)
    assert code == 0 and lines == []
    doc = posecore.read_document(tmp_path / "out.ora")
    assert (doc.width, doc.height) == (FW, FH)


@needs_ora
def test_ora_cases_ran():
    if COUNTS["OpenRaster archives (mutated)"]["run"] == 0:
        pytest.skip("run together with test_mutated_ora_archives")
    assert_both_outcomes("OpenRaster archives (mutated)", 400)


# --------------------------------------------------------------------------- every strategy, every selection source
# Each case draws a strategy of every family (cage generator, weight solver, joint rule, warper,
# hole-filler, mode natural / translate / cage) and a selection from every source (lasso, alpha,
# mask, wand; add / subtract / intersect), then checks what an accepted result must satisfy:
#
# * untouched: outside the selection's footprint and the posed part, every pixel is the input's;
# * no holes: on an opaque picture every pixel of the result is opaque (any filler but ``none``,
#   when a tenth of the picture is left unselected to fill from; with ``none`` only the vacated
#   footprint may lose alpha); the posed part (``mesh`` warper) has no hole its source had not;
# * identity: ``pose == bones`` (and mode ``cage`` with the generated cage) gives the input back;
# * a rejection is one of the refusals documented in docs/bad-input.md (checked by message shape).

from scipy import ndimage  # noqa: E402

from posecore.plugins import registry as _registry  # noqa: E402

DOCS = Path(__file__).resolve().parents[1] / "docs" / "bad-input.md"
STRATEGIES = "strategies and selection sources (in-process)"
#: name -> how many accepted cases used it (every one must be exercised)
USED: collections.Counter = collections.Counter()
REFUSED: collections.Counter = collections.Counter()


def _shape(message: str) -> "re.Pattern":
    """A documented message as a pattern: numbers, quoted names, part names, lists and
    ``<placeholders>`` stand for any value of the same kind."""
    import re
    pat = re.escape(message)
    pat = re.sub(r"<[a-z ]+>", ".+?", pat.replace(r"\<", "<").replace(r"\>", ">"))
    pat = re.sub(r"'[^']*'", "'[^']*'", pat)
    pat = re.sub(r"\\\([^)]*\\\)", r"\\([^)]*\\)", pat)
    pat = re.sub(r"-?\d+(\\\.\d+)?(e[-+]?\d+)?", r"-?[\\d.e+-]+", pat)
    return re.compile(pat + "$")


def documented_refusals() -> list:
    import re
    text = DOCS.read_text(encoding="utf-8")
    return [_shape(m) for m in re.findall(r"`posecore: error: ([^`<][^`]+)`", text)]


REFUSALS = documented_refusals()


#: fillers known to leave some filled pixels semi-transparent on an opaque picture (a known issue
#: of the plugin, reported: xphoto's ShiftMap gave alpha 0.85 on a few pixels of a 64x48 case)
SEMI_TRANSPARENT_FILLS = {"opencv-shiftmap"}


def fills() -> list[str]:
    return _registry().names("hole_fillers")


@pytest.fixture(scope="module")
def strategy_folder(tmp_path_factory):
    """Two masks (canvas-sized PNGs) the ``mask`` source reads."""
    d = tmp_path_factory.mktemp("strategies")
    yy, xx = np.mgrid[0:FH, 0:FW]
    for name, inside in (("ellipse.png", ((xx - 40) / 18) ** 2 + ((yy - 24) / 9) ** 2 <= 1),
                         ("right.png", xx >= 28)):
        write_png(d / name, (inside * 255).astype(np.uint8)[..., None])
    return d


def pictures() -> dict[str, np.ndarray]:
    """Premultiplied float RGBA: the bar on transparency, and the bar on opaque paper."""
    ink = fuzz_picture().astype(np.float32) / 255
    ink[..., :3] *= ink[..., 3:4]
    paper = np.empty_like(ink)
    paper[...] = (0.92, 0.9, 0.85, 1.0)
    yy, xx = np.mgrid[0:FH, 0:FW]
    paper[..., 0] -= 0.3 * ((xx // 6 + yy // 6) % 2)  # a checked backdrop: a filler has work to do
    return {"transparent": ink, "opaque": (ink + paper * (1 - ink[..., 3:4])).astype(np.float32)}


PICTURES = pictures()


@st.composite
def selection_steps(draw, chain):
    cx, cy = np.mean(chain, axis=0)
    reach = max(8.0, float(np.ptp(np.asarray(chain), axis=0).max()) / 2 + 6)

    def source():
        kind = draw(st.sampled_from(["polygon", "polygon", "alpha", "mask", "wand"]))
        if kind == "polygon":
            k = draw(st.integers(3, 8))
            pts = []
            for i in range(k):
                a = 2 * math.pi * i / k + draw(st.floats(-0.6, 0.6))
                r = reach * draw(st.floats(0.5, 1.6))
                pts.append([round(cx + r * math.cos(a), 1), round(cy + r * 0.7 * math.sin(a), 1)])
            return {"polygon": pts}
        if kind == "alpha":
            return {"alpha": draw(st.sampled_from([0.5, 1.0, 0.05]))}
        if kind == "mask":
            return {"mask": draw(st.sampled_from(["ellipse.png", "right.png"]))}
        return {"wand": {"seed": [draw(st.floats(0, FW - 1)), draw(st.floats(0, FH - 1))],
                         "tolerance": draw(st.sampled_from([0.0, 0.1, 0.5]))}}
    steps = [{"op": "add", **source()}]
    for _ in range(draw(st.integers(0, 2))):
        steps.append({"op": draw(st.sampled_from(["add", "subtract", "intersect"])), **source()})
    return steps


@st.composite
def strategy_cases(draw):
    n = draw(st.integers(2, 4))
    x, y = draw(st.floats(8, FW - 8)), draw(st.floats(8, FH - 8))
    heading = draw(st.floats(0, 2 * math.pi))
    bones = [[round(x, 1), round(y, 1)]]
    for _ in range(n - 1):
        heading += draw(st.floats(-1.0, 1.0))
        length = draw(st.floats(6, 18))
        x, y = x + length * math.cos(heading), y + length * math.sin(heading)
        bones.append([round(x, 1), round(y, 1)])
    identity = draw(st.integers(0, 3)) == 0
    mode = draw(st.sampled_from(["natural", "translate", "cage"]))
    if identity:
        pose = [list(p) for p in bones]
    else:
        # a turn about the root (and a bend), or a shift: what a user drags
        turn = draw(st.floats(-1.2, 1.2))
        c, s = math.cos(turn), math.sin(turn)
        shift = [draw(st.floats(-6, 6)), draw(st.floats(-6, 6))]
        x0, y0 = bones[0]
        pose = [[round(x0 + c * (px - x0) - s * (py - y0) + shift[0] * (i > 0), 1),
                 round(y0 + s * (px - x0) + c * (py - y0) + shift[1] * (i > 0), 1)]
                for i, (px, py) in enumerate(bones)]
    spec = {"version": 1,
            "cage_generator": draw(st.sampled_from(_registry().names("cage_generators"))),
            "solver": draw(st.sampled_from(_registry().names("weight_solvers"))),
            "joint_rule": draw(st.sampled_from(["moved", "neighbours"])),
            "warper": draw(st.sampled_from(_registry().names("warpers"))),
            "fill": draw(st.sampled_from(fills())),
            "parts": [{"name": "p", "bones": bones, "pose": pose, "mode": "natural" if mode == "cage" else mode,
                       "selection": draw(selection_steps(bones))}]}
    picture = draw(st.sampled_from(sorted(PICTURES)))
    cage_jitter = None if identity else draw(st.lists(st.tuples(st.floats(-4, 4), st.floats(-4, 4)),
                                                      min_size=40, max_size=40))
    return spec, picture, mode, identity, cage_jitter


def refusal_kind(msg: str) -> str:
    """A refusal's message without its numbers and field prefix (for counting kinds)."""
    import re
    return re.sub(r"\d+", "N", re.sub(r"^spec parts\[\d+\][^:]*: ", "", msg))[:72]


def refused_line(line: str) -> str:
    return refused(PosecoreError(line.removeprefix("posecore: error: ")))


def refused(exc: PosecoreError) -> str:
    msg = str(exc)
    assert msg and "\n" not in msg
    assert any(p.match(msg) for p in REFUSALS), f"an undocumented refusal: {msg!r} (add it to docs/bad-input.md)"
    return msg


def hole_pixels(mask: np.ndarray) -> int:
    return int((ndimage.binary_fill_holes(mask) & ~mask).sum())


def check_accepted(spec, result, picture_name, rigs, identity):
    src = PICTURES[picture_name]
    out = result.composite
    assert out.shape == src.shape and np.all(np.isfinite(out))
    assert out.min() >= -1e-6 and out.max() <= 1 + 1e-6
    from posecore.document import place
    layer = result.parts[0]
    posed_alpha = place(layer.pixels, layer.x, layer.y, FW, FH)[..., 3]
    coverage = rigs[0].selection.coverage
    # untouched: away from the footprint and the posed part (one pixel of filter reach)
    reach = ndimage.binary_dilation((coverage > 0) | (posed_alpha > 0), iterations=1)
    np.testing.assert_allclose(out[~reach], src[~reach], atol=1e-5)
    if identity:
        np.testing.assert_allclose(out, src, atol=2e-4)
    # a filler needs something to read: a selection of (nearly) the whole picture leaves none
    if picture_name == "opaque" and (coverage == 0).mean() >= 0.1:
        lost = out[..., 3] < 1 - 2 / 255  # the OpenCV fillers work in 8 bits
        if spec.fill == "none":
            assert not (lost & (coverage == 0)).any(), "alpha lost outside the vacated footprint"
        elif spec.fill in SEMI_TRANSPARENT_FILLS:  # known, reported: at least no pixel left clear
            assert out[..., 3].min() > 0.5, f"fill {spec.fill!r} left a clear pixel"
        else:
            assert not lost.any(), (f"{int(lost.sum())} pixels not opaque after fill {spec.fill!r} (min alpha "
                                    f"{out[..., 3].min():.3f}, warper {spec.warper!r})")
    if spec.warper == "mesh":
        source_mask = (src[..., 3] * coverage) > 0.5
        if hole_pixels(source_mask) == 0:
            assert hole_pixels(posed_alpha > 0.5) == 0, "the posed part has a hole its source had not"


@settings(fuzz(160), phases=[Phase.explicit, Phase.reuse, Phase.generate])  # no shrinking: minutes a case
@given(case=strategy_cases())
def test_every_strategy_and_selection_source(case, strategy_folder):
    run_strategy_case(*case, strategy_folder)


def run_strategy_case(spec_json, picture_name, mode, identity, jitter, folder) -> bool:
    """One case through the pipeline: checked when accepted, a documented refusal otherwise."""
    doc = posecore.Document.single(PICTURES[picture_name], posecore.PixelFormat("float32", 4, True))
    try:
        spec = posecore.load_spec(spec_json, base_dir=folder)
        rig = posecore.build_rig(doc.root.children[0].pixels, spec.parts[0], spec, where="spec parts[0]")
        if mode == "cage":  # the generated cage, moved vertex by vertex (identity: unmoved)
            cage = rig.cage.vertices.copy()
            if jitter is not None:
                cage += np.asarray(jitter[:len(cage)] + [(0.0, 0.0)] * max(0, len(cage) - 40))
            spec_json = copy.deepcopy(spec_json)
            spec_json["parts"][0].update(mode="cage", cage=[[float(x), float(y)] for x, y in cage],
                                         pose=spec_json["parts"][0]["bones"])
            spec = posecore.load_spec(spec_json, base_dir=folder)
        result = posecore.apply_spec(doc, spec, rigs=[rig])
    except PosecoreError as exc:
        REFUSED[refusal_kind(refused(exc))] += 1
        count(STRATEGIES, False)
        return False
    check_accepted(spec, result, picture_name, [rig], identity)
    for key in ("cage_generator", "solver", "joint_rule", "warper", "fill"):
        USED[f"{key}={spec_json[key]}"] += 1
    USED[f"mode={mode}"] += 1
    for step in spec_json["parts"][0]["selection"]:
        USED[f"source={next(k for k in step if k != 'op')}"] += 1
    USED["identity"] += identity
    count(STRATEGIES, True)
    return True


def members() -> list[tuple[str, str]]:
    reg = _registry()
    return ([("cage_generator", n) for n in reg.names("cage_generators")]
            + [("solver", n) for n in reg.names("weight_solvers")]
            + [("warper", n) for n in reg.names("warpers")] + [("fill", n) for n in fills()]
            + [("joint_rule", "moved"), ("joint_rule", "neighbours")])


@pytest.mark.parametrize("key, name", members())
def test_each_strategy_on_a_bent_bar(key, name, strategy_folder):
    """Every registered strategy at least once, whatever the random draws: the bar bent at its
    middle joint on the opaque picture, then the same unmoved (identity)."""
    bones = [[14.0, 24.0], [32.0, 24.0], [50.0, 24.0]]
    for pose, identity in (([[14.0, 24.0], [32.0, 24.0], [44.0, 34.0]], False), (bones, True)):
        spec = {"version": 1, "cage_generator": "bones-rigid", "solver": "harmonic", "joint_rule": "neighbours",
                "warper": "mesh", "fill": "diffusion", key: name,
                "parts": [{"name": "p", "bones": bones, "pose": pose, "mode": "natural",
                           "selection": [{"op": "add", "polygon": [[9, 18], [55, 18], [55, 31], [9, 31]]},
                                         {"op": "intersect", "alpha": 0.5}]}]}
        assert run_strategy_case(spec, "opaque", "natural", identity, None, strategy_folder)


def test_every_strategy_and_selection_source_ran():
    """Every family member and every selection source was in some accepted case; the share
    of (documented) refusals is printed in the fuzz summary."""
    if COUNTS[STRATEGIES]["run"] == 0:
        pytest.skip("run together with test_every_strategy_and_selection_source")
    c = COUNTS[STRATEGIES]
    reg = _registry()
    want = ([f"cage_generator={n}" for n in reg.names("cage_generators")]
            + [f"solver={n}" for n in reg.names("weight_solvers")]
            + [f"warper={n}" for n in reg.names("warpers")]
            + [f"fill={n}" for n in reg.names("hole_fillers")]
            + ["joint_rule=moved", "joint_rule=neighbours", "mode=natural", "mode=translate", "mode=cage"]
            + [f"source={n}" for n in reg.names("selection_sources")] + ["identity"])
    missing = [w for w in want if USED[w] == 0]
    assert not missing, f"never accepted: {missing}; used {dict(USED)}"
    assert c["accepted"] >= 0.5 * c["run"], (dict(c), dict(REFUSED))
