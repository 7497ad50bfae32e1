"""The bundled scenes (blend_scenes/*.blend): each has its script and a committed Cycles
reference at its own resolution, renders with every method without surprises, and brute force
agrees with the reference on a window of the full-resolution frame (a render border, so the
test costs a fraction of the frame)."""
import json
import os

import numpy as np
import pytest

import blender_scenes as bs
from manylights import exr

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = os.path.join(ROOT, "blend_scenes")
BUNDLED = ["cornell_box", "kitchen", "tableau", "hall", "glossy", "dof_motion", "textured"]
# What each scene is allowed to say: the features it uses on purpose that the core does not model
# (or reads as Blender bakes it).
EXPECTED_WARNINGS = {"textured": ["Blender baked it"]}


def open_scene(bpy, name):
    if bpy.app.version < (5, 0, 0):
        pytest.skip("the bundled .blend files are saved by Blender 5")
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES, f"{name}.blend"))
    return bpy.context.scene


def reference(name):
    path = os.path.join(SCENES, "references", f"{name}.exr")
    return exr.read_pass(path, "Combined")[..., :3].astype(np.float64), json.load(open(path[:-4] + ".json"))


@pytest.mark.parametrize("name", BUNDLED)
def test_scene_has_its_script_and_a_reference_of_its_own_size(bpy, name):
    assert os.path.exists(os.path.join(SCENES, f"make_{name}.py"))
    scene = open_scene(bpy, name)
    img, meta = reference(name)
    r = scene.render
    assert (meta["width"], meta["height"]) == (r.resolution_x * r.resolution_percentage // 100,
                                               r.resolution_y * r.resolution_percentage // 100)
    assert meta["diffuse_bounces"] == min(scene.cycles.diffuse_bounces, scene.cycles.max_bounces)
    assert img.shape[:2] == (meta["height"], meta["width"]) and np.all(np.isfinite(img)) and img.mean() > 0


@pytest.mark.parametrize("method", ["lightcuts", "mrcs", "mdlc"])
@pytest.mark.parametrize("name", BUNDLED)
def test_scene_renders_with_the_scalable_methods_and_only_its_expected_warnings(bpy, name, method):
    from manylights_addon.engine import Hooks
    scene = open_scene(bpy, name)
    scene.render.resolution_percentage = 20
    s = scene.manylights
    s.method, s.light_budget, s.samples = method, min(s.light_budget, 3000), 4 if method == "mdlc" else 1
    passes = bs.render_passes(scene)
    assert Hooks.last_error is None
    rgb = passes["Combined"][..., :3]
    assert np.all(np.isfinite(rgb)) and rgb.mean() > 0
    assert passes["channels"]["ViewLayer.CutSize.X"].max() > 0
    allowed = EXPECTED_WARNINGS.get(name, [])
    if method == "mdlc":  # one cut for all of a pixel's samples: textured's is full at 65% of pixels here
        allowed = allowed + ["multidimensional cut reached its maximum"]
    unexpected = [w for w in Hooks.last_warnings if not any(a in w for a in allowed)]
    assert unexpected == [], unexpected


# Brute force over each scene's lights at its F12 settings, or at the budget, clamp and compensation
# the kitchen and glossy files stored until 2026-12-19 (the window's last entry), against the
# committed reference, on a window of the frame. The mean must hold within 2%, as in the other
# accuracy tests. The relative RMSE is what those settings give, measured on this window (the
# reference's own noise, about 1%, not subtracted on a window), with a quarter of headroom: kitchen
# 6.9% (mean 1.0098, against the reference re-rendered with 8 transparent bounces; 24.6% when the
# tolerance was first set) — 2 compensation rays per pixel and 8 000 lights leave speckle and VPL
# noise; hall — 2 000 exact point lights, one bounce of unclamped VPLs, whose rare splotches make
# one draw's RMSE heavy-tailed (seeds 0-3: 5.7/4.6/3.1/8.5%; with the streams before light sources
# drew their own, 3.6/3.4/3.5/21.5%), so there the median of three seeds, 4.6%; glossy, on the red
# sphere and its highlights, with its 4 glossy bounces: 2.48% (mean 1.0026; 3.36% when the tolerance
# was first set; this window replaced a larger one with the clamped corner, 15.3%, to keep the test
# at a minute instead of three); textured, on the bricks, the photo, the leaves and the box, its
# 10 000 lights: 5.4% (mean 0.999; 60 000 lights made it 4.2%: the VPLs' noise, not the textures').
# What the noise costs against Cycles per second is the chart's business (bench/chart.py).
WINDOWS = {  # border (min x, max x, min y, max y), relative RMSE and mean tolerances, seeds, settings
    "kitchen": ((0.3, 0.6, 0.3, 0.6), 0.086, 0.02, (0,),
                {"light_budget": 8000, "clamp": 4.0, "compensation": 2}),
    "hall": ((0.3, 0.6, 0.3, 0.6), 0.058, 0.02, (0, 1, 2), {}),
    "glossy": ((0.2, 0.4, 0.42, 0.6), 0.031, 0.02, (0,),  # the first round of paths only, as measured
               {"clamp": 4.0, "compensation": 4, "glossy_max_samples": 8}),
    "textured": ((0.3, 0.6, 0.3, 0.6), 0.068, 0.02, (0,), {}),
}


def border_window(scene, ref, meta, box):
    """Set the scene's render border (cropped) to box = (min x, max x, min y, max y) and return
    the reference's luminance there."""
    x0, x1, y0, y1 = box
    r = scene.render
    r.use_border, r.use_crop_to_border = True, True
    r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = x0, x1, y0, y1
    w, h = meta["width"], meta["height"]
    # Blender truncates border × resolution (in single precision) to whole pixels; rows count
    # from the bottom there.
    f = np.float32
    px0, px1, py0, py1 = (int(f(a) * f(b)) for a, b in ((x0, w), (x1, w), (y0, h), (y1, h)))
    return ref[h - py1:h - py0, px0:px1].mean(-1)


@pytest.mark.parametrize("name", list(WINDOWS))
def test_brute_force_agrees_with_the_reference_on_a_window(bpy, name):
    scene = open_scene(bpy, name)
    ref, meta = reference(name)
    box, tol_rmse, tol_mean, seeds, settings = WINDOWS[name]
    window = border_window(scene, ref, meta, box)
    scene.manylights.method = "brute"
    for prop, value in settings.items():
        setattr(scene.manylights, prop, value)
    means, rmses = [], []
    for seed in seeds:
        scene.manylights.seed = seed
        ours = bs.render_passes(scene)["Combined"][..., :3].astype(np.float64).mean(-1)
        assert ours.shape == window.shape
        means.append(ours.mean() / window.mean())
        rmses.append(np.sqrt(np.mean((ours - window) ** 2)) / window.mean())
    mean, rmse = np.mean(means), np.median(rmses)
    print(name, "mean", round(mean, 4), "rel rmse", np.round(rmses, 4))
    assert abs(mean - 1) <= tol_mean and rmse <= tol_rmse


def test_textured_direct_light_agrees_with_its_reference(bpy):
    """Direct light only on the textured scene (references/textured_direct.exr, Cycles 1024
    spp), on the window of the bricks and their normal map, the leaves and their cut-outs, the
    photo's corner: brute force over 12 000 point lights. Measured: relative RMSE 0.25% (mean
    1.0001; the reference's own noise, 0.1% of the mean, not subtracted); before the bump
    shadowing term (normal_map.shadowing) 2.83%, on the mortar's edges, where the normal map
    turns by 56° within a texel. Asserted at 1% (the issue's bar is 3%), mean within 2%."""
    scene = open_scene(bpy, "textured")
    ref, meta = reference("textured_direct")
    window = border_window(scene, ref, meta, (0.3, 0.7, 0.45, 0.85))
    scene.manylights.use_auto_lights = False
    ours = bs.render_manylights(scene, lights=12000, bounces=0, method="brute")["Combined"]
    ours = ours[..., :3].astype(np.float64).mean(-1)
    mean = ours.mean() / window.mean()
    rmse = np.sqrt(np.mean((ours - window) ** 2)) / window.mean()
    print("textured direct", round(mean, 4), round(rmse, 4))
    assert abs(mean - 1) <= 0.02 and rmse <= 0.01
