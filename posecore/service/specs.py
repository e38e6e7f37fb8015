"""Specs built for adapters: parts whose selections come ready from the application.

One place for what every adapter needs: the defaults and choices an adapter offers (from
posecore's :class:`~posecore.spec.Spec` and registry, never hard-coded), and a validated
:class:`~posecore.spec.Spec` from joints and names, with each part's selection supplied as
ready coverage to :func:`~posecore.pipeline.apply_spec` (``selections=``) - no mask file.
"""
from __future__ import annotations

from dataclasses import replace

from .. import __version__, plugins
from ..spec import DEFAULT_MODE, DEFAULTS, MODES, Spec, load_spec

#: spec keys an adapter may set besides the parts and the fill
OPTIONS = ("solver", "warper", "cage_generator", "joint_rule")
#: stands in for the ready selection while the spec is validated, then removed
_VALIDATE_ONLY = [{"op": "add", "alpha": 1.0}]


def choices() -> dict:
    """What an adapter offers: fills, modes and their defaults, from posecore itself."""
    import platform
    return {"posecore": __version__, "python": platform.python_version(),
            "fills": list(plugins.registry().names("hole_fillers")),
            "default_fill": DEFAULTS["fill"],
            "modes": list(MODES), "default_mode": DEFAULT_MODE}


def ready_spec(parts, fill: str | None = None, options: dict | None = None) -> Spec:
    """A validated spec of ``parts`` (``{"name", "bones", "pose", "mode"[, "cage"][, "keys"]}``), ready selections.

    The parts' ``selection`` is empty: pass the selections to ``apply_spec(selections=...)``.
    Bad input raises :class:`~posecore.errors.PosecoreError` naming the field, as for a spec file.
    """
    data = {"version": 1, "parts": [
        {"name": p["name"], "mode": p.get("mode") or DEFAULT_MODE,
         "bones": [list(map(float, b)) for b in p["bones"]],
         "pose": [list(map(float, b)) for b in p["pose"]], "selection": _VALIDATE_ONLY,
         **({"cage": [list(map(float, c)) for c in p["cage"]]} if p.get("cage") is not None else {}),
         **({"keys": [dict(k, pose=[list(map(float, j)) for j in k["pose"]]) for k in p["keys"]]}
            if p.get("keys") else {})}
        for p in parts]}
    if fill:
        data["fill"] = fill
    for key, value in (options or {}).items():
        if key in OPTIONS and value is not None:
            data[key] = value
    spec = load_spec(data)
    return replace(spec, parts=tuple(replace(p, selection=()) for p in spec.parts))
