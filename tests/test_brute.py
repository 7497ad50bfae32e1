"""Brute force against closed-form answers, and the render loop's contracts."""
import time

import numpy as np
import pytest

import manylights as ml
from manylights.scene import clean_geometry
from scenes import cornell_scene, pixel_positions, plane_scene, quad

RHO = 0.5


def render(scene, progress=None, cancelled=None, **kw):
    kw.setdefault("lights", 4096)
    kw.setdefault("method", "brute")
    return ml.render(scene, ml.Settings(**kw), progress=progress, cancelled=cancelled)


def test_point_light_over_a_plane_is_exact():
    P, h = 200.0, 1.5
    s = plane_scene(points=[ml.PointLight(np.array([0.2, -0.1, h]), np.array([P] * 3))])
    f = render(s)
    x, y = pixel_positions(s)
    d2 = (x - 0.2) ** 2 + (y + 0.1) ** 2 + h * h
    want = RHO / np.pi * P / (4 * np.pi) * h / d2**1.5  # ρ/π · I · cosθ / d²
    assert np.allclose(f.rgb[..., 0], want, rtol=1e-4)
    assert np.all(f.cut_size == 1) and np.all(f.error == 0)


def test_disk_light_above_a_plane_matches_the_closed_form():
    P, h, a = 100.0, 1.0, 0.4
    disk = ml.AreaLight(np.array([0, 0, h]), np.array([2 * a, 0, 0]), np.array([0, 2 * a, 0]),
                        np.array([0, 0, -1.0]), np.array([P] * 3), "DISK")
    s = plane_scene(width=5, height=5, ortho_scale=0.01, areas=[disk])
    f = render(s, lights=20000)
    Le = P / (np.pi * np.pi * a * a)  # one-sided Lambertian: P / (π · area)
    E = np.pi * Le * a * a / (h * h + a * a)  # on the axis of a disk of radius a
    # 20K stratified points resolve the disk's integral far below 0.5%
    assert np.allclose(f.rgb[2, 2], RHO / np.pi * E, rtol=0.005)


def test_sun_gives_its_strength_as_irradiance():
    d = np.array([0.0, 0.6, 0.8])
    s = plane_scene(suns=[ml.SunLight(d, np.array([3.0, 2.0, 1.0]), 0.0)])
    f = render(s)
    assert np.allclose(f.rgb, RHO / np.pi * np.array([3.0, 2.0, 1.0]) * 0.8, rtol=1e-5)


def test_uniform_world_over_an_open_plane():
    L = 0.7
    s = plane_scene(world=ml.World(np.array([L] * 3, np.float32)))
    f = render(s, lights=4000)
    # E = π L from the upper hemisphere; 2000 stratified directions above it: within 1%
    assert np.allclose(f.rgb, RHO * L, rtol=0.01)


def test_emissive_square_above_a_plane():
    s = plane_scene(width=4, height=4, ortho_scale=0.01, cam_height=0.5)  # the camera under the emitter
    a, h, Le = 0.25, 1.0, 5.0
    s.vertices = np.concatenate([s.vertices, np.array([[[-a, -a, h], [a, -a, h], [a, a, h]],
                                                       [[-a, -a, h], [a, a, h], [-a, a, h]]], np.float32)])
    s.normals = np.zeros((4, 3, 3), np.float32) + [0, 0, 1]
    s.material = np.array([0, 0, 1, 1], np.int32)
    s.materials = ml.Materials.make([{"base_color": (RHO,) * 3},
                                     {"base_color": (0, 0, 0), "emission": (Le,) * 3}])
    f = render(s, lights=20000)
    # Under the centre of a parallel square of half-side a at height h: four corner view factors,
    # F = X/√(1+X²)·atan(X/√(1+X²))/π each with X = a/h, and E = π·Le·4F.
    X = a / h
    E = 4 * Le * X / np.sqrt(1 + X * X) * np.arctan(X / np.sqrt(1 + X * X))
    assert np.allclose(f.rgb[1:3, 1:3, 0], RHO / np.pi * E, rtol=0.01)


def test_same_image_whatever_tile_size_or_threads():
    s = cornell_scene(40, 30)
    a = render(s, lights=500, tile_size=64, threads=2)
    b = render(s, lights=500, tile_size=7, threads=1)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.cut_size, b.cut_size)


def test_border_renders_that_region_of_the_full_frame():
    s = cornell_scene(40, 30)
    full = render(s, lights=300)
    s.border = (10, 5, 33, 21)
    part = render(s, lights=300)
    assert part.rgb.shape == (16, 23, 3) and part.offset == (10, 5)
    assert np.array_equal(part.rgb, full.rgb[5:21, 10:33])


def test_progress_reaches_one_and_cancel_stops_quickly():
    s = cornell_scene(96, 96)
    seen = []
    render(s, lights=50, tile_size=32, progress=lambda f, tile, frame: seen.append(f))
    assert seen == sorted(seen) and seen[-1] == 1.0 and len(seen) == 9
    started = {}

    def cancelled():
        started.setdefault("t", time.perf_counter())
        return len(started) > 0 and time.perf_counter() - started["t"] > 0.2
    t0 = time.perf_counter()
    with pytest.raises(ml.Cancelled):
        render(s, lights=200000, cancelled=cancelled)
    assert time.perf_counter() - t0 < 1.5  # the full render would take minutes


def test_no_camera_is_a_clear_error():
    s = cornell_scene()
    s.camera = None
    with pytest.raises(ml.RenderError, match="no camera"):
        render(s)


def test_no_lights_and_black_world_is_black():
    s = cornell_scene()
    s.areas = []
    f = render(s)
    assert np.all(f.rgb == 0) and f.stats["lights"] == 0 and np.all(np.isfinite(f.rgb))


def test_empty_scene_renders_the_world():
    s = plane_scene(world=ml.World(np.array([0.2, 0.3, 0.4], np.float32)))
    s.vertices, s.normals, s.material = np.zeros((0, 3, 3)), np.zeros((0, 3, 3)), np.zeros(0, np.int32)
    f = render(s)
    assert np.allclose(f.rgb, [0.2, 0.3, 0.4])


def test_bad_triangles_are_dropped_and_nothing_is_nan():
    v = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]],  # fine
                  [[0, 0, 0], [1, 0, 0], [2, 0, 0]],  # collinear
                  [[1, 1, 1], [1, 1, 1], [1, 1, 1]],  # a point
                  [[np.nan, 0, 0], [1, 0, 0], [0, 1, 0]],  # NaN corner
                  [[1e30, 0, 0], [np.inf, 0, 0], [0, 1, 0]]], np.float64)
    n = np.zeros((5, 3, 3))  # zero shading normals: replaced by the face normal
    kv, kn, km, dropped = clean_geometry(v, n, np.zeros(5))
    assert len(kv) == 1 and dropped == 4 and np.all(np.isfinite(kn)) and np.allclose(kn[0], [0, 0, 1])


def test_settings_are_validated():
    s = cornell_scene()
    for bad in ({"method": "nope"}, {"lights": 0}, {"threshold": 0}, {"max_cut": 0}, {"bounces": -1}):
        with pytest.raises(ml.RenderError):
            render(s, **bad)


def test_gather_samples_average_over_the_pixel():
    """An emitting half-plane whose edge runs through the middle of a column of pixels: one
    sample per pixel (the centre) sees it or not; 64 jittered samples see half of it (the box
    filter's coverage), within the stratified samples' error; the image stays the same
    whatever the tile size."""
    h = 5.0
    v = np.array(quad((-h, -h, 0), (0.0, -h, 0), (0.0, h, 0), (-h, h, 0))
                 + quad((0.0, -h, 0), (h, -h, 0), (h, h, 0), (0.0, h, 0)), float)
    mats = ml.Materials.make([{"base_color": (0.0,) * 3, "emission": (1.0, 1.0, 1.0)},
                              {"base_color": (0.0,) * 3}])
    cam = np.eye(4)
    cam[0, 3] = 1.0 / 16  # 16 px over 2 m: pixel 7 is cut in half by the edge at x = 0
    cam[2, 3] = 3.0
    camera = ml.Camera(matrix=cam, type="ORTHO", ortho_scale=2.0, clip_start=0.01, clip_end=100)
    s = ml.Scene(v, None, np.array([0, 0, 1, 1]), mats, camera, 16, 4)
    one = ml.render(s, ml.Settings(method="brute", lights=1)).rgb[..., 0]
    many = ml.render(s, ml.Settings(method="brute", lights=1, samples=64)).rgb[..., 0]
    assert np.all(np.isin(one, [0.0, 1.0]))
    assert np.allclose(many[:, :7], 1) and np.allclose(many[:, 8:], 0)
    assert np.all(np.abs(many[:, 7] - 0.5) < 0.05), many[:, 7]
    again = ml.render(s, ml.Settings(method="brute", lights=1, samples=64, tile_size=3)).rgb[..., 0]
    assert np.array_equal(many, again)
