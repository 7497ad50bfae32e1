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

HERE = os.path.dirname(os.path.abspath(__file__))

WHITE = (0.73, 0.73, 0.73)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.091)


def diffuse(name, color):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender < 5 makes node trees on request
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    bsdf = tree.nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*color, 1.0)
    tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def mesh_object(name, verts, faces, mat):
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.update()
    ob = bpy.data.objects.new(name, me)
    ob.data.materials.append(mat)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def block(name, cx, cy, sx, sy, h, angle, mat):
    c, s = math.cos(angle), math.sin(angle)
    corners = [(-sx / 2, -sy / 2), (sx / 2, -sy / 2), (sx / 2, sy / 2), (-sx / 2, sy / 2)]
    ring = [(cx + c * x - s * y, cy + s * x + c * y) for x, y in corners]
    verts = [(x, y, 0.0) for x, y in ring] + [(x, y, h) for x, y in ring]
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    return mesh_object(name, verts, faces, mat)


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
    if hasattr(scene, "manylights"):
        # Clamp the VPLs' corner splotches and give their energy back (measured on this scene:
        # 4.1% RMSE against Cycles with 16 rays at 10K lights; 8 here keep F12 quick).
        scene.manylights.clamp = 4.0
        scene.manylights.compensation = 8
    return scene


def render_settings(scene, width, height, bounces):
    """Resolution, engine, view transform, and Light Paths: `bounces` diffuse bounces, none of
    the kinds the core does not model (the bundled scenes share these)."""
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    r.engine = "MANYLIGHTS" if hasattr(scene, "manylights") else "CYCLES"
    scene.view_settings.view_transform = "Standard"
    c = scene.cycles
    c.diffuse_bounces = c.max_bounces = bounces
    c.glossy_bounces = c.transmission_bounces = c.volume_bounces = c.transparent_max_bounces = 0


def save(build_fn, default_name, argv):
    """Build a scene and save it (to argv[0], or blend_scenes/default_name)."""
    out = argv[0] if argv else os.path.join(HERE, default_name)
    sys.path.insert(0, os.path.dirname(HERE))
    try:  # store the Many Lights settings and engine in the file when the add-on is at hand
        import manylights_addon
        manylights_addon.register()
    except Exception:  # noqa: BLE001 - the scene is valid without it
        pass
    build_fn()
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(out), compress=True)
    print(f"wrote {out}")


if __name__ == "__main__":
    save(build, "cornell_box.blend", sys.argv[1:])
