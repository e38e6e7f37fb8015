import sys, time, numpy as np, math
sys.path.insert(0, "benchmarks")
import cv2; cv2.setNumThreads(1)
from posecore_bench.render import drag_setup
from posecore.pipeline import is_folded, pose_part
from posecore import plugins
side = int(sys.argv[1])
t0 = time.perf_counter()
rig, bones, canvas = drag_setup(side)
print("setup", time.perf_counter() - t0)
j = bones.copy(); a = math.radians(25); d = bones[2]-bones[1]
j[2] = bones[1] + [d[0]*math.cos(a)-d[1]*math.sin(a), d[0]*math.sin(a)+d[1]*math.cos(a)]
def t(fn, n=7):
    fn(); ts=[]
    for _ in range(n):
        a=time.perf_counter(); fn(); ts.append(time.perf_counter()-a)
    return np.min(ts)*1e3
cage = rig.pose_cage(j, "natural"); pts = rig.weights.deform(cage)
W = plugins.get("warpers", "mesh")
print("V", len(pts), "T", len(rig.weights.triangles), "K", len(cage), "part", rig.part.pixels.shape)
print("pose_cage", t(lambda: rig.pose_cage(j, "natural")))
print("deform", t(lambda: rig.weights.deform(cage)))
print("folded", t(lambda: is_folded(rig.weights.points, pts, rig.weights.triangles)))
print("warp", t(lambda: W.warp(rig.part, rig.weights.points, pts, rig.weights.triangles, rig.draw_order, canvas)))
print("pose_part", t(lambda: pose_part(rig, j, canvas=canvas)))
from posecore.warpers.maps import source_map, sample_map
from posecore.warpers.mesh import posed_box
box = posed_box(pts, canvas[1], canvas[0])
m = source_map(pts, rig.weights.triangles, rig.draw_order, rig.weights.points, box, (rig.part.x, rig.part.y))
print("box", box, m.shape)
print("map", t(lambda: source_map(pts, rig.weights.triangles, rig.draw_order, rig.weights.points, box, (rig.part.x, rig.part.y))))
print("sample", t(lambda: sample_map(rig.part.pixels, m)))
print("remap only", t(lambda: cv2.remap(rig.part.pixels, m, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)))
out = m[..., 0] == -16
print("outside frac", out.mean())
m2 = m.copy(); m2[out] = 5.0
print("remap no outside", t(lambda: cv2.remap(rig.part.pixels, m2, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)))
ident = np.stack(np.meshgrid(np.arange(m.shape[1], dtype=np.float32)*0.9+0.3, np.arange(m.shape[0], dtype=np.float32)*0.9+0.3), -1)
print("remap ident", t(lambda: cv2.remap(rig.part.pixels, ident, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)))
order = rig.draw_order
print("map arange order", t(lambda: source_map(pts, rig.weights.triangles, np.arange(len(order)), rig.weights.points, box, (rig.part.x, rig.part.y))))
P = pts[rig.weights.triangles]
area = 0.5*np.abs((P[:,1,0]-P[:,0,0])*(P[:,2,1]-P[:,0,1])-(P[:,1,1]-P[:,0,1])*(P[:,2,0]-P[:,0,0]))
print("sum area", area.sum(), "covered", (~out).sum(), "max tri area", area.max(), "median", np.median(area))
