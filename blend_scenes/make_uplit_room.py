"""Build blend_scenes/uplit_room.blend: a closed room lit by an uplighter — a spot aimed at the
ceiling — so nearly all the light on the walls, floor and furniture is indirect.

Rerun with:  .venv/bin/python blend_scenes/make_uplit_room.py [OUT.blend]

This is the development interior of issue 15 (why the cut grows towards its maximum where light
is indirect): the automatic settings were worked out on it and the older bundled scenes, never on
window_room or hdri_objects. A 5 × 4 × 2.6 m room (x in [-2.5, 2.5], y in [-2, 2]) of off-white
walls, a wooden floor colour, a sofa-like block, a table and a cabinet; a 300 W spot of 60° at
1.6 m in a corner, aimed up. Four diffuse bounces.
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import box, camera, diffuse, light, render_settings, room, save, world  # noqa: E402

X, Y, H = 2.5, 2.0, 2.6


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    walls = diffuse("Walls", (0.8, 0.78, 0.72))
    floor = diffuse("Floor", (0.45, 0.3, 0.18))
    fabric = diffuse("Fabric", (0.2, 0.3, 0.55))
    wood = diffuse("Wood", (0.55, 0.4, 0.25))
    room(X, Y, H, walls, floor)
    box("SofaSeat", (-2.3, 0.9, 0.0), (-0.3, 1.8, 0.45), fabric)
    box("SofaBack", (-2.3, 1.6, 0.45), (-0.3, 1.95, 0.95), fabric)
    box("TableTop", (-1.6, -0.2, 0.42), (-0.4, 0.5, 0.47), wood)
    for i, (x, y) in enumerate(((-1.55, -0.15), (-0.5, -0.15), (-1.55, 0.4), (-0.5, 0.4))):
        box(f"TableLeg.{i}", (x, y, 0.0), (x + 0.05, y + 0.05, 0.42), wood)
    box("Cabinet", (1.6, -1.9, 0.0), (2.4, -0.9, 1.4), wood)
    spot = bpy.data.lights.new("Uplighter", "SPOT")
    spot.energy, spot.spot_size, spot.spot_blend, spot.shadow_soft_size = 300.0, math.radians(60), 0.3, 0.05
    spot.color = (1.0, 0.9, 0.75)
    light("Uplighter", spot, (2.1, 1.6, 1.6), (0.0, math.radians(180), 0.0))  # local -Z turned to +Z
    camera((0.4, -1.85, 1.35), (80, 0, 8), lens=20.0)
    world((0, 0, 0))
    render_settings(scene, 320, 240, bounces=4)
    return scene


if __name__ == "__main__":
    save(build, "uplit_room.blend", sys.argv[1:])
