"""Blender's camera model: field of view, sensor fit, shift, orthographic extent, pixel centres."""
import numpy as np
import pytest

import manylights as ml
from manylights.camera import eye_rays


def cam(**kw):
    return ml.Camera(matrix=np.eye(4), **kw)


def angle_x(d):
    return np.arctan2(d[:, 0], -d[:, 2])


def test_centre_ray_looks_down_minus_z():
    o, d, far = eye_rays(cam(), 2, 2, np.array([0.5]), np.array([0.5]))  # the frame's centre point
    assert np.allclose(d[0], [0, 0, -1], atol=1e-6)


@pytest.mark.parametrize("w,h", [(64, 48), (48, 64)])
def test_auto_fit_puts_sensor_width_on_the_larger_side(w, h):
    c = cam(lens=50, sensor_width=36)
    half = np.arctan(18 / 50)
    # pixel edges at x = 0 and x = w (sample "pixel" -0.5 and w-0.5 centres are at the edges)
    if w >= h:
        o, d, _ = eye_rays(c, w, h, np.array([-0.5, w - 0.5]), np.array([h / 2 - 0.5] * 2))
        assert np.allclose(angle_x(d), [-half, half], atol=1e-6)
    else:
        o, d, _ = eye_rays(c, w, h, np.array([w / 2 - 0.5] * 2), np.array([-0.5, h - 0.5]))
        ang = np.arctan2(d[:, 1], -d[:, 2])
        assert np.allclose(ang, [half, -half], atol=1e-6)


def test_vertical_fit_uses_sensor_height():
    c = cam(lens=50, sensor_height=24, sensor_fit="VERTICAL")
    o, d, _ = eye_rays(c, 64, 48, np.array([31.5, 31.5]), np.array([-0.5, 47.5]))
    ang = np.arctan2(d[:, 1], -d[:, 2])
    assert np.allclose(ang, [np.arctan(12 / 50), -np.arctan(12 / 50)], atol=1e-6)


def test_shift_is_a_fraction_of_the_larger_side():
    c = cam(lens=50, sensor_width=36, shift_x=0.25)
    o, d, _ = eye_rays(c, 64, 32, np.array([31.5]), np.array([15.5]))
    # at unit depth the plane is 36/50 wide; a shift of 0.25 moves it by a quarter of that
    assert np.isclose(d[0, 0] / -d[0, 2], 0.25 * 36 / 50, atol=1e-6)


def test_ortho_extent_and_clipping():
    c = cam(type="ORTHO", ortho_scale=4.0, clip_start=0.5, clip_end=10)
    o, d, far = eye_rays(c, 40, 20, np.array([-0.5, 39.5]), np.array([9.5, 9.5]))
    assert np.allclose(o[:, 0], [-2, 2], atol=1e-6)
    assert np.allclose(o[:, 2], -0.5) and np.allclose(far, 9.5)
    assert np.allclose(d, [[0, 0, -1]] * 2)


def test_perspective_near_clip_is_planar():
    c = cam(lens=50, sensor_width=36, clip_start=1.0)
    o, d, far = eye_rays(c, 64, 64, np.array([-0.5]), np.array([31.5]))
    assert np.isclose(o[0, 2], -1.0, atol=1e-6)  # on the plane z = -clip_start


def test_rows_run_top_down():
    o, d, _ = eye_rays(cam(), 8, 8, np.array([3.5, 3.5]), np.array([0, 7]))
    assert d[0, 1] > 0 > d[1, 1]


def test_thin_lens_rays_start_on_the_lens_and_meet_at_the_focus_plane():
    """Every ray of a pixel, whatever its lens point, passes through the pinhole ray's point at
    the focus depth (the view axis is -Z here); the lens disk has the aperture's radius."""
    c = cam(lens=50, aperture_radius=0.02, focus_distance=3.0, clip_start=0.0)
    rng = np.random.default_rng(1)
    k = 500
    xs, ys = np.full(k, 7.0), np.full(k, 3.0)
    lens = ml.sampling.square_to_disk(rng.random((k, 2)))
    o, d, _ = eye_rays(c, 16, 12, xs, ys, lens=lens)
    o0, d0, _ = eye_rays(c, 16, 12, xs[:1], ys[:1])
    focus = o0[0] + d0[0] * (3.0 / -d0[0, 2])
    t = (3.0 + o[:, 2]) / -d[:, 2]
    assert np.allclose(o + d * t[:, None], focus, atol=1e-5)
    r = np.linalg.norm(o[:, :2], axis=1)
    assert r.max() <= 0.02 + 1e-6 and r.max() > 0.018
    # without an aperture the lens points are ignored: the pinhole rays
    o2, d2, _ = eye_rays(cam(lens=50, clip_start=0.0), 16, 12, xs, ys, lens=lens)
    assert np.allclose(d2, d0[0], atol=1e-6) and np.allclose(o2, 0, atol=1e-6)


def test_jitter_moves_the_sample_within_its_pixel():
    c = cam(lens=50)
    corner = eye_rays(c, 16, 12, np.array([0.0]), np.array([0.0]), jitter=np.array([[0.0, 0.0]]))[1]
    centre_of_next = eye_rays(c, 16, 12, np.array([-0.5]), np.array([-0.5]))[1]
    assert np.allclose(corner, centre_of_next, atol=1e-6)


@pytest.mark.parametrize("kind", ["PERSP", "ORTHO"])
def test_projection_inverts_the_eye_rays(kind):
    """Points along each pixel's pinhole ray land on that pixel's centre (shift and a vertical fit
    included); a point behind a perspective camera has no pixel."""
    from manylights.camera import project
    m = np.eye(4)
    m[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # looking along +Y
    m[:3, 3] = [0.5, -3, 1]
    cam = ml.Camera(matrix=m, type=kind, lens=35, sensor_fit="VERTICAL", shift_x=0.1, shift_y=-0.05,
                    ortho_scale=4.0)
    xs, ys = np.array([0.0, 10, 47, 23]), np.array([0.0, 31, 5, 12])
    o, d, _ = eye_rays(cam, 48, 32, xs, ys)
    for depth in (1.0, 7.5):
        p = project(cam, 48, 32, o.astype(np.float64) + depth * d)
        assert np.allclose(p, np.stack([xs + 0.5, ys + 0.5], 1), atol=1e-3)
    if kind == "PERSP":
        assert np.all(np.isnan(project(cam, 48, 32, np.array([[0.5, -5.0, 1.0]]))[:, 0]))
