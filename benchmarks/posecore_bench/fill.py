"""Fill: every registered hole-filler against scikit-image's inpaint_biharmonic."""
from __future__ import annotations

import numpy as np

from .common import interleaved, record, texture


def bench_fill(quick: bool) -> list[dict]:
    from skimage.restoration import inpaint_biharmonic

    from posecore import plugins
    n, r = (128, 20) if quick else (512, 80)
    layer = texture(n, n, seed=3)
    yy, xx = np.mgrid[0:n, 0:n]
    hole = ((yy + 0.5 - n / 2) ** 2 + (xx + 0.5 - n / 2) ** 2) < r * r
    layer[hole] = 0.0
    out = []
    try:
        names = plugins.registry().names("hole_fillers")
    except Exception as exc:  # another team's module failing to load must not stop the bench
        return [record("fill-*", "inpaint-biharmonic", None, None, note=f"fillers unavailable: {exc}")]

    def baseline():
        return inpaint_biharmonic(layer, hole, channel_axis=-1)

    for name in names:
        try:
            filler = plugins.get("hole_fillers", name)
            ours = lambda f=filler: f.fill(layer.copy(), hole.copy(), hole.copy())  # noqa: E731
            t_o, t_b = interleaved(ours, baseline, 3)
            out.append(record(f"fill-{name}", "inpaint-biharmonic", t_o, t_b, "", None,
                              hole_pixels=int(hole.sum()), layer=f"{n}x{n}"))
        except Exception as exc:
            out.append(record(f"fill-{name}", "inpaint-biharmonic", None, None,
                              note=f"failed: {type(exc).__name__}: {exc}"))
    return out



#: (section name, function(quick) -> records), run in this order by `posecore bench`
SECTIONS = (("fill", bench_fill),)
