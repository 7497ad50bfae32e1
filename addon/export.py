"""The evaluated depsgraph → `manylights.Scene` (flat arrays in world space).

Every object instance is exported with modifiers applied (collection and geometry-nodes
instancing included, as the depsgraph lists them). What the core does not model is named once
per render in a warning.
"""
from __future__ import annotations

import math

import numpy as np

import manylights
from manylights import motion as core_motion
from manylights.scene import AreaLight, Camera, PointLight, SunLight, World, clean_geometry
from manylights import pixel_filter
from manylights.textures import srgb_to_linear

from . import motion_export
from .shaders import convert_material
from .shaders.textures import euler_matrix
from .texture_export import TextureExport

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}
# Coordinates beyond this (metres) lose too much float32 precision for ray offsets to work.
MAX_COORD = 1e7


class Warnings:
    """Collects warnings, each text once."""

    def __init__(self):
        self.items: list[str] = []

    def __call__(self, text: str):
        if text not in self.items:
            self.items.append(text)


def _matrix(m) -> np.ndarray:
    return np.array([list(row) for row in m], np.float64)


def resolution(scene) -> tuple[int, int]:
    r = scene.render
    return (max(1, int(r.resolution_x * r.resolution_percentage / 100)),
            max(1, int(r.resolution_y * r.resolution_percentage / 100)))


def border(scene, width, height):
    """The render border in pixels, row 0 at the top; None for the full frame.

    Blender truncates border × resolution to whole pixels, with y running bottom-up (measured:
    a border of x 0.25–0.75 on 150 px gives pixels 37–112, 75 wide), multiplying in single
    precision: 0.45 × 160 is 72 there, where doubles make it 71.99… and 71."""
    r = scene.render
    if not r.use_border:
        return None
    f = np.float32
    x0, x1 = int(f(r.border_min_x) * f(width)), int(f(r.border_max_x) * f(width))
    yb0, yb1 = int(f(r.border_min_y) * f(height)), int(f(r.border_max_y) * f(height))
    return (x0, height - yb1, x1, height - yb0)


def export_camera(scene, depsgraph, warn) -> Camera | None:
    ob = scene.camera
    if ob is None:
        return None
    ob = ob.evaluated_get(depsgraph)
    data = ob.data
    if data.type not in {"PERSP", "ORTHO"}:
        raise manylights.RenderError(f"camera '{ob.name}' is {data.type.lower()}; Many Lights renders "
                                     "perspective and orthographic cameras only")
    m = _matrix(ob.matrix_world)
    if not np.all(np.isfinite(m)):
        raise manylights.RenderError(f"camera '{ob.name}' has a non-finite transform")
    rot = m[:3, :3]
    norms = np.linalg.norm(rot, axis=0)
    if np.any(norms < 1e-12):
        raise manylights.RenderError(f"camera '{ob.name}' has a zero scale")
    m[:3, :3] = rot / norms  # Blender ignores the camera object's scale for projection
    if scene.render.pixel_aspect_x != scene.render.pixel_aspect_y:
        warn("non-square pixel aspect is not modelled")
    radius, focus = _depth_of_field(ob, data, m, warn)
    film = getattr(scene, "cycles", None)  # the Film panel's pixel filter (Cycles' settings)
    kind = getattr(film, "pixel_filter_type", "BLACKMAN_HARRIS")
    width = float(getattr(film, "filter_width", 1.5))
    if kind not in pixel_filter.KINDS:
        warn(f"pixel filter {kind} is not modelled; gather samples use Blackman-Harris")
        kind = "BLACKMAN_HARRIS"
    return Camera(matrix=m, type=data.type, lens=data.lens, sensor_width=data.sensor_width,
                  sensor_height=data.sensor_height, sensor_fit=data.sensor_fit, ortho_scale=data.ortho_scale,
                  shift_x=data.shift_x, shift_y=data.shift_y, clip_start=data.clip_start,
                  clip_end=data.clip_end,
                  aperture_radius=radius, focus_distance=focus, pixel_filter=kind,
                  filter_width=max(width, 1e-3))


def _depth_of_field(ob, data, m, warn) -> tuple[float, float]:
    """(aperture radius in metres, focus distance along the view axis), as Cycles derives them:
    radius = focal length / (2 f-stop); the focus object's distance is measured along the view
    axis. (0, 10) without depth of field."""
    dof = getattr(data, "dof", None)
    if dof is None or not dof.use_dof:
        return 0.0, 10.0
    if data.type != "PERSP":
        warn(f"camera '{ob.name}': depth of field of an orthographic camera is not modelled")
        return 0.0, 10.0
    if dof.aperture_blades >= 3 or abs(dof.aperture_ratio - 1.0) > 1e-6:
        warn(f"camera '{ob.name}': polygonal or anamorphic apertures are not modelled; the aperture is round")
    focus = float(dof.focus_distance)
    if dof.focus_object is not None:
        target = np.array(dof.focus_object.matrix_world.translation, np.float64)
        view = -m[:3, 2] / np.linalg.norm(m[:3, 2])
        focus = float(np.dot(target - m[:3, 3], view))
    return float(data.lens) * 1e-3 / (2.0 * max(float(dof.aperture_fstop), 1e-6)), max(focus, 1e-5)


def _mesh_arrays(ob, coord_keys=(), warn=None):
    """(vertices (T,3,3), corner normals (T,3,3), slot index (T,), {key: coordinates (T,3,3)})
    in object space, or None; the coordinates are those `coord_keys` name (shaders.textures)."""
    mesh = ob.to_mesh()
    try:
        if mesh is None or len(mesh.polygons) == 0:
            return None
        mesh.calc_loop_triangles()
        nt = len(mesh.loop_triangles)
        if nt == 0:
            return None
        co = np.empty(len(mesh.vertices) * 3, np.float32)
        mesh.vertices.foreach_get("co", co)
        tv = np.empty(nt * 3, np.int32)
        mesh.loop_triangles.foreach_get("vertices", tv)
        tl = np.empty(nt * 3, np.int32)
        mesh.loop_triangles.foreach_get("loops", tl)
        mi = np.empty(nt, np.int32)
        mesh.loop_triangles.foreach_get("material_index", mi)
        cn = np.empty(len(mesh.loops) * 3, np.float32)
        mesh.corner_normals.foreach_get("vector", cn)
        v = co.reshape(-1, 3)[tv].reshape(nt, 3, 3)
        coords = {key: _corner_coordinates(ob, mesh, key, v, tl, warn) for key in coord_keys}
        return v, cn.reshape(-1, 3)[tl].reshape(nt, 3, 3), mi, coords
    finally:
        ob.to_mesh_clear()


def _tangents(ob, mesh, name, tl, warn) -> np.ndarray:
    """MikkTSpace tangents (T, 3, 4) of a UV map (its name, else the active render map) at each
    triangle corner, object space, with the bitangent sign; zeros (the normal map then leaves
    the normal as it is) where Blender cannot make them."""
    out = np.zeros((len(tl) // 3, 3, 4), np.float32)
    if not name:
        name = next((u.name for u in mesh.uv_layers if u.active_render), "")
    if not name or mesh.uv_layers.get(name) is None:
        warn(f"object '{ob.name}' has no UV map {name!r} for its normal map's tangents; "
             "the map is not applied")
        return out
    try:
        mesh.calc_tangents(uvmap=name)
    except RuntimeError as e:  # e.g. n-gons in older Blenders
        warn(f"object '{ob.name}': Blender made no tangents for its normal map ({e}); the map is not applied")
        return out
    t = np.empty(len(mesh.loops) * 3, np.float32)
    mesh.loops.foreach_get("tangent", t)
    sign = np.empty(len(mesh.loops), np.float32)
    mesh.loops.foreach_get("bitangent_sign", sign)
    out[..., :3] = t.reshape(-1, 3)[tl].reshape(-1, 3, 3)
    out[..., 3] = sign[tl].reshape(-1, 3)
    return out


def _corner_colors(ob, mesh, name, tl, warn) -> np.ndarray:
    """A colour attribute (its name, else the active render one) at each triangle corner,
    scene-linear RGBA (T, 3, 4); black where the mesh has none, as Cycles reads it (warned)."""
    attrs = mesh.color_attributes
    attr = attrs.get(name) if name else None
    if attr is None and not name:
        i = getattr(attrs, "render_color_index", -1)
        attr = attrs[i] if 0 <= i < len(attrs) else (attrs[0] if len(attrs) else None)
    out = np.zeros((len(tl) // 3, 3, 4), np.float32)
    if attr is None:
        warn(f"object '{ob.name}' has no colour attribute {name!r}; it reads black, as in Cycles")
        return out
    buf = np.empty(len(attr.data) * 4, np.float32)
    attr.data.foreach_get("color", buf)
    buf = buf.reshape(-1, 4)
    if attr.domain == "POINT":
        tv = np.empty(len(mesh.loops), np.int32)
        mesh.loops.foreach_get("vertex_index", tv)
        buf = buf[tv]
    elif attr.domain != "CORNER":
        warn(f"object '{ob.name}': colour attribute '{attr.name}' on the {attr.domain.lower()} domain is not "
             f"modelled; it reads black")
        return out
    return buf[tl].reshape(-1, 3, 4)


def _corner_coordinates(ob, mesh, key, v, tl, warn) -> np.ndarray:
    """Texture coordinates (T, 3, 3) at each triangle corner, as Cycles derives them: a UV map
    (z = 0; the named one, else the active render map), Generated ((co − L)/2S + ½ over the
    texture space L ± S) or Object (object space)."""
    if key[0] == "OBJECT":
        return v.astype(np.float32)
    if key[0] == "TANGENT":
        return _tangents(ob, mesh, key[1], tl, warn)
    if key[0] == "COLOR":
        return _corner_colors(ob, mesh, key[1], tl, warn)
    if key[0] == "GENERATED":
        loc = np.array(mesh.texspace_location[:3], np.float64)
        size = np.array(mesh.texspace_size[:3], np.float64)
        size = np.where(size == 0, 1.0, size)
        return ((v - loc) / (2 * size) + 0.5).astype(np.float32)
    name = key[1]
    layer = mesh.uv_layers.get(name) if name else next((u for u in mesh.uv_layers if u.active_render), None)
    if layer is None:
        which = f"UV map '{name}'" if name else "UV map"
        warn(f"object '{ob.name}' has no {which}; its textures read the image at UV (0, 0)")
        return np.zeros(v.shape, np.float32)
    uv = np.empty(len(mesh.loops) * 2, np.float32)
    layer.uv.foreach_get("vector", uv)
    out = np.zeros(v.shape, np.float32)
    out[..., :2] = uv.reshape(-1, 2)[tl].reshape(-1, 3, 2)
    return out


def _terminator_offset(ob, warn) -> float:
    """The object's Shadow Terminator Geometry Offset (manylights.terminator); its Shading
    Offset is not modelled."""
    if getattr(ob, "shadow_terminator_shading_offset", 0.0) > 0:
        warn(f"object '{ob.name}': Shadow Terminator Shading Offset is not modelled")
    return float(getattr(ob, "shadow_terminator_geometry_offset", 0.1))


def _light_power(data) -> np.ndarray:
    exposure = getattr(data, "exposure", 0.0) or 0.0
    return np.array(data.color[:3], np.float64) * data.energy * (2.0 ** exposure)


def _light_nodes_matter(tree) -> bool:
    """A light's node tree changes the light unless it is the default Emission (white, strength 1)
    into the output, which newer Blenders give every light."""
    if tree is None:
        return False
    kinds = {n.bl_idname for n in tree.nodes}
    if not kinds <= {"ShaderNodeEmission", "ShaderNodeOutputLight"}:
        return True
    for n in tree.nodes:
        if n.bl_idname == "ShaderNodeEmission":
            c, st = n.inputs["Color"], n.inputs["Strength"]
            if (c.is_linked or st.is_linked or abs(st.default_value - 1) > 1e-6
                    or min(c.default_value[:3]) < 1 - 1e-6):
                return True
    return False


def _uses_nodes(data) -> bool:
    """A light's Use Nodes: newer Blenders deprecate it (always True, read with a warning) and
    will remove it, and then a light always uses its node tree."""
    prop = data.bl_rna.properties.get("use_nodes")
    return prop is None or getattr(prop, "is_deprecated", False) or bool(data.use_nodes)


def export_light(ob, matrix, scene_out, warn):
    data = ob.data
    name = ob.name
    if _uses_nodes(data) and _light_nodes_matter(getattr(data, "node_tree", None)):
        warn(f"light '{name}': light node trees are not modelled")
    if not getattr(data, "use_shadow", True):
        warn(f"light '{name}': 'Cast Shadow' off is not modelled; it casts shadows")
    if getattr(data, "use_temperature", False):
        warn(f"light '{name}': colour temperature is not modelled")
    pos = matrix[:3, 3].copy()
    col = matrix[:3, :3]
    power = _light_power(data)
    glossy = bool(getattr(ob, "visible_glossy", True))  # its ray visibility: seen in mirrors
    if data.type in {"POINT", "SPOT"}:
        light = PointLight(position=pos, power=power, radius=float(data.shadow_soft_size),
                           soft_falloff=bool(getattr(data, "use_soft_falloff", True)), visible_glossy=glossy)
        if data.type == "SPOT":
            axis = -col[:, 2]
            light.spot_axis = axis / np.linalg.norm(axis)
            light.spot_size = float(data.spot_size)
            light.spot_blend = float(data.spot_blend)
            s = np.linalg.norm(col, axis=0)
            if not np.allclose(s, s[0], rtol=1e-3):
                warn(f"light '{name}': a non-uniformly scaled spot cone is not modelled; "
                     "the cone stays round")
        scene_out.points.append(light)
    elif data.type == "AREA":
        sx = float(data.size)
        sy = float(data.size_y) if data.shape in {"RECTANGLE", "ELLIPSE"} else sx
        u, v = col[:, 0] * sx, col[:, 1] * sy
        n = -col[:, 2]
        n = n / np.linalg.norm(n)
        if getattr(data, "spread", math.pi) < math.pi - 1e-4:
            warn(f"light '{name}': area light spread below 180° is not modelled")
        light = AreaLight(position=pos, axis_u=u, axis_v=v, normal=n, power=power, shape=data.shape,
                          visible_glossy=glossy)
        if not getattr(data, "normalize", True):
            light.power = power * light.area  # 'Normalize' off: the power is per square metre
        if light.area <= 0:
            return
        if getattr(ob, "visible_camera", False):
            warn(f"light '{name}': the light's own shape is not drawn for the camera")
        scene_out.areas.append(light)
    elif data.type == "SUN":
        d = col[:, 2] / np.linalg.norm(col[:, 2])
        scene_out.suns.append(SunLight(direction=d, strength=power, angle=float(data.angle),
                                         visible_glossy=glossy))


def _image_pixels(img, warn) -> np.ndarray:
    """An image's linear RGB pixels (H, W, 3) float32, row 0 at the top."""
    w, h = img.size
    if w == 0 or h == 0:
        raise manylights.RenderError(f"image '{img.name}' has no pixels (missing file?)")
    buf = np.empty(w * h * img.channels, np.float32)
    img.pixels.foreach_get(buf)
    px = buf.reshape(h, w, img.channels)[::-1, :, :3]
    if img.channels < 3:
        px = np.repeat(buf.reshape(h, w, img.channels)[::-1, :, :1], 3, axis=2)
    if not img.is_float and img.colorspace_settings.name.lower().startswith("srgb"):
        px = srgb_to_linear(px)
    return np.ascontiguousarray(px, np.float32)


def _direct_environment(node):
    """(image node, rotation) when an Environment Texture is read directly: equirectangular,
    looked up along the view direction, at most through one uniform, rotation-only Mapping.
    None when Blender must evaluate it."""
    if node.projection != "EQUIRECTANGULAR" or node.image is None:
        return None
    vec = node.inputs["Vector"]
    if not vec.is_linked:
        return node, np.eye(3)
    src = vec.links[0].from_node
    if src.bl_idname == "ShaderNodeTexCoord":
        return (node, np.eye(3)) if vec.links[0].from_socket.identifier == "Generated" else None
    if src.bl_idname != "ShaderNodeMapping" or src.vector_type not in {"POINT", "VECTOR", "TEXTURE"}:
        return None
    if any(s.is_linked for s in src.inputs if s.identifier != "Vector"):
        return None
    scale = np.array(src.inputs["Scale"].default_value[:3], np.float64)
    if not np.allclose(scale, scale[0]) or scale[0] <= 0:
        return None
    if src.vector_type == "POINT" and np.any(np.asarray(src.inputs["Location"].default_value[:3]) != 0):
        return None
    inner = src.inputs["Vector"]
    if inner.is_linked and not (inner.links[0].from_node.bl_idname == "ShaderNodeTexCoord"
                                and inner.links[0].from_socket.identifier == "Generated"):
        return None
    rot = euler_matrix(src.inputs["Rotation"].default_value)
    return node, (rot.T if src.vector_type == "TEXTURE" else rot)


def _direct_world(tree):
    """The world read without Blender's help — a Background of a constant colour or of an
    equirectangular Environment Texture — as (colour × strength, image node, rotation), or None."""
    outs = [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputWorld"]
    out_node = next((n for n in outs if n.is_active_output), outs[0] if outs else None)
    if out_node is None or not out_node.inputs["Surface"].is_linked:
        return np.zeros(3), None, None
    link = out_node.inputs["Surface"].links[0]
    node = link.from_node
    if (link.is_muted or node.mute or node.bl_idname != "ShaderNodeBackground"
            or node.inputs["Strength"].is_linked):
        return None
    k = float(node.inputs["Strength"].default_value)
    col = node.inputs["Color"]
    if not col.is_linked:
        return np.array(col.default_value[:3], np.float64) * k, None, None
    src = col.links[0].from_node
    if src.bl_idname != "ShaderNodeTexEnvironment" or src.mute or col.links[0].is_muted:
        return None
    env = _direct_environment(src)
    if env is None:
        return None
    return np.full(3, k), env[0], env[1]


def export_world(scene, warn, camera=None, size=None) -> World:
    """The world as the core sees it: read directly when it is a colour or an equirectangular
    image, else evaluated by Blender into an equirectangular map (world_bake) — and, through
    `camera` (a core Camera without depth of field) at `size` (width, height), into what the
    camera sees of it."""
    w = scene.world
    out = World(transparent=bool(scene.render.film_transparent))
    if w is None:
        return out
    out.visible_glossy = bool(getattr(getattr(w, "cycles_visibility", None), "glossy", True))
    tree = w.node_tree
    import bpy
    if tree is None or (bpy.app.version < (5, 0, 0) and not w.use_nodes):
        out.color = np.array(w.color[:3], np.float32)
        return out
    direct = _direct_world(tree)
    if direct is not None:
        k, env, rotation = direct
        if env is None:
            out.color = k.astype(np.float32)
        else:
            out.image, out.rotation = _image_pixels(env.image, warn) * np.float32(k[0]), rotation
        return out
    for node in tree.nodes:
        if node.bl_idname in {"ShaderNodeTexEnvironment", "ShaderNodeTexImage"} and node.image is None:
            warn(f"world '{w.name}': '{node.name}' has no image; Blender shows it magenta")
    from . import world_bake
    try:
        if camera is not None and size is not None and camera.aperture_radius == 0 and not out.transparent:
            out.image, out.plate = world_bake.bake(w, view=world_bake.view_of(camera, *size))
        else:
            out.image = world_bake.bake(w)
    except world_bake.BakeError as e:
        warn(f"world '{w.name}': {e}; the world is black")
    return out


def _light_path_warnings(scene, mats, warn):
    """What Cycles' Light Paths would add to glossy reflections that the core leaves out."""
    from .properties import scene_bounces, scene_glossy_bounces
    c = getattr(scene, "cycles", None)
    s = getattr(scene, "manylights", None)
    if c is None or s is None or not np.any((mats.metallic > 0) | (mats.specular > 0)):
        return
    glossy = s.glossy_bounces if s.glossy_bounces >= 0 else scene_glossy_bounces(scene)
    diffuse = s.bounces if s.bounces >= 0 else scene_bounces(scene)
    if glossy >= 2 and getattr(c, "blur_glossy", 0) > 0:
        warn("Filter Glossy is not modelled: glossy surfaces seen in other glossy surfaces are as sharp "
             "as with Filter Glossy 0")
    if glossy >= 1 and diffuse >= 1 and getattr(c, "caustics_reflective", False):
        warn("reflective caustics are not modelled: light reaching diffuse surfaces by way of glossy ones "
             "is left out (as with Light Paths → Caustics → Reflective off)")


def _motion(out, steps, moving, kept, camera_ob, warn):
    """The core's Motion from the moving instances' triangle ranges (before cleaning), or None;
    as many instants as the travel on the frame asks for (motion_export.instants)."""
    groups = []
    for first, count, key, matrix in moving:
        pre = np.arange(first, first + count)
        pos = np.searchsorted(kept, pre)
        ok = (pos < len(kept)) & (kept[np.minimum(pos, len(kept) - 1)] == pre)
        if np.any(ok):
            groups.append((pos[ok], key, matrix))
    name = camera_ob.name_full if camera_ob is not None else None
    if not groups and (name is None or motion_export.camera_matrices(steps, name, steps.offsets) is None):
        return None
    times = core_motion.instant_times(steps.shutter, steps.position,
                                      motion_export.instants(steps, out, groups, name, warn))
    cams = motion_export.camera_matrices(steps, name, times) if name is not None else None
    parts = [(tris, motion_export.deltas(steps, key, matrix, times)) for tris, key, matrix in groups]
    return core_motion.rigid(out, parts, times, cams)


def export(depsgraph, engine=None) -> manylights.Scene:
    """The scene the core renders. Raises manylights.RenderError for what cannot be rendered.
    `engine` (the RenderEngine) evaluates the motion steps when motion blur is on."""
    scene = depsgraph.scene
    warn = Warnings()
    steps = motion_export.collect(engine, depsgraph, warn) if engine is not None else None
    if steps is None and scene.render.use_motion_blur:
        warn("motion blur is not modelled here; objects are rendered where they are at the frame")
    width, height = resolution(scene)
    camera = export_camera(scene, depsgraph, warn)
    materials: list[dict] = []
    mat_index: dict = {}
    textures = TextureExport(warn)
    verts, norms, mats, terms, coords = [], [], [], [], []
    moving = []  # (first triangle before cleaning, count, key, matrix at the frame) per moving instance
    out = manylights.Scene(np.zeros((0, 3, 3)), np.zeros((0, 3, 3)), np.zeros(0),
                           manylights.Materials.make([]), camera, width, height,
                           border=border(scene, width, height), frame=scene.frame_current)

    converted: dict = {}

    def material_id(mat, ob):
        """The material's row; its own row per object where Blender bakes some input of it."""
        key = mat.name_full if mat is not None else None
        if key not in converted:
            converted[key] = convert_material(mat, warn)
        row = converted[key]
        per_object = textures.needs_object(row)
        vkey = (key, ob.original.name) if per_object else key
        if vkey not in mat_index:
            mat_index[vkey] = len(materials)
            materials.append(textures.bind(row, ob.original if per_object else None, mat))
        return mat_index[vkey]

    for inst in depsgraph.object_instances:
        ob = inst.object
        if ob.type not in GEOMETRY_TYPES and ob.type != "LIGHT":
            continue
        m = _matrix(inst.matrix_world)
        if not np.all(np.isfinite(m)):
            warn(f"object '{ob.name}' has a non-finite transform; skipped")
            continue
        key = motion_export.instance_key(inst) if steps is not None else None
        if ob.type == "LIGHT":
            if key is not None and motion_export.moving(steps, key):
                warn(f"light '{ob.name}': its motion is not blurred; it shines from where it is at the frame")
            export_light(ob, m, out, warn)
            continue
        if not (getattr(ob, "visible_camera", True) and getattr(ob, "visible_shadow", True)):
            warn(f"object '{ob.name}': per-object ray visibility is not modelled; it is fully visible")
        slots = [s.material for s in ob.material_slots] or [None]
        lut = np.array([material_id(mat, ob) for mat in slots], np.int32)
        arrays = _mesh_arrays(ob, textures.keys_of(materials[i] for i in lut), warn)
        if arrays is None:
            continue
        v, n, slot, co = arrays
        v = v.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
        if np.any(np.abs(v) > MAX_COORD):
            warn(f"object '{ob.name}' reaches beyond {MAX_COORD:g} m, too far to render in float32; skipped")
            continue
        nm = np.linalg.inv(m[:3, :3]).T if abs(np.linalg.det(m[:3, :3])) > 1e-30 else m[:3, :3]
        if key is not None and motion_export.moving(steps, key):
            moving.append((sum(len(x) for x in verts), len(v), key, m))
            motion_export.deformation_warning(ob, warn)
        verts.append(v.astype(np.float32))
        norms.append((n.astype(np.float64) @ nm.T).astype(np.float32))
        mats.append(lut[np.clip(slot, 0, len(lut) - 1)])
        terms.append(np.full(len(v), _terminator_offset(ob, warn), np.float32))
        for key in co:
            if key[0] == "TANGENT":  # a direction: turns with the object
                co[key][..., :3] = co[key][..., :3].astype(np.float64) @ m[:3, :3].T
        coords.append(co)
    tex_coords, tangents, colors = textures.channels(coords, [len(x) for x in verts])
    channels = tex_coords + tangents + colors
    kept = np.zeros(0, np.int64)  # each kept triangle's index before cleaning
    if verts:
        parts = (np.concatenate(x) for x in (verts, norms, mats, terms))
        total = sum(len(x) for x in verts)
        v, n, mt, tm, *channels, kept, _dropped = clean_geometry(*parts, *channels, np.arange(total))
    else:
        v, n, mt = np.zeros((0, 3, 3), np.float32), np.zeros((0, 3, 3), np.float32), np.zeros(0, np.int32)
        tm = np.zeros(0, np.float32)
    out.vertices, out.normals, out.material, out.terminator = v, n, mt, tm
    nc, nt = len(tex_coords), len(tangents)
    out.tex_coords, out.tangents, out.colors = channels[:nc], channels[nc:nc + nt], channels[nc + nt:]
    if steps is not None:
        out.motion = _motion(out, steps, moving, kept, scene.camera, warn)
    textures.run_bakes()
    out.materials = manylights.Materials.make(materials, textures=textures.textures)
    _light_path_warnings(scene, out.materials, warn)
    out.world = export_world(scene, warn, camera, (width, height))
    out.warnings = warn.items
    return out
