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
    opacity = rng.uniform(0.2, 1, (8, 8, 1)) if alpha else np.ones((8, 8, 1))
    px = np.concatenate([rng.uniform(0.05, 1, (8, 8, 3)), opacity],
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
    for kind, domain in (("FLOAT_COLOR", "POINT"), ("BYTE_COLOR", "CORNER")):  # vertex colours
        col = ob.data.color_attributes.new(f"{kind}_{domain}", kind, domain)
        c = [(0.9, 0.2, 0.1, 1), (0.1, 0.8, 0.2, 1), (0.2, 0.3, 0.9, 1), (0.9, 0.9, 0.2, 1)]
        col.data.foreach_set("color", np.array(c, np.float32).ravel())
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
    assert [b.expr.texture for b in out.materials.inputs] == [-1]  # read as magenta
    err, _, _ = check(scene)
    assert err < TOL, f"relative RMSE {err:.2%}"


def normal_pixels(tilt=35):
    """An 8×8 normal map: each texel's normal tilted up to `tilt` degrees in a random direction."""
    rng = np.random.default_rng(11)
    t = np.radians(rng.uniform(0, tilt, (8, 8)))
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


@pytest.mark.parametrize("space, strength, turn, tilt, sun, correction", [
    ("TANGENT", 1.0, False, 35, 40, True), ("TANGENT", 0.6, True, 35, 40, True),
    ("WORLD", 1.0, False, 35, 40, True), ("TANGENT", 1.0, False, 75, 70, True),
    ("TANGENT", 1.0, False, 75, 70, False)])
def test_normal_map_matches_cycles(bpy, tmp_path, space, strength, turn, tilt, sun, correction):
    """A grey diffuse plane whose normals a normal map tilts, under a sun 40° from overhead:
    each texel's tilt shows as its shade. Turning the UVs turns the tangents (B = sign N × T).
    Measured: within 0.18% of Cycles, where the shades spread 8–12% about their mean (the
    plane without its map would be that far off). Tilts up to 75° under a sun 70° off: the
    bump shadowing term decides (normal_map.shadowing): 0.13% with it, 16.9% without; with the
    material's Bump Map Correction off, Cycles leaves it out too (0.11%). Blender 4.2's term is
    Chiang's, not Blender 5's: with the latter these cases were 0.8–21% off there, with its own
    every one passes (run by hand with bpy 4.2.23; CI runs this file on Blender 5 only)."""
    scene = textured_plane(bpy, tmp_path, normal_mapped(space, strength), space="Non-Color",
                           pixels=normal_pixels(tilt), sun=(sun, 0, 25), uv_turn=turn)
    bpy.data.materials["Textured"].cycles.use_bump_map_correction = correction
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


def node(tree, kind, **inputs):
    n = tree.nodes.new(kind)
    for k, v in inputs.items():
        if k.startswith("_"):
            setattr(n, k[1:], v)
        else:
            n.inputs[k].default_value = v
    return n


def chain(build):
    """A wire whose `build(tree, tex)` returns the socket that feeds Base Color."""
    def wire(tree, tex, bsdf):
        tree.links.new(build(tree, tex), bsdf.inputs["Base Color"])
    return wire


def _mix(blend, fac=0.7, color=(0.9, 0.5, 0.3, 1)):
    def build(tree, tex):
        m = node(tree, "ShaderNodeMix", _data_type="RGBA", _blend_type=blend)
        m.inputs["Factor"].default_value = fac
        m.inputs[7].default_value = color  # B (colour)
        tree.links.new(tex.outputs["Color"], m.inputs[6])  # A (colour)
        return m.outputs[2]  # Result (colour)
    return build


def _math(op, b=2.2, clamp=True):
    def build(tree, tex):
        m = node(tree, "ShaderNodeMath", _operation=op, _use_clamp=clamp)
        m.inputs[1].default_value = b
        tree.links.new(tex.outputs["Color"], m.inputs[0])
        return m.outputs[0]
    return build


def _ramp(interpolation):
    def build(tree, tex):
        sep = node(tree, "ShaderNodeSeparateColor")
        tree.links.new(tex.outputs["Color"], sep.inputs["Color"])
        r = node(tree, "ShaderNodeValToRGB")
        r.color_ramp.interpolation = interpolation
        r.color_ramp.elements[0].color = (0.1, 0.2, 0.6, 1)
        r.color_ramp.elements[1].position = 0.7
        r.color_ramp.elements[1].color = (1.0, 0.8, 0.2, 1)
        e = r.color_ramp.elements.new(0.35)
        e.color = (0.2, 0.9, 0.3, 1)
        tree.links.new(sep.outputs["Red"], r.inputs["Fac"])
        return r.outputs["Color"]
    return build


def _curves(tree, tex):
    c = node(tree, "ShaderNodeRGBCurve")
    c.mapping.curves[3].points.new(0.4, 0.7)  # the combined curve lifted
    c.mapping.curves[0].points.new(0.5, 0.3)  # red pulled down
    c.mapping.update()
    tree.links.new(tex.outputs["Color"], c.inputs["Color"])
    return c.outputs["Color"]


def _simple(kind, out="Color", **inputs):
    def build(tree, tex):
        n = node(tree, kind, **inputs)
        tree.links.new(tex.outputs["Color"], n.inputs["Color"])
        return n.outputs[out]
    return build


def _swap(tree, tex):
    sep = node(tree, "ShaderNodeSeparateColor")
    comb = node(tree, "ShaderNodeCombineColor")
    tree.links.new(tex.outputs["Color"], sep.inputs["Color"])
    for a, b in ((0, 2), (1, 0), (2, 1)):
        tree.links.new(sep.outputs[a], comb.inputs[b])
    return comb.outputs["Color"]


def _vertex(name, with_texture):
    def build(tree, tex):
        v = node(tree, "ShaderNodeVertexColor", _layer_name=name)
        if not with_texture:
            return v.outputs["Color"]
        m = node(tree, "ShaderNodeMix", _data_type="RGBA", _blend_type="MULTIPLY")
        m.inputs["Factor"].default_value = 1.0
        tree.links.new(v.outputs["Color"], m.inputs[6])
        tree.links.new(tex.outputs["Color"], m.inputs[7])
        return m.outputs[2]
    return build


NODE_CASES = {
    "mix_multiply": _mix("MULTIPLY"), "mix_screen": _mix("SCREEN"), "mix_overlay": _mix("OVERLAY"),
    "mix_difference": _mix("DIFFERENCE", 0.9), "mix_add": _mix("ADD", 0.4), "mix_darken": _mix("DARKEN", 1.0),
    "math_power": _math("POWER"), "math_multiply_add": _math("MULTIPLY", 1.7, clamp=False),
    "ramp_linear": _ramp("LINEAR"), "ramp_ease": _ramp("EASE"),
    # Closest: texel edges fall on pixel edges, so no pixel centre sits within Cycles' 0.01 px
    # filter of a step (two did with Linear: 4 samples across a step are noise, not a bias)
    "ramp_constant": (_ramp("CONSTANT"), {"interpolation": "Closest"}),
    "rgb_curves": _curves, "invert": _simple("ShaderNodeInvert", Fac=0.8),
    "hue_saturation": _simple("ShaderNodeHueSaturation", Hue=0.62, Saturation=1.3, Value=0.9),
    "bright_contrast": _simple("ShaderNodeBrightContrast", Bright=0.1, Contrast=0.4),
    "gamma": _simple("ShaderNodeGamma", Gamma=1.8), "separate_combine": _swap,
    "vertex_colour_point": _vertex("FLOAT_COLOR_POINT", False),
    "vertex_colour_corner_times_texture": _vertex("BYTE_COLOR_CORNER", True),
}


@pytest.mark.parametrize("case", sorted(NODE_CASES))
def test_nodes_between_texture_and_shader_match_cycles(bpy, tmp_path, case):
    build, kw = NODE_CASES[case] if isinstance(NODE_CASES[case], tuple) else (NODE_CASES[case], {})
    err, _, _ = check(textured_plane(bpy, tmp_path, chain(build), **kw))
    assert err < TOL, f"{case}: relative RMSE {err:.2%}"


def emissive_wall(bpy, tmp_path, strength_texture=False):
    """A 4 m floor seen from above, lit only by a 4 × 2 m wall beside it whose Emission colour is a
    2 × 2 image (red, green / blue, white); with `strength_texture`, the strength comes from the
    image's red channel too (× 20) instead of 8."""
    scene = bpy.context.scene
    bs.black_world()
    scene.render.resolution_x = scene.render.resolution_y = SIZE
    scene.render.resolution_percentage = 100
    img = bpy.data.images.new("Emit", 2, 2)
    img.pixels.foreach_set(np.array([1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 1, 1, 1, 1, 1], np.float32))
    img.filepath_raw, img.file_format = str(tmp_path / "emit.png"), "PNG"
    img.save()
    img = bpy.data.images.load(str(tmp_path / "emit.png"))
    img.colorspace_settings.name = "Non-Color"
    mat = bpy.data.materials.new("Emitter")
    if mat.node_tree is None:  # Blender < 5 makes node trees on request
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    em = tree.nodes.new("ShaderNodeEmission")
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation = img, "Closest"
    tree.links.new(tex.outputs["Color"], em.inputs["Color"])
    em.inputs["Strength"].default_value = 8.0
    if strength_texture:
        sep = tree.nodes.new("ShaderNodeSeparateColor")
        m = tree.nodes.new("ShaderNodeMath")
        m.operation, m.inputs[1].default_value = "MULTIPLY", 20.0
        tree.links.new(tex.outputs["Color"], sep.inputs["Color"])
        tree.links.new(sep.outputs["Red"], m.inputs[0])
        tree.links.new(m.outputs[0], em.inputs["Strength"])
    tree.links.new(em.outputs["Emission"], out.inputs["Surface"])
    wall = bs.mesh("Wall", [(-2.1, -2, 0), (-2.1, 2, 0), (-2.1, 2, 2), (-2.1, -2, 2)], [(0, 1, 2, 3)], mat)
    uv = wall.data.uv_layers.new(name="UVMap")
    uv.uv.foreach_set("vector", np.array([(0, 0), (1, 0), (1, 1), (0, 1)], np.float32).ravel())
    bs.mesh("Floor", [(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)], [(0, 1, 2, 3)],
            bs.diffuse_material("Floor", (0.8, 0.8, 0.8)))
    cam = bs.camera((0.011, 0.004, 5), (0, 0, 0))
    cam.data.type, cam.data.ortho_scale = "ORTHO", 4.0
    return scene


@pytest.mark.parametrize("strength_texture", [False, True])
def test_emission_texture_lights_the_floor_as_in_cycles(bpy, tmp_path, strength_texture):
    """The floor's light from a textured emitter (colour, and strength through Separate and
    Math): red light near one end, blue near the other, as Cycles shows it. Brute force over
    16 384 of its point lights, each reading the texture where it lies; Cycles at 256 samples,
    two seeds, its own noise taken out (blender_scenes.compare). Measured: mean ratio 0.998 and
    0.999, relative RMSE 0.1% and 0 net of the reference's 1.4% and 2.9% noise; tolerance 2%
    (the emitter read at its material's own colour instead of its texture's: 161% and 72%)."""
    scene = emissive_wall(bpy, tmp_path, strength_texture)
    ours = bs.render_manylights(scene, method="brute", lights=16384)["Combined"]
    a, b = bs.cycles_pair(scene, 256)
    r = bs.compare(ours, a, b)
    assert abs(r["mean_ratio"] - 1) < 0.02 and r["rel_rmse"] < 0.02, r


def test_a_procedural_texture_is_baked_by_blender(bpy, tmp_path):
    """A Noise Texture (which the core does not model) into Base Color: Blender bakes it on the
    plane's UV map and the render matches Cycles (measured 0.013%: 1024² texels over 48² pixels);
    a second export reuses the bake, a changed tree bakes again."""
    import manylights_addon.export as ex
    from manylights_addon import material_bake

    def wire(tree, tex, bsdf):
        noise = tree.nodes.new("ShaderNodeTexNoise")
        noise.inputs["Scale"].default_value = 3.0
        tree.links.new(noise.outputs["Color"], bsdf.inputs["Base Color"])
    scene = textured_plane(bpy, tmp_path, wire)
    out = ex.export(bpy.context.evaluated_depsgraph_get())
    assert any("baked" in w and "Noise" in w for w in out.warnings), out.warnings
    assert len(out.materials.textures) == 1 and out.materials.textures[0].pixels.shape[:2] == (1024, 1024)
    cached = len(material_bake._cache)
    ex.export(bpy.context.evaluated_depsgraph_get())
    assert len(material_bake._cache) == cached  # one bake per tree
    err, ours, a = check(scene)
    assert err < TOL, f"relative RMSE {err:.2%}"
    bpy.data.materials["Textured"].node_tree.nodes["Noise Texture"].inputs["Scale"].default_value = 5.0
    ex.export(bpy.context.evaluated_depsgraph_get())
    assert len(material_bake._cache) == cached + 1  # a changed tree bakes again
    err, ours, a = check(scene)
    assert err < TOL, f"relative RMSE {err:.2%}"


def test_a_bump_node_is_baked_as_a_world_space_normal(bpy, tmp_path):
    """A Noise Texture through a Bump node (distance 0.3) into Normal, under a sun 50° off: the
    core does not differentiate heights, so Blender bakes the normal the Bump node makes (world
    space, on the UV map) and the core reads it as a world-space normal map, with the bump
    shadowing term. Measured: 0.31% relative RMSE against Cycles, where the bumps spread the
    shades by 7.3% (distance 0.5: 0.51% of 12%). Tolerance 1%: the bake differentiates the
    heights over a tenth of a texel (0.4 mm), the render over a tenth of a pixel (8 mm), and the
    noise's finer octaves tell the two apart. (Blender 4.2, whose Bump has no Filter Width and
    differentiates over the ray's footprint, a texel baking and a pixel rendering: 2.7%.)"""
    import manylights_addon.export as ex

    def wire(tree, tex, bsdf):
        noise = tree.nodes.new("ShaderNodeTexNoise")
        noise.inputs["Scale"].default_value = 4.0
        bump = tree.nodes.new("ShaderNodeBump")
        bump.inputs["Strength"].default_value = 0.6
        bump.inputs["Distance"].default_value = 0.3
        tree.links.new(noise.outputs["Fac"], bump.inputs["Height"])
        tree.links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    scene = textured_plane(bpy, tmp_path, wire, sun=(50, 0, 25))
    out = ex.export(bpy.context.evaluated_depsgraph_get())
    assert any("Bump" in w and "baked" in w for w in out.warnings), out.warnings
    assert [(b.target, b.space) for b in out.materials.inputs] == [("normal", "WORLD")]
    err, ours, a = check(scene)
    assert err < 0.01, f"relative RMSE {err:.2%}"


def test_inputs_beyond_the_bake_limit_keep_their_own_values(bpy, tmp_path, monkeypatch):
    """With more inputs to bake than the limit allows, the rest keep their own values, said in
    a warning naming them (here a limit of 0: nothing is baked, no child is started)."""
    import manylights_addon.export as ex
    from manylights_addon import material_bake
    monkeypatch.setattr(material_bake, "MAX_JOBS", 0)
    monkeypatch.setattr(material_bake, "_run", lambda jobs: pytest.fail("no bake was due"))

    def wire(tree, tex, bsdf):
        noise = tree.nodes.new("ShaderNodeTexNoise")
        tree.links.new(noise.outputs["Color"], bsdf.inputs["Base Color"])
    textured_plane(bpy, tmp_path, wire)
    material_bake._cache.clear()
    out = ex.export(bpy.context.evaluated_depsgraph_get())
    assert any("more than 0 inputs" in w and "Base Color" in w for w in out.warnings), out.warnings
    assert not out.materials.inputs and not out.materials.textures
