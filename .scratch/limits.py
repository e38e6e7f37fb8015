import sys, numpy as np
sys.path.insert(0, "benchmarks")
from posecore_bench import render as R
from posecore_bench.common import table
from posecore.warpers.mesh import MeshWarper
R.one_thread()
recs = []
for box, ma in ((256, 256 * 256 / 300.0), (512, None), (2048, None)):
    w, part, posed, order, canvas, bx, coords, hit = R.render_setup(box, max_area=ma)
    ours = lambda: MeshWarper().warp(part, w.points, posed, w.triangles, order, canvas)
    recs += R.limit_records(f"render-{box}", ours, part.pixels, coords, hit, 2.0)
print(table(recs))
