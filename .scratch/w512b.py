import sys, time, numpy as np
sys.path.insert(0, "benchmarks")
from posecore_bench import render as R
from posecore.warpers.mesh import MeshWarper, posed_box
from posecore.warpers import maps
R.one_thread()
w, part, posed, order, canvas, bx, coords, hit = R.render_setup(512)
W = MeshWarper()
ts = []
for i in range(30):
    t0 = time.perf_counter()
    box = posed_box(posed, canvas[1], canvas[0])
    t1 = time.perf_counter()
    where = maps.scratch_map(box[3] - box[1], box[2] - box[0])
    t2 = time.perf_counter()
    maps.fill_source_map(posed, w.triangles, order, w.points, box, (part.x, part.y), where)
    t3 = time.perf_counter()
    o = maps.sample_map(part.pixels, where)
    t4 = time.perf_counter()
    W.warp(part, w.points, posed, w.triangles, order, canvas)
    t5 = time.perf_counter()
    ts.append(np.diff([t0, t1, t2, t3, t4, t5]) * 1e3)
print(np.round(np.min(ts, 0), 3), np.round(np.median(ts, 0), 3))
