"""The add-on through bpy: export, passes, AOVs, border and resolution, warnings, bad input, cancel."""
import math
import os

import numpy as np
import pytest

import blender_scenes as bs
from manylights import exr

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORNELL = os.path.join(ROOT, "blend_scenes", "cornell_box.blend")


def hooks():
    from manylights_addon.engine import Hooks
    return Hooks


def test_aovs_arrive_in_the_multilayer_exr_and_cutsize_is_the_light_count(bpy):
    scene = bs.stage(32, 24)
    bs.light("AREA", location=(0, -0.5, 2), energy=100.0, size=0.5)
    scene.render.film_transparent = True  # alpha tells which pixels see a surface
    out = bs.render_manylights(scene, lights=777)
    chans = out["channels"]
    for name in ("ViewLayer.CutSize.X", "ViewLayer.Error.X", "ViewLayer.Combined.R", "ViewLayer.Combined.A"):
        assert name in chans, sorted(chans)
    cut = chans["ViewLayer.CutSize.X"]
    hit = chans["ViewLayer.Combined.A"] > 0
    assert cut.shape == (24, 32) and hit.mean() > 0.8
    assert np.all(cut[hit] == 777) and np.all(cut[~hit] == 0)
    assert np.all(chans["ViewLayer.Error.X"] == 0)
    assert hooks().last_frame.stats["lights"] == 777


def test_passes_are_registered_for_the_compositor(bpy):
    scene = bs.stage(8, 8)
    scene.render.engine = "MANYLIGHTS"
    if hasattr(scene, "compositing_node_group"):  # Blender 5
        tree = bpy.data.node_groups.new("Compositor", "CompositorNodeTree")
        scene.compositing_node_group = tree
    else:
        scene.use_nodes = True
        tree = scene.node_tree
    node = tree.nodes.new("CompositorNodeRLayers")  # Blender asks update_render_passes for its sockets
    outputs = [o.name for o in node.outputs if o.enabled]
    assert "CutSize" in outputs and "Error" in outputs, outputs


def test_image_is_the_right_way_up(bpy):
    scene = bs.stage(32, 24)
    bs.light("SUN", rotation_deg=(0, 0, 0), energy=2.0)
    img = bs.render_manylights(scene, lights=1)["Combined"]
    ref, _ = __import__("cycles_reference").render_cycles(scene, 16)
    # the floor (bottom rows) is lit by a sun overhead, the wall (top rows) is not
    assert img[-1, :, 0].mean() > img[0, :, 0].mean()
    assert np.allclose(img[..., :3].mean(), ref[..., :3].mean(), rtol=0.02)


def test_resolution_percentage(bpy):
    scene = bs.stage(40, 30)
    bs.light("POINT", location=(0, -1, 2), energy=200.0)
    scene.render.resolution_percentage = 50
    assert bs.render_manylights(scene, lights=1)["Combined"].shape[:2] == (15, 20)


@pytest.mark.parametrize("border", [(0.25, 0.75, 0.335, 0.9), (0.1, 0.33, 0.5, 0.77),
                                    (0.013, 0.5, 0.0, 0.505), (0.06, 0.12, 0.2, 0.7)])
def test_border_gives_the_pixels_of_the_full_frame(bpy, border):
    """150×101 renders in several 64-px tiles; borders that cut pixels in fractions land where
    Blender puts them, cropped or not. Blender multiplies in single precision: 0.06 × 150 is 9
    there, 8.99… in doubles (a border once came back a row short of Blender's result)."""
    scene = bs.stage(150, 101)
    bs.light("POINT", location=(0, -1, 2), energy=200.0)
    full = bs.render_manylights(scene, lights=1)["Combined"]
    r = scene.render
    r.use_border = True
    r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = border
    f = np.float32
    x0, x1 = int(f(border[0]) * f(150)), int(f(border[1]) * f(150))
    y0, y1 = 101 - int(f(border[3]) * f(101)), 101 - int(f(border[2]) * f(101))  # rows top-down
    r.use_crop_to_border = True
    crop = bs.render_manylights(scene, lights=1)["Combined"]
    assert np.array_equal(crop, full[y0:y1, x0:x1])
    r.use_crop_to_border = False
    part = bs.render_manylights(scene, lights=1)["Combined"]
    inside = np.zeros(part.shape[:2], bool)
    inside[y0:y1, x0:x1] = True
    assert np.array_equal(part[inside], full[inside]) and np.all(part[~inside] == 0)


def test_a_border_gets_the_full_frames_reflections(bpy):
    """With glossy bounces a pixel's second round of paths and sight rays is judged by its
    neighbours (core/adaptive.py): a border's first round takes the neighbourhood around it, and
    its tiles reach Blender within the border, so its pixels are the full frame's."""
    scene = bs.stage(96, 72)
    metal = bs.shader_material("Metal", "ShaderNodeBsdfPrincipled",
                               **{"Base Color": (0.9, 0.8, 0.7, 1), "Metallic": 1.0, "Roughness": 0.25})
    bpy.data.objects["Floor"].data.materials[0] = metal
    bs.light("AREA", location=(0.3, -1.5, 2.5), rotation_deg=(-20, 0, 0), energy=200.0, size=0.8)
    full = bs.render_manylights(scene, lights=256, method="lightcuts", glossy=2)["Combined"]
    st = hooks().last_frame.stats
    assert st["glossy_more_paths_pixels"] + st["glossy_more_sight_pixels"] > 0
    r = scene.render
    r.use_border, r.use_crop_to_border = True, True
    r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = 0.3, 0.8, 0.1, 0.6
    f = np.float32
    x0, x1 = int(f(0.3) * f(96)), int(f(0.8) * f(96))
    y0, y1 = 72 - int(f(0.6) * f(72)), 72 - int(f(0.1) * f(72))  # rows top-down
    crop = bs.render_manylights(scene, lights=256, method="lightcuts", glossy=2)["Combined"]
    assert hooks().last_error is None and np.array_equal(crop, full[y0:y1, x0:x1])


def test_modifiers_and_instancing_are_exported(bpy):
    from manylights_addon import export
    scene = bs.stage(8, 8)
    cube = bs.box("Sub", (2, 0, 0.5), (0.5, 0.5, 0.5), None)
    cube.modifiers.new("subsurf", "SUBSURF").levels = 1  # 6 quads → 24 quads → 48 triangles
    # collection instancing: an empty instancing a collection holding one 12-triangle box
    coll = bpy.data.collections.new("Props")
    prop = bs.box("Prop", (0, 0, 0), (0.2, 0.2, 0.2), None)
    scene.collection.objects.unlink(prop)
    coll.objects.link(prop)
    for i in range(3):
        e = bpy.data.objects.new(f"Inst{i}", None)
        e.instance_type, e.instance_collection = "COLLECTION", coll
        e.location = (i, -1, 0.1)
        scene.collection.objects.link(e)
    # geometry nodes: a cube instanced on the 4 points of a line
    gn = bs.mesh("GN", [(0, 0, 0)], [], None)
    mod = gn.modifiers.new("gn", "NODES")
    tree = bpy.data.node_groups.new("Scatter", "GeometryNodeTree")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    line = tree.nodes.new("GeometryNodeMeshLine")
    line.inputs["Count"].default_value = 4
    pts = tree.nodes.new("GeometryNodeMeshToPoints")
    inst = tree.nodes.new("GeometryNodeInstanceOnPoints")
    cubegn = tree.nodes.new("GeometryNodeMeshCube")
    out = tree.nodes.new("NodeGroupOutput")
    tree.links.new(line.outputs["Mesh"], pts.inputs["Mesh"])
    tree.links.new(pts.outputs["Points"], inst.inputs["Points"])
    tree.links.new(cubegn.outputs["Mesh"], inst.inputs["Instance"])
    tree.links.new(inst.outputs["Instances"], out.inputs[0])
    mod.node_group = tree
    depsgraph = bpy.context.evaluated_depsgraph_get()
    s = export.export(depsgraph)
    stage_tris = 2 + 2 + 12
    assert s.triangle_count == stage_tris + 48 + 3 * 12 + 4 * 12


def test_unmodelled_shader_node_warns_by_name_and_renders_grey(bpy):
    scene = bs.stage(16, 12)
    bs.light("SUN", rotation_deg=(20, 0, 0), energy=2.0)
    glass = bs.shader_material("Glassy", "ShaderNodeBsdfGlass")
    bpy.data.objects["Box"].data.materials[0] = glass
    img = bs.render_manylights(scene, lights=1)["Combined"]
    assert np.all(np.isfinite(img))
    warnings = hooks().last_warnings
    assert any("Glassy" in w and "ShaderNodeBsdfGlass" in w for w in warnings), warnings


def test_a_light_node_tree_is_warned_about_and_the_default_one_is_not(bpy):
    """A light whose node tree changes its light is named in a warning (not modelled); the default
    tree newer Blenders give every light is not. Where Blender deprecates Use Nodes (5.3: always
    on) it is not read, so no DeprecationWarning either."""
    import warnings as w_
    scene = bs.stage(8, 8)
    ob = bs.light("POINT", energy=50.0)
    data = ob.data
    prop = data.bl_rna.properties["use_nodes"]
    if not getattr(prop, "is_deprecated", False):
        data.use_nodes = True
    bs.render_manylights(scene, lights=1)
    assert not any("light node trees" in w for w in hooks().last_warnings), hooks().last_warnings
    emission = next(n for n in data.node_tree.nodes if n.bl_idname == "ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 2.0
    with w_.catch_warnings(record=True) as caught:
        w_.simplefilter("always")
        bs.render_manylights(scene, lights=1)
    assert any(ob.name in w and "light node trees are not modelled" in w for w in hooks().last_warnings)
    assert not [c for c in caught if issubclass(c.category, DeprecationWarning) and "use_nodes" in str(c.message)]


def test_linked_texture_input_warns(bpy):
    scene = bs.stage(8, 8)
    bs.light("SUN", energy=1.0)
    mat = bpy.data.objects["Floor"].data.materials[0]
    tex = mat.node_tree.nodes.new("ShaderNodeTexChecker")
    bsdf = mat.node_tree.nodes["Diffuse BSDF"]
    mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Color"])
    bs.render_manylights(scene, lights=1)
    assert any("ShaderNodeTexChecker" in w for w in hooks().last_warnings)


def test_world_node_trees_are_evaluated_by_blender_and_cached(bpy):
    """A Sky Texture world becomes an equirectangular map (its sun the brightest texel, at the
    sun's elevation); the same tree is baked once; a changed tree is baked again."""
    from manylights_addon import export
    bs.stage(8, 8)
    w = bs.sky_world(elevation_deg=30.0, rotation_deg=0.0)
    warn = export.Warnings()
    first = export.export_world(bpy.context.scene, warn)
    assert warn.items == [] and first.image is not None and first.image.shape == (512, 1024, 3)
    h = first.image.shape[0]
    row = np.unravel_index(first.image.mean(2).argmax(), first.image.shape[:2])[0]
    assert abs((0.5 - (row + 0.5) / h) * 180 - 30.0) < 1.0
    again = export.export_world(bpy.context.scene, warn)
    assert again.image is first.image  # cached: an animation bakes once
    w.node_tree.nodes["Sky Texture"].sun_elevation = math.radians(10.0)
    changed = export.export_world(bpy.context.scene, warn)
    assert changed.image is not first.image and not np.allclose(changed.image, first.image)


def test_a_world_that_cannot_be_evaluated_warns_and_renders_black(bpy, monkeypatch):
    from manylights_addon import world_bake
    monkeypatch.setattr(world_bake, "_cache", {})
    monkeypatch.setattr(world_bake, "_command", lambda script,
                        args: [os.sys.executable, "-c", "raise SystemExit('no Blender here')"])
    scene = bs.stage(8, 8)
    bs.gradient_world()
    img = bs.render_manylights(scene)["Combined"]
    assert np.all(img[..., :3] == 0) and hooks().last_error is None
    assert any("evaluating the world failed: no Blender here" in w for w in hooks().last_warnings), hooks().last_warnings


def test_bad_geometry_and_transforms_render_without_nan(bpy):
    scene = bs.stage(16, 12)
    bs.light("POINT", location=(0, -1, 2), energy=200.0)
    bs.mesh("Loose", [(0, 0, 0), (1, 1, 1)], [], None)  # vertices, no faces
    bs.mesh("Degenerate", [(0, 0, 1), (1, 0, 1), (2, 0, 1), (3, 3, 3)], [(0, 1, 2), (3, 3, 3)], None)
    nan = bs.box("NaNBox", (0, 0, 0), (1, 1, 1), None)
    nan.location = (float("nan"), 0, 0)
    huge = bs.box("HugeBox", (0, 0, 0), (1, 1, 1), None)
    huge.scale = (1e30, 1e30, 1e30)
    img = bs.render_manylights(scene, lights=1)["Combined"]
    assert np.all(np.isfinite(img)) and img[..., :3].max() > 0
    w = hooks().last_warnings
    assert any("NaNBox" in x for x in w) and any("HugeBox" in x for x in w), w


def test_no_lights_black_world_is_black_without_error(bpy):
    scene = bs.stage(16, 12)
    img = bs.render_manylights(scene)["Combined"]
    assert np.all(img[..., :3] == 0) and hooks().last_error is None


def test_no_camera_is_refused_with_a_message(bpy):
    scene = bs.stage(8, 8)
    scene.camera = None
    scene.render.engine = "MANYLIGHTS"
    with pytest.raises(RuntimeError, match="(?i)camera"):
        bpy.ops.render.render()


def test_cancel_stops_within_a_second(bpy):
    import time
    scene = bs.stage(256, 192)  # 12 tiles of 64×64
    bs.light("AREA", location=(0, -0.5, 2), energy=100.0, size=0.5)
    scene.manylights.light_budget = 20000  # a minute of work if it ran to the end
    scene.render.engine = "MANYLIGHTS"
    H = hooks()
    stamp = {}

    def progress(fraction):
        if "t" not in stamp:
            stamp["t"] = time.perf_counter()
            H.cancel = True
    H.progress = progress
    try:
        bpy.ops.render.render()
    finally:
        H.progress = None
    assert "t" in stamp and time.perf_counter() - stamp["t"] < 1.0
    assert H.last_error == "cancelled" and H.last_frame is None


def test_blender_command_line_equivalent_writes_the_exr(bpy, tmp_path, cornell_blend):
    """`blender --background cornell_box.blend -E MANYLIGHTS -f 1`, through bpy."""
    bpy.ops.wm.open_mainfile(filepath=cornell_blend)
    scene = bpy.context.scene
    scene.render.engine = "MANYLIGHTS"
    scene.render.resolution_x = scene.render.resolution_y = 32
    scene.manylights.light_budget, scene.manylights.bounces = 64, 0
    scene.manylights.method = "brute"  # CutSize is then the light count
    if hasattr(scene.render.image_settings, "media_type"):
        scene.render.image_settings.media_type = "MULTI_LAYER_IMAGE"
    scene.render.image_settings.file_format = "OPEN_EXR_MULTILAYER"
    scene.render.filepath = str(tmp_path / "frame_")
    scene.frame_set(1)
    bpy.ops.render.render(write_still=True)
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].suffix == ".exr"
    chans = exr.read(files[0])
    cut = chans["ViewLayer.CutSize.X"]
    assert set(np.unique(cut)) == {0, 64}  # pixels that see the box, and the open front
    assert chans["ViewLayer.Combined.R"].max() > 0


def test_panels_show_only_for_this_engine(bpy):
    from manylights_addon import ui

    class Ctx:
        engine = "CYCLES"
    assert not ui.RENDER_PT_manylights.poll(Ctx)
    Ctx.engine = "MANYLIGHTS"
    assert ui.RENDER_PT_manylights.poll(Ctx)


def test_the_panel_shows_what_the_automatic_mode_chose(bpy):
    from manylights_addon import properties, ui
    scene = bs.stage(24, 18)
    bs.light("AREA", location=(0, -0.5, 2), energy=100.0, size=0.5)
    s = scene.manylights
    s.bounces = 1
    s.light_budget = 3000  # set: no longer automatic, and not reported as chosen
    assert not properties.is_auto(s, "use_auto_lights", "light_budget")
    assert properties.is_auto(s, "use_auto_clamp", "clamp")
    bs.render_passes(scene)
    chosen = properties.last_choice[scene.name]
    assert chosen["method"] == "lightcuts" and "lights" not in chosen and chosen["clamp"] > 0
    lines = ui.chosen_lines(chosen)
    assert "Method: lightcuts" in lines and any(line.startswith("Clamp (median): ") for line in lines)
    assert hooks().last_frame.stats["lights"] == pytest.approx(3000, rel=0.1)
    # the panel's Auto button hands the budget back, and takes it again
    bpy.ops.manylights.toggle_auto(setting="light_budget")
    assert properties.is_auto(s, "use_auto_lights", "light_budget")
    bpy.ops.manylights.toggle_auto(setting="light_budget")
    assert not properties.is_auto(s, "use_auto_lights", "light_budget") and s.light_budget == 3000


@pytest.mark.parametrize("method", ["lightcuts", "mrcs"])
def test_scalable_methods_render_through_the_engine_with_their_aovs(bpy, method):
    scene = bs.stage(48, 36)
    bs.light("AREA", location=(0, -0.5, 2), energy=100.0, size=0.5)
    scene.render.film_transparent = True
    s = scene.manylights
    s.method, s.rows, s.columns = method, 60, 120
    out = bs.render_passes(scene)
    chans = out["channels"]
    hit = chans["ViewLayer.Combined.A"] > 0
    cut, err = chans["ViewLayer.CutSize.X"][hit], chans["ViewLayer.Error.X"][hit]
    if method == "lightcuts":
        assert 1 <= cut.min() and cut.max() <= s.max_cut and len(np.unique(cut)) > 5
    else:
        assert np.all(cut == cut[0]) and 0 < cut[0] <= 120
    assert np.all(np.isfinite(err)) and err.max() > 0 and hooks().last_frame.stats["method"] == method


def test_an_environment_texture_without_image_is_named(bpy):
    """Blender shows a missing image magenta; the render says which node has none."""
    from manylights_addon import export
    bs.stage(8, 8)
    w = bs.black_world()
    env = w.node_tree.nodes.new("ShaderNodeTexEnvironment")
    w.node_tree.links.new(env.outputs["Color"], w.node_tree.nodes["Background"].inputs["Color"])
    warn = export.Warnings()
    export.export_world(bpy.context.scene, warn)
    assert any("has no image" in x and env.name in x for x in warn.items), warn.items
