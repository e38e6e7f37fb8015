import time, sys, numpy as np
sys.path.insert(0, "benchmarks")
from posecore_bench.render import render_setup
w, part, posed, order, canvas, bx, coords, hit = render_setup(256)
P = posed[w.triangles]
ys = P[..., 1]
rows = np.floor(ys.max(1) - 0.5) - np.ceil(ys.min(1) - 0.5) + 1
print("tris", len(P), "rows", rows.sum(), "px", hit.sum(), "verts", len(posed))
import numba
from numba import njit
@njit(cache=False)
def loop(screen, tris, order):
    s = 0.0
    for oi in range(order.shape[0]):
        t = order[oi]
        s += screen[tris[t,0],0] + screen[tris[t,1],1] + screen[tris[t,2],0]
    return s
s = np.ascontiguousarray(posed); tr = np.ascontiguousarray(w.triangles, np.int64); od = np.ascontiguousarray(order, np.int64)
loop(s, tr, od)
a = time.perf_counter()
for _ in range(100): loop(s, tr, od)
print("bare loop", (time.perf_counter()-a)/100*1e3, "ms")
