import sys; sys.path.insert(0, "tests")
import numpy as np, posecore
from helpers import SAMPLES
from posecore.warpers import maps
from posecore.warpers.mesh import MeshWarper, warp_reference, posed_box
from posecore.warpers.raster import rasterize
doc = posecore.read_document(SAMPLES / "kid_01.png"); spec = posecore.load_spec(SAMPLES / "kid_01.pose.json")
rig = posecore.apply_spec(doc, spec).rigs[0]
pts = rig.weights.deform(rig.pose_cage(rig.bones, "natural"))
args = (rig.part, rig.weights.points, pts, rig.weights.triangles, rig.draw_order, rig.selection.shape)
new, ref = MeshWarper().warp(*args), warp_reference(*args)
bad = (ref.pixels[...,3] > 0) & (new.pixels[...,3] <= 0)
H, W = rig.selection.shape
box = posed_box(pts, W, H)
m = maps.source_map(pts, rig.weights.triangles, rig.draw_order, rig.weights.points, box, (rig.part.x, rig.part.y))
coords, hit = rasterize(pts, rig.weights.triangles, rig.draw_order, rig.weights.points, box)
print("bad", bad.sum(), "hit missing", (hit & (m[...,0]==maps.OUTSIDE)).sum())
r, c = np.nonzero(bad)
for i in range(5):
    print(ref.pixels[r[i], c[i]], new.pixels[r[i], c[i]], m[r[i], c[i]], coords[r[i], c[i]] - [rig.part.x+0.5, rig.part.y+0.5], rig.part.pixels.shape)
