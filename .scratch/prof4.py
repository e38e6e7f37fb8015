import time, sys, numpy as np
sys.path.insert(0, "benchmarks")
from posecore_bench.render import render_setup
from posecore.warpers import maps
src = open("posecore/warpers/maps.py").read()
src2 = src.replace("""            for k in range(c1 - c0 + 1):
                flat[base + 2 * k] = u + ux * k
                flat[base + 2 * k + 1] = v + vx * k""", """            flat[base] = u
            flat[base+1] = v""").replace("cache=True", "cache=False")
ns = {}
exec(compile(src2, "x", "exec"), ns)
def t(fn, n=25):
    fn(); ts=[]
    for _ in range(n):
        a=time.perf_counter(); fn(); ts.append(time.perf_counter()-a)
    return np.min(ts)*1e3
for box in (256, 1024):
    w, part, posed, order, canvas, bx, coords, hit = render_setup(box)
    h, wd = bx[3]-bx[1], bx[2]-bx[0]
    out = np.full((h, wd, 2), maps.OUTSIDE, np.float32)
    s, tr, od, at = [np.ascontiguousarray(a, d) for a, d in ((posed, np.float64), (w.triangles, np.int64), (order, np.int64), (w.points, np.float64))]
    P = posed[w.triangles]; ys = P[..., 1]
    rows = (np.floor(ys.max(1) - 0.5) - np.ceil(ys.min(1) - 0.5) + 1).clip(0).sum()
    tk = t(lambda: maps._source_map(s, tr, od, at, bx[0], bx[1], h, wd, 0.5, 0.5, out))
    tn = t(lambda: ns["_source_map"](s, tr, od, at, bx[0], bx[1], h, wd, 0.5, 0.5, out))
    print(box, "rows", rows, f"kernel {tk:.3f} no-pixels {tn:.3f}")
