import time, sys, numpy as np
sys.path.insert(0, "benchmarks")
from posecore_bench.render import render_setup
from posecore.warpers import maps
def t(fn, n=25):
    fn(); ts=[]
    for _ in range(n):
        a=time.perf_counter(); fn(); ts.append(time.perf_counter()-a)
    return np.min(ts)*1e3
for box, ma in ((256, None), (512, None), (1024, None)):
    w, part, posed, order, canvas, bx, coords, hit = render_setup(box, max_area=ma)
    h, wd = bx[3]-bx[1], bx[2]-bx[0]
    tf = t(lambda: np.full((h, wd, 2), maps.OUTSIDE, np.float32))
    out = np.full((h, wd, 2), maps.OUTSIDE, np.float32)
    s, tr, od, at = [np.ascontiguousarray(a, d) for a, d in ((posed, np.float64), (w.triangles, np.int64), (order, np.int64), (w.points, np.float64))]
    tk = t(lambda: maps._source_map(s, tr, od, at, bx[0], bx[1], h, wd, 0.5, 0.5, out))
    te = t(lambda: maps._source_map(s, tr, od[:0], at, bx[0], bx[1], h, wd, 0.5, 0.5, out))
    print(box, f"full {tf:.3f} kernel {tk:.3f} empty {te:.4f} px {h*wd}")
