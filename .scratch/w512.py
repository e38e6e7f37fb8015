import sys, time, numpy as np
sys.path.insert(0, "benchmarks")
from posecore_bench import render as R
from posecore.warpers.mesh import MeshWarper, posed_box
from posecore.warpers.maps import source_map, sample_map
if len(sys.argv) > 1: R.one_thread()
def t(fn, n=15):
    fn(); ts=[]
    for _ in range(n):
        a=time.perf_counter(); fn(); ts.append(time.perf_counter()-a)
    return round(np.median(ts)*1e3, 3), round(np.min(ts)*1e3, 3)
w, part, posed, order, canvas, bx, coords, hit = R.render_setup(512)
m = source_map(posed, w.triangles, order, w.points, bx, (part.x, part.y))
print("warp", t(lambda: MeshWarper().warp(part, w.points, posed, w.triangles, order, canvas)))
print("map", t(lambda: source_map(posed, w.triangles, order, w.points, bx, (part.x, part.y))))
print("sample", t(lambda: sample_map(part.pixels, m)))
ts = []
for i in range(15):
    a = time.perf_counter()
    m2 = source_map(posed, w.triangles, order, w.points, bx, (part.x, part.y))
    b = time.perf_counter()
    o = sample_map(part.pixels, m2)
    c = time.perf_counter()
    ts.append((round((b-a)*1e3, 2), round((c-b)*1e3, 2)))
print(ts)
