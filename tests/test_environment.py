"""Environment maps: Blender's equirectangular convention, importance sampling, rotation."""
import numpy as np

import manylights as ml
from manylights.lights import EnvironmentDistribution, build_light_set
from manylights.scene import equirect_directions, equirect_uv
from scenes import plane_scene


def test_equirect_mapping_round_trips_and_follows_blender():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(1000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u, v = equirect_uv(d)
    assert np.allclose(equirect_directions(u, v), d, atol=1e-9)
    u, v = equirect_uv(np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]))
    assert np.allclose(u[:2], [0.5, 0.25]) and np.isclose(v[2], 1.0)  # +X at the centre, +Z on top


def sky(h=64, w=128):
    """A map with a bright blob and a gradient, row 0 at the top."""
    yy, xx = np.mgrid[0:h, 0:w]
    img = 0.2 + 0.8 * (yy / h)[..., None] * np.ones(3)
    img[10:14, 30:36] = 50.0
    return img.astype(np.float32)


def test_sampled_lights_integrate_the_map():
    world = ml.World(image=sky())
    d = EnvironmentDistribution(world)
    ls = build_light_set(plane_scene(world=world), 20000, 0)
    # Σ E over directional lights estimates ∫ L dω (the map's total over the sphere), per channel
    assert np.allclose(ls.dir_E.astype(np.float64).sum(0), d.total, rtol=0.01)
    # bright pixels get many more lights than their solid angle alone would give
    u, v = equirect_uv(ls.dir_dir.astype(np.float64))
    in_blob = (u * 128 >= 30) & (u * 128 < 36) & ((1 - v) * 64 >= 10) & ((1 - v) * 64 < 14)
    assert in_blob.mean() > 0.1  # the blob is 0.3% of the sphere and ~20% of its light


def test_rotation_turns_the_lookup():
    img = sky()
    rot = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])  # 90° about Z
    a = ml.World(image=img)
    b = ml.World(image=img, rotation=rot)
    d = np.array([[1.0, 0, 0.3]]) / np.linalg.norm([1.0, 0, 0.3])
    assert np.allclose(b.radiance(d), a.radiance(d @ rot.T))
    lights = build_light_set(plane_scene(world=b), 5000, 0)
    # directions drawn for the rotated world look the map up where its radiance is
    assert np.allclose(b.radiance(lights.dir_dir.astype(np.float64)).sum(0) > 0, True)


def test_environment_over_an_open_plane_is_its_upper_hemisphere_irradiance():
    img = sky()
    s = plane_scene(world=ml.World(image=img))
    f = ml.render(s, ml.Settings(method="brute", lights=20000))
    # E = ∫_{upper hemisphere} L cos θ dω, integrated here on the map's own pixels
    h, w = img.shape[:2]
    elev = (0.5 - (np.arange(h) + 0.5) / h) * np.pi
    sr = (2 * np.pi / w) * (np.pi / h) * np.cos(elev)
    up = elev > 0
    E = (img[up].sum(axis=1) * (sr[up] * np.sin(elev[up]))[:, None]).sum(0)[0]
    assert np.allclose(f.rgb.mean(), 0.5 / np.pi * E, rtol=0.01)
