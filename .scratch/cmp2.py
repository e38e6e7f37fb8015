import sys, time, numpy as np, math
sys.path.insert(0, "benchmarks")
from posecore_bench.render import drag_setup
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
T = rig.weights.triangles
R = rig.weights.points
print("base", t(lambda: source_map(pts, T, rig.draw_order, R, box, (rig.part.x, rig.part.y))))
p2 = pts + [0.37, 0.21]
print("shift", t(lambda: source_map(p2, T, rig.draw_order, R, posed_box(p2, 5000, 5000), (rig.part.x, rig.part.y))))
print("half", t(lambda: source_map(pts*0.5, T, rig.draw_order, R, posed_box(pts*0.5, 5000, 5000), (rig.part.x, rig.part.y))))
print("origin0", t(lambda: source_map(pts, T, rig.draw_order, R, box, (0, 0))))
print("attr zero", t(lambda: source_map(pts, T, rig.draw_order, R*0, box, (0, 0))))
