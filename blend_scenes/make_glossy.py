"""Build blend_scenes/glossy.blend: glossy and diffuse objects under area lights — where VPL
methods are known to struggle.

Rerun with:  .venv/bin/python blend_scenes/make_glossy.py [OUT.blend]

A 6 × 5 m stage with a back and a side wall (diffuse), a polished dark floor (Principled,
roughness 0.25), and on it a glossy red sphere (roughness 0.2), a rough gold metal sphere
(0.35), a diffuse white sphere, a brushed-steel box (metal, 0.3) and a diffuse blue box. Two
rectangular area lights, their highlights in view. Two diffuse bounces and four glossy ones
(Cycles' default): indirect light reaches the glossy lobes through eye paths (manylights.glossy).
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import area, box, camera, diffuse, mesh_object, principled, render_settings, save, sphere, world  # noqa: E402


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    wall = diffuse("Wall", (0.7, 0.7, 0.68))
    side = diffuse("SideWall", (0.6, 0.45, 0.3))
    floor = principled("PolishedFloor", (0.08, 0.08, 0.09), 0.25)
    mesh_object("Floor", [(-3, -3, 0), (3, -3, 0), (3, 2, 0), (-3, 2, 0)], [(0, 1, 2, 3)], floor)
    mesh_object("Back", [(-3, 2, 0), (3, 2, 0), (3, 2, 3), (-3, 2, 3)], [(0, 1, 2, 3)], wall)
    mesh_object("Side", [(-3, -3, 0), (-3, 2, 0), (-3, 2, 3), (-3, -3, 3)], [(0, 1, 2, 3)], side)
    sphere("GlossyRed", (-1.2, 0.2, 0.6), 0.6, principled("RedPlastic", (0.7, 0.06, 0.04), 0.2), 48, 24)
    sphere("Gold", (0.4, 0.6, 0.5), 0.5, principled("Gold", (0.95, 0.75, 0.35), 0.35, metallic=1.0), 48, 24)
    sphere("Chalk", (1.6, -0.4, 0.4), 0.4, diffuse("Chalk", (0.8, 0.8, 0.78)), 32, 16)
    box("Steel", (-0.4, -0.9, 0.0), (0.3, -0.2, 0.7),
        principled("Steel", (0.6, 0.6, 0.62), 0.3, metallic=1.0))
    box("BlueBox", (1.4, 0.9, 0.0), (2.2, 1.7, 1.0), diffuse("Blue", (0.15, 0.25, 0.6)))
    area("KeyLight", 250.0, 1.2, (-1.5, -1.8, 2.8), (math.radians(35), 0, math.radians(-30)), size_y=0.5)
    area("FillLight", 120.0, 0.8, (2.2, -1.0, 2.5), (math.radians(30), 0, math.radians(45)), size_y=0.8)
    world((0, 0, 0))
    camera((0.5, -5.2, 1.7), (78, 0, 4), lens=32.0)
    render_settings(scene, 320, 240, bounces=2, glossy=4)
    # Many Lights' own settings are left automatic: at the defaults lightcuts reached 4.37%
    # relative RMSE against Cycles in 102 s, where the clamp 4 and 4 compensation rays this file
    # stored before gave 4.85% in 236 s (one after the other on the F12 path).
    return scene


if __name__ == "__main__":
    save(build, "glossy.blend", sys.argv[1:])
