"""Image textures through the add-on against Cycles, per node and option.

A 4 m plane with a UV map 0–1 fills an orthographic view (48² pixels); a sun straight above
(direct light only) makes each pixel its material's response to the texture at the pixel's
centre, which Cycles (pixel filter 0.01 px: the centre too) shows with no noise on a diffuse
surface. The image is an 8×8 PNG of random colours on disk (or packed), so every texel, both
interpolations, the extensions, the colour spaces and the alpha handling show up in the pixels.

Measured (bpy 5.0.1): every case within 0.13% relative RMSE of Cycles (the worst: Mapping +
Mirror). The tolerance, 0.5%, leaves room for float round-off and no more: rounding where
Cycles truncates in its alpha association was 1.2–1.4% off, a missing association 190%.
"""
import math

import numpy as np
import pytest

import blender_scenes as bs

pytestmark = pytest.mark.blender

TOL = 0.005
SIZE = 48


def textured_plane(bpy, tmp_path, wire, space="sRGB", pack=False, interpolation="Linear", extension="REPEAT",
                   metal=False, alpha=False, pixels=None, sun=None, uv_turn=False):
    """The plane with a Principled material; `wire(tree, image_node, bsdf)` links the texture."""
    scene = bpy.context.scene
    bs.black_world()
    scene.render.resolution_x = scene.render.resolution_y = SIZE
    scene.render.resolution_percentage = 100
    rng = np.random.default_rng(7)
    img = bpy.data.images.new("Random", 8, 8, alpha=True)
    px = np.concatenate([rng.uniform(0.05, 1, (8, 8, 3)), rng.uniform(0.2, 1, (8, 8, 1)) if alpha else np.ones((8, 8, 1))],
                        axis=2)
    img.pixels.foreach_set((px if pixels is None else pixels).astype(np.float32).ravel())
    path = str(tmp_path / "random.png")
    img.filepath_raw, img.file_format = path, "PNG"
    img.save()
    img = bpy.data.images.load(path)
    img.colorspace_settings.name = space
    if pack:
        img.pack()
    mat = bpy.data.materials.new("Textured")
    if mat.node_tree is None:  # Blender < 5 makes node trees on request
        mat.use_nodes = True
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    bsdf.inputs["Metallic"].default_value = 1.0 if metal else 0.0
    bsdf.inputs["Specular IOR Level"].default_value = 0.0  # a plain diffuse unless metal
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation, tex.extension = img, interpolation, extension
    wire(tree, tex, bsdf)
    ob = bs.mesh("Plane", [(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)], [(0, 1, 2, 3)], mat)
    uv = ob.data.uv_layers.new(name="UVMap")
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    if uv_turn:  # the image turned a quarter on the plane: tangents along y
        corners = corners[1:] + corners[:1]
    uv.uv.foreach_set("vector", np.array(corners, np.float32).ravel())
    cam = bs.camera((0.011, 0.004, 5), (0, 0, 0))  # no pixel centre on the diagonal: Cycles misses some
    cam.data.type, cam.data.ortho_scale = "ORTHO", 4.0
    if sun is not None:
        bs.light("SUN", rotation_deg=sun, energy=3.0, angle=0.0)
    elif metal:  # a sun 30° off the view: the lobe's shape matters, not only its albedo
        bs.light("SUN", rotation_deg=(30, 0, 0), energy=3.0, angle=0.0)
    else:
        bs.light("SUN", rotation_deg=(0, 0, 0), energy=3.0, angle=0.0)
    return scene


def check(scene):
    ours = bs.render_manylights(scene, method="brute", lights=16)["Combined"]
    a, _ = bs.cycles_reference.render_cycles(scene, 4, 0, 0)
    lum = lambda im: im[..., :3].astype(np.float64).mean(-1)  # noqa: E731
    x, ref = lum(ours), lum(a)
    assert ref.mean() > 0.05, "the reference is dark: the scene is not set up"
    return float(np.sqrt(np.mean((x - ref) ** 2)) / ref.mean()), ours, a


def base_colour(tree, tex, bsdf):
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])


def mapped(kind, coords="UV", scale=(2.0, 1.5, 1.0), rot=30.0, loc=(0.1, -0.2, 0.0)):
    def wire(tree, tex, bsdf):
        tc = tree.nodes.new("ShaderNodeTexCoord")
        m = tree.nodes.new("ShaderNodeMapping")
        m.vector_type = kind
        m.inputs["Scale"].default_value = scale
        m.inputs["Rotation"].default_value = (0, 0, math.radians(rot))
        if "Location" in m.inputs:
            m.inputs["Location"].default_value = loc
        tree.links.new(tc.outputs[coords], m.inputs["Vector"])
        tree.links.new(m.outputs["Vector"], tex.inputs["Vector"])
        base_colour(tree, tex, bsdf)
    return wire


CASES = {
    "srgb_linear_repeat": dict(wire=base_colour),
    "packed_noncolor_closest": dict(wire=base_colour, space="Non-Color", pack=True, interpolation="Closest"),
    "mapping_point_mirror": dict(wire=mapped("POINT"), extension="MIRROR"),
    "mapping_texture_extend": dict(wire=mapped("TEXTURE"), extension="EXTEND"),
    "generated_clip": dict(wire=mapped("POINT", "Generated", (1.4, 1.4, 1.0), 0.0, (-0.2, -0.2, 0)),
                           extension="CLIP"),
    "object_vector": dict(wire=mapped("VECTOR", "Object", (0.3, 0.3, 1.0), 10.0)),
    "straight_alpha_colour": dict(wire=base_colour, alpha=True),  # premultiplied: Alpha unused
    "unassociated_colour": dict(wire=lambda t, x, b: (base_colour(t, x, b), t.links.new(
        x.outputs["Alpha"], b.inputs["Roughness"])), alpha=True),  # used, to no effect
    "alpha_to_colour": dict(wire=lambda t, x, b: t.links.new(x.outputs["Alpha"], b.inputs["Base Color"]),
                            alpha=True),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_base_colour_texture_matches_cycles(bpy, tmp_path, case):
    err, _, _ = check(textured_plane(bpy, tmp_path, **CASES[case]))
    assert err < TOL, f"{case}: relative RMSE {err:.2%}"


def test_roughness_and_metallic_maps_match_cycles(bpy, tmp_path):
    """Metal with its roughness from the texture's green channel (Separate Color) and its
    metallic from the colour's luminance (Color → Float), base colour from the colour."""
    def wire(tree, tex, bsdf):
        sep = tree.nodes.new("ShaderNodeSeparateColor")
        tree.links.new(tex.outputs["Color"], sep.inputs["Color"])
        tree.links.new(sep.outputs["Green"], bsdf.inputs["Roughness"])
        tree.links.new(tex.outputs["Color"], bsdf.inputs["Metallic"])
        base_colour(tree, tex, bsdf)
    err, _, _ = check(textured_plane(bpy, tmp_path, wire, space="Non-Color", metal=True))
    assert err < TOL, f"relative RMSE {err:.2%}"


def test_missing_image_is_magenta_with_a_warning(bpy, tmp_path):
    scene = textured_plane(bpy, tmp_path, base_colour)
    img = bpy.data.images["random.png"]
    img.filepath = str(tmp_path / "gone.png")
    img.reload()
    import manylights_addon.export as ex
    out = ex.export(bpy.context.evaluated_depsgraph_get())
    assert any("random.png" in w and "magenta" in w for w in out.warnings), out.warnings
    assert np.allclose(out.materials.base_color[0], (1, 0, 1)) and not out.materials.inputs
    err, _, _ = check(scene)
    assert err < TOL, f"relative RMSE {err:.2%}"


def normal_pixels():
    """An 8×8 normal map: each texel's normal tilted up to 35° in a random direction."""
    rng = np.random.default_rng(11)
    t = np.radians(rng.uniform(0, 35, (8, 8)))
    p = rng.uniform(0, 2 * np.pi, (8, 8))
    n = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    return np.concatenate([(n + 1) / 2, np.ones((8, 8, 1))], axis=2)


def normal_mapped(space, strength):
    def wire(tree, tex, bsdf):
        nm = tree.nodes.new("ShaderNodeNormalMap")
        nm.space = space
        nm.inputs["Strength"].default_value = strength
        tree.links.new(tex.outputs["Color"], nm.inputs["Color"])
        tree.links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    return wire


@pytest.mark.parametrize("space, strength, turn", [("TANGENT", 1.0, False), ("TANGENT", 0.6, True),
                                                    ("WORLD", 1.0, False)])
def test_normal_map_matches_cycles(bpy, tmp_path, space, strength, turn):
    """A grey diffuse plane whose normals a normal map tilts, under a sun 40° from overhead:
    each texel's tilt shows as its shade. Turning the UVs turns the tangents (B = sign N × T).
    Measured: within 0.18% of Cycles, where the shades spread 8–12% about their mean (the
    plane without its map would be that far off)."""
    scene = textured_plane(bpy, tmp_path, normal_mapped(space, strength), space="Non-Color",
                           pixels=normal_pixels(), sun=(40, 0, 25), uv_turn=turn)
    err, ours, a = check(scene)
    assert err < TOL, f"relative RMSE {err:.2%}"


def test_alpha_cutout_matches_cycles(bpy, tmp_path):
    """The textured plane as a card 0.8 m above a grey floor, its Alpha from the image's alpha
    (0 or 1 per texel, Closest: no fractional alpha, where Cycles would blend): the camera sees
    the floor through the holes, and the sun (35° off overhead) throws the card's patterned
    shadow onto the floor beside it."""
    rng = np.random.default_rng(5)
    px = np.concatenate([rng.uniform(0.1, 1, (8, 8, 3)), (rng.uniform(0, 1, (8, 8, 1)) > 0.5)], axis=2)

    def wire(tree, tex, bsdf):
        base_colour(tree, tex, bsdf)
        tree.links.new(tex.outputs["Alpha"], bsdf.inputs["Alpha"])
    scene = textured_plane(bpy, tmp_path, wire, pixels=px, interpolation="Closest", sun=(35, 0, 20))
    bpy.data.objects["Plane"].location.z = 0.8
    bpy.data.objects["Plane"].scale = (0.6, 0.6, 1)
    bs.mesh("Floor", [(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)], [(0, 1, 2, 3)],
            bs.diffuse_material("Floor", (0.7, 0.7, 0.7)))
    err, ours, a = check(scene)
    assert err < TOL, f"relative RMSE {err:.2%}"
