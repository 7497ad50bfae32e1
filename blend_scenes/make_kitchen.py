"""Build blend_scenes/kitchen.blend: an interior with dozens of area lights, a sun and a sky
through a window — the lightcuts paper's Kitchen in spirit.

Rerun with:  .venv/bin/python blend_scenes/make_kitchen.py [OUT.blend]

A 6 × 5 × 2.7 m room (x in [-3, 3], y in [-2.5, 2.5]) with a window in the wall at x = −3:
counters and wall cabinets along the back wall, a fridge, an island and a table with chairs.
Lights: 24 recessed square ceiling lights and 6 strips under the wall cabinets (30 area
lights), a Sun lamp shining in through the window, and Blender's physical Sky Texture as the
world (its own sun disc off: the lamp is the sun). The sky is evaluated by Blender into an
equirectangular map (addon/world_bake.py). Two diffuse bounces.
"""
import math
import os
import sys

import bpy
from mathutils import Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import area, box, camera, diffuse, light, mesh_object, principled, render_settings, save, sky_world  # noqa: E402

SUN_ELEVATION = math.radians(22)
SUN_AZIMUTH = math.radians(160)  # direction towards the sun, from +X anticlockwise


def aim(ob, target):
    d = Vector(target) - ob.location
    ob.rotation_euler = d.to_track_quat("-Z", "Y").to_euler()


def room(wall, floor, ceiling):
    X, Y, H = 3.0, 2.5, 2.7
    mesh_object("Floor", [(-X, -Y, 0), (X, -Y, 0), (X, Y, 0), (-X, Y, 0)], [(0, 1, 2, 3)], floor)
    mesh_object("Ceiling", [(-X, -Y, H), (-X, Y, H), (X, Y, H), (X, -Y, H)], [(0, 1, 2, 3)], ceiling)
    mesh_object("BackWall", [(-X, Y, 0), (X, Y, 0), (X, Y, H), (-X, Y, H)], [(0, 1, 2, 3)], wall)
    mesh_object("FrontWall", [(-X, -Y, 0), (-X, -Y, H), (X, -Y, H), (X, -Y, 0)], [(0, 1, 2, 3)], wall)
    mesh_object("RightWall", [(X, -Y, 0), (X, -Y, H), (X, Y, H), (X, Y, 0)], [(0, 1, 2, 3)], wall)
    # The window wall at x = -X, with an opening y in [w0, w1], z in [s0, s1].
    w0, w1, s0, s1 = -1.4, 0.8, 0.9, 2.2
    quads = [((-Y, 0), (Y, s0)), ((-Y, s1), (Y, H)), ((-Y, s0), (w0, s1)), ((w1, s0), (Y, s1))]
    for k, ((ya, za), (yb, zb)) in enumerate(quads):
        mesh_object(f"WindowWall.{k}", [(-X, ya, za), (-X, yb, za), (-X, yb, zb), (-X, ya, zb)],
                    [(0, 1, 2, 3)], wall)
    # the reveal: the wall's thickness around the opening
    t = 0.2
    for k, (a, b) in enumerate([((w0, s0), (w1, s0)), ((w0, s1), (w1, s1))]):
        (ya, za), (yb, zb) = a, b
        mesh_object(f"Reveal.{k}", [(-X, ya, za), (-X - t, ya, za), (-X - t, yb, zb), (-X, yb, zb)],
                    [(0, 1, 2, 3)], wall)
    for k, y in enumerate((w0, w1)):
        mesh_object(f"Reveal.{k + 2}", [(-X, y, s0), (-X - t, y, s0), (-X - t, y, s1), (-X, y, s1)],
                    [(0, 1, 2, 3)], wall)


def furniture():
    cab = diffuse("Cabinet", (0.42, 0.5, 0.55))
    top = principled("Stone", (0.25, 0.24, 0.22), 0.35)
    wood = diffuse("Wood", (0.5, 0.33, 0.18))
    white = diffuse("Appliance", (0.8, 0.8, 0.78))
    box("Counter", (-2.4, 1.9, 0.0), (2.2, 2.5, 0.86), cab)
    box("CounterTop", (-2.45, 1.85, 0.86), (2.25, 2.5, 0.9), top)
    box("WallCabinets", (-2.0, 2.15, 1.5), (2.2, 2.5, 2.3), cab)
    box("Fridge", (2.3, 0.4, 0.0), (3.0, 1.8, 2.0), white)
    box("Island", (-0.7, -0.3, 0.0), (1.1, 0.5, 0.86), wood)
    box("IslandTop", (-0.8, -0.4, 0.86), (1.2, 0.6, 0.9), top)
    box("TableTop", (-2.6, -2.0, 0.72), (-1.5, -0.6, 0.76), wood)
    for k, (x, y) in enumerate([(-2.55, -1.95), (-1.6, -1.95), (-2.55, -0.7), (-1.6, -0.7)]):
        box(f"TableLeg.{k}", (x, y, 0.0), (x + 0.05, y + 0.05, 0.72), wood)
    for k, y in enumerate((-1.7, -0.95)):
        box(f"ChairSeat.{k}", (-1.35, y, 0.44), (-0.95, y + 0.4, 0.48), wood)
        box(f"ChairBack.{k}", (-1.0, y, 0.48), (-0.95, y + 0.4, 0.95), wood)
        box(f"ChairBase.{k}", (-1.3, y + 0.05, 0.0), (-1.0, y + 0.35, 0.44), wood)


def lights():
    warm = (1.0, 0.86, 0.72)
    for i in range(6):
        for j in range(4):
            area(f"Ceiling.{i}{j}", 10.0, 0.25, (-2.5 + i, -1.8 + 1.2 * j, 2.69), color=warm)
    for k in range(6):
        area(f"Strip.{k}", 3.0, 0.6, (-1.65 + 0.7 * k, 2.3, 1.49), size_y=0.05, color=warm)
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy = 15.0
    sun.angle = math.radians(0.545)
    to_sun = Vector((math.cos(SUN_ELEVATION) * math.cos(SUN_AZIMUTH),
                     math.cos(SUN_ELEVATION) * math.sin(SUN_AZIMUTH), math.sin(SUN_ELEVATION)))
    ob = light("Sun", sun, (0, 0, 5))
    ob.rotation_euler = (-to_sun).to_track_quat("-Z", "Y").to_euler()


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    room(diffuse("Wall", (0.75, 0.72, 0.66)), diffuse("Floor", (0.45, 0.32, 0.2)),
         diffuse("Plaster", (0.8, 0.8, 0.8)))
    furniture()
    lights()
    # Blender's sky: the sun's azimuth is measured from +Y clockwise (checked with a bake).
    sky_world(SUN_ELEVATION, math.pi / 2 - SUN_AZIMUTH, strength=0.25, sun_disc=False)
    cam = camera((2.55, -2.2, 1.65), (0, 0, 0), lens=20.0)
    aim(cam, (-1.2, 1.0, 1.0))
    render_settings(scene, 320, 240, bounces=2)
    # Many Lights' own settings are left automatic: at the defaults lightcuts reached 2.56%
    # relative RMSE against Cycles in 42.0 s, where the 8 000 lights, clamp 4 and 2 compensation
    # rays this file stored before gave 7.03% in 38.9 s (bench/settings_chart.py).
    return scene


if __name__ == "__main__":
    save(build, "kitchen.blend", sys.argv[1:])
