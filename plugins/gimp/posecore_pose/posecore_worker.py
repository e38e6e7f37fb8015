#!/usr/bin/env python3
"""posecore's worker for the GIMP plug-in.

Runs in posecore's own environment (the interpreter ``posecore install gimp`` recorded), never
inside GIMP, and uses only posecore's public API::

    python posecore_worker.py info            -> JSON on stdout: version, fill strategies, modes
    python posecore_worker.py pose JOB.json   -> writes the result PNGs + result.json beside JOB

JOB.json (written by the plug-in; relative file names resolve against its folder)::

    {"image": "layer.png", "mask": "mask.png", "layer_name": "Background",
     "part_name": "Background (posed)", "bones": [[x, y], ...], "pose": [[x, y], ...],
     "mode": "natural", "fill": "auto"}

Progress goes to stdout as ``progress FRACTION MESSAGE`` lines.  Any failure exits non-zero
with one line ``posecore: error: ...`` on stderr (the plug-in shows that line).
"""
from __future__ import annotations

import json
import os
import sys


def info() -> dict:
    import posecore
    from posecore import spec as spec_module
    return {"version": posecore.__version__,
            "fills": list(posecore.registry().names("hole_fillers")),
            "modes": [m for m in spec_module.MODES if m != "cage"]}


def pose(job_path: str) -> dict:
    import warnings

    import posecore
    warnings.simplefilter("ignore", posecore.PosecoreWarning)  # reported via result.warnings
    folder = os.path.dirname(os.path.abspath(job_path))
    with open(job_path, encoding="utf-8") as f:
        job = json.load(f)
    spec = posecore.load_spec({
        "version": 1,
        "fill": job["fill"],
        "parts": [{"name": job["part_name"], "mode": job["mode"],
                   "selection": [{"op": "add", "mask": job["mask"]}],
                   "bones": job["bones"], "pose": job["pose"]}],
    }, base_dir=folder)
    source = posecore.read_document(os.path.join(folder, job["image"]))
    layer = source.top_visible_layer()
    document = posecore.Document.single(layer.pixels, source.pixel_format, name=job["layer_name"])

    def progress(fraction, message):
        print(f"progress {fraction:.3f} {message}", flush=True)

    result = posecore.apply_spec(document, spec, progress=progress)
    layers = []
    for role, items in (("part", result.parts), ("filled", result.filled)):
        for i, lay in enumerate(items):
            name = f"{role}-{i}.png"
            posecore.write_document(os.path.join(folder, name),
                                    posecore.Document.single(lay.pixels, source.pixel_format, name=lay.name))
            layers.append({"role": role, "name": lay.name, "file": name, "x": lay.x, "y": lay.y})
    posecore.write_document(os.path.join(folder, "composite.png"), result.flat_document())
    out = {"layers": layers, "composite": "composite.png", "warnings": list(result.warnings)}
    with open(os.path.join(folder, "result.json"), "w", encoding="utf-8") as f:
        json.dump(out, f)
    return out


def main(argv) -> int:
    try:
        import posecore
    except Exception as exc:  # noqa: BLE001 - one line for the user, never a traceback
        print(f"posecore: error: cannot import posecore in {sys.executable}: {exc}", file=sys.stderr)
        return 1
    try:
        if len(argv) == 2 and argv[1] == "info":
            print(json.dumps(info()))
            return 0
        if len(argv) == 3 and argv[1] == "pose":
            pose(argv[2])
            return 0
        print("posecore: error: usage: posecore_worker.py info | pose JOB.json", file=sys.stderr)
        return 2
    except posecore.PosecoreError as exc:
        print(f"posecore: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print("posecore: error: out of memory (try a smaller layer or part)", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001
        if os.environ.get("POSECORE_DEBUG"):
            raise
        print(f"posecore: error: internal error: {type(exc).__name__}: {exc} "
              f"(set POSECORE_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
