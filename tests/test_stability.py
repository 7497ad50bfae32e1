"""Stability where the methods fail: the fast subset of bench/stability.py (which has the full
table). Every method on hard and degenerate scenes: no crash, no NaN, a clear message where it
refuses; frame-to-frame stability; the same image whatever the scene's units; and a method
whose own figures show it failed says so."""
import numpy as np
import pytest

import manylights as ml
from manylights.lighttree import LUMA

import hard_scenes as hs

METHODS = ("brute", "lightcuts", "mrcs", "auto")


def lum(frame):
    return frame.rgb.astype(np.float64) @ LUMA


def finite(frame):
    for a in (frame.rgb, frame.cut_size, frame.error):
        assert np.all(np.isfinite(a))
    assert not any("NaN" in w for w in frame.stats["warnings"]), frame.stats["warnings"]


@pytest.mark.parametrize("name", sorted(hs.DEGENERATE))
def test_degenerate_input_renders_or_refuses_clearly(name):
    scene = hs.DEGENERATE[name]()
    for method in METHODS:
        try:
            f = ml.render(scene, ml.Settings(method=method, lights=2000, bounces=1, threads=1))
        except ml.RenderError as exc:  # a refusal is a sentence, not a traceback
            assert str(exc) and "\n" not in str(exc)
            continue
        finite(f)
        assert np.all(f.rgb >= 0)


def test_a_sealed_light_lights_nothing_outside():
    """Its VPLs sit in the cube's inside corners too: their shadow rays are traced from the VPL
    (brute.visible_pairs), so none ends before the other wall (traced from the receiver and
    shortened at the VPL, the cube leaked 2.3e-5 of what the light gives the room from outside)."""
    for method in ("brute", "lightcuts", "mrcs"):
        settings = ml.Settings(method=method, lights=4000, bounces=2, threads=1)
        f = ml.render(hs.light_inside_closed_mesh(), settings)
        assert lum(f).max() == 0, method


def test_degenerate_inputs_give_the_right_image():
    kw = dict(lights=2000, bounces=1, threads=1)
    # no geometry: the camera sees the world, exactly
    w = hs.world_only()
    for method in METHODS:
        f = ml.render(w, ml.Settings(method=method, **kw))
        assert np.allclose(f.rgb, w.world.color, rtol=1e-6)
    f = ml.render(hs.empty_scene(), ml.Settings(method="auto", **kw))
    assert lum(f).max() == 0
    # 50 coincident lights are one light of 50 times the power
    one = hs.coincident_lights()
    one.points = [ml.PointLight(one.points[0].position, one.points[0].power * 50)]
    a = lum(ml.render(hs.coincident_lights(), ml.Settings(method="brute", lights=50)))
    b = lum(ml.render(one, ml.Settings(method="brute", lights=1)))
    assert np.allclose(a, b, rtol=1e-4, atol=1e-7)
    # zero-area triangles change nothing
    a = lum(ml.render(hs.room(48, 36), ml.Settings(method="lightcuts", **kw)))
    b = lum(ml.render(hs.zero_area_faces(), ml.Settings(method="lightcuts", **kw)))
    assert np.allclose(a, b, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("make", [hs.slats, hs.gloss, hs.room])
def test_lightcuts_certificate_holds_on_hard_scenes(make):
    """Lightcuts' Error AOV bounds the actual error against brute force over the same lights."""
    scene = make(40, 30)
    kw = dict(lights=6000, bounces=1 if make is hs.room else 0, clamp=0.0, threads=1)
    ref = lum(ml.render(scene, ml.Settings(method="brute", **kw)))
    lc = ml.render(scene, ml.Settings(method="lightcuts", **kw))
    finite(lc)
    y = lum(lc)
    lit = ref > 1e-8
    actual = np.abs(y - ref)[lit] / np.maximum(y[lit], 1e-30)
    # (1 − 1e-3) and 1e-6: float32 rounding of the sums the two renders add in different orders
    assert np.mean(lc.error[lit] >= actual * (1 - 1e-3) - 1e-6) >= 0.999


def test_a_still_scene_renders_the_same_frame_with_every_method():
    kw = dict(lights=3000, bounces=1, threads=1)
    for method in METHODS:
        a, b = (ml.render(hs.still(t, 40, 30), ml.Settings(method=method, **kw)) for t in (0, 5))
        assert np.array_equal(a.rgb, b.rgb), method


def test_a_moving_camera_keeps_the_lights():
    from manylights.materials import MaterialTable
    from manylights.render import make_lights
    from manylights.tracer import Tracer
    settings = ml.Settings(method="brute", lights=3000, bounces=2, indirect_fraction=0.8, clamp=0.0,
                           compensation=0)
    out = []
    for t in (0, 7):
        s = hs.moving_camera(t)
        tr = Tracer(s.vertices, s.size, 1)
        out.append(make_lights(s, settings, tr, MaterialTable(s.materials))[0])
        tr.close()
    a, b = out
    assert len(a) == len(b) and np.array_equal(a.ori_pos, b.ori_pos) and np.array_equal(a.ori_I, b.ori_I)


def test_flicker_of_pixels_a_moving_object_never_touches():
    """The room's cube slides along the floor, camera and light still. Flicker: the mean
    frame-to-frame relative change of pixels the cube never covers or shadows. Measured (48×36,
    10K lights, 2 bounces, 4 frames): brute force 0.2%, lightcuts 0.6%, MRCS 1.2% (reported, not
    asserted: its rows and clusters follow the image). Before light paths kept their own random
    numbers (a scene-wide key, draws by place among live paths): 1.2%, 1.4%, 1.5%."""
    frames = [hs.moving_object(t, 48, 36) for t in range(4)]
    still = hs.untouched_pixels(frames)
    assert still.mean() > 0.8
    flicker = {}
    for method in ("brute", "lightcuts", "mrcs"):
        settings = ml.Settings(method=method, lights=10000, bounces=2, threads=2)
        imgs = [lum(ml.render(s, settings)) for s in frames]
        flicker[method] = np.mean(hs.flicker(imgs, still))
    print("flicker", flicker)
    assert flicker["brute"] <= 0.01 and flicker["lightcuts"] <= 0.01


def test_a_light_moving_out_of_sight_changes_nothing_in_brute_force():
    """A second light moves inside the closed cube: no pixel's true value changes. Each source
    measures its own VPLs per path (vpl.build), so the room light's VPLs stay put and brute force
    renders the same image, bit for bit (with one pilot for all sources, the hidden light's
    light paths changed the room light's path count: 0.03% flicker). Lightcuts and MRCS change
    (their trees and clusters hold the hidden VPLs too); measured at 64×48, 20K lights, 2 bounces,
    4 frames: lightcuts 0.92%, MRCS 1.15% (bench/stability.py); here (32×24, 4K lights, 3 frames)
    0.93% and 0.73%, asserted below 2%: twice that, a bound on regressions, not a target."""
    frames = [hs.moving_light_boxed(t, 32, 24) for t in range(3)]
    kw = dict(lights=4000, bounces=2, threads=2)
    imgs = [ml.render(s, ml.Settings(method="brute", **kw)).rgb for s in frames]
    assert all(np.array_equal(imgs[0], im) for im in imgs[1:])
    for method in ("lightcuts", "mrcs"):
        imgs = [lum(ml.render(s, ml.Settings(method=method, **kw))) for s in frames]
        assert np.mean(hs.flicker(imgs, np.ones(imgs[0].shape, bool))) < 0.02, method


def test_the_same_image_whatever_the_units():
    """The room at 1 mm and at 10 km per unit of the 1 m room (the light's power scaled by the
    square): the image is the same up to float rounding in direct light; with GI the light
    paths draw other numbers (their source moved), so the two differ by VPL noise only."""
    kw = dict(lights=4000, bounces=0, threads=1)
    base = lum(ml.render(hs.room(40, 30), ml.Settings(method="lightcuts", **kw)))
    for scale in (1e-3, 1e4):
        y = lum(ml.render(hs.room(40, 30, scale=scale), ml.Settings(method="lightcuts", **kw)))
        assert np.allclose(y, base, rtol=2e-3, atol=1e-6 * base.max()), scale
    gi = dict(lights=20000, bounces=2, threads=2)
    base = lum(ml.render(hs.room(40, 30), ml.Settings(method="lightcuts", **gi)))
    for scale in (1e-3, 1e4):
        y = lum(ml.render(hs.room(40, 30, scale=scale), ml.Settings(method="lightcuts", **gi)))
        assert abs(y.mean() / base.mean() - 1) <= 0.02, scale
        assert np.sqrt(np.mean((y - base) ** 2)) / base.mean() <= 0.08, scale


def test_work_is_bounded_by_the_maximum_cut():
    """Where the cut runs to its maximum M, a shading point still costs at most 2 M shadow rays
    (a refinement adds one node and casts one ray for the new representative, and one more only
    where the parent was never traced), so lightcuts' time is bounded whatever the scene."""
    for M in (8, 64):
        f = ml.render(hs.high_rank(40, 30), ml.Settings(method="lightcuts", lights=400, max_cut=M, threads=1))
        print(M, f.stats["shadow_rays"], f.cut_size.sum())
        assert f.cut_size.max() <= M and np.mean(f.cut_size == M) > 0.25
        assert f.stats["shadow_rays"] <= 2 * f.cut_size.sum()


def test_a_method_that_fails_says_so():
    # lightcuts with its cut held to 8 nodes among 400 lights behind posts
    f = ml.render(hs.high_rank(40, 30), ml.Settings(method="lightcuts", lights=400, max_cut=8, threads=1))
    assert f.stats["cut_full_share"] > 0.25
    assert any("reached its maximum (8)" in w for w in f.stats["warnings"]), f.stats["warnings"]
    # MRCS with 10 columns for 400 lights each casting its own shadows
    f = ml.render(hs.high_rank(40, 30),
                  ml.Settings(method="mrcs", lights=400, rows=60, columns=10, threads=1))
    assert f.stats["predicted_error"] > 0.15
    assert any("MRCS's own error estimate" in w for w in f.stats["warnings"]), f.stats["warnings"]
    # and where they do not fail, no such warning
    f = ml.render(hs.room(40, 30), ml.Settings(method="mrcs", lights=3000, bounces=1, threads=1))
    assert not any("own error estimate" in w for w in f.stats["warnings"]), f.stats
