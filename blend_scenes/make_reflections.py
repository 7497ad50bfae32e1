"""Build blend_scenes/reflections.blend: glossy and mirror reflections with glossy bounces on.

Rerun with:  .venv/bin/python blend_scenes/make_reflections.py [OUT.blend]

Held out (issue 17): built to check the glossy eye paths and never used to choose their
settings. A polished floor (Principled dielectric, roughness 0.2), a diffuse back wall and a
terracotta side wall, three metal spheres (gold 0.05, silver 0.15, copper 0.3), a flat mirror
(metal, roughness 0) turned towards them, a diffuse blue box; two area lights and Blender's
forest.exr studio light as the world (strength 0.6), no ceiling. Two diffuse bounces and four
glossy ones (Cycles' default), Filter Glossy and reflective caustics off.
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import (area, box, camera, diffuse, hdri_path, mesh_object, principled,  # noqa: E402
                 render_settings, save, sphere, world)


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    floor = principled("PolishedFloor", (0.25, 0.25, 0.27), 0.2)
    mesh_object("Floor", [(-4, -3, 0), (4, -3, 0), (4, 3, 0), (-4, 3, 0)], [(0, 1, 2, 3)], floor)
    mesh_object("Back", [(-4, 2.5, 0), (4, 2.5, 0), (4, 2.5, 3), (-4, 2.5, 3)], [(0, 1, 2, 3)],
                diffuse("Wall", (0.7, 0.7, 0.68)))
    mesh_object("Side", [(-3.2, -3, 0), (-3.2, 2.5, 0), (-3.2, 2.5, 3), (-3.2, -3, 3)], [(0, 1, 2, 3)],
                diffuse("Terracotta", (0.65, 0.3, 0.18)))
    sphere("Gold", (-1.3, 0.4, 0.5), 0.5, principled("Gold", (0.95, 0.72, 0.32), 0.05, metallic=1.0), 64, 32)
    silver = principled("Silver", (0.9, 0.9, 0.92), 0.15, metallic=1.0)
    sphere("Silver", (0.1, 0.9, 0.55), 0.55, silver, 64, 32)
    sphere("Copper", (1.5, 0.0, 0.45), 0.45, principled("Copper", (0.95, 0.5, 0.35), 0.3, metallic=1.0),
           64, 32)
    box("BlueBox", (-0.5, -1.2, 0.0), (0.2, -0.5, 0.6), diffuse("Blue", (0.15, 0.25, 0.6)))
    c, s = math.cos(math.radians(-35)), math.sin(math.radians(-35))
    corners = [(-0.9, 0.0), (0.9, 0.0)]
    base = [(2.6 + c * x, 1.6 + s * x) for x, _ in corners]
    mesh_object("Mirror", [(base[0][0], base[0][1], 0.05), (base[1][0], base[1][1], 0.05),
                           (base[1][0], base[1][1], 1.9), (base[0][0], base[0][1], 1.9)], [(0, 1, 2, 3)],
                principled("Mirror", (0.95, 0.95, 0.95), 0.0, metallic=1.0))
    area("KeyLight", 300.0, 1.2, (-1.8, -1.6, 3.0), (math.radians(35), 0, math.radians(-30)), size_y=0.6)
    area("FillLight", 150.0, 0.8, (2.4, -1.4, 2.6), (math.radians(30), 0, math.radians(45)), size_y=0.8)
    w = world(strength=0.6)
    tree = w.node_tree
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(hdri_path())
    tree.links.new(env.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    camera((0.3, -5.4, 1.9), (78, 0, 3), lens=30.0)
    render_settings(scene, 240, 180, bounces=2, glossy=4)
    return scene


if __name__ == "__main__":
    save(build, "reflections.blend", sys.argv[1:])
