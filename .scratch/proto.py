import time, sys, numpy as np
sys.path.insert(0, "benchmarks")
import cv2
cv2.setNumThreads(1)
from posecore_bench.render import render_setup
from posecore.warpers.mesh import MeshWarper, posed_box
from posecore.warpers.maps import source_map

def t(fn, n=15):
    fn(); ts=[]
    for _ in range(n):
        a=time.perf_counter(); fn(); ts.append(time.perf_counter()-a)
    return np.min(ts)*1e3

for box, ma in ((256, 256*256/300), (256, None), (512, None), (1024, None), (2048, None)):
    w, part, posed, order, canvas, bx, coords, hit = render_setup(box, max_area=ma)
    old = MeshWarper().warp(part, w.points, posed, w.triangles, order, canvas)
    m = source_map(posed, w.triangles, order, w.points, bx, (part.x, part.y))
    src = part.pixels
    new = cv2.remap(src, m, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    d = np.abs(new - old.pixels).max()
    newhit = m[..., 0] != -16
    print("new holes", int((hit & ~newhit).sum()), "extra", int((newhit & ~hit).sum()))
    tm = t(lambda: source_map(posed, w.triangles, order, w.points, bx, (part.x, part.y)))
    tr = t(lambda: cv2.remap(src, m, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0))
    out = np.empty_like(new)
    tc = t(lambda: np.copyto(out, new))
    print(box, new.shape, "tri", len(w.triangles), f"maxdiff {d:.6f} map {tm:.3f} remap {tr:.3f} copy {tc:.3f}  ratio {(tm+tr)/tr:.2f}")
