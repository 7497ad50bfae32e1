"""Build blend_scenes/window_room.blend: a closed room lit by the sun and a sky through one window,
so the light on most of the room is indirect.

Rerun with:  .venv/bin/python blend_scenes/make_window_room.py [OUT.blend]

Held out (issue 15): built to check the automatic settings and never used to choose them. A 6 × 4
× 2.7 m room (x in [-3, 3], y in [-2, 2]) with a 1.6 × 1.2 m window in the left wall; the sun
(strength 4, 0.5° angle) falls through it onto the floor, a pale-blue uniform sky (strength 1)
fills it. A bed-like block, a desk and a shelf. Four diffuse bounces.
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import box, camera, diffuse, light, mesh_object, render_settings, room, save, world  # noqa: E402

X, Y, H = 3.0, 2.0, 2.7
WY0, WY1, WZ0, WZ1 = -0.6, 1.0, 0.9, 2.1  # the window's opening in the left wall (x = -X)


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    walls = diffuse("Plaster", (0.75, 0.75, 0.72))
    floor = diffuse("Oak", (0.5, 0.36, 0.22))
    cloth = diffuse("Cloth", (0.6, 0.2, 0.15))
    desk = diffuse("Desk", (0.3, 0.3, 0.32))
    room(X, Y, H, walls, floor, skip=("Left",))
    # the left wall around its window: four quads facing +x
    ys, zs = (-Y, WY0, WY1, Y), (0.0, WZ0, WZ1, H)
    verts = [(-X, y, z) for z in zs for y in ys]
    faces = [(4 * j + i, 4 * j + i + 1, 4 * (j + 1) + i + 1, 4 * (j + 1) + i)
             for j in range(3) for i in range(3) if (i, j) != (1, 1)]
    mesh_object("Left", verts, [f[::-1] for f in faces], walls)
    box("Bed", (0.6, 0.2, 0.0), (2.9, 1.9, 0.55), cloth)
    box("Desk", (-2.9, -1.9, 0.72), (-1.9, -1.1, 0.76), desk)
    box("DeskBody", (-2.9, -1.9, 0.0), (-2.6, -1.1, 0.72), desk)
    box("Shelf", (-0.5, 1.55, 0.0), (0.5, 1.95, 1.9), desk)
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy, sun.angle = 4.0, math.radians(0.5)
    light("Sun", sun, (0, 0, 5), (math.radians(50), 0.0, math.radians(-100)))
    world((0.45, 0.6, 0.9), 1.0)
    camera((2.6, -1.75, 1.5), (82, 0, 52), lens=18.0)
    render_settings(scene, 320, 240, bounces=4)
    return scene


if __name__ == "__main__":
    save(build, "window_room.blend", sys.argv[1:])
