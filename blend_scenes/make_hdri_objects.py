"""Build blend_scenes/hdri_objects.blend: diffuse objects on a floor under an HDRI.

Rerun with:  .venv/bin/python blend_scenes/make_hdri_objects.py [OUT.blend]

Held out (issue 15): built to check the automatic settings and never used to choose them. Blender's
own forest.exr studio light as the world (strength 1), a grey floor disc of 8 m, a smooth sphere,
a torus-like ring of blocks and a tall box, diffuse. Two diffuse bounces.
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import box, camera, diffuse, hdri_path, mesh_object, render_settings, save, sphere, world  # noqa: E402


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    grey = diffuse("Floor", (0.5, 0.5, 0.5))
    clay = diffuse("Clay", (0.7, 0.45, 0.3))
    white = diffuse("White", (0.8, 0.8, 0.8))
    teal = diffuse("Teal", (0.15, 0.45, 0.45))
    ring = [(4 * math.cos(2 * math.pi * k / 48), 4 * math.sin(2 * math.pi * k / 48), 0.0) for k in range(48)]
    mesh_object("Floor", ring, [tuple(range(48))], grey)
    sphere("Ball", (0.0, 0.0, 0.6), 0.6, clay, segments=48, rings=24)
    box("Tower", (-1.6, 0.4, 0.0), (-1.0, 1.0, 1.8), white)
    for k in range(8):
        a = 2 * math.pi * k / 8
        cx, cy = 1.4 + 0.6 * math.cos(a), -0.2 + 0.6 * math.sin(a)
        box(f"Ring.{k}", (cx - 0.12, cy - 0.12, 0.0), (cx + 0.12, cy + 0.12, 0.3 + 0.05 * k), teal)
    w = world()
    tree = w.node_tree
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(hdri_path())
    tree.links.new(env.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    camera((0.0, -4.6, 1.7), (74, 0, 0), lens=32.0)
    render_settings(scene, 320, 240, bounces=2)
    return scene


if __name__ == "__main__":
    save(build, "hdri_objects.blend", sys.argv[1:])
