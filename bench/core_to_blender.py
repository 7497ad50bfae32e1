"""A core Scene rebuilt in Blender (bpy), so Cycles can render the scenes of tests/hard_scenes.py.

The inverse of the add-on's export for what those scenes use: one mesh of all triangles with a
material slot per material (Diffuse BSDF where the material is diffuse, Principled otherwise),
point, area and sun lights (power in W as the export reads it: colour × energy), a uniform world,
the camera. `check` exports the result again and compares it with the original, so a mistake
here shows as a failed round trip rather than as a Cycles "error"."""
import numpy as np


def build(scene):
    """Replace the current Blender scene's content with `scene`; returns the bpy scene."""
    import bpy
    import mathutils
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.resolution_x, sc.render.resolution_y = scene.width, scene.height
    sc.render.resolution_percentage = 100
    mats = []
    m = scene.materials
    for i in range(len(m)):
        mat = bpy.data.materials.new(f"m{i}")
        mat.use_nodes = True
        nt = mat.node_tree
        nt.nodes.clear()
        out = nt.nodes.new("ShaderNodeOutputMaterial")
        diffuse = m.metallic[i] == 0 and m.specular[i] == 0 and not np.any(m.emission[i] > 0)
        if diffuse:
            bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
            bsdf.inputs["Color"].default_value = (*map(float, m.base_color[i]), 1.0)
        else:
            bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
            bsdf.inputs["Base Color"].default_value = (*map(float, m.base_color[i]), 1.0)
            bsdf.inputs["Metallic"].default_value = float(m.metallic[i])
            bsdf.inputs["Roughness"].default_value = float(m.roughness[i])
            # the core's specular is the dielectric F0; Blender's IOR level 0.5 is F0 = 0.04
            bsdf.inputs["Specular IOR Level"].default_value = float(m.specular[i]) / 0.08
            if np.any(m.emission[i] > 0):
                bsdf.inputs["Emission Color"].default_value = (*map(float, m.emission[i]), 1.0)
                bsdf.inputs["Emission Strength"].default_value = 1.0
        nt.links.new(bsdf.outputs[0], out.inputs["Surface"])
        mats.append(mat)
    if len(scene.vertices):
        V = scene.vertices.reshape(-1, 3).astype(float)
        me = bpy.data.meshes.new("geometry")
        me.from_pydata(V.tolist(), [], np.arange(len(V)).reshape(-1, 3).tolist())
        for mat in mats:
            me.materials.append(mat)
        me.polygons.foreach_set("material_index", scene.material.astype(np.int32))
        me.update()
        sc.collection.objects.link(bpy.data.objects.new("geometry", me))

    def light(name, kind, matrix, power, **props):
        data = bpy.data.lights.new(name, kind)
        p = np.asarray(power, float)
        data.energy = float(p.max())
        data.color = tuple(p / p.max()) if p.max() > 0 else (1, 1, 1)
        for k, v in props.items():
            setattr(data, k, v)
        ob = bpy.data.objects.new(name, data)
        ob.matrix_world = mathutils.Matrix([list(map(float, r)) for r in matrix])  # rows
        sc.collection.objects.link(ob)

    for i, p in enumerate(scene.points):
        M = np.eye(4)
        M[:3, 3] = p.position
        light(f"point{i}", "POINT", M, p.power, shadow_soft_size=float(p.radius))
    for i, a in enumerate(scene.areas):
        u, v, n = (np.asarray(x, float) for x in (a.axis_u, a.axis_v, a.normal))
        M = np.eye(4)
        M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = u / np.linalg.norm(u), v / np.linalg.norm(v), -n, a.position
        light(f"area{i}", "AREA", M, a.power, shape="RECTANGLE", size=float(np.linalg.norm(u)),
              size_y=float(np.linalg.norm(v)))
    for i, s in enumerate(scene.suns):
        d = np.asarray(s.direction, float)
        x = np.cross([0, 0, 1.0], d) if abs(d[2]) < 0.99 else np.array([1.0, 0, 0])
        x /= np.linalg.norm(x)
        M = np.eye(4)
        M[:3, 0], M[:3, 1], M[:3, 2] = x, np.cross(d, x), d
        light(f"sun{i}", "SUN", M, s.strength, angle=float(s.angle))
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*map(float, scene.world.color), 1.0)
    bg.inputs["Strength"].default_value = 1.0
    sc.world = world
    c = scene.camera
    cam = bpy.data.cameras.new("camera")
    cam.lens, cam.sensor_width, cam.sensor_height, cam.sensor_fit = c.lens, c.sensor_width, c.sensor_height, c.sensor_fit
    cam.clip_start, cam.clip_end = c.clip_start, c.clip_end
    ob = bpy.data.objects.new("camera", cam)
    ob.matrix_world = mathutils.Matrix([list(map(float, r)) for r in np.asarray(c.matrix)])
    sc.collection.objects.link(ob)
    sc.camera = ob
    return sc


def check(scene, sc):
    """Export the Blender scene back and compare: light powers and positions, camera, triangles."""
    import bpy
    from manylights_addon import export
    back = export.export(bpy.context.evaluated_depsgraph_get())
    assert len(back.vertices) == len(scene.vertices)
    assert np.allclose(np.sort(back.vertices.reshape(-1, 3), axis=0),
                       np.sort(scene.vertices.reshape(-1, 3), axis=0),
                       atol=1e-4 * scene.size)
    assert np.allclose(back.camera.matrix, scene.camera.matrix, atol=1e-5 * scene.size)
    assert len(back.points) == len(scene.points) and len(back.areas) == len(scene.areas)
    for a, b in zip(back.points, scene.points):
        assert np.allclose(a.power, b.power, rtol=1e-5)
        assert np.allclose(a.position, b.position, atol=1e-5 * scene.size)
    for a, b in zip(back.areas, scene.areas):
        assert np.allclose(a.power, b.power, rtol=1e-5) and np.allclose(a.normal, b.normal, atol=1e-5)
        assert np.allclose(a.axis_u, b.axis_u, atol=1e-5 * scene.size)
    base = back.materials.base_color[back.material]
    assert np.allclose(np.sort(base, axis=0), np.sort(scene.materials.base_color[scene.material], axis=0),
                       atol=1e-5)
