import sys, time, numpy as np, math
sys.path.insert(0, "benchmarks")
from posecore_bench.render import drag_setup, render_setup
from posecore.warpers.maps import source_map
from posecore.warpers.mesh import posed_box
def t(fn, n=9):
    fn(); ts=[]
    for _ in range(n):
        a=time.perf_counter(); fn(); ts.append(time.perf_counter()-a)
    return np.min(ts)*1e3
rig, bones, canvas = drag_setup(1024)
pts = rig.weights.deform(rig.pose_cage(bones, "natural"))
box = posed_box(pts, canvas[1], canvas[0])
w, part, posed, order, canvas2, bx, coords, hit = render_setup(1024)
for i in range(2):
    print("drag", t(lambda: source_map(pts, rig.weights.triangles, rig.draw_order, rig.weights.points, box, (rig.part.x, rig.part.y))), box)
    print("render", t(lambda: source_map(posed, w.triangles, order, w.points, bx, (part.x, part.y))), bx)
print(pts.dtype, rig.weights.points.dtype, rig.weights.triangles.dtype, rig.weights.points.flags.c_contiguous, pts.flags.c_contiguous)
print(rig.weights.points[:3], pts[:3])
for name, P in (("drag", pts[rig.weights.triangles]), ("render", posed[w.triangles])):
    ys = P[..., 1]; xs = P[..., 0]
    rows = (np.floor(ys.max(1) - 0.5) - np.ceil(ys.min(1) - 0.5) + 1).clip(0)
    print(name, "rows", rows.sum(), "max rows", rows.max(), "xext med", np.median(xs.max(1)-xs.min(1)), "yext med", np.median(ys.max(1)-ys.min(1)))
cy = pts[rig.weights.triangles][..., 1].mean(1)
so = np.argsort(cy)
print("drag y-sorted", t(lambda: source_map(pts, rig.weights.triangles, so, rig.weights.points, box, (rig.part.x, rig.part.y))))
cy2 = posed[w.triangles][..., 1].mean(1)
rnd = np.random.default_rng(0).permutation(len(w.triangles))
print("render random", t(lambda: source_map(posed, w.triangles, rnd, w.points, bx, (part.x, part.y))))
print("render y-sorted", t(lambda: source_map(posed, w.triangles, np.argsort(cy2), w.points, bx, (part.x, part.y))))
