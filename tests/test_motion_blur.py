"""Motion blur through Blender (addon/motion_export.py + core/motion.py) against Cycles."""
import math

import numpy as np
import pytest

import blender_scenes as bs
import cycles_reference  # noqa: F401  (bs.cycles_reference)

pytestmark = pytest.mark.blender


def _animate(ob, path, values, frames=(0, 2)):
    """Keyframes of `path` at `frames`, linear between them (the scene is rendered at frame 1)."""
    for f, v in zip(frames, values):
        setattr(ob, path, v)
        ob.keyframe_insert(path, frame=f)
    for fc in ob.animation_data.action.fcurves if hasattr(ob.animation_data.action, "fcurves") else ():
        for k in fc.keyframe_points:
            k.interpolation = "LINEAR"
    _linear(ob)


def _linear(ob):
    """Every keyframe of the object linear (Blender 5 keeps F-curves in layered actions)."""
    action = ob.animation_data.action
    curves = list(getattr(action, "fcurves", ()))
    for layer in getattr(action, "layers", ()):
        for strip in layer.strips:
            for bag in strip.channelbags:
                curves += list(bag.fcurves)
    for fc in curves:
        for k in fc.keyframe_points:
            k.interpolation = "LINEAR"


def _moving_stage(bpy, what):
    scene = bs.stage()
    bs.light("SUN", rotation_deg=(35, 10, 30), energy=3.0, angle=0.0)
    if what == "object":
        box = bpy.data.objects["Box"]
        _animate(box, "location", [(-1.4, 0.3, 0.4), (0.6, 0.3, 0.4)])
    elif what == "rotation":
        box = bpy.data.objects["Box"]
        box.scale = (2.0, 0.4, 1.0)
        _animate(box, "rotation_euler", [(0, 0, -math.radians(60)), (0, 0, math.radians(60))])
    else:
        _animate(scene.camera, "location", [(-0.5, -4.6, 3.1), (1.1, -4.6, 3.1)])
    scene.frame_set(1)
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = 1.0
    return scene


@pytest.mark.parametrize("what", ["object", "rotation", "camera"])
def test_motion_blur_agrees_with_cycles(bpy, what):
    """A box sliding 1 m over the shutter (12 pixels), the same box turning 60°, and the camera
    sliding: sun-lit, its shadow blurred too. 64 gather samples a pixel over an instant per pixel
    of travel (Cycles: every sample at its own time, 256 per render, two seeds), so the steps
    stay below the pixel; measured mean 1.000 and relative RMSE 0.63% (sliding, 13 instants),
    0.66% (turning), 0.67% (camera) — with 16 fixed instants 0.48%, 0.56%, 0.76%; asserted at
    the issue's 2% / 5%.
    Without motion blur the same render is 7.7%, 8.0% and 11.7% off: asserted at 5× the error
    with it, so the blur is what agrees."""
    scene = _moving_stage(bpy, what)
    pair = []
    for seed in (0, 1):
        bs.cycles_reference.configure(scene, 256, seed, 0)
        pair.append(bs.cycles_reference.render_to_array(scene))
    scene.render.engine = "MANYLIGHTS"
    scene.manylights.samples = 64
    out = bs.render_manylights(scene, lights=1)
    c = bs.compare(out["Combined"], *pair)
    print("motion", what, {k: round(float(v), 4) for k, v in c.items()})
    assert abs(c["mean_ratio"] - 1) <= 0.02, c
    assert c["rel_rmse"] <= 0.05, c
    scene.render.use_motion_blur = False
    still = bs.compare(bs.render_manylights(scene, lights=1)["Combined"], *pair)
    assert still["rel_rmse"] > 5 * c["rel_rmse"], (still, c)


def test_multidimensional_lightcuts_with_lens_and_shutter_agree_with_cycles(bpy):
    """The sliding box seen through a wide lens (f/0.4, focused before the stage), 2 000 lights
    of an area light and a sun, one bounce: the automatic method (multidimensional lightcuts,
    its 32 gather samples over pixel, lens and shutter) against Cycles at 2 × 512 samples.
    Measured mean 1.002, relative RMSE 1.7%; asserted at the issue's 2% / 5%."""
    scene = _moving_stage(bpy, "object")
    bs.light("AREA", location=(0.3, -0.5, 2.0), energy=120.0, size=0.8)
    cam = scene.camera.data
    cam.dof.use_dof, cam.dof.aperture_fstop, cam.dof.focus_distance = True, 0.4, 3.0
    pair = []
    for seed in (0, 1):
        bs.cycles_reference.configure(scene, 512, seed, 1)
        pair.append(bs.cycles_reference.render_to_array(scene))
    scene.render.engine = "MANYLIGHTS"
    s = scene.manylights
    s.method, s.use_auto_samples = "auto", True
    from manylights_addon.engine import Hooks
    out = bs.render_manylights(scene, lights=2000, bounces=1, method="auto")
    assert Hooks.last_frame.stats["method"] == "mdlc" and Hooks.last_frame.stats["settings"]["samples"] == 32
    c = bs.compare(out["Combined"], *pair)
    print("mdlc", {k: round(float(v), 4) for k, v in c.items()})
    assert abs(c["mean_ratio"] - 1) <= 0.02, c
    assert c["rel_rmse"] <= 0.05, c


def test_instants_follow_what_moves_on_the_frame(bpy):
    """The sliding box crosses about 12 of the stage's 64 pixels: one instant per pixel of travel
    (its corners travel a little more than its centre), reported in the stats; twice the
    resolution, twice the instants; a still scene with motion blur on has none."""
    from manylights_addon.engine import Hooks
    scene = _moving_stage(bpy, "object")
    scene.manylights.samples = 1
    counts = []
    for percent in (100, 200):
        scene.render.resolution_percentage = percent
        bs.render_manylights(scene, lights=1)
        counts.append(Hooks.last_frame.stats["motion_instants"])
    print("instants", counts)
    assert 12 <= counts[0] <= 20, counts
    assert abs(counts[1] - 2 * counts[0]) <= 2, counts
    scene.render.resolution_percentage = 100
    box = bpy.data.objects["Box"]
    box.animation_data_clear()
    box.location = (-0.4, 0.3, 0.4)
    bs.render_manylights(scene, lights=1)
    assert Hooks.last_frame.stats["motion_instants"] == 0


def test_nothing_moving_renders_as_without_motion_blur(bpy):
    """Motion blur on in a still scene changes nothing, to the bit, and warns of nothing."""
    from manylights_addon.engine import Hooks
    scene = bs.stage()
    bs.light("SUN", rotation_deg=(35, 10, 30), energy=3.0, angle=0.0)
    scene.manylights.samples = 4
    plain = bs.render_manylights(scene, lights=1)["Combined"]
    scene.render.use_motion_blur = True
    blurred = bs.render_manylights(scene, lights=1)["Combined"]
    assert np.array_equal(plain, blurred)
    assert not [w for w in Hooks.last_warnings if "motion" in w]


def test_what_is_not_blurred_is_named(bpy):
    """A moving light shines from where it is at the frame, and a deforming mesh is blurred only
    as its transform moves: each is said in a warning; the render still blurs the box."""
    from manylights_addon.engine import Hooks
    scene = _moving_stage(bpy, "object")
    sun = [o for o in bpy.data.objects if o.type == "LIGHT"][0]
    _animate(sun, "rotation_euler", [(0.5, 0, 0), (0.7, 0, 0)])
    box = bpy.data.objects["Box"]
    box.modifiers.new("Wave", "WAVE")
    scene.frame_set(1)
    bs.render_manylights(scene, lights=1)
    text = " | ".join(Hooks.last_warnings)
    assert f"light '{sun.name}': its motion is not blurred" in text, text
    assert "object 'Box': deformation motion blur is not modelled" in text, text
    assert Hooks.last_error is None
