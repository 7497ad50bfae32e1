"""Build blend_scenes/textured.blend: textured surfaces of every kind the core reads (issue 19).

Rerun with:  .venv/bin/python blend_scenes/make_textured.py [OUT.blend]

A room corner lit by a low sun and an area light, one diffuse bounce: a checker floor (a 2×2
image, Closest, through a Mapping that repeats it six times), a brick wall (its colour and a
normal map made from the same height field), a photograph on it (Blender's forest.exr studio
light, cropped to its horizon and stored as an 8-bit sRGB PNG, as a photo would be), leaf cards
whose alpha cuts them out and whose shadows fall on the floor, a box coloured by a vertex colour
attribute, and a ball whose colour is a Noise Texture through a ColorRamp (which Blender bakes
for the core). Every image is generated here and packed into the file.
"""
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import (area, box, camera, hdri_path, light, mesh_object,  # noqa: E402
                 render_settings, save, sphere, world)


def packed_image(name, px, space="sRGB", float_buffer=False):
    """An image of pixels px (H, W, 4) in [0, 1] (row 0 at the bottom), packed into the file as a
    PNG (8 bits) or an EXR (float)."""
    h, w = px.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=True, float_buffer=float_buffer)
    img.pixels.foreach_set(np.asarray(px, np.float32).ravel())
    img.file_format = "OPEN_EXR" if float_buffer else "PNG"
    img.pack()
    img.colorspace_settings.name = space
    return img


def principled(name):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender < 5 makes node trees on request
        mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = 0.6
    return mat, mat.node_tree, bsdf


def image_node(tree, img, interpolation="Linear", scale=None):
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation = img, interpolation
    if scale is not None:
        coord = tree.nodes.new("ShaderNodeTexCoord")
        mapping = tree.nodes.new("ShaderNodeMapping")
        mapping.inputs["Scale"].default_value = scale
        tree.links.new(coord.outputs["UV"], mapping.inputs["Vector"])
        tree.links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    return tex


def uv_quad(name, verts, mat, uv=((0, 0), (1, 0), (1, 1), (0, 1))):
    ob = mesh_object(name, verts, [(0, 1, 2, 3)], mat)
    layer = ob.data.uv_layers.new(name="UVMap")
    layer.uv.foreach_set("vector", np.array(uv, np.float32).ravel())
    return ob


def bricks(w=256, h=128):
    """(colour (h, w, 4), height (h, w)): running-bond bricks 64×32 texels with 4-texel mortar."""
    y, x = np.mgrid[0:h, 0:w]
    row = y // 32
    xs = (x + 32 * (row % 2)) % 64
    mortar = (xs < 4) | (y % 32 < 4)
    rng = np.random.default_rng(3)
    tint = rng.uniform(0.75, 1.0, (h // 32 + 1, w // 64 + 2))[row, (x + 32 * (row % 2)) // 64]
    brick = np.stack([0.62 * tint, 0.30 * tint, 0.22 * tint], -1)
    col = np.where(mortar[..., None], [0.72, 0.70, 0.66], brick)
    height = np.where(mortar, 0.0, 1.0)
    return np.concatenate([col, np.ones((h, w, 1))], -1), height


def normal_map(height, strength=3.0):
    """A tangent-space normal map of a height field (texels of the UV map's u and v)."""
    gy, gx = np.gradient(height)
    n = np.stack([-strength * gx, -strength * gy, np.ones_like(height)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.concatenate([(n + 1) / 2, np.ones(height.shape + (1,))], -1)


def leaf(size=128):
    """RGBA (size, size, 4): a leaf (an ellipse with a stem vein) on transparent texels."""
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size - 0.5
    inside = (x / 0.22) ** 2 + (y / 0.46) ** 2 < 1
    vein = np.abs(x) < 0.012
    col = np.where(vein[..., None], [0.35, 0.45, 0.12], [0.18, 0.42, 0.10])
    col = col * (0.8 + 0.4 * (y + 0.5))[..., None]
    return np.concatenate([col, inside[..., None].astype(float)], -1)


def photo():
    """Blender's forest.exr, its horizon band, 256×128, tone-mapped to [0, 1]."""
    img = bpy.data.images.load(hdri_path())
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    px = px.reshape(h, w, 4)[h // 4: 3 * h // 4, w // 4: 3 * w // 4, :3]
    sy, sx = px.shape[0] // 128, px.shape[1] // 256
    px = px[:128 * sy, :256 * sx].reshape(128, sy, 256, sx, 3).mean((1, 3))
    px = px / (1 + px)  # Reinhard, then sRGB as a camera would store it
    srgb = np.where(px <= 0.0031308, 12.92 * px, 1.055 * np.power(px, 1 / 2.4) - 0.055)
    bpy.data.images.remove(img)
    return np.concatenate([np.clip(srgb, 0, 1), np.ones((128, 256, 1))], -1)


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene

    floor, tree, bsdf = principled("Checker")
    checker = np.array([[[0.85, 0.80, 0.70, 1], [0.25, 0.18, 0.12, 1]],
                        [[0.25, 0.18, 0.12, 1], [0.85, 0.80, 0.70, 1]]])
    tex = image_node(tree, packed_image("checker.png", checker), "Closest", (6.0, 6.0, 1.0))
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    uv_quad("Floor", [(-3, -2, 0), (3, -2, 0), (3, 4, 0), (-3, 4, 0)], floor)

    wall, tree, bsdf = principled("Bricks")
    col, height = bricks()
    tex = image_node(tree, packed_image("bricks.png", col), scale=(3.0, 3.0, 1.0))
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    normals = packed_image("bricks_normal.png", normal_map(height), "Non-Color")
    ntex = image_node(tree, normals, scale=(3.0, 3.0, 1.0))
    nmap = tree.nodes.new("ShaderNodeNormalMap")
    tree.links.new(ntex.outputs["Color"], nmap.inputs["Color"])
    tree.links.new(nmap.outputs["Normal"], bsdf.inputs["Normal"])
    uv_quad("Wall", [(-3, 2, 0), (3, 2, 0), (3, 2, 3), (-3, 2, 3)], wall)

    canvas, tree, bsdf = principled("Photo")
    tex = image_node(tree, packed_image("photo.png", photo()))
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    uv_quad("Photo", [(-1.9, 1.97, 1.1), (-0.3, 1.97, 1.1), (-0.3, 1.97, 1.9), (-1.9, 1.97, 1.9)], canvas)

    leaves, tree, bsdf = principled("Leaves")
    tex = image_node(tree, packed_image("leaf.png", leaf()), "Closest")
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    tree.links.new(tex.outputs["Alpha"], bsdf.inputs["Alpha"])
    rng = np.random.default_rng(8)
    for k in range(7):  # cards tilted 40° towards the camera, between it and the wall
        cx, cy, cz = rng.uniform(-0.6, 1.8), rng.uniform(0.6, 1.5), rng.uniform(1.0, 1.6)
        a = rng.uniform(-0.6, 0.6)
        t = math.radians(40)
        u = np.array([math.cos(a), math.sin(a), 0.0]) * 0.25
        v = np.array([-math.sin(a) * math.cos(t), math.cos(a) * math.cos(t), math.sin(t)]) * 0.5
        c = np.array([cx, cy, cz])
        uv_quad(f"Leaf.{k}", [tuple(c - u - v), tuple(c + u - v), tuple(c + u + v), tuple(c - u + v)], leaves)

    painted, tree, bsdf = principled("Painted")
    attr = tree.nodes.new("ShaderNodeVertexColor")
    attr.layer_name = "Paint"
    tree.links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    ob = box("Box", (0.9, -0.6, 0.0), (1.6, 0.1, 0.7), painted)
    paint = ob.data.color_attributes.new("Paint", "BYTE_COLOR", "POINT")
    corners = [(0.9, 0.2, 0.1, 1), (0.1, 0.6, 0.9, 1), (0.95, 0.85, 0.2, 1), (0.2, 0.8, 0.3, 1)] * 2
    paint.data.foreach_set("color", np.array(corners, np.float32).ravel())

    marble, tree, bsdf = principled("Marble")
    noise = tree.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 4.0
    ramp = tree.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.15, 0.2, 0.45, 1)
    ramp.color_ramp.elements[1].color = (0.9, 0.85, 0.8, 1)
    tree.links.new(noise.outputs["Fac"], ramp.inputs["Fac"])
    tree.links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    sphere("Ball", (-1.0, 0.0, 0.45), 0.45, marble, segments=48, rings=24)

    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy, sun.angle = 3.0, math.radians(0.5)
    light("Sun", sun, (0, 0, 5), (math.radians(35), 0, math.radians(30)))
    area("Lamp", 150.0, 1.0, (-1.5, -1.0, 2.6), (math.radians(20), 0, 0))
    world((0.4, 0.5, 0.7), 0.15)
    camera((0.6, -4.4, 1.9), (76, 0, 4), lens=30.0)
    render_settings(scene, 240, 160, bounces=1)
    scene.cycles.transparent_max_bounces = 8  # Cycles' default: the leaves' cut-outs let light through
    return scene


if __name__ == "__main__":
    save(build, "textured.blend", sys.argv[1:])
