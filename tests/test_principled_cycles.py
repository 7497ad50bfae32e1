"""The Principled BSDF and shading normals against Cycles, at every angle (brute force, direct light).

The sweep: roughness 0, 0.1, 0.3, 0.5, 0.7, 1 × metallic 0 and 1 (base colour 0.8), on a plane
whose image rows run from 85° to 35° between the view ray and the normal, and on smooth-shaded
spheres (every view angle, their silhouettes and terminators), each under a sun and under an
area light. (Roughness 0 under the area light is left out: a mirror shows the light's shape,
which Cycles finds by following the mirror direction — the glossy-paths issue, not this model's:
point lights cannot be seen in a mirror.) Checked per image row (a plane's row is one view angle; a sphere's row crosses it
from lit side to terminator to silhouette): the ratio of the row means within 2% of 1, net of
the reference's noise — the row's mean difference between two Cycles renders of different
seeds, σ ≈ |A − B|/2, is allowed on top (three of it), and a row must hold enough light to be
measured (below 2% of the image's brightest row the ratio is noise). The sun is a delta light
(Cycles' estimate has no noise there); the area light is 32 768 of our point lights.

Measured (bpy 5.0.1): the worst row of any material, view angle and light is 0.78% off (metal
at roughness 0.3, where the highlight is sharpest among the lobes the sweep keeps); the model
before this one was 0.39× Cycles at 86° on a rough dielectric plane (0.18× at 88°).
"""
import math

import numpy as np
import pytest

import blender_scenes as bs
import cycles_reference  # noqa: F401  (bs.cycles_reference)

pytestmark = pytest.mark.blender

ROUGHNESS = [0.0, 0.1, 0.3, 0.5, 0.7, 1.0]
METALLIC = [0.0, 1.0]
MATERIALS = [(r, m) for m in METALLIC for r in ROUGHNESS]
BASE = (0.8, 0.8, 0.8, 1.0)
# Point lights the area light becomes: at 8 192 the highlight of roughness 0.1 on metal is a
# visible grid of 8 192 tiny highlights (a row of the sphere 2.2% off, measured); 32 768 make it
# 0.8%, like the rest.
LIGHTS = 32768


def principled(r, m):
    return bs.shader_material(f"P{r}_{m}", "ShaderNodeBsdfPrincipled",
                              **{"Base Color": BASE, "Roughness": r, "Metallic": m})


def add_light(kind, sun=(60, 0, 150)):
    if kind == "sun":  # plane: 30° above the horizon, in front of the camera and 30° to its right
        bs.light("SUN", rotation_deg=sun, energy=3.0, angle=0.0)
    else:
        bs.light("AREA", location=(2.5, 9.0, 3.0), rotation_deg=(-55, 0, -15), energy=2500.0, size=2.0)


def plane_scene(kind, r, m):
    """A 200 m plane; the camera 1.6 m above it looks 30° down with a 50° vertical field of view:
    its 100 rows see the plane from 85° (the top row) to 35° from the normal."""
    scene = bpy_scene(8, 100)
    bs.mesh("Plane", [(-100, -100, 0), (100, -100, 0), (100, 100, 0), (-100, 100, 0)], [(0, 1, 2, 3)],
            principled(r, m))
    cam = bs.camera((0, 0, 1.6), (60, 0, 0), lens=20.0, sensor_fit="VERTICAL")
    cam.data.sensor_height = 2 * 20.0 * math.tan(math.radians(25))
    add_light(kind)
    return scene


def sphere_scene(kind):
    """Twelve smooth-shaded UV spheres (64 × 32), one per material, seen by an orthographic camera."""
    scene = bpy_scene(180, 64)
    scene.render.film_transparent = True  # alpha tells which pixels the spheres cover
    for i, (r, m) in enumerate(MATERIALS):
        bs.kit.sphere(f"S{i}", ((i % 6) - 2.5, 0, 0.5 - (i // 6)), 0.45, principled(r, m), segments=64,
                      rings=32)
    bs.camera((0, -6, 0), (90, 0, 0), type="ORTHO", ortho_scale=6.0)
    add_light(kind, sun=(45, 0, -30))  # from the camera's side, upper left: a terminator on the right
    if kind == "area":
        area = [o for o in scene.objects if o.type == "LIGHT"][0]
        area.location, area.rotation_euler = (-2.0, -3.0, 3.0), tuple(math.radians(a) for a in (50, 0, -35))
        area.data.energy = 800.0
    return scene


def bpy_scene(w, h):
    import bpy
    scene = bpy.context.scene
    bs.black_world()
    scene.render.resolution_x, scene.render.resolution_y = w, h
    scene.render.resolution_percentage = 100
    return scene


def renders(scene, kind, alpha=False, spp=1024, lights=LIGHTS):
    """(ours, Cycles A, Cycles B): luminance (H, W); with alpha, also the pixels every render
    covers fully (Cycles' pixel filter, 0.01 px wide, still straddles a silhouette)."""
    lum = lambda im: im[..., :3].astype(np.float64).mean(-1)  # noqa: E731
    spp = 16 if kind == "sun" else spp
    a, _ = bs.cycles_reference.render_cycles(scene, spp, 0, 0)
    b, _ = bs.cycles_reference.render_cycles(scene, spp, 1, 0)
    ours = bs.render_manylights(scene, lights=lights)["Combined"]
    assert np.all(np.isfinite(ours))
    out = lum(ours), lum(a), lum(b)
    return out + ((a[..., 3] == 1) & (b[..., 3] == 1) & (ours[..., 3] == 1),) if alpha else out


def row_check(x, a, b, cols=slice(None), label=""):
    """Rows whose ratio of means is off by more than 2% + 3σ of the reference (see the module
    docstring); returns (worst |ratio − 1| over measured rows, failures)."""
    x, a, b = x[:, cols], a[:, cols], b[:, cols]
    ref = (a + b) / 2
    rm, xm = ref.mean(1), x.mean(1)
    sigma = np.abs(a.mean(1) - b.mean(1)) / 2
    measured = rm > 0.02 * rm.max()
    ratio = xm / np.maximum(rm, 1e-30)
    tol = 0.02 + 3 * sigma / np.maximum(rm, 1e-30)
    bad = measured & (np.abs(ratio - 1) > tol)
    worst = float(np.max(np.abs(ratio[measured] - 1))) if np.any(measured) else 0.0
    fails = [f"{label} row {i}: {ratio[i]:.4f} (tol {tol[i]:.4f})" for i in np.nonzero(bad)[0]]
    return worst, fails


@pytest.mark.parametrize("kind", ["sun", "area"])
def test_principled_plane_at_every_view_angle(bpy, kind):
    fails, worst = [], {}
    for r, m in MATERIALS:
        if kind == "area" and r == 0:
            continue  # a mirror image of the light (module docstring)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = plane_scene(kind, r, m)
        x, a, b = renders(scene, kind, spp=512, lights=8192)  # no sharp highlight in view
        w, f = row_check(x, a, b, label=f"r={r} m={m}")
        worst[(r, m)] = round(w, 4)
        fails += f
    print(kind, "plane: worst |row ratio − 1|", worst)
    assert not fails, fails[:20]


@pytest.mark.parametrize("kind", ["sun", "area"])
def test_principled_spheres_at_every_view_angle(bpy, kind):
    scene = sphere_scene(kind)
    x, a, b, covered = renders(scene, kind, alpha=True)
    fails, worst = [], {}
    keep = np.ones_like(covered)
    for i, (r, m) in enumerate(MATERIALS):
        cols = slice((i % 6) * 30, (i % 6) * 30 + 30)
        rows = slice((i // 6) * 32, (i // 6) * 32 + 32)
        if kind == "area" and r == 0:
            keep[rows, cols] = False  # a mirror image of the light (module docstring)
            continue
        w, f = row_check(x[rows], a[rows], b[rows], cols, label=f"r={r} m={m}")
        worst[(r, m)] = round(w, 4)
        fails += f
    lit = covered & keep & ((a + b) / 2 > 0.01 * np.percentile((a + b) / 2, 99))
    dark = lit & (x < 0.05 * (a + b) / 2)
    print(kind, "spheres: worst |row ratio − 1|", worst, "dark where Cycles is lit:", int(dark.sum()))
    assert not fails, fails[:20]
    assert dark.sum() == 0


def test_principled_white_furnace_against_cycles(bpy):
    """White Principled spheres (base colour 1) in a uniform white world, direct light only: every
    pixel is the BSDF's albedo at its view angle, in Cycles as in ours — no energy gained, and lost
    only where Cycles loses it. Roughness 0.3 and up (below, the lobe sees the world as a mirror
    does, by following the mirror direction: the glossy-paths issue); per row as above."""
    scene = bpy_scene(180, 64)
    scene.render.film_transparent = True
    for i, (r, m) in enumerate(MATERIALS):
        mat = bs.shader_material(f"W{r}_{m}", "ShaderNodeBsdfPrincipled",
                                 **{"Base Color": (1, 1, 1, 1), "Roughness": r, "Metallic": m})
        bs.kit.sphere(f"S{i}", ((i % 6) - 2.5, 0, 0.5 - (i // 6)), 0.45, mat, segments=64, rings=32)
    bs.camera((0, -6, 0), (90, 0, 0), type="ORTHO", ortho_scale=6.0)
    bs.black_world((1.0, 1.0, 1.0), 1.0)
    lum = lambda im: im[..., :3].astype(np.float64).mean(-1)  # noqa: E731
    a, _ = bs.cycles_reference.render_cycles(scene, 512, 0, 0)
    b, _ = bs.cycles_reference.render_cycles(scene, 512, 1, 0)
    ours = bs.render_manylights(scene, lights=16384)["Combined"]  # 8 192: roughness 0.3 metal 2.0% off
    x, a3, b3 = lum(ours), lum(a), lum(b)
    covered = (a[..., 3] == 1) & (b[..., 3] == 1) & (ours[..., 3] == 1)
    fails, worst = [], {}
    for i, (r, m) in enumerate(MATERIALS):
        if r < 0.3:
            continue
        cols = slice((i % 6) * 30, (i % 6) * 30 + 30)
        rows = slice((i // 6) * 32, (i // 6) * 32 + 32)
        mask = covered[rows, cols]
        w, f = row_check(np.where(mask, x[rows, cols], 0), np.where(mask, a3[rows, cols], 0),
                         np.where(mask, b3[rows, cols], 0), label=f"r={r} m={m}")
        worst[(r, m)] = round(w, 4)
        fails += f
        assert x[rows, cols][mask].max() <= 1.02, (r, m)  # no energy gained
    print("furnace: worst |row ratio − 1|", worst, "Cycles' albedo range",
          round(float(((a3 + b3) / 2)[covered].min()), 3), round(float(((a3 + b3) / 2)[covered].max()), 3))
    assert not fails, fails[:20]


def test_glossy_spheres_take_the_floors_light_as_cycles_does_with_glossy_zero(bpy):
    """Blue plastic spheres (roughness 0.2 / 0.35 / 0.6, IOR 1.5) over a white floor in the sun,
    one diffuse bounce, Glossy bounces 0: the light the floor gives the spheres' lower halves,
    per channel, against Cycles (its 1-bounce render minus its direct one). With no glossy bounce
    left Cycles lets indirect light in along its diffuse draws only, but weighs them by the
    specular lobe too (materials.indirect_share). Through the diffuse lobe alone the spheres' red
    (their smallest albedo) came out 0.91 / 0.83 / 0.80 of Cycles' and their blue 1.00 / 1.02 /
    1.06; now 0.98 / 0.97 / 1.00 in every channel alike (bpy 5.0.1, Cycles 512 samples, 16 384
    lights; with the floor 20 m across its VPLs were too sparse near the spheres: 0.93–0.95).
    Asserted: every channel within 5% + 3σ of the reference's noise."""
    scene = bpy_scene(120, 48)
    floor = bs.shader_material("Floor", "ShaderNodeBsdfDiffuse", **{"Color": (0.8, 0.8, 0.8, 1)})
    bs.mesh("Floor", [(-2.5, -2.5, 0), (2.5, -2.5, 0), (2.5, 2.5, 0), (-2.5, 2.5, 0)], [(0, 1, 2, 3)], floor)
    rough = (0.2, 0.35, 0.6)
    for i, r in enumerate(rough):
        mat = bs.shader_material(f"B{r}", "ShaderNodeBsdfPrincipled",
                                 **{"Base Color": (0.1, 0.25, 0.6, 1), "Roughness": r})
        bs.kit.sphere(f"S{i}", ((i - 1) * 1.3, 0, 0.5), 0.45, mat, segments=64, rings=32)
    bs.camera((0, -6, 0.5), (90, 0, 0), type="ORTHO", ortho_scale=4.0)
    bs.light("SUN", rotation_deg=(30, 0, 20), energy=3.0, angle=0.0)
    scene.render.film_transparent = True
    spp = 512
    c0, _ = bs.cycles_reference.render_cycles(scene, 16, 0, 0)
    a, _ = bs.cycles_reference.render_cycles(scene, spp, 0, 1)
    b, _ = bs.cycles_reference.render_cycles(scene, spp, 1, 1)
    o0 = bs.render_manylights(scene, lights=16384, bounces=0, glossy=0)["Combined"]
    o1 = bs.render_manylights(scene, lights=16384, bounces=1, glossy=0)["Combined"]
    assert np.all(np.isfinite(o1))
    covered = (a[..., 3] == 1) & (b[..., 3] == 1) & (o1[..., 3] == 1)
    rows = np.arange(a.shape[0])[:, None] >= a.shape[0] // 2  # row 0 is the top: the lower half
    x = np.arange(a.shape[1])[None, :]
    fails, seen = [], {}
    for i, r in enumerate(rough):
        centre = (i - 1) * 1.3 / 4.0 * a.shape[1] + a.shape[1] / 2
        mask = covered & rows & (np.abs(x + 0.5 - centre) < 0.3 / 4.0 * a.shape[1] * 2)
        ind_a = (a[mask, :3] - c0[mask, :3]).astype(np.float64).mean(0)
        ind_b = (b[mask, :3] - c0[mask, :3]).astype(np.float64).mean(0)
        ref = (ind_a + ind_b) / 2
        ours = (o1[mask, :3] - o0[mask, :3]).astype(np.float64).mean(0)
        ratio = ours / ref
        tol = 0.05 + 3 * np.abs(ind_a - ind_b) / 2 / ref
        seen[r] = (ratio.round(3), int(mask.sum()))
        if np.any(np.abs(ratio - 1) > tol):
            fails.append((r, ratio.round(3), tol.round(3)))
    print("indirect on the spheres' lower halves, ours / Cycles per channel:", seen)
    assert not fails, fails


def test_a_half_metal_lights_its_surroundings_as_cycles_does_with_caustics_off(bpy):
    """An orange block, metallic 0.5, in the sun before a white wall, one diffuse bounce, Glossy 0,
    reflective caustics off (the references' setting): after a diffuse bounce Cycles builds no
    metal or specular closure but keeps the metal's share off the diffuse layer, so the block
    scatters base × (1 − metallic) diffusely (materials.MaterialTable.kd) — a full metal lights
    nothing. The light on the wall beside and above the block, against Cycles' 1-bounce render
    minus its direct one, per channel: 1.04 / 1.04 / 1.04 (a diffuse block: 1.04 too; with the
    base colour whole it would be twice that) (bpy 5.0.1, Cycles 256 samples, 16 384 lights).
    Asserted: within 8% + 3σ of the reference's noise."""
    scene = bpy_scene(64, 48)
    wall = bs.shader_material("Wall", "ShaderNodeBsdfDiffuse", **{"Color": (0.8, 0.8, 0.8, 1)})
    bs.mesh("Wall", [(-3, 1, -1), (3, 1, -1), (3, 1, 3), (-3, 1, 3)], [(0, 1, 2, 3)], wall)
    metal = bs.shader_material("Metal", "ShaderNodeBsdfPrincipled",
                               **{"Base Color": (0.9, 0.5, 0.1, 1), "Metallic": 0.5, "Roughness": 0.4})
    bs.mesh("Block", [(-0.5, 0.2, 0), (0.5, 0.2, 0), (0.5, 0.6, 0), (-0.5, 0.6, 0),
                      (-0.5, 0.2, 1), (0.5, 0.2, 1), (0.5, 0.6, 1), (-0.5, 0.6, 1)],
            [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)], metal)
    bs.camera((0, -5, 0.5), (90, 0, 0), type="ORTHO", ortho_scale=4.0)
    bs.light("SUN", rotation_deg=(50, 0, 0), energy=3.0, angle=0.0)  # from behind the camera, high
    c0, _ = bs.cycles_reference.render_cycles(scene, 16, 0, 0)
    a, _ = bs.cycles_reference.render_cycles(scene, 256, 0, 1)
    b, _ = bs.cycles_reference.render_cycles(scene, 256, 1, 1)
    o0 = bs.render_manylights(scene, lights=16384, bounces=0, glossy=0)["Combined"]
    o1 = bs.render_manylights(scene, lights=16384, bounces=1, glossy=0)["Combined"]
    assert np.all(np.isfinite(o1))
    H, W = a.shape[:2]  # the wall above the block's top (z > 1) and beside it (|x| > 0.5)
    z = 0.5 + (H / 2 - (np.arange(H) + 0.5)) * 4.0 / W
    x = (np.arange(W) + 0.5 - W / 2) * 4.0 / W
    mask = (z[:, None] > 1.05) | (np.abs(x[None, :]) > 0.55)
    ra, rb, ro = ((v[..., :3] - w[..., :3]).astype(np.float64)[mask].mean(0)
                  for v, w in ((a, c0), (b, c0), (o1, o0)))
    ref = (ra + rb) / 2
    ratio = ro / ref
    tol = 0.08 + 3 * np.abs(ra - rb) / 2 / ref
    print("the light the block gives the wall, ours / Cycles per channel:", ratio.round(3), tol.round(3))
    assert np.all(np.abs(ratio - 1) < tol), (ratio, tol)
