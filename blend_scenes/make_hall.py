"""Build blend_scenes/hall.blend: a large hall lit by thousands of small point lights, with
heavy occlusion — the many-light stress case, where cuts grow in shadow.

Rerun with:  .venv/bin/python blend_scenes/make_hall.py [OUT.blend]

A 12 × 30 × 8 m hall (x in [-6, 6], y in [-15, 15]): two rows of ten octagonal columns joined by
beams and arches (stepped lintels) split it into a nave and two aisles, with parapets between
the columns. Lights: 2 000 point lights of radius 0 (one light each, exact): rings of candles
around every column, sconces along both side walls and a grid of lamps hanging in the nave.
They share one light datablock per kind. One diffuse bounce.
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import box, camera, diffuse, light, mesh_object, prism, render_settings, save, world  # noqa: E402

X, Y, H = 6.0, 15.0, 8.0
COLUMN_X = (-3.0, 3.0)
COLUMN_Y = [-13.5 + 3.0 * k for k in range(10)]


def shell(stone, floor):
    mesh_object("Floor", [(-X, -Y, 0), (X, -Y, 0), (X, Y, 0), (-X, Y, 0)], [(0, 1, 2, 3)], floor)
    mesh_object("Ceiling", [(-X, -Y, H), (-X, Y, H), (X, Y, H), (X, -Y, H)], [(0, 1, 2, 3)], stone)
    mesh_object("LeftWall", [(-X, -Y, 0), (-X, Y, 0), (-X, Y, H), (-X, -Y, H)], [(0, 1, 2, 3)], stone)
    mesh_object("RightWall", [(X, -Y, 0), (X, -Y, H), (X, Y, H), (X, Y, 0)], [(0, 1, 2, 3)], stone)
    mesh_object("EndWall", [(-X, Y, 0), (X, Y, 0), (X, Y, H), (-X, Y, H)], [(0, 1, 2, 3)], stone)
    mesh_object("EntranceWall", [(-X, -Y, 0), (-X, -Y, H), (X, -Y, H), (X, -Y, 0)], [(0, 1, 2, 3)], stone)


def arcade(stone, dark):
    for i, cx in enumerate(COLUMN_X):
        for j, cy in enumerate(COLUMN_Y):
            prism(f"Column.{i}.{j}", cx, cy, 0.4, 0.0, 5.5, stone)
            box(f"Capital.{i}.{j}", (cx - 0.55, cy - 0.55, 5.5), (cx + 0.55, cy + 0.55, 5.8), stone)
        # the beam along the row and a stepped arch between each pair of columns
        box(f"Beam.{i}", (cx - 0.45, -Y, 5.8), (cx + 0.45, Y, 6.6), stone)
        for j in range(len(COLUMN_Y) - 1):
            y0, y1 = COLUMN_Y[j] + 0.55, COLUMN_Y[j + 1] - 0.55
            # the steps end below the lintel: boxes that overlap with coplanar sides render black
            # in Cycles where they overlap (a shadow ray from one face hits the other at once)
            box(f"Arch.{i}.{j}.a", (cx - 0.35, y0, 5.0), (cx + 0.35, y0 + 0.45, 5.45), stone)
            box(f"Arch.{i}.{j}.b", (cx - 0.35, y1 - 0.45, 5.0), (cx + 0.35, y1, 5.45), stone)
            box(f"Arch.{i}.{j}.c", (cx - 0.35, y0, 5.45), (cx + 0.35, y1, 5.8), stone)
            if j % 2 == 0:
                box(f"Parapet.{i}.{j}", (cx - 0.15, y0 - 0.15, 0.0), (cx + 0.15, y1 + 0.15, 1.2), dark)
    # transverse beams across the nave
    for j, cy in enumerate(COLUMN_Y[::3]):
        box(f"Crossbeam.{j}", (-X, cy - 0.3, 6.6), (X, cy + 0.3, 7.2), stone)


def lights():
    candle = bpy.data.lights.new("Candle", "POINT")
    candle.energy, candle.shadow_soft_size, candle.color = 0.4, 0.0, (1.0, 0.7, 0.4)
    sconce = bpy.data.lights.new("Sconce", "POINT")
    sconce.energy, sconce.shadow_soft_size, sconce.color = 0.8, 0.0, (1.0, 0.85, 0.65)
    lamp = bpy.data.lights.new("Lamp", "POINT")
    lamp.energy, lamp.shadow_soft_size, lamp.color = 0.6, 0.0, (0.85, 0.9, 1.0)
    n = 0
    for i, cx in enumerate(COLUMN_X):
        for j, cy in enumerate(COLUMN_Y):
            for r, z in enumerate((1.6, 2.8, 4.0)):
                for k in range(16):
                    a = 2 * math.pi * (k + 0.5 * r) / 16
                    light(f"Candle.{n}", candle, (cx + 0.6 * math.cos(a), cy + 0.6 * math.sin(a), z))
                    n += 1
    for side in (-1, 1):
        for row, z in enumerate((2.0, 3.5, 5.0)):
            for k in range(80):
                y = -Y + 0.5 + k * (2 * Y - 1.0) / 79
                light(f"Sconce.{n}", sconce, (side * (X - 0.5), y, z + 0.3 * (k % 2)))
                n += 1
    for k in range(560):  # the rest of the 2 000: a grid of hanging lamps in the nave
        gx, gy = k % 8, k // 8
        light(f"Lamp.{n}", lamp, (-2.1 + 0.6 * gx, -14.0 + 28.0 * gy / 69, 4.5 + 0.4 * ((gx + gy) % 3)))
        n += 1
    assert n == 2000, n


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    stone, floor = diffuse("Stone", (0.62, 0.58, 0.52)), diffuse("Tiles", (0.35, 0.3, 0.28))
    dark = diffuse("Dark", (0.2, 0.18, 0.17))
    shell(stone, floor)
    arcade(stone, dark)
    lights()
    world((0, 0, 0))
    camera((-0.9, -14.4, 1.7), (84, 0, -10), lens=18.0)
    render_settings(scene, 320, 240, bounces=1)
    return scene


if __name__ == "__main__":
    save(build, "hall.blend", sys.argv[1:])
