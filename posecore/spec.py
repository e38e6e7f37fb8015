"""Pose spec format v1: parsing and validation.

A spec says which parts of a picture to move and where their joints go::

    {"version": 1,
     "solver": "harmonic", "warper": "mesh", "fill": "auto",
     "cage_generator": "bones-rigid", "joint_rule": "neighbours",
     "parts": [{"name": "left arm",
                "layer": "ink",                      # layered inputs only
                "selection": [{"op": "add", "polygon": [[x, y], ...]}],
                "bones": [[x, y], ...], "pose": [[x, y], ...],
                "mode": "natural", "cage": [[x, y], ...],
                "keys": [{"t": 0.5, "pose": [[x, y], ...],   # keyframes (posecore animate)
                          "mode": "natural", "ease": "ease-in-out"}]}]}

Every problem raises :class:`~posecore.errors.PosecoreError` naming the
offending field, e.g. ``spec parts[0].bones[2]: ...``.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from . import plugins
from .errors import PosecoreError
from .limits import Limits, check_regular_file

SPEC_VERSION = 1
MODES = ("natural", "translate", "cage")
OPS = ("add", "subtract", "intersect")
JOINT_RULES = ("moved", "neighbours")
#: coordinates beyond this magnitude are refused as absurd before any geometry runs
MAX_COORDINATE = 1e6

PART_KEYS = {"name", "layer", "selection", "bones", "pose", "mode", "cage", "keys"}
FAMILY_OF = {"solver": "weight_solvers", "warper": "warpers", "fill": "hole_fillers",
             "cage_generator": "cage_generators"}


@dataclass(frozen=True)
class SelectionStep:
    """One entry of a part's selection: combine ``source`` with what came before by ``op``."""

    op: str
    source: str
    params: Any


@dataclass(frozen=True)
class PartSpec:
    name: str
    selection: tuple[SelectionStep, ...]
    bones: tuple[tuple[float, float], ...]
    pose: tuple[tuple[float, float], ...]
    mode: str = "natural"
    cage: tuple[tuple[float, float], ...] | None = None
    layer: str | None = None
    keys: tuple["Key", ...] = ()


@dataclass(frozen=True)
class Spec:
    """A validated spec.  Its field defaults are posecore's defaults (:data:`DEFAULTS`): the
    paper-faithful configuration is cage_generator "bones" with joint_rule "moved";
    bones-rigid/neighbours wins the ground-truth pose benchmark (benchmarks/pose)."""

    parts: tuple[PartSpec, ...]
    solver: str = "harmonic"
    warper: str = "mesh"
    fill: str = "auto"
    cage_generator: str = "bones-rigid"
    joint_rule: str = "neighbours"
    version: int = SPEC_VERSION
    base_dir: Path = field(default=Path("."), compare=False)

    def to_json(self) -> dict:
        """The spec as plain JSON data (paths stay as written)."""
        return {
            "version": self.version, "solver": self.solver, "warper": self.warper,
            "fill": self.fill, "cage_generator": self.cage_generator,
            "joint_rule": self.joint_rule,
            "parts": [_part_json(p) for p in self.parts],
        }

    def with_poses(self, poses) -> "Spec":
        """The same spec with new target joints per part (a list, one per part)."""
        from dataclasses import replace
        parts = tuple(replace(p, pose=tuple(map(tuple, pose))) for p, pose in zip(self.parts, poses))
        return replace(self, parts=parts)


#: the top-level options and their defaults, from :class:`Spec` (the one place they are written)
DEFAULTS = {f.name: f.default for f in fields(Spec) if f.name in (*FAMILY_OF, "joint_rule")}
#: a part's mode when the spec gives none
DEFAULT_MODE = next(f.default for f in fields(PartSpec) if f.name == "mode")
TOP_KEYS = {"version", "parts", *DEFAULTS}


def _part_json(p: PartSpec) -> dict:
    out = {"name": p.name,
           "selection": [{"op": s.op, s.source: _param_json(s.params)} for s in p.selection],
           "bones": [list(b) for b in p.bones], "pose": [list(b) for b in p.pose],
           "mode": p.mode}
    if p.cage is not None:
        out["cage"] = [list(c) for c in p.cage]
    if p.layer is not None:
        out["layer"] = p.layer
    if p.keys:
        out["keys"] = [_key_json(k) for k in p.keys]
    return out


def _param_json(params):
    to_json = getattr(params, "to_json", None)
    return to_json() if to_json else params


def load_spec(source: str | Path | dict, base_dir: str | Path | None = None,
              limits: Limits | None = None) -> Spec:
    """Read and validate a spec.

    Parameters
    ----------
    source : path to a JSON file, a JSON string, or already-decoded data.
    base_dir : folder that relative paths in the spec (masks) resolve against;
        defaults to the spec file's folder, or the current folder.
    limits : caps on parts and joints.
    """
    limits = limits or Limits.from_env()
    if isinstance(source, dict):
        data = source
        base = Path(base_dir) if base_dir else Path(".")
    else:
        text = None
        if isinstance(source, Path) or (isinstance(source, str) and not source.lstrip().startswith("{")):
            path = Path(source)
            check_regular_file(path, "spec file")
            try:
                size = path.stat().st_size
                if size > limits.max_spec_bytes:
                    raise PosecoreError(f"spec file {path} is {size} bytes, over the cap of {limits.max_spec_bytes} "
                                        f"(set POSECORE_MAX_SPEC_BYTES to raise it)")
                text = path.read_text(encoding="utf-8")
            except FileNotFoundError:
                raise PosecoreError(f"spec file not found: {path}") from None
            except (OSError, UnicodeDecodeError) as exc:
                raise PosecoreError(f"cannot read spec file {path}: {exc}") from None
            base = Path(base_dir) if base_dir else path.parent
        else:
            text = source
            base = Path(base_dir) if base_dir else Path(".")
        data = parse_json(text)
    return parse_spec(data, base, limits)


def parse_json(text: str) -> Any:
    def no_constants(name):
        raise PosecoreError(f"spec: {name} is not allowed (numbers must be finite)")
    def no_duplicates(pairs):
        out = dict(pairs)
        if len(out) != len(pairs):
            seen = set()
            dup = next(k for k, _ in pairs if k in seen or seen.add(k))
            raise PosecoreError(f"spec is not valid: the key {dup!r} appears twice in one object")
        return out
    try:
        return json.loads(text, parse_constant=no_constants, object_pairs_hook=no_duplicates)
    except json.JSONDecodeError as exc:
        raise PosecoreError(f"spec is not valid JSON: line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise PosecoreError("spec is not valid JSON: nested too deeply") from None
    except ValueError:  # an integer beyond Python's digit limit for conversions
        raise PosecoreError("spec is not valid JSON: a number has too many digits") from None


def json_object(raw, where: str, allowed, required=(), expected: str = "an object") -> dict:
    """``raw`` if it is a JSON object of ``allowed`` keys holding every ``required`` one;
    else a :class:`~posecore.errors.PosecoreError` naming ``where``."""
    if not isinstance(raw, dict):
        raise PosecoreError(f"{where}: expected {expected}, got {_kind(raw)}")
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise PosecoreError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(allowed))})")
    for key in required:
        if key not in raw:
            raise PosecoreError(f"{where}: missing key {key!r}")
    return raw


def parse_spec(data: Any, base_dir: Path, limits: Limits) -> Spec:
    json_object(data, "spec", TOP_KEYS, expected="a JSON object at the top")
    if "version" not in data:
        raise PosecoreError("spec: missing key 'version' (use 1)")
    version = data["version"]
    if not isinstance(version, int) or isinstance(version, bool):
        raise PosecoreError(f"spec version: expected a whole number, got {_kind(version)}")
    if version != SPEC_VERSION:
        raise PosecoreError(f"spec version: unsupported version {version} (this posecore reads version {SPEC_VERSION})")
    reg = plugins.registry()
    options = {}
    for key, default in DEFAULTS.items():
        value = data.get(key, default)
        if not isinstance(value, str):
            raise PosecoreError(f"spec {key}: expected a string, got {_kind(value)}")
        if key == "joint_rule":
            if value not in JOINT_RULES:
                raise PosecoreError(f"spec joint_rule: unknown joint rule {value!r} (known: {', '.join(JOINT_RULES)})")
        elif value not in reg.families[FAMILY_OF[key]]:
            known = ", ".join(reg.names(FAMILY_OF[key]))
            raise PosecoreError(f"spec {key}: unknown {key.replace('_', ' ')} {value!r} (known: {known})")
        options[key] = value
    if "parts" not in data:
        raise PosecoreError("spec: missing key 'parts'")
    parts_raw = data["parts"]
    if not isinstance(parts_raw, list):
        raise PosecoreError(f"spec parts: expected a list, got {_kind(parts_raw)}")
    if not parts_raw:
        raise PosecoreError("spec parts: the list is empty (give at least one part)")
    if len(parts_raw) > limits.max_parts:
        raise PosecoreError(f"spec parts: {len(parts_raw)} parts, over the cap of {limits.max_parts} (set POSECORE_MAX_PARTS to raise it)")
    parts = tuple(_parse_part(p, f"spec parts[{i}]", base_dir, limits, reg)
                  for i, p in enumerate(parts_raw))
    return Spec(parts=parts, version=version, base_dir=base_dir, **options)


def _parse_part(raw, where, base_dir, limits, reg) -> PartSpec:
    required = ("selection", "bones") + (() if isinstance(raw, dict) and "keys" in raw else ("pose",))
    json_object(raw, where, PART_KEYS, required)
    name = raw.get("name", "part " + str(int(where.rsplit("[", 1)[1].rstrip("]")) + 1))
    if not isinstance(name, str):
        raise PosecoreError(f"{where}.name: expected a string, got {_kind(name)}")
    layer = raw.get("layer")
    if layer is not None and not isinstance(layer, str):
        raise PosecoreError(f"{where}.layer: expected a string, got {_kind(layer)}")
    mode = raw.get("mode", DEFAULT_MODE)
    if not isinstance(mode, str):
        raise PosecoreError(f"{where}.mode: expected a string, got {_kind(mode)}")
    if mode not in MODES:
        raise PosecoreError(f"{where}.mode: unknown mode {mode!r} (known: {', '.join(MODES)})")
    bones = points(raw["bones"], f"{where}.bones")
    pose = points(raw["pose"], f"{where}.pose") if "pose" in raw else None  # None: from the keys
    if len(bones) < 2:
        raise PosecoreError(f"{where}.bones: a chain needs at least 2 joints, got {len(bones)}")
    if len(bones) > limits.max_joints:
        raise PosecoreError(f"{where}.bones: {len(bones)} joints, over the cap of {limits.max_joints} (set POSECORE_MAX_JOINTS to raise it)")
    if pose is not None and len(pose) != len(bones):
        raise PosecoreError(f"{where}.pose: {len(pose)} joints, but bones has {len(bones)}")
    for label, chain in (("bones", bones), ("pose", pose or ())):
        for k in range(1, len(chain)):
            if math.dist(chain[k - 1], chain[k]) < 1e-6:
                raise PosecoreError(f"{where}.{label}[{k}]: repeats joint {k - 1} (zero-length bone)")
    cage = raw.get("cage")
    if mode == "cage":
        if cage is None:
            raise PosecoreError(f"{where}.cage: mode 'cage' needs the target cage vertices")
        cage = points(cage, f"{where}.cage")
    elif cage is not None:
        raise PosecoreError(f"{where}.cage: only allowed with mode 'cage' (mode is {mode!r})")
    selection = _parse_selection(raw["selection"], f"{where}.selection", base_dir, reg)
    keys = parse_keys(raw["keys"], f"{where}.keys", len(bones), mode) if "keys" in raw else ()
    if pose is None:
        pose = keys[0].pose  # the still pose of a keyed part: where it starts
    return PartSpec(name=name, selection=selection, bones=bones, pose=pose, mode=mode,
                    cage=cage, layer=layer, keys=keys)


def _parse_selection(raw, where, base_dir, reg) -> tuple[SelectionStep, ...]:
    if not isinstance(raw, list):
        raise PosecoreError(f"{where}: expected a list, got {_kind(raw)}")
    if not raw:
        raise PosecoreError(f"{where}: the list is empty (give at least one entry)")
    sources = reg.families["selection_sources"]
    steps = []
    for i, entry in enumerate(raw):
        here = f"{where}[{i}]"
        if not isinstance(entry, dict):
            raise PosecoreError(f"{here}: expected an object, got {_kind(entry)}")
        op = entry.get("op", "add")
        if op not in OPS:
            raise PosecoreError(f"{here}.op: unknown op {op!r} (known: {', '.join(OPS)})")
        keys = [k for k in entry if k != "op"]
        if len(keys) != 1:
            known = ", ".join(sorted(sources))
            if not keys:
                raise PosecoreError(f"{here}: names no selection source (known: {known})")
            raise PosecoreError(f"{here}: names {len(keys)} selection sources {sorted(keys)}; give one per entry")
        key = keys[0]
        if key not in sources:
            raise PosecoreError(f"{here}: unknown selection source {key!r} (known: {', '.join(sorted(sources))})")
        params = sources[key].strategy.parse(entry[key], f"{here}.{key}", base_dir)
        steps.append(SelectionStep(op=op, source=key, params=params))
    return tuple(steps)


def number(value, where) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PosecoreError(f"{where}: expected a number, got {_kind(value)}")
    try:
        value = float(value)
    except OverflowError:  # a JSON integer of hundreds of digits
        raise PosecoreError(f"{where}: expected a finite number, got {_kind(value)}") from None
    if not math.isfinite(value):
        raise PosecoreError(f"{where}: expected a finite number, got {value}")
    return value


def point(value, where) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise PosecoreError(f"{where}: expected [x, y], got {_kind(value)}")
    x, y = number(value[0], f"{where}[0]"), number(value[1], f"{where}[1]")
    if abs(x) > MAX_COORDINATE or abs(y) > MAX_COORDINATE:
        raise PosecoreError(f"{where}: coordinate ({x:g}, {y:g}) is absurd (limit ±{MAX_COORDINATE:g} px)")
    return (x, y)


def points(value, where) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list):
        raise PosecoreError(f"{where}: expected a list of [x, y], got {_kind(value)}")
    return tuple(point(v, f"{where}[{i}]") for i, v in enumerate(value))


def _kind(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, int) and abs(value) >= 10**40:
        return "a number too large"
    if isinstance(value, (int, float)):
        return f"number {value!r}"
    if isinstance(value, str):
        return f"string {value[:40]!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def check_against_image(spec: Spec, width: int, height: int) -> None:
    """Refuse joints further outside the image than the image's own size, and lassos
    (added or intersected) that lie entirely outside the image."""
    for i, part in enumerate(spec.parts):
        for j, step in enumerate(part.selection):
            if step.source != "polygon" or step.op == "subtract":
                continue
            xs = [p[0] for p in step.params]
            ys = [p[1] for p in step.params]
            if max(xs) <= 0 or min(xs) >= width or max(ys) <= 0 or min(ys) >= height:
                raise PosecoreError(
                    f"spec parts[{i}].selection[{j}].polygon: the lasso lies entirely outside the "
                    f"{width}x{height} image")
        chains = [("bones", part.bones), ("pose", part.pose)]
        chains += [(f"keys[{j}].pose", key.pose) for j, key in enumerate(part.keys)]
        for label, chain in chains:
            for k, (x, y) in enumerate(chain):
                if x < -width or x > 2 * width or y < -height or y > 2 * height:
                    raise PosecoreError(
                        f"spec parts[{i}].{label}[{k}]: joint ({x:g}, {y:g}) is further outside the "
                        f"{width}x{height} image than its own size")


# --------------------------------------------------------------------------- keyframes
# A part's "keys" animate it (``posecore animate``): at time ``t`` (seconds) its joints
# are at ``pose``; between keys every bone's angle about its parent and its length are
# interpolated (posecore.animate), eased by the earlier key's ``ease``.

EASES = ("linear", "ease-in", "ease-out", "ease-in-out", "step")
KEY_MODES = ("natural", "translate")
KEY_KEYS = {"t", "pose", "mode", "ease"}
#: keys per part, and the latest time a key may have (seconds)
MAX_KEYS, MAX_KEY_TIME = 10_000, 3600.0


@dataclass(frozen=True)
class Key:
    """One keyframe of a part: at ``t`` seconds its joints are at ``pose``.

    ``mode`` poses the part from this key until the next one; ``ease`` shapes the
    motion from this key to the next (``linear``, ``ease-in``, ``ease-out``,
    ``ease-in-out``, or ``step``: hold this pose until the next key).
    """

    t: float
    pose: tuple[tuple[float, float], ...]
    mode: str = "natural"
    ease: str = "linear"


def _key_json(k: Key) -> dict:
    return {"t": k.t, "pose": [list(p) for p in k.pose], "mode": k.mode, "ease": k.ease}


def parse_keys(raw, where: str, joints: int, mode: str) -> tuple[Key, ...]:
    """Validate a part's ``keys``: a list of ``{"t", "pose", "mode"?, "ease"?}`` in time order."""
    if mode == "cage":
        raise PosecoreError(f"{where}: a part in mode 'cage' cannot have keys (keys move joints: "
                            f"use mode natural or translate)")
    if not isinstance(raw, list):
        raise PosecoreError(f"{where}: expected a list of keys, got {_kind(raw)}")
    if not raw:
        raise PosecoreError(f"{where}: the list is empty (give at least one key)")
    if len(raw) > MAX_KEYS:
        raise PosecoreError(f"{where}: {len(raw)} keys, over the cap of {MAX_KEYS}")
    keys: list[Key] = []
    for i, entry in enumerate(raw):
        here = f"{where}[{i}]"
        json_object(entry, here, KEY_KEYS, ("t", "pose"), 'an object {"t": seconds, "pose": [...]}')
        t = number(entry["t"], f"{here}.t")
        if not 0.0 <= t <= MAX_KEY_TIME:
            raise PosecoreError(f"{here}.t: a key's time must be in [0, {MAX_KEY_TIME:g}] seconds, got {t:g}")
        if keys and t <= keys[-1].t:
            raise PosecoreError(f"{here}.t: {t:g} s is not after the previous key's {keys[-1].t:g} s "
                                f"(keys go in time order, one per time)")
        pose = points(entry["pose"], f"{here}.pose")
        if len(pose) != joints:
            raise PosecoreError(f"{here}.pose: {len(pose)} joints, but bones has {joints}")
        for k in range(1, len(pose)):
            if math.dist(pose[k - 1], pose[k]) < 1e-6:
                raise PosecoreError(f"{here}.pose[{k}]: repeats joint {k - 1} (zero-length bone)")
        keys.append(Key(t=t, pose=pose, mode=_choice(entry, "mode", mode, KEY_MODES, here),
                        ease=_choice(entry, "ease", "linear", EASES, here)))
    return tuple(keys)


def _choice(entry: dict, key: str, default: str, allowed: tuple, where: str) -> str:
    value = entry.get(key, default)
    if not isinstance(value, str):
        raise PosecoreError(f"{where}.{key}: expected a string, got {_kind(value)}")
    if value not in allowed:
        raise PosecoreError(f"{where}.{key}: unknown {key} {value!r} (known: {', '.join(allowed)})")
    return value
