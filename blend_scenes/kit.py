"""Building blocks shared by the bundled scenes' scripts (blend_scenes/make_*.py): materials
from the nodes the core models, meshes, Light Paths settings, saving."""
import math
import os
import sys

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))


def shader_material(name, bl_idname, **inputs):
    """A material of one shader node (`bl_idname`) with the given input values."""
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender < 5 makes node trees on request
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    node = tree.nodes.new(bl_idname)
    for key, value in inputs.items():
        node.inputs[key].default_value = value
    tree.links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def diffuse(name, color):
    return shader_material(name, "ShaderNodeBsdfDiffuse", Color=(*color, 1.0))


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


def principled(name, color, roughness, metallic=0.0):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender < 5 makes node trees on request
        mat.use_nodes = True
    node = mat.node_tree.nodes["Principled BSDF"]
    node.inputs["Base Color"].default_value = (*color, 1.0)
    node.inputs["Roughness"].default_value = roughness
    node.inputs["Metallic"].default_value = metallic
    return mat


def hdri_path(name="forest.exr"):
    base = bpy.utils.system_resource("DATAFILES", path=os.path.join("studiolights", "world"))
    path = os.path.join(base, name)
    if not os.path.exists(path):
        raise SystemExit(f"Blender's world HDRI {path} is missing")
    return path


def render_settings(scene, width, height, bounces, glossy=0):
    """Resolution, engine, view transform, and Light Paths: `bounces` diffuse bounces, `glossy`
    glossy ones (their sum the total), none of the kinds the core does not model, Filter Glossy
    and reflective caustics off (not modelled; the bundled scenes share these)."""
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    r.engine = "MANYLIGHTS" if hasattr(scene, "manylights") else "CYCLES"
    scene.view_settings.view_transform = "Standard"
    c = scene.cycles
    c.diffuse_bounces, c.glossy_bounces, c.max_bounces = bounces, glossy, bounces + glossy
    c.transmission_bounces = c.volume_bounces = c.transparent_max_bounces = 0
    c.blur_glossy, c.caustics_reflective = 0.0, False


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


def room(x, y, h, walls, floor, skip=()):
    """A closed room x in [-x, x], y in [-y, y], z in [0, h], its faces turned inwards; walls
    named in `skip` (Left, Right, Back, Front) are left for the caller to build."""
    mesh_object("Floor", [(-x, -y, 0), (x, -y, 0), (x, y, 0), (-x, y, 0)], [(0, 1, 2, 3)], floor)
    mesh_object("Ceiling", [(-x, -y, h), (-x, y, h), (x, y, h), (x, -y, h)], [(0, 1, 2, 3)], walls)
    quads = {"Back": [(-x, y, 0), (x, y, 0), (x, y, h), (-x, y, h)],
             "Front": [(-x, -y, 0), (-x, -y, h), (x, -y, h), (x, -y, 0)],
             "Left": [(-x, -y, 0), (-x, y, 0), (-x, y, h), (-x, -y, h)],
             "Right": [(x, -y, 0), (x, -y, h), (x, y, h), (x, y, 0)]}
    for name, verts in quads.items():
        if name not in skip:
            mesh_object(name, verts, [(0, 1, 2, 3)], walls)


def box(name, lo, hi, mat):
    """An axis-aligned box from corner `lo` to corner `hi`."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x, y, z) for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)]
    f = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return mesh_object(name, v, f, mat)


def prism(name, cx, cy, radius, z0, z1, mat, sides=8):
    """A vertical prism (a column) of `sides` faces with its caps."""
    ring = [(cx + radius * math.cos(2 * math.pi * k / sides), cy + radius * math.sin(2 * math.pi * k / sides))
            for k in range(sides)]
    v = [(x, y, z0) for x, y in ring] + [(x, y, z1) for x, y in ring]
    f = [(k, (k + 1) % sides, sides + (k + 1) % sides, sides + k) for k in range(sides)]
    f += [tuple(reversed(range(sides))), tuple(range(sides, 2 * sides))]
    return mesh_object(name, v, f, mat)


def sphere(name, location, radius, mat, segments=32, rings=16):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=radius, location=location, segments=segments,
                                         ring_count=rings)
    ob = bpy.context.object
    ob.name = name
    bpy.ops.object.shade_smooth()
    ob.data.materials.append(mat)
    return ob


def light(name, data, location, rotation=(0.0, 0.0, 0.0)):
    """An object for light `data` (shared between objects when given the same datablock);
    its own shape is hidden from the camera, as Many Lights does not draw light shapes."""
    ob = bpy.data.objects.new(name, data)
    ob.location = location
    ob.rotation_euler = rotation
    ob.visible_camera = False
    bpy.context.scene.collection.objects.link(ob)
    return ob


def area(name, energy, size, location, rotation=(0.0, 0.0, 0.0), size_y=None, color=(1, 1, 1)):
    data = bpy.data.lights.new(name, "AREA")
    data.shape = "SQUARE" if size_y is None else "RECTANGLE"
    data.size = size
    if size_y is not None:
        data.size_y = size_y
    data.energy = energy
    data.color = color
    return light(name, data, location, rotation)


def camera(location, rotation_deg, lens=35.0):
    cam = bpy.data.cameras.new("Camera")
    cam.lens = lens
    ob = bpy.data.objects.new("Camera", cam)
    ob.location = location
    ob.rotation_euler = tuple(math.radians(a) for a in rotation_deg)
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.scene.camera = ob
    return ob


def world(color=(0, 0, 0), strength=1.0):
    w = bpy.data.worlds.new("World")
    if w.node_tree is None:
        w.use_nodes = True
    bg = w.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*color, 1)
    bg.inputs["Strength"].default_value = strength
    bpy.context.scene.world = w
    return w


def sky_world(elevation, rotation, strength=1.0, sun_disc=True):
    """Blender's physical Sky Texture (evaluated by Blender for Many Lights, see world_bake)."""
    w = world()
    tree = w.node_tree
    sky = tree.nodes.new("ShaderNodeTexSky")
    sky.sun_elevation, sky.sun_rotation, sky.sun_disc = elevation, rotation, sun_disc
    tree.nodes["Background"].inputs["Strength"].default_value = strength
    tree.links.new(sky.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    return w
