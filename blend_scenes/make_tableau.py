"""Build blend_scenes/tableau.blend: a still life lit only by an HDR environment map.

Rerun with:  .venv/bin/python blend_scenes/make_tableau.py [OUT.blend]

The lighting is Blender's own CC0 world HDRI 'forest.exr' (1K equirectangular, shipped in the bpy
package under datafiles/studiolights/world), packed into the .blend so nothing is read from
outside at render time, rotated 40° about Z by a Mapping node. On a diffuse table: boxes,
spheres, a glossy Principled bowl-ish sphere and a metal block, all from Diffuse and Principled
BSDFs. The paper's 'Tableau' in spirit.
"""
import math
import os
import sys

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from kit import diffuse, hdri_path, principled, render_settings, save  # noqa: E402


def add(ob, mat):
    ob.data.materials.append(mat)
    return ob


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_plane_add(size=6.0, location=(0, 0, 0))
    add(bpy.context.object, diffuse("Table", (0.55, 0.5, 0.45)))
    bpy.ops.mesh.primitive_cube_add(size=0.8, location=(-0.9, 0.4, 0.4), rotation=(0, 0, math.radians(25)))
    add(bpy.context.object, diffuse("Clay", (0.7, 0.35, 0.25)))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.45, location=(0.2, 0.1, 0.45), segments=48, ring_count=24)
    bpy.ops.object.shade_smooth()
    add(bpy.context.object, principled("Plastic", (0.1, 0.25, 0.6), 0.35))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.3, location=(1.0, -0.5, 0.3), segments=32, ring_count=16)
    bpy.ops.object.shade_smooth()
    add(bpy.context.object, diffuse("Chalk", (0.85, 0.85, 0.8)))
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0.9, 0.8, 0.25))
    add(bpy.context.object, principled("Brass", (0.9, 0.7, 0.4), 0.4, metallic=1.0))

    world = bpy.data.worlds.new("Forest")
    if world.node_tree is None:
        world.use_nodes = True
    tree = world.node_tree
    bg = tree.nodes["Background"]
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    img = bpy.data.images.load(hdri_path())
    img.pack()
    env.image = img
    mapping = tree.nodes.new("ShaderNodeMapping")
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(40))
    coord = tree.nodes.new("ShaderNodeTexCoord")
    tree.links.new(coord.outputs["Generated"], mapping.inputs["Vector"])
    tree.links.new(mapping.outputs["Vector"], env.inputs["Vector"])
    tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    bg.inputs["Strength"].default_value = 1.0
    scene.world = world

    cam = bpy.data.cameras.new("Camera")
    cam.lens = 40.0
    cob = bpy.data.objects.new("Camera", cam)
    cob.location = (0.4, -4.2, 1.9)
    cob.rotation_euler = (math.radians(72), 0.0, math.radians(4))
    scene.collection.objects.link(cob)
    scene.camera = cob

    render_settings(scene, 320, 240, bounces=2)
    return scene


if __name__ == "__main__":
    save(build, "tableau.blend", sys.argv[1:])
