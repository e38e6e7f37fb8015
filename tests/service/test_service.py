"""The posecore service: a real worker process (``python -m posecore.service``) driven through the
standard-library client, as the Krita and GIMP adapters drive it."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import posecore
from posecore.data import PixelFormat
from posecore.formats import read_straight
from posecore.pixels import over, to_working
from posecore.selection import select
from posecore.service import client_source
from posecore.service.client import Client, ServiceError

from helpers import SAMPLES

ORDER = {"RGBA": [0, 1, 2, 3], "BGRA": [2, 1, 0, 3]}
SCALE = {"uint8": 255, "uint16": 65535}
NP = {"uint8": np.uint8, "uint16": np.uint16, "half": np.float16, "float": np.float32}


class App:
    """What an application holds: a layer in its own storage format, read back by rectangles."""

    def __init__(self, straight: np.ndarray, fmt: dict, offset=(0, 0), canvas=None):
        h, w = straight.shape[:2]
        W, H = canvas or (w, h)
        full = np.zeros((H, W, 4), np.float32)
        full[offset[1]:offset[1] + h, offset[0]:offset[0] + w] = straight
        dtype = fmt["dtype"]
        if dtype in SCALE:
            stored = np.rint(full * SCALE[dtype]).astype(NP[dtype])
        else:
            stored = full.astype(NP[dtype])
        self.stored = np.ascontiguousarray(stored[..., ORDER[fmt["order"]]])
        self.fmt, self.size, self.offset = fmt, (W, H), offset
        self.read_pixels = 0

    def read(self, x, y, w, h):
        self.read_pixels += w * h
        return self.stored[y:y + h, x:x + w].tobytes()

    def working(self, data, rect):
        x, y, w, h = rect
        values = np.frombuffer(data, NP[self.fmt["dtype"]]).reshape(h, w, 4)[..., ORDER[self.fmt["order"]]]
        return to_working(values, PixelFormat(self.fmt["dtype"], 4, True))

    def open(self, client, key="L"):
        client.open_layer(key, self.size, self.fmt)


def kid():
    straight, _ = read_straight(SAMPLES / "kid_01.png")
    return straight


def kid_spec():
    return posecore.load_spec(SAMPLES / "kid_01.pose.json")


def selection_bytes(coverage, offset=(0, 0)):
    q = np.rint(np.clip(coverage, 0, 1) * 255).astype(np.uint8)
    ys, xs = np.nonzero(q)
    x0, y0, x1, y1 = xs.min(), ys.min(), xs.max() + 1, ys.max() + 1
    return (int(x0 + offset[0]), int(y0 + offset[1]), int(x1 - x0), int(y1 - y0)), q[y0:y1, x0:x1].tobytes()


def shifted(points, offset):
    return [(x + offset[0], y + offset[1]) for x, y in points]


@pytest.fixture(scope="module")
def client():
    c = Client(sys.executable)
    yield c
    c.close()


def rig_kid(client, app, key="L"):
    """Rig both arms of the sample through the service; the parts as apply/preview want them."""
    spec = kid_spec()
    layer = to_working(kid(), PixelFormat("float", 4, True))
    app.open(client, key)
    items = []
    for i, part in enumerate(spec.parts):
        rect, data = selection_bytes(select(layer, part.selection).coverage, app.offset)
        reply = client.rig(key, f"{key}{i}", part.name, shifted(part.bones, app.offset), rect, data, app.read)
        assert len(reply["cage"]) >= 8
        items.append({"part": f"{key}{i}", "joints": shifted(part.pose, app.offset), "mode": part.mode,
                      "name": part.name})
    return items


def composite(app, result):
    """The picture the application shows: the filled window over the layer, the parts over that."""
    canvas = app.working(app.stored.tobytes(), (0, 0, *app.size))
    for lay in reversed(result["layers"]):  # filled first, then the parts bottom to top
        x, y, w, h = lay["rect"]
        pixels = app.working(lay["pixels"], lay["rect"])
        canvas[y:y + h, x:x + w] = pixels if lay["role"] == "filled" else over(pixels, canvas[y:y + h, x:x + w])
    return canvas


# ---------------------------------------------------------------------- the client

def test_the_client_is_one_standard_library_file_for_python_3_8():
    src = client_source()
    tree = ast.parse(src.read_text(), feature_version=(3, 8))
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level == 0}
    assert imported <= set(sys.stdlib_module_names), imported - set(sys.stdlib_module_names)
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level > 0]
    # loaded on its own, as a plug-in does, it pulls in neither posecore nor numpy
    code = ("import importlib.util, sys; s = importlib.util.spec_from_file_location('posecore_client', "
            f"{str(src)!r}); m = importlib.util.module_from_spec(s); s.loader.exec_module(m); "
            "print(sorted(k for k in sys.modules if k.split('.')[0] in ('numpy', 'posecore', 'scipy')))")
    out = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_hello_reports_posecores_own_choices(client):
    from dataclasses import fields
    from posecore import plugins
    from posecore.spec import MODES, Spec
    info = client.info
    assert info["protocol"] == 1 and info["posecore"] == posecore.__version__
    assert info["fills"] == list(plugins.registry().names("hole_fillers"))
    assert info["default_fill"] == next(f.default for f in fields(Spec) if f.name == "fill")
    assert info["modes"] == list(MODES)


# ---------------------------------------------------------------------- results

@pytest.mark.parametrize("fmt", [{"dtype": "uint8", "order": "BGRA"}, {"dtype": "uint16", "order": "BGRA"},
                                 {"dtype": "float", "order": "RGBA"}])
def test_apply_through_the_service_matches_the_full_canvas_pipeline(client, fmt):
    app = App(kid(), fmt)
    items = rig_kid(client, app, key="apply-" + fmt["dtype"])
    result = client.apply("apply-" + fmt["dtype"], items, None, app.read, name="kid")
    roles = [(lay["role"], lay["name"]) for lay in result["layers"]]
    assert roles == [("part", "right arm"), ("part", "left arm"), ("filled", "kid (filled)")]
    ref = posecore.apply_spec(posecore.Document.single(
        to_working(kid(), PixelFormat("float", 4, True)), name="kid"), kid_spec())
    # each 8-bit layer is rounded once (half a step), the composite of three at most 1.5 steps;
    # the rigs' meshes are built in window coordinates, which moves some mesh vertices a
    # little (Triangle's refinement depends on the coordinates' low bits): a few pixels differ more
    diff = np.abs(composite(app, result) - ref.composite).max(axis=2)
    assert (diff > 1.5 / 255 + 1e-6).mean() < 1e-4, (diff > 1.5 / 255 + 1e-6).sum()
    assert diff.max() < 6 / 255
    assert (np.abs(ref.composite - app.working(app.stored.tobytes(), (0, 0, *app.size))).max(axis=2)
            > 0.1).sum() > 1000  # the arms moved
    client.drop(layer="apply-" + fmt["dtype"])


def test_preview_shows_what_apply_without_fill_makes_over_the_changed_rectangle(client):
    from posecore.pixels import disjoint_over
    fmt = {"dtype": "uint8", "order": "BGRA"}
    app = App(kid(), fmt)
    items = rig_kid(client, app, key="preview")
    first = client.preview("preview", items, app.read)
    x, y, w, h = first["rect"]
    got = app.working(first["pixels"], first["rect"])
    # what Apply without a fill makes, from the same rigs - except that Apply clears the whole
    # vacated area, where the preview keeps what a soft selection edge left of the part
    unfilled = composite(app, client.apply("preview", items, "none", app.read, name="kid"))[y:y + h, x:x + w]
    from scipy import ndimage
    differs = np.abs(got - unfilled).max(axis=2) > 1.5 / 255 + 1e-6
    layer = to_working(kid(), PixelFormat("float", 4, True))
    lassos = np.zeros(layer.shape[:2], bool)
    for p in kid_spec().parts:
        lassos |= select(layer, p.selection).coverage > 0
    edges = ndimage.binary_dilation(lassos, iterations=5) & ~ndimage.binary_erosion(lassos, iterations=5)
    assert not (differs & ~edges[y:y + h, x:x + w]).any() and differs.sum() < 100
    # independently: the layer with both arms taken off, the posed arms over it (disjoint-over)
    spec = kid_spec()
    rigs = [posecore.build_rig(layer, p, spec) for p in spec.parts]
    expect = layer.copy()
    for r in rigs:
        expect *= 1 - r.selection.coverage[..., None]
    for r, p in zip(rigs, spec.parts):
        patch = posecore.pose_part(r, p.pose, p.mode).patch
        expect = disjoint_over(posecore.document.place(patch.pixels, patch.x, patch.y, *app.size), expect)
    expect = np.clip(expect, 0, 1)
    diff = np.abs(got - expect[y:y + h, x:x + w]).max(axis=2)
    assert (diff > 1.5 / 255).mean() < 1e-3 and diff.max() < 6 / 255  # meshes in window coordinates
    changed = np.abs(expect - layer).max(axis=2) > 6 / 255
    inside = np.zeros_like(changed)
    inside[y:y + h, x:x + w] = True
    assert changed.sum() > 1000 and not (changed & ~inside).any()  # nothing changed outside it
    # the next frame sends only what moved: the left arm's posed box now and before
    moved = [dict(items[0], joints=[(jx + 3, jy) for jx, jy in items[0]["joints"]]), items[1]]
    second = client.preview("preview", moved, app.read)
    assert second["rect"][2] * second["rect"][3] < 0.5 * w * h
    back = client.preview("preview", items, app.read)
    bx, by, bw, bh = back["rect"]
    assert x <= bx and y <= by and bx + bw <= x + w and by + bh <= y + h
    again = np.frombuffer(first["pixels"], np.uint8).reshape(h, w, 4)[by - y:by - y + bh, bx - x:bx - x + bw]
    assert (np.frombuffer(back["pixels"], np.uint8).reshape(bh, bw, 4) == again).all()
    client.drop(layer="preview")


def test_the_service_reads_only_windows_so_a_big_canvas_costs_what_a_small_one_does(client):
    fmt = {"dtype": "uint8", "order": "BGRA"}
    small = App(kid(), fmt, offset=(700, 700), canvas=(2200, 2600))  # 5.7 MP
    big = App(kid(), fmt, offset=(1500, 2100), canvas=(4096, 4096))  # 16.8 MP
    results = []
    for key, app in (("small", small), ("big", big)):
        items = rig_kid(client, app, key=key)
        client.preview(key, items, app.read)
        results.append(client.apply(key, items, None, app.read, name="kid"))
        client.drop(layer=key)
    assert big.read_pixels == small.read_pixels  # the same parts: the same windows
    assert big.read_pixels < 3 * 794 * 1123  # a few times the picture, a sixth of the canvas
    for a, b in zip(*(r["layers"] for r in results)):
        assert a["rect"][2:] == b["rect"][2:] and a["pixels"] == b["pixels"]
        assert [b["rect"][0] - a["rect"][0], b["rect"][1] - a["rect"][1]] == [800, 1400]


# ---------------------------------------------------------------------- messages

def test_bad_input_is_one_line_naming_the_part(client):
    app = App(np.zeros((60, 80, 4), np.float32), {"dtype": "uint8", "order": "BGRA"})
    app.open(client, "bad")
    with pytest.raises(ServiceError) as err:
        client.rig("bad", "b0", "left arm", [(10, 10), (40, 40)], (0, 0, 10, 10), bytes(100), app.read)
    assert str(err.value) == "left arm: the selection is empty: select the body part first"
    assert err.value.kind == "input"
    with pytest.raises(ServiceError) as err:
        client.rig("bad", "b0", "left arm", [(10, 10), (10, 10)], (0, 0, 10, 10), b"\xff" * 100, app.read)
    assert "left arm.bones[1]: repeats joint 0" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ServiceError, match="unknown part 'nope'"):
        client.pose("nope", [(1, 1), (2, 2)])
    client.drop(layer="bad")


def test_a_pose_that_folds_the_cage_warns_in_words(client):
    app = App(kid(), {"dtype": "uint8", "order": "BGRA"})
    items = rig_kid(client, app, key="fold")
    left = items[0]
    (sx, sy), (ex, ey) = left["joints"][0], (205, 342)
    folded = dict(left, joints=[(sx, sy), (ex, ey), (300, 330), (340, 300)], mode="natural")
    assert client.pose(folded["part"], folded["joints"])["folded"]
    result = client.apply("fold", [folded], "none", app.read, name="kid")
    assert any("left arm: the pose folds the cage over itself" in w for w in result["warnings"]), result["warnings"]
    client.drop(layer="fold")


def test_a_worker_that_dies_is_reported_and_leaves_no_shared_memory():
    c = Client(sys.executable)
    app = App(kid(), {"dtype": "uint8", "order": "BGRA"})
    c.open_layer("L", app.size, app.fmt, (0, 0, 50, 40), app.read(0, 0, 50, 40))
    names = [name for name in c._maps]
    assert names and all(Path("/dev/shm", n).exists() for n in names)
    c._proc.kill()
    c._proc.wait()
    with pytest.raises(ServiceError, match="posecore's worker stopped") as err:
        c.pose("x", [(0, 0), (1, 1)])
    assert err.value.kind == "internal"
    c.close()
    # the worker's resource tracker frees its blocks even when it is killed
    import time
    deadline = time.time() + 10
    while time.time() < deadline and any(Path("/dev/shm", n).exists() for n in names):
        time.sleep(0.1)
    assert not any(Path("/dev/shm", n).exists() for n in names)


def test_closing_frees_every_block():
    c = Client(sys.executable)
    app = App(kid(), {"dtype": "uint8", "order": "BGRA"})
    c.open_layer("L", app.size, app.fmt, (0, 0, 50, 40), app.read(0, 0, 50, 40))
    names = list(c._maps)
    assert names
    c.close()
    assert not any(Path("/dev/shm", n).exists() for n in names)
    assert not c.alive


def test_a_missing_python_is_a_clear_error():
    with pytest.raises(ServiceError, match="does not exist"):
        Client(os.path.join(os.sep, "no", "such", "python"))


# ---------------------------------------------------------------------- ready selections

def test_apply_spec_with_ready_selections_equals_the_specs_own_selections():
    from posecore.service.specs import ready_spec
    spec = kid_spec()
    layer = to_working(kid(), PixelFormat("float", 4, True))
    doc = posecore.Document.single(layer, name="kid")
    ready = ready_spec([{"name": p.name, "bones": p.bones, "pose": p.pose, "mode": p.mode} for p in spec.parts])
    assert all(p.selection == () for p in ready.parts)
    selections = [select(layer, p.selection) for p in spec.parts]
    a = posecore.apply_spec(doc, spec)
    b = posecore.apply_spec(doc, ready, selections=selections)
    assert np.array_equal(a.composite, b.composite)
    assert [lay.name for lay in b.parts] == ["left arm", "right arm"]


def test_ready_specs_refuse_bad_joints_naming_the_field():
    from posecore.service.specs import ready_spec
    with pytest.raises(posecore.PosecoreError, match=r"spec parts\[0\]\.pose: 1 joints, but bones has 2"):
        ready_spec([{"name": "arm", "bones": [(0, 0), (5, 5)], "pose": [(0, 0)]}])
    with pytest.raises(posecore.PosecoreError, match="spec fill: unknown fill 'sparkle'"):
        ready_spec([{"name": "arm", "bones": [(0, 0), (5, 5)], "pose": [(0, 0), (5, 6)]}], fill="sparkle")


@pytest.mark.parametrize("dtype", ["uint8", "uint16", "half", "float"])
def test_encoding_for_the_application_is_posecores_own_conversion(dtype):
    from posecore.pixels import from_working
    from posecore.service.windows import decode, encode
    rng = np.random.default_rng(7)
    px = rng.random((37, 53, 4), dtype=np.float32)
    px[..., 3][px[..., 3] < 0.2] = 0.0
    px[..., :3] *= px[..., 3:4]  # premultiplied
    px[0, 0] = (0.3, 0.2, 0.1, 1e-4)  # colour that rounds to a stored alpha of 0
    want = from_working(px, PixelFormat(dtype, 4, True))
    got = encode(px, {"dtype": dtype, "order": "BGRA"})
    assert got.dtype == want.dtype and np.array_equal(got, want[..., [2, 1, 0, 3]])
    back = decode(got.tobytes(), (0, 0, 53, 37), {"dtype": dtype, "order": "BGRA"})
    assert np.array_equal(encode(back, {"dtype": dtype, "order": "RGBA"}), want)


def test_a_split_preview_is_the_parts_alone_and_what_they_left(client):
    from posecore.pixels import over
    fmt = {"dtype": "uint8", "order": "BGRA"}
    app = App(kid(), fmt)
    items = rig_kid(client, app, key="split")
    whole = client.preview("split", items, app.read, full=True)
    split = client.preview("split", items, app.read, full=True, split=True)
    assert split["rect"] and split["base_rect"]
    layer = app.working(app.stored.tobytes(), (0, 0, *app.size))
    x, y, w, h = split["base_rect"]
    layer[y:y + h, x:x + w] = app.working(split["base_pixels"], split["base_rect"])  # the copy, parts off
    x, y, w, h = split["rect"]
    parts = app.working(split["pixels"], split["rect"])
    layer[y:y + h, x:x + w] = over(parts, layer[y:y + h, x:x + w])  # the posed parts' layer above it
    x, y, w, h = whole["rect"]
    diff = np.abs(layer[y:y + h, x:x + w] - app.working(whole["pixels"], whole["rect"])).max(axis=2)
    # src-over and disjoint-over differ only where a posed part's soft edge meets the rest
    assert (diff > 1.5 / 255).mean() < 0.01 and parts[..., 3].max() == 1.0
    client.drop(layer="split")


# ---------------------------------------------------------------------- animation

def test_animate_through_the_service_matches_posecore_animate(client):
    """Keys set on parts rigged through the service give the frames posecore animate gives."""
    from posecore import animate
    fmt = {"dtype": "uint8", "order": "RGBA"}
    app = App(kid(), fmt)
    wave = posecore.load_spec(SAMPLES / "kid_01.wave.json")
    layer = to_working(kid(), PixelFormat("float", 4, True))
    app.open(client, "anim")
    items = []
    for i, part in enumerate(wave.parts):
        rect, data = selection_bytes(select(layer, part.selection).coverage)
        client.rig("anim", f"anim{i}", part.name, part.bones, rect, data, app.read)
        items.append({"part": f"anim{i}", "name": part.name,
                      "keys": [{"t": k.t, "joints": k.pose, "mode": k.mode, "ease": k.ease} for k in part.keys]})
    fps = 6
    reply = client.animate("anim", items, fps=fps, read_layer=app.read, name="kid")
    ref = animate.prepare(posecore.Document.single(layer, name="kid"), wave, fps)
    assert len(reply["frames"]) == len(ref) == 12
    assert [f["duration_ms"] for f in reply["frames"]] == ref.durations()
    x, y, w, h = reply["window"]
    whole = app.working(app.stored.tobytes(), (0, 0, *app.size))
    moved = 0
    for got, want in zip(reply["frames"], ref.frames()):
        frame = whole.copy()
        frame[y:y + h, x:x + w] = app.working(got["pixels"], reply["window"])
        diff = np.abs(frame - want.composite).max(axis=2)
        # 8-bit rounding, and the window's mesh differs from the full canvas's in its low bits
        assert (diff > 1.5 / 255 + 1e-6).mean() < 2e-4, (got["t"], (diff > 1.5 / 255 + 1e-6).sum())
        moved += (np.abs(frame - whole).max(axis=2) > 0.1).sum()
    assert moved > 10_000  # the arms wave
    client.drop(layer="anim")


def test_animate_refuses_bad_keys_in_one_line(client):
    app = App(kid(), {"dtype": "uint8", "order": "RGBA"})
    items = rig_kid(client, app, key="badkeys")
    part = kid_spec().parts[0]
    keys = [{"t": 0.0, "joints": part.bones}, {"t": "soon", "joints": part.pose}]
    with pytest.raises(ServiceError) as err:
        client.animate("badkeys", [{"part": items[0]["part"], "name": "left arm", "keys": keys}],
                       read_layer=app.read)
    assert "\n" not in str(err.value) and "t" in str(err.value)
    with pytest.raises(ServiceError) as err:
        client.animate("badkeys", [{"part": items[0]["part"], "name": "left arm",
                                    "keys": [{"t": 0.0, "joints": part.bones[:2]}]}], read_layer=app.read)
    assert "left arm" in str(err.value) and "\n" not in str(err.value)
    client.drop(layer="badkeys")


def test_a_draft_at_the_views_step_is_the_frame_at_1_over_k(client):
    """``step`` k: the draft comes at 1/k over a rectangle on multiples of k, and is the full
    frame box-filtered to 1/k (up to the warp's own resampling at the edges); a request without
    ``step`` (a client that predates it) gets the full-resolution frame as before."""
    from posecore.service.drafts import reduce
    fmt = {"dtype": "uint8", "order": "BGRA"}
    app = App(kid(), fmt)
    items = rig_kid(client, app, key="step")
    moved = [dict(items[0], joints=[(jx + 9, jy - 5) for jx, jy in items[0]["joints"]]), items[1]]
    whole = client.preview("step", moved, app.read, full=True)
    old = client.preview("step", moved, app.read, full=True, draft=True)
    assert "step" not in old and len(old["pixels"]) == old["rect"][2] * old["rect"][3] * 4
    for k in (2, 3):
        draft = client.preview("step", moved, app.read, full=True, draft=True, step=k)
        x, y, w, h = draft["rect"]
        assert draft["step"] == k and x % k == y % k == w % k == h % k == 0
        assert len(draft["pixels"]) == (w // k) * (h // k) * 4
        got = app.working(draft["pixels"], (x, y, w // k, h // k))
        wx, wy, ww, wh = whole["rect"]  # the posed box at 1/k may differ by a pixel at 1/k
        assert max(abs(x - wx), abs(y - wy), abs(x + w - wx - ww), abs(y + h - wy - wh)) <= 2 * k
        want, (ox, oy) = reduce(app.working(whole["pixels"], whole["rect"]), (wx, wy), k)
        x0, y0 = max(ox, x // k) + 1, max(oy, y // k) + 1  # the overlap, less the cells cut by an edge
        x1 = min(ox + want.shape[1], (x + w) // k) - 1
        y1 = min(oy + want.shape[0], (y + h) // k) - 1
        assert (x1 - x0) * (y1 - y0) > 0.8 * got.shape[0] * got.shape[1]
        diff = np.abs(got[y0 - y // k:y1 - y // k, x0 - x // k:x1 - x // k]
                      - want[y0 - oy:y1 - oy, x0 - ox:x1 - ox]).max(axis=2)
        # the layer around the part is the same box filter; the part is warped from its own 1/k
        # copy (bilinear between coarser samples), which differs from the full warp filtered
        # down along its outlines only
        stats = ((diff > 8 / 255).mean(), float(diff.mean()), float(diff.max()))
        assert np.median(diff) == 0 and stats[0] < 0.06 and stats[1] < 0.01, stats
    with pytest.raises(ServiceError, match="step"):
        client.preview("step", moved, app.read, draft=True, step=0)
    client.drop(layer="step")
