#!/usr/bin/env python3
"""What a pipeline developer writes with `import dsm`: bake a map of a smoky slab and a
half-transparent card from a scene dict, look up visibility at a point cloud (a grid on the
ground and a ball of points inside the smoke), and plot a depth slice and one pixel's V(z).

  PYTHONPATH=build/python /usr/bin/python3 examples/point_cloud_shadows.py [OUTPUT_FOLDER]

Writes OUTPUT_FOLDER/example.dtex, slice.png, vz.png and shadowed_points.csv.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt
import numpy as np

import dsm

out = sys.argv[1] if len(sys.argv) > 1 else "."
os.makedirs(out, exist_ok=True)

scene = {
    "light": {"type": "spot", "from": [2, 8, 1], "to": [0, 0, 0], "fov": 45},
    "map": {"resolution": [256, 256], "samples": 3, "epsilon": 0.005},
    "objects": [
        {"type": "box_volume", "min": [-1.5, 1.5, -1.5], "max": [1.5, 2.5, 1.5], "density": 0.8},
        {"type": "quad", "center": [0.5, 3.5, 0.2], "normal": [0, 1, 0], "size": [1.2, 1.2], "opacity": 0.7},
        {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [8, 8]},
    ],
}
path = os.path.join(out, "example.dtex")
summary = dsm.bake(scene, path, progress=lambda done, total, s: print(f"\rbaking {done}/{total}", end=""))
print(f"\nbaked {path}: {summary['resolution']}, {summary['nodes_after_compression']} nodes, "
      f"{summary['seconds']:.2f} s")

m = dsm.Map(path)
# The point cloud: a grid on the ground (surface points: the map's own bias, the default,
# slope-scaled by their normals facing up) and a ball of points in the smoke (volume points:
# no bias).
g = np.linspace(-3, 3, 200)
ground = np.array([[x, 0.0, z] for x in g for z in g])
rng = np.random.default_rng(0)
ball = rng.normal(size=(20000, 3))
ball = 0.6 * ball / np.linalg.norm(ball, axis=1, keepdims=True) * rng.uniform(0, 1, (20000, 1)) ** (1 / 3)
ball += [0, 2, 0]
v_ground = m.visibility(ground, normals=np.tile([0.0, 1.0, 0.0], (len(ground), 1)))
v_ball = m.visibility(ball, bias=0.0)
print(f"ground: mean visibility {v_ground.mean():.3f}; smoke ball: {v_ball.mean():.3f} "
      f"(from {v_ball.min():.3f} to {v_ball.max():.3f})")
np.savetxt(os.path.join(out, "shadowed_points.csv"), np.column_stack([ground, v_ground]), delimiter=",",
           header="x,y,z,visibility", comments="", fmt="%.5g")

# A depth slice through the smoke, and the V(z) of the pixel under the card.
info = m.info
i, j = info["width"] // 2, info["height"] // 2
depths, values = m.pixel(i, j)
middle = float(np.median(depths)) if len(depths) else 1.0
plt.figure(figsize=(5, 4.5))
plt.imshow(m.slice(middle), cmap="gray", vmin=0, vmax=1)
plt.colorbar(label="visibility")
plt.title(f"V at light depth {middle:.2f}")
plt.savefig(os.path.join(out, "slice.png"), dpi=100)
plt.figure(figsize=(6, 3.5))
plt.plot(depths, values, "-o", markersize=2)
plt.xlabel("light depth")
plt.ylabel("V(z)")
plt.ylim(-0.02, 1.02)
plt.title(f"pixel ({i}, {j}): {len(depths)} nodes")
plt.tight_layout()
plt.savefig(os.path.join(out, "vz.png"), dpi=100)
print(f"wrote {out}/slice.png, {out}/vz.png and {out}/shadowed_points.csv")
