"""Build blend_scenes/dof_motion.blend: depth of field and a moving object, for the
multidimensional method.

Rerun with:  .venv/bin/python blend_scenes/make_dof_motion.py [OUT.blend]

A row of spheres and boxes receding across a diffuse floor before a wall, seen through a 50 mm
lens at f/1.4 focused on the third object (depth of field: Many Lights samples the lens with its
gather samples, 4 per pixel here, over 2 000 lights). A ball flies across the frame between
frames 1 and 2, with motion blur on (shutter 0.5, centred on frame 1: the ball rests for the
shutter's first half, its keyframe's ease-in, then moves): the gather samples spread over the
shutter too. An area light and a low sun, one diffuse bounce.
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import area, box, camera, diffuse, light, mesh_object, render_settings, save, sphere, world  # noqa: E402


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    floor = diffuse("Floor", (0.6, 0.6, 0.58))
    mesh_object("Floor", [(-6, -4, 0), (6, -4, 0), (6, 12, 0), (-6, 12, 0)], [(0, 1, 2, 3)], floor)
    mesh_object("Wall", [(-6, 12, 0), (6, 12, 0), (6, 12, 4), (-6, 12, 4)], [(0, 1, 2, 3)],
                diffuse("Wall", (0.5, 0.55, 0.6)))
    colours = [(0.7, 0.2, 0.15), (0.2, 0.6, 0.25), (0.85, 0.8, 0.7), (0.2, 0.3, 0.7), (0.75, 0.6, 0.2),
               (0.5, 0.2, 0.6)]
    for k, col in enumerate(colours):
        x, y = -1.8 + 0.75 * k, -1.0 + 2.2 * k
        mat = diffuse(f"Object.{k}", col)
        if k % 2 == 0:
            sphere(f"Ball.{k}", (x, y, 0.45), 0.45, mat)
        else:
            box(f"Block.{k}", (x - 0.4, y - 0.4, 0.0), (x + 0.4, y + 0.4, 0.8), mat)
    mover = sphere("Mover", (-1.5, 2.0, 1.4), 0.3, diffuse("Mover", (0.9, 0.9, 0.9)))
    scene.frame_start, scene.frame_end = 1, 2
    scene.frame_set(1)
    mover.keyframe_insert("location", frame=1)
    mover.location = (0.5, 2.4, 1.5)
    mover.keyframe_insert("location", frame=2)
    scene.frame_set(1)
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = 0.5
    area("Key", 300.0, 1.5, (-3.0, -1.0, 3.5), (math.radians(40), 0, math.radians(-60)))
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy, sun.angle = 2.0, math.radians(2.0)
    light("Sun", sun, (0, 0, 6), (math.radians(60), 0, math.radians(150)))
    world((0.02, 0.025, 0.03))
    cam = camera((0.6, -5.5, 1.3), (84, 0, 8), lens=50.0)
    cam.data.dof.use_dof = True
    cam.data.dof.aperture_fstop = 1.4
    cam.data.dof.focus_object = bpy.data.objects["Ball.2"]
    render_settings(scene, 320, 240, bounces=1)
    # Many Lights' own settings are left automatic: at the defaults (multidimensional lightcuts, 32
    # gather samples) 1.29% relative RMSE against Cycles in 154 s, where the 4 samples and 2 000
    # lights this file stored before gave 6.00% in 51 s (HDR-FLIP 0.0150 against 0.0476).
    return scene


if __name__ == "__main__":
    save(build, "dof_motion.blend", sys.argv[1:])
