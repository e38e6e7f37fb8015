import time, sys, numpy as np
sys.path.insert(0, "benchmarks")
from posecore_bench.render import render_setup
from posecore.warpers import maps
src = open("posecore/warpers/maps.py").read().replace("cache=True", "cache=False")
a = src.index("        for py in range(r0, r1 + 1):")
b = src.index("def source_map(")
setup_only = src[:a] + "        flat[0] = ux + uy + vx + vy + s02 + s01 + s12\n\n\n" + src[b:]
nopix = src.replace("""            for k in range(c1 - c0 + 1):
                flat[base + 2 * k] = u + ux * k
                flat[base + 2 * k + 1] = v + vx * k""", """            flat[base] = u
            flat[base+1] = v""")
fns = {}
for name, code in (("full", src), ("setup", setup_only), ("nopix", nopix)):
    ns = {}; exec(compile(code, name, "exec"), ns); fns[name] = ns["_source_map"]
def t(fn, n=41):
    fn(); ts=[]
    for _ in range(n):
        a=time.perf_counter(); fn(); ts.append(time.perf_counter()-a)
    return np.min(ts)*1e3
w, part, posed, order, canvas, bx, coords, hit = render_setup(512)
h, wd = bx[3]-bx[1], bx[2]-bx[0]
out = np.full((h, wd, 2), maps.OUTSIDE, np.float32)
s, tr, od, at = [np.ascontiguousarray(a, d) for a, d in ((posed, np.float64), (w.triangles, np.int64), (order, np.int64), (w.points, np.float64))]
for r in range(2):
    print({k: round(t(lambda: f(s, tr, od, at, bx[0], bx[1], h, wd, 0.5, 0.5, out)), 3) for k, f in fns.items()})
