"""Conversion of Blender light sources into point lights: units, shapes, budget, determinism."""
import numpy as np
import pytest

import manylights as ml
from manylights.lights import build_light_set, allocate, spot_attenuation, NO_CONE, _ball_radius
from scenes import plane_scene

P = np.array([100.0, 50.0, 25.0])


def lights_of(n=4096, seed=0, **sources):
    return build_light_set(plane_scene(**sources), n, seed)


def test_point_light_total_intensity_is_power_over_4pi():
    ls = lights_of(points=[ml.PointLight(np.array([0, 0, 1.0]), P)])
    assert ls.count("omni") == 1  # a point without radius is one light, whatever the budget
    assert np.allclose(ls.omni_I.sum(0, dtype=np.float64), P / (4 * np.pi))


def test_soft_point_light_projects_as_a_uniform_disk():
    r = 0.3
    ls = lights_of(points=[ml.PointLight(np.array([0, 0, 1.0]), P, radius=r)])
    assert ls.count("omni") == 4096 and np.allclose(ls.omni_I.sum(0, dtype=np.float64), P / (4 * np.pi),
                                                    rtol=1e-5)
    rel = ls.omni_pos - [0, 0, 1.0]
    assert np.all(np.linalg.norm(rel, axis=1) <= r + 1e-6)
    for axis in np.eye(3):  # projected onto any plane: uniform over the disk of radius r
        proj = rel - np.outer(rel @ axis, axis)
        s = np.linalg.norm(proj, axis=1) / r
        for q in (0.25, 0.5, 0.75):
            assert abs(np.mean(s <= np.sqrt(q)) - q) < 0.02


def test_ball_radius_inverse_cdf_is_monotone_and_bounded():
    s = _ball_radius(np.linspace(0, 1, 101))
    assert s[0] == 0 and np.isclose(s[-1], 1) and np.all(np.diff(s) >= 0)


def test_hard_sphere_light_is_oriented_lights_on_its_surface():
    ls = lights_of(points=[ml.PointLight(np.array([0, 0, 1.0]), P, radius=0.2, soft_falloff=False)])
    rel = ls.ori_pos - [0, 0, 1.0]
    assert np.allclose(np.linalg.norm(rel, axis=1), 0.2, atol=1e-5)
    assert np.allclose(rel / 0.2, ls.ori_normal, atol=1e-4)
    # radiance P/(4π² r²) over area 4πr²: intensity sums to P/π (cos-weighted: P/4π per direction)
    assert np.allclose(ls.ori_I.sum(0, dtype=np.float64), P / np.pi, rtol=1e-5)


@pytest.mark.parametrize("shape", ["SQUARE", "RECTANGLE", "DISK", "ELLIPSE"])
def test_area_light_points_cover_the_shape(shape):
    u, v = np.array([2.0, 0, 0]), np.array([0, 1.0, 0])
    a = ml.AreaLight(np.array([0, 0, 2.0]), u, v, np.array([0, 0, -1.0]), P, shape)
    ls = lights_of(areas=[a])
    assert np.allclose(ls.ori_I.sum(0, dtype=np.float64), P / np.pi, rtol=1e-5)
    x, y = ls.ori_pos[:, 0] / 1.0, ls.ori_pos[:, 1] / 0.5
    if shape in ("DISK", "ELLIPSE"):
        assert np.all(x * x + y * y <= 1 + 1e-5)
        assert abs(np.mean(x * x + y * y <= 0.25) - 0.25) < 0.01  # uniform in area
    else:
        assert np.all(np.abs(x) <= 1) and np.all(np.abs(y) <= 1)
        assert abs(np.mean(np.abs(x) <= 0.5) - 0.5) < 0.01
    assert np.allclose(ls.ori_normal, [0, 0, -1])


def test_sun_directions_fill_its_disk():
    angle = np.radians(10)
    d = np.array([0, 0.6, 0.8])
    ls = lights_of(suns=[ml.SunLight(d, np.array([3.0, 2, 1]), angle)])
    assert np.allclose(ls.dir_E.sum(0, dtype=np.float64), [3, 2, 1], rtol=1e-5)
    cos = ls.dir_dir @ d
    assert np.all(cos >= np.cos(angle / 2) - 1e-6)
    assert abs(np.mean(cos >= np.cos(angle / 4)) - 0.25) < 0.02  # uniform in solid angle (small cone)


def test_world_directions_are_uniform_over_the_sphere():
    ls = lights_of(world=ml.World(np.array([0.5, 0.5, 0.5], np.float32)))
    assert np.allclose(ls.dir_E.sum(0, dtype=np.float64), 4 * np.pi * 0.5, rtol=1e-5)
    assert np.allclose(ls.dir_dir.mean(0), 0, atol=0.01)
    assert np.allclose(np.linalg.norm(ls.dir_dir, axis=1), 1, atol=1e-5)


def test_black_world_builds_nothing():
    assert len(lights_of()) == 0


def test_emissive_triangles_are_two_sided_oriented_lights():
    s = plane_scene()
    s.materials = ml.Materials.make([{"base_color": (0, 0, 0), "emission": (2.0, 1.0, 0.5)}])
    ls = build_light_set(s, 2000, 0)
    area = 100.0
    # each face: radiance L over `area` m², intensity along the normal L·area
    assert np.allclose(ls.ori_I.sum(0, dtype=np.float64), 2 * np.array([2.0, 1.0, 0.5]) * area, rtol=1e-4)
    assert np.isclose(np.sum(ls.ori_normal[:, 2] > 0), np.sum(ls.ori_normal[:, 2] < 0))


def test_budget_follows_power_and_point_lights_take_one():
    assert allocate([10, 30, 5], [True, True, False], 101) == [25, 75, 1]
    ls = lights_of(n=1000, points=[ml.PointLight(np.zeros(3), P)],
                   areas=[ml.AreaLight(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]),
                                       np.array([0, 0, -1.0]), P)])
    assert ls.count("omni") == 1 and ls.count("oriented") == 999


def test_spot_attenuation_matches_cycles_smoothstep():
    cos_half = np.cos(np.radians(30))
    smooth = 1 / ((1 - cos_half) * 0.5)
    c = np.array([1.0, cos_half - 1e-3, cos_half + (1 - cos_half) * 0.25])
    att = spot_attenuation(c, cos_half, smooth)
    assert att[0] == 1 and att[1] == 0 and np.isclose(att[2], 0.5)  # smoothstep(0.5) = 0.5
    assert spot_attenuation(np.array([-1.0]), NO_CONE, 0)[0] == 1


def test_same_seed_same_lights_other_seed_other_lights():
    a = ml.AreaLight(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, -1.0]), P)
    one, two, other = lights_of(seed=3, areas=[a]), lights_of(seed=3, areas=[a]), lights_of(seed=4, areas=[a])
    assert np.array_equal(one.ori_pos, two.ori_pos)
    assert not np.array_equal(one.ori_pos, other.ori_pos)
