"""The Pose dialog in the real GIMP 3.0 GUI (gimp-3.0 under Xvfb), driven by xdotool.

One GIMP session runs the whole user story (fixture ``story``), recording what the dialog showed
(its state file, written only when POSECORE_GIMP_TEST_STATE is set), what the image holds after
each step and screenshots (kept in ``artifacts/gimp``); the tests then check the records:

1. rest drawn first, then the target: Filters > Distorts > Pose... lists both paths, preselects
   the older as the rest; a joint is dragged on the preview (the preview follows live); OK
   gives layers equal to the CLI on the same spec; Edit > Undo restores the original exactly;
2. target drawn first: the rule takes the older path as the rest, the user picks the right
   paths in the choosers with the keyboard, and OK poses the right way round;
3. paths named "bones" and "target" are preselected by name whatever the order;
4. a 1 MP part on a 14.7 MP picture: the live preview's rate while dragging (reported).
"""
from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gimp_harness import REPO, read_raw_layer, write_lasso_mask, write_png16
from gui_harness import GimpGui

pytestmark = pytest.mark.gimp

SAMPLES = REPO / "posecore" / "samples"
ARTIFACTS = REPO / "artifacts" / "gimp"
TOL = 1 / 255 + 1e-6
STATE = "dialog-state.json"
BIG = 6     # the 1 MP part: the sample scaled 6x (3510 x 4200 px, the arm's box ~1 MP)
#: what GIMP must not print while the plug-in runs
WARNINGS = ("WARNING", "CRITICAL", "couldn't serialize", "mnemonic", "Traceback", "posecore: error")


# ---------------------------------------------------------------------- driving the dialog

def state(work: Path) -> dict:
    path = work / STATE
    return json.loads(path.read_text()) if path.exists() else {}


def wait_state(work: Path, ok, what: str, timeout: float = 180) -> dict:
    t0 = time.monotonic()
    while True:
        st = state(work)
        if st and ok(st):
            return st
        if st.get("error"):
            raise AssertionError(f"the dialog shows an error while waiting for {what}: {st['error']}")
        if time.monotonic() - t0 > timeout:
            raise TimeoutError(f"the dialog never showed {what}; last state: {st}")
        time.sleep(0.2)


def settled(st) -> bool:
    """The rig is built and the newest pose is on the preview."""
    return st.get("rig_ready") and st.get("frames", 0) >= 1 and not st.get("busy")


def open_filter(g: GimpGui) -> int:
    """Filters > Distorts > Pose... with the keyboard, as a user without a mouse would."""
    (g.work / STATE).unlink(missing_ok=True)
    g.x("xdotool", "mousemove", "1590", "990")           # out of the way of the menus
    main = g.wait_window("GIMP$")
    g.keys(main, "alt+r")                                  # Filte_rs
    time.sleep(0.8)
    # from the menu's last entry (Development) up to Distorts, into it, to its last entry (Pose...)
    g.x("xdotool", "key", "End", *["Up"] * 12)
    time.sleep(0.4)
    g.x("xdotool", "key", "Right")
    time.sleep(0.6)
    g.x("xdotool", "key", "End")
    time.sleep(0.4)
    g.x("xdotool", "key", "Return")
    t0 = time.monotonic()
    while True:
        names = {w: g.x("xdotool", "getwindowname", str(w)).strip() for w in g.windows(".") if w != main}
        found = [w for w, n in names.items() if n == "Pose"]
        if found:
            return found[-1]
        if names and time.monotonic() - t0 > 5:
            shot = shoot(g, list(names)[-1], "unexpected-window.png")
            raise AssertionError(f"the menu opened {sorted(names.values())} instead of the Pose "
                                 f"dialog (screenshot: {shot})")
        if time.monotonic() - t0 > 120:
            raise TimeoutError("the Pose dialog did not open")
        time.sleep(0.2)


def open_dialog(g: GimpGui, tag: str, picture: str, paths):
    """Load ``picture`` with its selection and ``paths`` (name, joints) drawn in this order, show
    it in a display sized like a user's window, open the dialog; (dialog window, first state,
    the image's layers before)."""
    g.cmd("open", tag=tag, image=f"{picture}.png", mask=f"{picture}-mask.png",
          paths=[{"name": name, "strokes": [joints]} for name, joints in paths])
    main = g.wait_window("GIMP$")
    g.x("xdotool", "windowsize", str(main), "1500", "950")
    before = g.cmd("layers", tag=tag, dump=f"{tag}-before")
    win = open_filter(g)
    return win, wait_state(g.work, settled, f"the first pose ({tag})", timeout=300), before


def joint_on_screen(st, k):
    pv = st["preview"]
    x, y = st["joints"][k]
    return (pv["origin"][0] + pv["offset"][0] + (x - pv["view"][0]) * pv["scale"],
            pv["origin"][1] + pv["offset"][1] + (y - pv["view"][1]) * pv["scale"])


def drag(g: GimpGui, st, k, dx, dy, seconds=3.0, steps=60):
    """Press on joint ``k`` of the preview, move by (dx, dy) screen px over ``seconds``, release."""
    x, y = joint_on_screen(st, k)
    argv = ["xdotool", "mousemove", str(round(x)), str(round(y)), "sleep", "0.3", "mousedown", "1",
            "sleep", "0.2"]
    for i in range(1, steps + 1):
        argv += ["mousemove", str(round(x + dx * i / steps)), str(round(y + dy * i / steps)),
                 "sleep", f"{seconds / steps:.3f}"]
    argv += ["sleep", "0.3", "mouseup", "1"]
    g.x(*argv)


def press_ok(g: GimpGui, window: int, tag: str, layers_expected: int, timeout: float = 300):
    g.keys(window, "alt+o")                                 # _OK
    t0 = time.monotonic()
    while True:
        # names only while the plug-in works: its new layers exist before their pixels are written
        names = g.cmd("names", tag=tag)["layers"]
        if len(names) == layers_expected and not g.windows("^Pose$"):
            break
        if time.monotonic() - t0 > timeout:
            raise TimeoutError(f"no result after OK: {names}")
        time.sleep(0.5)
    plugin_done(timeout)
    got = g.cmd("layers", tag=tag, dump=f"{tag}-poll")
    # posecore's warnings (e.g. a pose folding the part) come as GIMP messages: keep and close them
    got["messages"] = []
    for w in g.windows("^GIMP Message$"):
        got["messages"].append(str(shoot(g, w, f"message-{tag}.png")))
        g.keys(w, "Return")
    return got


def plugin_done(timeout: float = 300):
    """Wait until no posecore plug-in process runs (it has written its layers and returned)."""
    t0 = time.monotonic()
    while subprocess.run(["pgrep", "-f", "posecore_pose.py"], capture_output=True).returncode == 0:
        if time.monotonic() - t0 > timeout:
            raise TimeoutError("the posecore plug-in did not finish")
        time.sleep(0.3)
    time.sleep(0.5)


def shoot(g: GimpGui, window: int, name: str) -> Path:
    x, y, w, h = g.geometry(window)
    path = g.screenshot(g.work / name, rect=(x, y, w, h))
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shutil.copy(path, ARTIFACTS / name)
    return ARTIFACTS / name


# ---------------------------------------------------------------------- the story

def _sample(work: Path, scale: int, name: str):
    """The sample picture (optionally scaled), the lasso's coverage as a PNG's alpha, the bones."""
    import posecore
    spec = posecore.load_spec(SAMPLES / "man_01.pose.json")
    doc = posecore.read_document(SAMPLES / "man_01.png")
    part = spec.parts[0]
    layer = doc.top_visible_layer().pixels
    if scale != 1:
        layer = np.repeat(np.repeat(layer, scale, axis=0), scale, axis=1)
        posecore.write_document(work / f"{name}.png", posecore.Document.single(layer, doc.pixel_format))
    else:
        shutil.copy(SAMPLES / "man_01.png", work / f"{name}.png")
    cov = write_lasso_mask(work / f"{name}-mask.png", part, layer, scale)
    rest = [[x * scale, y * scale] for x, y in part.bones]
    target = [[x * scale, y * scale] for x, y in part.pose]
    ys, xs = np.nonzero(cov)
    return rest, target, [int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]


def _log_since(g: GimpGui, mark: int) -> list[str]:
    return [ln for ln in g.log()[mark:].splitlines() if ln.strip()]


@pytest.fixture(scope="module")
def story(gimp, tmp_path_factory):
    work = tmp_path_factory.mktemp("gimp-gui")
    rest, target, _ = _sample(work, 1, "man")
    big_rest, _, big_box = _sample(work, BIG, "big")
    g = GimpGui(work, {"POSECORE_GIMP_TEST_STATE": f"/mnt/work/{STATE}"})
    rec = {"work": work, "rest": rest, "target": target}
    g.start()
    try:
        # 1. rest drawn first, then the target; drag a joint; OK; undo
        mark = len(g.log())
        win, rec["a_open"], rec["a_before"] = open_dialog(g, "a", "man", [("Unnamed", rest),
                                                                          ("Unnamed #1", target)])
        main = g.wait_window("GIMP$")
        shoot(g, win, "dialog-open.png")
        drag(g, rec["a_open"], 2, 60, 45)
        rec["a_dragged"] = wait_state(work, lambda s: s.get("last_rate") and settled(s), "the dragged pose")
        shoot(g, win, "dialog-dragged.png")
        g.keys(win, "alt+d", "Down")                        # _Drag joints: IK (remembered next time)
        rec["a_ik"] = wait_state(work, lambda s: s["drag_mode"] == "ik", "the IK drag mode")
        rec["a_after"] = press_ok(g, win, "a", 3)
        rec["a_selection"] = g.cmd("selection", tag="a", dump="a-selection.raw")
        shoot(g, main, "result.png")
        rec["a_log"] = _log_since(g, mark)
        g.keys(main, "ctrl+z")                              # Edit > Undo
        time.sleep(2)
        rec["a_undone"] = g.cmd("layers", tag="a", dump="a-undone")
        g.cmd("close", tag="a")

        # 2. target drawn first: the user picks the paths in the choosers
        win, rec["b_open"], _ = open_dialog(g, "b", "man", [("Unnamed", target), ("Unnamed #1", rest)])
        g.keys(win, "alt+r", "Down")                        # _Rest bones: the other path
        wait_state(work, lambda s: s["rest_active"].startswith("Unnamed #1") and settled(s), "the new rest")
        g.keys(win, "alt+t", "Home")                        # _Target pose: the first entry
        rec["b_fixed"] = wait_state(work, lambda s: s["target_active"].startswith("Unnamed ")
                                    and settled(s), "the chosen target")
        shoot(g, win, "dialog-chosen.png")
        rec["b_after"] = press_ok(g, win, "b", 3)
        rec["b_selection"] = g.cmd("selection", tag="b", dump="b-selection.raw")
        g.cmd("close", tag="b")

        # 3. named paths, drawn target first
        win, rec["c_open"], _ = open_dialog(g, "c", "man", [("target", target), ("bones", rest)])
        g.keys(win, "Escape")                               # Cancel
        time.sleep(1.5)
        rec["c_after"] = g.cmd("layers", tag="c", dump="c-after")
        g.cmd("close", tag="c")

        # 4. Filters > Animation > Pose Animation, found with GIMP's command search ("/"): key
        #    poses drawn as paths after the rest bones, the dialog's defaults, OK -> a new image
        rec["e_open"] = g.cmd("open", tag="e", image="man.png", mask="man-mask.png",
                              paths=[{"name": "bones", "strokes": [rest]}, {"name": "Unnamed", "strokes": [target]}])
        main = g.wait_window("GIMP$")
        rec["e_before"] = g.cmd("layers", tag="e", dump="e-before")
        known = set(g.windows("."))
        g.keys(main, "slash")                               # Help > Search and Run a Command
        search = g.wait_window("^Search Actions$")
        g.x("xdotool", "windowfocus", "--sync", str(search), "type", "--delay", "60", "Pose Animation")
        time.sleep(1.5)
        g.keys(search, "Return")
        win = g.wait_window("^Pose Animation$")
        g.x("xdotool", "windowmove", str(win), "200", "80")   # no window manager places it
        time.sleep(1.0)
        shoot(g, win, "animate-dialog.png")
        g.keys(win, "alt+o")                                # _OK
        t0 = time.monotonic()
        while len(g.cmd("images")["images"]) < 2:
            if time.monotonic() - t0 > 300:
                raise TimeoutError("Pose Animation made no image")
            time.sleep(0.5)
        plugin_done()
        rec["e_images"] = g.cmd("images")["images"]
        frames_window = [w for w in g.windows("GIMP$") if w not in known and w != main]
        shot = frames_window[-1] if frames_window else g.wait_window("GIMP$")
        shoot(g, shot, "animate-frames.png")
        rec["e_after"] = g.cmd("layers", tag="e", dump="e-after")
        g.cmd("close", tag="e")

        # 5. the live preview's rate for a 1 MP part
        win, rec["d_open"], _ = open_dialog(g, "d", "big", [("bones", big_rest)])
        drag(g, rec["d_open"], 2, 70, 40, seconds=4.0, steps=80)
        rec["d_dragged"] = wait_state(work, lambda s: s.get("last_rate") and settled(s),
                                      "the dragged 1 MP pose", timeout=300)
        shoot(g, win, "dialog-1mp.png")
        g.keys(win, "Escape")
        time.sleep(1.0)
        rec["log"] = g.log()
    finally:
        (work / "gimp-gui.copy.log").write_text(g.log())
        g.stop()
    rate = rec["d_dragged"]["last_rate"]
    (ARTIFACTS / "preview-rate.json").write_text(json.dumps(
        {"part_box_px": big_box, "picture_px": [585 * BIG, 700 * BIG], "frames": rate[0], "seconds": rate[1],
         "updates_per_s": rate[2], "small_part_updates_per_s": rec["a_dragged"]["last_rate"][2],
         "frame_timing_s": {"worker, scaling, painting, bytes, draft": rec["d_dragged"]["timing"]}}))
    return rec


# ---------------------------------------------------------------------- the CLI on the same spec

def _cli_layers(work: Path, image: str, selection: dict, bones, pose, tag: str):
    """posecore's CLI on the same spec (the GIMP selection as a mask), layered output (ORA)."""
    import posecore
    w, h = selection["width"], selection["height"]
    sel = np.frombuffer((work / selection["raw"]).read_bytes(), np.uint8).reshape(h, w) / 255.0
    write_png16(work / f"{tag}-sel.png", sel[..., None])
    spec = {"version": 1, "parts": [{"name": "Background (posed)", "mode": "natural",
                                     "selection": [{"op": "add", "mask": f"{tag}-sel.png"}],
                                     "bones": bones, "pose": pose}]}
    (work / f"{tag}-spec.json").write_text(json.dumps(spec))
    exe = Path(sys.executable).with_name("posecore")
    out = subprocess.run([str(exe), "pose", image, "-s", f"{tag}-spec.json", "-o", f"{tag}-ref.ora"],
                         cwd=work, capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert out.returncode == 0, out.stderr
    return posecore.read_document(work / f"{tag}-ref.ora"), posecore.read_document(work / image)


def _document(work, entries, width, height):
    import posecore
    layers = [posecore.Layer(e["name"], read_raw_layer(work, e), e["x"], e["y"], visible=e["visible"])
              for e in entries]
    return posecore.Document(width, height, posecore.Group(children=tuple(layers)))


def _check_equals_cli(story, key, bones, pose):
    """GIMP's layers against the CLI's layers (both stored in 8 bits), and the pictures they make."""
    work = story["work"]
    ref, doc = _cli_layers(work, "man.png", story[f"{key}_selection"], bones, pose, key)
    after = story[f"{key}_after"]["layers"]
    assert [e["name"] for e in after] == ["Background (posed)", "Background (filled)", "Background"]
    assert [e["visible"] for e in after] == [True, True, False]
    got = _document(work, after, doc.width, doc.height)
    mine = [(layer, got.canvas_pixels(layer)) for layer, *_ in got.layers()]
    theirs = [ref.canvas_pixels(layer) for layer, *_ in ref.layers()]
    assert len(theirs) == len(mine) == 3
    for (layer, px), ref_px in zip(mine, theirs):
        d = np.abs(px - ref_px).max()
        assert d <= TOL, f"layer {layer.name!r} differs from the CLI's by {d * 255:.2f}/255"
    diff = np.abs(got.composite() - ref.composite()).max()
    assert diff <= TOL, f"the GUI result differs from the CLI's by {diff * 255:.2f}/255"
    assert np.abs(got.composite() - doc.composite()).max() > 0.5          # the arm really moved


# ---------------------------------------------------------------------- the tests

def test_choosers_list_the_paths_and_preselect_the_older_as_rest(story):
    st = story["a_open"]
    assert st["rest_choices"] == ["Unnamed (4 joints)", "Unnamed #1 (4 joints)"]
    assert st["rest_active"] == "Unnamed (4 joints)"
    assert st["target_choices"] == ["Unnamed #1 (4 joints)", "Drag the joints on the preview"]
    assert st["target_active"] == "Unnamed #1 (4 joints)"
    assert st["joints"] == story["target"] and st["bones"] == story["rest"]
    assert st["mode"] == "natural" and st["fill"] == "auto" and st["output"] == "new-layers"


def test_dragging_a_joint_on_the_preview_poses_live(story):
    before, st = story["a_open"], story["a_dragged"]
    assert st["target_active"] == "Drag the joints on the preview"
    # FK on joint 2: joints 0 and 1 stay, the bone 1 -> 2 keeps its length, joint 3 is carried
    assert st["joints"][:2] == before["joints"][:2]
    moved = [math.dist(a, b) for a, b in zip(st["joints"], before["joints"])]
    assert moved[2] > 10 and moved[3] > 10
    l_before = math.dist(before["joints"][1], before["joints"][2])
    assert abs(math.dist(st["joints"][1], st["joints"][2]) - l_before) < 1e-6
    frames, seconds, rate = st["last_rate"]
    assert frames >= 5, f"the preview followed the drag with only {frames} updates in {seconds:.1f} s"


def test_ok_gives_what_the_cli_gives_on_the_same_spec(story):
    st = story["a_dragged"]
    _check_equals_cli(story, "a", st["bones"], st["joints"])


def test_undo_restores_the_original_exactly(story):
    before, undone = story["a_before"]["layers"], story["a_undone"]["layers"]
    assert [(e["name"], e["visible"], e["sha1"], e["x"], e["y"]) for e in undone] == \
        [(e["name"], e["visible"], e["sha1"], e["x"], e["y"]) for e in before]
    assert story["a_undone"]["dirty"] is False


def test_no_gimp_warnings_during_the_run(story):
    bad = [ln for ln in story["a_log"] if any(w in ln for w in WARNINGS)]
    assert not bad, "GIMP printed while the plug-in ran:\n" + "\n".join(bad)


def test_target_drawn_first_the_users_choice_poses_the_right_way_round(story):
    st = story["b_open"]
    # the rule: the older path ('Unnamed', here the target) is preselected as the rest ...
    assert st["rest_active"] == "Unnamed (4 joints)" and st["target_active"] == "Unnamed #1 (4 joints)"
    fixed = story["b_fixed"]
    # ... and the user's choice in the two choosers decides
    assert fixed["rest_active"] == "Unnamed #1 (4 joints)" and fixed["target_active"] == "Unnamed (4 joints)"
    assert fixed["bones"] == story["rest"] and fixed["joints"] == story["target"]
    _check_equals_cli(story, "b", story["rest"], story["target"])


def test_paths_named_bones_and_target_are_preselected_by_name(story):
    st = story["c_open"]
    assert st["rest_active"] == "bones (4 joints)" and st["target_active"] == "target (4 joints)"
    assert "named" in st["why"]
    assert [e["name"] for e in story["c_after"]["layers"]] == ["Background"]   # Cancel: no change


def test_settings_are_remembered_between_runs(story):
    # the second run starts from the first one's settings (GIMP stores them, without warnings)
    assert story["a_dragged"]["drag_mode"] == "fk" and story["b_open"]["drag_mode"] == "ik"
    assert story["b_open"]["fill"] == story["a_dragged"]["fill"]


def test_one_mnemonic_per_key(story):
    labels = story["a_open"]["mnemonics"]
    keys = [label[label.index("_") + 1].lower() for label in labels]
    assert len(labels) >= 9 and "_OK" in labels and "_Cancel" in labels, labels
    assert len(set(keys)) == len(keys), labels


def test_only_windows_of_the_big_picture_travel(story):
    # the 1 MP part on a 14.7 MP picture: the dialog's windows stay near the part
    reads = story["d_dragged"]["reads"]
    area = sum(w * h for _, _, w, h in reads)
    assert reads and area < 0.5 * (585 * BIG) * (700 * BIG), reads


def test_preview_rate_for_a_1mp_part_is_reported(story):
    frames, seconds, rate = story["d_dragged"]["last_rate"]
    print(f"\nGIMP dialog: live preview {rate:.1f} updates/s for a 1 MP part ({frames} frames in "
          f"{seconds:.1f} s); screenshots in {ARTIFACTS}")
    assert frames >= 1


def test_pose_animation_from_the_menu_makes_one_layer_per_frame(story):
    images = story["e_images"]
    source = next(im for im in images if im["id"] == story["e_open"]["image"])
    frames = [im for im in images if im["id"] != source["id"]]
    assert len(frames) == 1, images
    names = list(reversed(frames[0]["layers"]))          # the first frame is the bottom layer
    # the dialog's defaults: 2 s at 12 fps, looping
    assert len(names) == 24 and all(re.fullmatch(rf"Frame {i + 1} \((83|84)ms\) \(replace\)", n)
                                    for i, n in enumerate(names)), names
    assert (frames[0]["width"], frames[0]["height"]) == (source["width"], source["height"])
    # the source image is left as it was: nothing to undo
    before, after = story["e_before"], story["e_after"]
    assert [e["sha1"] for e in after["layers"]] == [e["sha1"] for e in before["layers"]]
    assert after["dirty"] is False
