"""Small scenes built with bpy for the add-on and accuracy tests, and ways to render them."""
import math

import bpy
import numpy as np

import cycles_reference
import kit


def diffuse_material(name, color):
    return kit.diffuse(name, color)


def shader_material(name, bl_idname, **inputs):
    return kit.shader_material(name, bl_idname, **inputs)


def mesh(name, verts, faces, mat=None, location=(0, 0, 0)):
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.update()
    ob = bpy.data.objects.new(name, me)
    if mat is not None:
        ob.data.materials.append(mat)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    return ob


def box(name, center, size, mat):
    cx, cy, cz = center
    sx, sy, sz = (s / 2 for s in size)
    v = [(cx + x * sx, cy + y * sy, cz + z * sz) for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)]
    f = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return mesh(name, v, f, mat)


def camera(location, rotation_deg, lens=35.0, **kw):
    ob = kit.camera(location, rotation_deg, lens)
    for k, v in kw.items():
        setattr(ob.data, k, v)
    return ob


def light(kind, location=(0, 0, 2), rotation_deg=(0, 0, 0), **props):
    data = bpy.data.lights.new(kind.lower(), kind)
    for k, v in props.items():
        setattr(data, k, v)
    return kit.light(kind.lower(), data, location, tuple(math.radians(a) for a in rotation_deg))


def black_world(color=(0, 0, 0), strength=1.0):
    return kit.world(color, strength)


def sky_world(elevation_deg=35.0, rotation_deg=40.0, strength=0.2):
    """Blender's default physical sky (multiple scattering in Blender 5, Nishita before)."""
    return kit.sky_world(math.radians(elevation_deg), math.radians(rotation_deg), strength)


def gradient_world():
    """A horizon gradient: the view direction's z through a colour ramp, over a blue colour."""
    w = black_world()
    tree = w.node_tree
    coord = tree.nodes.new("ShaderNodeTexCoord")
    xyz = tree.nodes.new("ShaderNodeSeparateXYZ")
    ramp = tree.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].position = 0.0
    ramp.color_ramp.elements[0].color = (0.05, 0.04, 0.03, 1)
    ramp.color_ramp.elements[1].position = 0.6
    ramp.color_ramp.elements[1].color = (0.3, 0.5, 1.2, 1)
    tree.links.new(coord.outputs["Generated"], xyz.inputs["Vector"])
    tree.links.new(xyz.outputs["Z"], ramp.inputs["Fac"])
    tree.links.new(ramp.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    return w


def stage(width=64, height=48):
    """A floor, a back wall and a box casting shadows, seen from above at an angle."""
    scene = bpy.context.scene
    floor = diffuse_material("Floor", (0.8, 0.8, 0.8))
    wall = diffuse_material("Wall", (0.5, 0.6, 0.7))
    mesh("Floor", [(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)], [(0, 1, 2, 3)], floor)
    mesh("Wall", [(-3, 2, 0), (3, 2, 0), (3, 2, 3), (-3, 2, 3)], [(0, 1, 2, 3)], wall)
    box("Box", (-0.4, 0.3, 0.4), (0.8, 0.8, 0.8), diffuse_material("Box", (0.7, 0.4, 0.3)))
    camera((0.3, -4.6, 3.1), (58, 0, 3))
    black_world()
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    return scene


def render_passes(scene, engine="MANYLIGHTS"):
    """Render through bpy.ops.render.render(write_still=True) to a multilayer EXR; every channel."""
    scene.render.engine = engine
    return cycles_reference.render_channels(scene)


def render_manylights(scene, lights=4096, bounces=0, method="brute", glossy=None):
    """glossy: the glossy bounces (None: the scene's Light Paths, as Cycles was last set)."""
    s = scene.manylights
    s.method, s.light_budget, s.bounces = method, lights, bounces
    if glossy is not None:
        s.glossy_bounces = glossy
    return render_passes(scene)


def cycles_pair(scene, samples, bounces=0, glossy=0):
    """Two Cycles renders with different seeds (direct light only by default)."""
    a, _ = cycles_reference.render_cycles(scene, samples, 0, bounces, glossy)
    b, _ = cycles_reference.render_cycles(scene, samples, 1, bounces, glossy)
    return a, b


def compare(ours, a, b):
    """Mean ratio and relative RMSE of `ours` against the mean of two Cycles renders, with the
    reference's own noise taken out: E[(x − ref)²] = (x − truth)² + var(ref), and var(ref) of a
    two-render mean is estimated per pixel as (A − B)²/4, so it is subtracted from the MSE.
    Errors are on the RGB mean; relative RMSE is RMSE / mean of the reference."""
    lum = lambda im: im[..., :3].astype(np.float64).mean(-1)
    x, ra, rb = lum(ours), lum(a), lum(b)
    ref = (ra + rb) / 2
    mse = np.mean((x - ref) ** 2)
    noise = np.mean((ra - rb) ** 2) / 4
    m = ref.mean()
    return {"mean_ratio": x.mean() / m, "rel_rmse": np.sqrt(max(mse - noise, 0.0)) / m,
            "rel_rmse_raw": np.sqrt(mse) / m, "ref_noise": np.sqrt(noise) / m}
