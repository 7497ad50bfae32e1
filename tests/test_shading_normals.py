"""Shading normals as Cycles treats them, against Cycles (brute force, direct light).

A floor, a 16-sided smooth pillar whose every third face is wound backwards while its custom
(split) normals all point out — what an OBJ with inconsistent winding gives: a third of its
corner normals point away from their faces, and on those faces the shading normal faces away
from the viewer — a smooth octagonal pillar (near its silhouettes the interpolated normals face
away from the viewer) and a low-poly smooth ball (12 × 6: the shadow terminator), all Principled
at roughness 0.7, under a low sun and under an area light.

Measured (64 spp sun / 1024 spp area light, two seeds; 8 192 lights): relative RMSE 2.5% and
1.3%, mean 1.000 (the model before: 33% and 29%, means 0.88 and 0.92, and a black seam down the
octagon). What remains is sub-pixel: silhouettes and shadow edges that Cycles' 0.01 px filter
straddles. Asserted: the issue's 3% and a mean within 2%, and no seam: no pixel below 10% of
Cycles where Cycles lights it and both its neighbours above and below, or left and right (≥ 20%
of the image's 99th percentile) — an edge pixel has a dark neighbour across its edge, a seam
along a pillar or an arch does not (the model before left 20 such pixels down the octagon).
"""
import math

import numpy as np
import pytest

import blender_scenes as bs
import cycles_reference  # noqa: F401  (bs.cycles_reference)

pytestmark = pytest.mark.blender


def pillar(name, x, mat, n=16, r=0.35, h=1.6, flip_every=3):
    """A smooth open cylinder; every `flip_every`-th face wound backwards, custom normals outward."""
    import bpy
    v = [(x + r * math.cos(2 * math.pi * k / n), r * math.sin(2 * math.pi * k / n), z)
         for z in (0, h) for k in range(n)]
    f = [(k, (k + 1) % n, n + (k + 1) % n, n + k) for k in range(n)]
    f = [tuple(reversed(q)) if flip_every and i % flip_every == 0 else q for i, q in enumerate(f)]
    me = bpy.data.meshes.new(name)
    me.from_pydata(v, [], f)
    me.update()
    normals = []
    for poly in me.polygons:
        for li in poly.loop_indices:
            co = me.vertices[me.loops[li].vertex_index].co
            d = np.array([co.x - x, co.y, 0.0])
            normals.append(tuple(d / np.linalg.norm(d)))
    me.normals_split_custom_set(normals)
    me.materials.append(mat)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return me


def build(bpy, kind):
    scene = bpy.context.scene
    bs.black_world()
    scene.render.resolution_x, scene.render.resolution_y = 96, 64
    scene.render.resolution_percentage = 100
    bs.mesh("Floor", [(-6, -6, 0), (6, -6, 0), (6, 6, 0), (-6, 6, 0)], [(0, 1, 2, 3)],
            bs.kit.principled("Floor", (0.8, 0.8, 0.8), 0.7))
    stone = bs.kit.principled("Stone", (0.7, 0.65, 0.6), 0.7)
    me = pillar("Pillar", -1.0, stone)
    pillar("Octagon", -2.3, stone, n=8, r=0.3, flip_every=0)
    bs.kit.sphere("Ball", (0.9, 0.0, 0.6), 0.6, stone, segments=12, rings=6)
    bs.camera((0, -5.5, 1.6), (82, 0, 0), lens=30)
    if kind == "sun":
        bs.light("SUN", rotation_deg=(70, 0, -70), energy=3.0, angle=0.0)
    else:
        bs.light("AREA", location=(-3, -2, 3), rotation_deg=(50, 0, -60), energy=600.0, size=1.5)
    return scene, me


@pytest.mark.parametrize("kind", ["sun", "area"])
def test_custom_normals_against_their_faces_render_as_in_cycles(bpy, kind):
    scene, me = build(bpy, kind)
    cn = np.zeros(len(me.loops) * 3)
    me.corner_normals.foreach_get("vector", cn)
    faces = np.array([p.normal[:] for p in me.polygons])
    owner = np.repeat(np.arange(len(me.polygons)), [p.loop_total for p in me.polygons])
    against = np.mean(np.sum(cn.reshape(-1, 3) * faces[owner], 1) < 0)
    assert 0.3 < against < 0.4  # Blender keeps them: a third of the corners point into their faces
    a, b = bs.cycles_pair(scene, 64 if kind == "sun" else 1024)
    ours = bs.render_manylights(scene, lights=8192)["Combined"]
    c = bs.compare(ours, a, b)
    lum = lambda im: im[..., :3].astype(np.float64).mean(-1)  # noqa: E731
    ref, x = (lum(a) + lum(b)) / 2, lum(ours)
    lit = ref > 0.2 * np.percentile(ref, 99)
    pad = np.pad(lit, 1)
    along = (pad[:-2, 1:-1] & pad[2:, 1:-1]) | (pad[1:-1, :-2] & pad[1:-1, 2:])
    seams = lit & along & (x < 0.1 * ref)
    print(kind, {k: round(float(v), 4) for k, v in c.items()}, "seam pixels", int(seams.sum()))
    assert abs(c["mean_ratio"] - 1) <= 0.02, c
    assert c["rel_rmse"] <= 0.03, c
    assert not seams.any(), np.argwhere(seams)[:10]
