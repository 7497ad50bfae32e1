"""Build blend_scenes/cornell_box.blend: the Cornell box, diffuse walls, one square area light.

Rerun with:  .venv/bin/python blend_scenes/make_cornell_box.py [OUT.blend]

The box is 2 m wide, deep and high (x, y in [-1, 1], z in [0, 2]), open towards the camera at
y = -1; a tall and a short block stand on the floor. Colours are the classic measured albedos
(white 0.73, red and green walls). The light is a 0.5 m square area light of 40 W just under the
ceiling; its own shape is hidden from the camera (Many Lights does not draw light shapes).
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kit import block, diffuse, mesh_object, render_settings, save  # noqa: E402

WHITE = (0.73, 0.73, 0.73)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.091)


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    white, red, green = diffuse("White", WHITE), diffuse("Red", RED), diffuse("Green", GREEN)
    # Walls face into the box.
    mesh_object("Floor", [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [(0, 1, 2, 3)], white)
    mesh_object("Ceiling", [(-1, -1, 2), (-1, 1, 2), (1, 1, 2), (1, -1, 2)], [(0, 1, 2, 3)], white)
    mesh_object("Back", [(-1, 1, 0), (1, 1, 0), (1, 1, 2), (-1, 1, 2)], [(0, 1, 2, 3)], white)
    mesh_object("Left", [(-1, -1, 0), (-1, 1, 0), (-1, 1, 2), (-1, -1, 2)], [(0, 1, 2, 3)], red)
    mesh_object("Right", [(1, -1, 0), (1, -1, 2), (1, 1, 2), (1, 1, 0)], [(0, 1, 2, 3)], green)
    block("TallBlock", -0.33, 0.3, 0.6, 0.6, 1.2, math.radians(17), white)
    block("ShortBlock", 0.35, -0.3, 0.6, 0.6, 0.6, math.radians(-17), white)

    light = bpy.data.lights.new("CeilingLight", "AREA")
    light.shape = "SQUARE"
    light.size = 0.5
    light.energy = 40.0
    lob = bpy.data.objects.new("CeilingLight", light)
    lob.location = (0.0, 0.0, 1.98)  # an area light emits along its local -Z: down
    lob.visible_camera = False
    scene.collection.objects.link(lob)

    cam = bpy.data.cameras.new("Camera")
    cam.lens = 35.0
    cam.sensor_width = 36.0
    cob = bpy.data.objects.new("Camera", cam)
    cob.location = (0.0, -3.9, 1.03)  # off-centre: no edge runs exactly through pixel centres
    cob.rotation_euler = (math.radians(90), 0.0, 0.0)  # look along +Y
    scene.collection.objects.link(cob)
    scene.camera = cob

    world = bpy.data.worlds.new("Black")
    if world.node_tree is None:
        world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
    scene.world = world

    render_settings(scene, 256, 256, bounces=4)
    # Many Lights' own settings are left automatic: at the defaults lightcuts reached 3.45%
    # relative RMSE against Cycles in 15.8 s, where the clamp 4 and 8 compensation rays this file
    # stored before gave 5.89% in 42.9 s (bench/settings_chart.py).
    return scene


if __name__ == "__main__":
    save(build, "cornell_box.blend", sys.argv[1:])
