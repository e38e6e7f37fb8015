"""Keyframes and ``posecore animate`` (issue 17): interpolation properties, the spec's keys,
the frames, and every output kind read back by Pillow / OpenImageIO."""
from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from posecore import animate as anim
from posecore import load_spec, read_document
from posecore.animate import EASING, chain_angles, frame_durations, frame_times, pose_at, spec_at
from posecore.batch import Job, pose_job, run_job
from posecore.animated_files import AnimateOptions
from posecore.errors import PosecoreError
from posecore.spec import Key, PartSpec
from test_bad_input import GOOD, bar_pixels, rotated, write_png

# --------------------------------------------------------------------------- interpolation


def chain(root, angles, lengths):
    """Joints from a root, absolute bone angles (radians) and lengths."""
    pts = [np.asarray(root, float)]
    for a, l in zip(angles, lengths):
        pts.append(pts[-1] + l * np.array([math.cos(a), math.sin(a)]))
    return tuple(tuple(p) for p in pts)


def part_with(keys) -> PartSpec:
    return PartSpec(name="p", selection=(), bones=keys[0].pose, pose=keys[0].pose, keys=tuple(keys))


angles = st.floats(-math.pi * 3, math.pi * 3, allow_nan=False)
lengths = st.floats(1.0, 200.0)


@settings(max_examples=150, deadline=None)
@given(st.integers(2, 6).flatmap(lambda n: st.tuples(
    st.lists(lengths, min_size=n - 1, max_size=n - 1),
    st.lists(angles, min_size=n - 1, max_size=n - 1),
    st.lists(angles, min_size=n - 1, max_size=n - 1),
    st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
    st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
    st.sampled_from(sorted(EASING)))))
def test_bones_keep_their_length_between_keys(case):
    ls, a0, a1, r0, r1, ease = case
    keys = [Key(0.0, chain(r0, a0, ls), ease=ease), Key(1.0, chain(r1, a1, ls))]
    part = part_with(keys)
    for t in np.linspace(0.0, 1.0, 41):
        joints, _ = pose_at(part, float(t))
        assert np.max(np.abs(chain_angles(joints)[2] - np.asarray(ls))) <= 1e-9


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(0.05, 2.0), angles, angles, st.sampled_from(sorted(EASING))),
                min_size=1, max_size=6))
def test_keys_are_hit_exactly(steps):
    keys, t = [], 0.0
    for dt, a, b, ease in steps:
        t += dt
        keys.append(Key(t, chain((10.0, 20.0), (a, b), (30.0, 20.0)), ease=ease))
    part = part_with(keys)
    for k in keys:
        assert pose_at(part, k.t)[0].tolist() == [list(p) for p in k.pose]
    assert pose_at(part, 0.0)[0].tolist() == [list(p) for p in keys[0].pose]        # before: the first
    assert pose_at(part, t + 5)[0].tolist() == [list(p) for p in keys[-1].pose]     # after: the last


@pytest.mark.parametrize("name", sorted(EASING))
def test_easing_is_monotone_from_0_to_1(name):
    u = np.linspace(0.0, 1.0, 2001)
    v = np.array([EASING[name](float(x)) for x in u])
    assert v[0] == 0.0 and v[-1] == 1.0
    assert np.all(np.diff(v) >= 0.0)
    assert np.all((v >= 0.0) & (v <= 1.0))


def test_angles_turn_the_short_way_about_the_parent():
    """170 deg to -170 deg passes through 180 (20 deg), not through 0 (340 deg)."""
    a, b = math.radians(170), math.radians(-170)
    part = part_with([Key(0.0, chain((0, 0), (a,), (10,))), Key(1.0, chain((0, 0), (b,), (10,)))])
    mid, _ = pose_at(part, 0.5)
    assert mid[1] == pytest.approx([-10.0, 0.0], abs=1e-9)
    # the angle is about the parent: a forearm keyed straight stays straight while the upper arm turns
    keys = [Key(0.0, chain((0, 0), (0.0, 0.0), (10, 10))), Key(1.0, chain((0, 0), (math.pi / 2, math.pi / 2), (10, 10)))]
    for t in np.linspace(0, 1, 11):
        j, _ = pose_at(part_with(keys), float(t))
        _, rel, _ = chain_angles(j)
        assert rel[1] == pytest.approx(0.0, abs=1e-12)
        assert np.linalg.norm(j[2]) == pytest.approx(20.0, abs=1e-9)    # joints lerped would shrink to 14.1


def test_step_holds_and_the_earlier_key_sets_mode_and_ease():
    a, b = chain((0, 0), (0.0,), (10,)), chain((0, 0), (1.0,), (10,))
    part = part_with([Key(0.0, a, mode="translate", ease="step"), Key(1.0, b, mode="natural")])
    for t in (0.0, 0.3, 0.999):
        joints, mode = pose_at(part, t)
        assert joints.tolist() == [list(p) for p in a] and mode == "translate"
    joints, mode = pose_at(part, 1.0)
    assert joints.tolist() == [list(p) for p in b] and mode == "natural"
    eased = part_with([Key(0.0, a, ease="ease-in"), Key(1.0, b)])
    assert chain_angles(pose_at(eased, 0.5)[0])[1][0] == pytest.approx(0.25)


def test_frame_times_and_durations():
    times = frame_times(2.0, 24)
    assert len(times) == 48 and times[0] == 0.0 and times[24] == 1.0 and times[-1] == 47 / 24
    once = frame_times(2.0, 24, loop=False)
    assert len(once) == 49 and once[-1] == 2.0
    assert frame_times(1.01, 24, loop=False)[-1] == 1.01           # played once: ends on the last key
    ms = frame_durations(48, 24)
    assert sum(ms) == 2000 and set(ms) <= {41, 42}
    cs = frame_durations(48, 24, 100)
    assert sum(cs) == 200 and set(cs) <= {4, 5}
    with pytest.raises(PosecoreError, match="over the cap"):
        frame_times(3600.0, 1000)


# --------------------------------------------------------------------------- the spec's keys

def keyed(keys=None, **part):
    spec = copy.deepcopy(GOOD)
    spec["parts"][0].pop("pose")
    spec["parts"][0]["keys"] = keys or [
        {"t": 0, "pose": GOOD["parts"][0]["bones"], "ease": "ease-in-out"},
        {"t": 0.5, "pose": rotated(25)},
        {"t": 1.0, "pose": rotated(-20), "mode": "translate"}]
    spec["parts"][0].update(part)
    return spec


def test_spec_keys_parse_and_round_trip():
    spec = load_spec(keyed())
    part = spec.parts[0]
    assert [k.t for k in part.keys] == [0.0, 0.5, 1.0]
    assert [k.ease for k in part.keys] == ["ease-in-out", "linear", "linear"]
    assert [k.mode for k in part.keys] == ["natural", "natural", "translate"]
    assert part.pose == part.keys[0].pose        # no "pose": the still is the first key
    assert load_spec(json.loads(json.dumps(spec.to_json()))) == spec
    assert load_spec(GOOD).parts[0].keys == ()    # format v1 without keys reads as before
    still = spec_at(spec, 0.5)
    assert still.parts[0].keys == () and still.parts[0].pose == part.keys[1].pose


# --------------------------------------------------------------------------- frames and outputs

@pytest.fixture()
def scene(tmp_path):
    write_png(tmp_path / "in.png", bar_pixels())
    (tmp_path / "spec.json").write_text(json.dumps(keyed()))
    return tmp_path


def animate_to(d: Path, out: str, **options) -> list[str]:
    return run_job(Job(d / "in.png", d / "spec.json", d / out, AnimateOptions(**options)))


def test_each_frame_with_fill_frame_equals_posecore_pose_of_that_instant(scene):
    animate_to(scene, "f_%02d.png", fps=6, fill="frame")
    spec = load_spec(scene / "spec.json")
    times = frame_times(1.0, 6)
    assert sorted(p.name for p in scene.glob("f_*.png")) == [f"f_{i:02d}.png" for i in range(6)]
    for i, t in enumerate(times):
        (scene / f"s{i}.json").write_text(json.dumps(spec_at(spec, t).to_json()))
        pose_job(Job(scene / "in.png", scene / f"s{i}.json", scene / f"p{i}.png"))
        assert (scene / f"f_{i:02d}.png").read_bytes() == (scene / f"p{i}.png").read_bytes(), i


def test_union_fill_keeps_the_background_still_and_rigs_are_built_once(scene, monkeypatch):
    built = []
    real = anim.build_rig
    monkeypatch.setattr(anim, "build_rig", lambda *a, **k: built.append(1) or real(*a, **k))
    a = anim.prepare(read_document(scene / "in.png"), load_spec(scene / "spec.json"), fps=8)
    frames = list(a.frames())
    assert len(built) == 1 and len(frames) == 8
    covered = np.zeros(frames[0].composite.shape[:2], bool)
    for f in frames:
        p = f.parts[0]
        covered[p.y:p.y + p.pixels.shape[0], p.x:p.x + p.pixels.shape[1]] |= p.pixels[..., 3] > 0
    still = np.stack([f.composite for f in frames])[:, ~covered]
    assert still.size and np.all(still == still[0])          # no flicker where no part ever is
    moving = np.stack([f.composite for f in frames])[:, covered]
    assert all(not np.array_equal(moving[i], moving[i + 1]) for i in range(len(frames) - 1))


def test_parts_keep_their_draw_order_in_every_frame(tmp_path):
    """Two parts over one spot: the later one is drawn on top in each frame."""
    img = np.zeros((80, 120, 4), np.uint8)
    img[30:50, 20:100] = (200, 80, 30, 255)
    write_png(tmp_path / "in.png", img)
    lower = {"name": "a", "selection": [{"polygon": [[18, 28], [60, 28], [60, 52], [18, 52]]}],
             "bones": [[22, 40], [40, 40], [58, 40]],
             "keys": [{"t": 0, "pose": [[22, 40], [40, 40], [58, 40]]}, {"t": 1, "pose": [[40, 10], [58, 10], [76, 10]]}]}
    upper = {"name": "b", "selection": [{"polygon": [[60, 28], [102, 28], [102, 52], [60, 52]]}],
             "bones": [[62, 40], [80, 40], [98, 40]],
             "keys": [{"t": 0, "pose": [[62, 40], [80, 40], [98, 40]]}, {"t": 1, "pose": [[44, 10], [62, 10], [80, 10]]}]}
    spec = load_spec({"version": 1, "fill": "none", "parts": [lower, upper]})
    a = anim.prepare(read_document(tmp_path / "in.png"), spec, fps=4, loop=False)
    last = list(a.frames())[-1]
    b = last.parts[1]
    top = np.zeros((80, 120, 4), np.float32)
    top[b.y:b.y + b.pixels.shape[0], b.x:b.x + b.pixels.shape[1]] = b.pixels
    both = (top[..., 3] > 0.999) & (last.parts[0].pixels[..., 3].max() > 0)
    assert both.any()
    np.testing.assert_allclose(last.composite[both], top[both], atol=1e-6)


def pillow_frames(path: Path):
    from PIL import Image, ImageSequence
    with Image.open(path) as im:
        return [(np.asarray(f.convert("RGBA")), f.info.get("duration")) for f in ImageSequence.Iterator(im)], \
            im.info.get("loop")


@pytest.mark.parametrize("name", ["out.webp", "out.png", "out.apng", "out.gif"])
def test_animated_files_read_back_with_frame_count_and_timing(scene, name):
    animate_to(scene, name, fps=12)
    frames, loop = pillow_frames(scene / name)
    assert len(frames) == 12
    ms = [d for _, d in frames]
    assert sum(ms) == pytest.approx(1000, abs=1e-6)
    unit = 10 if name.endswith(".gif") else 1
    assert all(abs(d - 1000 / 12) <= unit for d in ms)
    assert loop == 0                                        # loops forever
    first = frames[0][0]
    assert first.shape == (80, 120, 4)
    tol = 40 if name.endswith(".gif") else 0               # GIF: a palette per frame
    expected = read_document(scene / "in.png").composite()
    from posecore.animated_files import RGBA8
    from posecore.pixels import from_working
    ref = from_working(expected, RGBA8).astype(int)
    assert np.abs(first.astype(int) - ref)[ref[..., 3] > 0].max() <= tol   # frame 0 is the rest pose
    assert not any(np.array_equal(frames[i][0], frames[i + 1][0]) for i in range(11))


def test_gif_and_once_and_lossy_webp(scene):
    import OpenImageIO as oiio
    animate_to(scene, "once.gif", fps=10, loop=False)
    frames, loop = pillow_frames(scene / "once.gif")
    assert len(frames) == 11 and loop is None and sum(d for _, d in frames) == 1100
    inp = oiio.ImageInput.open(str(scene / "once.gif"))      # OpenImageIO reads the frames too
    count = 1
    while inp.seek_subimage(count, 0):
        count += 1
    inp.close()
    assert count == 11
    animate_to(scene, "small.webp", fps=10, size="50%", quality=70)
    frames, loop = pillow_frames(scene / "small.webp")
    assert len(frames) == 10 and frames[0][0].shape == (40, 60, 4) and loop == 0


def test_sequence_keeps_16_bit_and_ora_holds_one_layer_per_frame(tmp_path):
    import OpenImageIO as oiio
    deep = (bar_pixels().astype(np.uint16) * 257)
    spec = oiio.ImageSpec(120, 80, 4, "uint16")
    out = oiio.ImageOutput.create(str(tmp_path / "in.png"))
    out.open(str(tmp_path / "in.png"), spec)
    out.write_image(deep)
    out.close()
    (tmp_path / "spec.json").write_text(json.dumps(keyed()))
    animate_to(tmp_path, "seq_%d.png", fps=4)
    assert sorted(p.name for p in tmp_path.glob("seq_*.png")) == [f"seq_{i}.png" for i in range(4)]
    assert oiio.ImageBuf(str(tmp_path / "seq_1.png")).spec().format == oiio.UINT16
    with pytest.warns(UserWarning, match="8 bits per channel"):
        import warnings
        for m in animate_to(tmp_path, "deep.webp", fps=4):
            warnings.warn(m)
    animate_to(tmp_path, "frames.ora", fps=4)
    doc = read_document(tmp_path / "frames.ora")
    layers = list(doc.layers())
    assert [l.name for l, *_ in layers] == [f"frame {i} ({ms}ms) (replace)" for i, ms in ((4, 250), (3, 250), (2, 250), (1, 250))]
    assert [visible for *_, visible in layers] == [False, False, False, True]
    assert doc.pixel_format.dtype == "uint16"


def test_cli_animate_writes_atomically_and_refuses_bad_outputs(scene):
    from test_bad_input import run_cli
    proc = run_cli(["animate", "in.png", "-s", "spec.json", "-o", "out.webp", "--fps", "8"], scene)
    assert proc.returncode == 0 and proc.stderr == "" and proc.stdout == ""
    assert sorted(p.name for p in scene.iterdir()) == ["in.png", "out.webp", "spec.json"]
    proc = run_cli(["animate", "in.png", "-s", "spec.json", "-o", "out.tif"], scene)
    assert proc.returncode == 2 and proc.stderr.startswith("posecore: error: output out.tif: a .tif file holds one picture")


def test_readme_embeds_the_waving_demo_made_from_the_embedded_sample():
    from PIL import Image
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    assert "](docs/kid_01-wave.webp)" in readme
    assert "posecore animate posecore/samples/kid_01.png -s posecore/samples/kid_01.wave.json" in readme
    with Image.open(root / "docs" / "kid_01-wave.webp") as im:
        assert im.n_frames > 10 and im.info.get("loop") == 0
    spec = load_spec(root / "posecore" / "samples" / "kid_01.wave.json")
    assert all(p.keys for p in spec.parts) and anim.duration_of(spec) == 2.0


def test_compiled_stored_conversion_matches_numpy():
    """from_working's compiled path for 8/16-bit gives numpy's values exactly."""
    from posecore import pixels as px
    from posecore.data import PixelFormat
    rng = np.random.default_rng(3)
    p = rng.random((64, 96, 4)).astype(np.float32)
    alpha = p[..., 3]
    alpha[rng.random(alpha.shape) < 0.2] = 0.0
    alpha[rng.random(alpha.shape) < 0.1] = 1e-6
    alpha[rng.random(alpha.shape) < 0.1] = 1.0
    p[..., :3] = np.minimum(p[..., :3], p[..., 3:4] * np.float32(1.02))
    for fmt in (PixelFormat("uint8", 4, True), PixelFormat("uint8", 3, False),
                PixelFormat("uint16", 4, True), PixelFormat("uint16", 3, False)):
        straight = px.unpremultiply(p)
        v = np.concatenate([straight[..., :3]] + ([straight[..., 3:4]] if fmt.alpha else []), axis=2)
        v = np.rint(np.clip(v, 0.0, 1.0) * px.SCALE[fmt.dtype]).astype(px.DTYPES[fmt.dtype])
        if fmt.alpha:
            v[..., :-1][v[..., -1] == 0] = 0
        got = px.from_working(p, fmt)
        assert got.dtype == v.dtype and np.array_equal(got, v), fmt
