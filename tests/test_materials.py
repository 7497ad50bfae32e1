"""The BRDF model: energy of the Lambert and Phong lobes, roughness mapping."""
import numpy as np
import pytest

import manylights as ml
from manylights.materials import MaterialTable, material_term, phong_exponent, reflect


def hemisphere_integral(mat_row, wo, n_dirs=400_000, seed=0):
    """∫ f·cos dω over the hemisphere, by Monte Carlo with uniform directions."""
    rng = np.random.default_rng(seed)
    z = rng.random(n_dirs)
    phi = 2 * np.pi * rng.random(n_dirs)
    s = np.sqrt(1 - z * z)
    wi = np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1).astype(np.float32)
    table = MaterialTable(ml.Materials.make([mat_row]))
    pm = table.shading(np.zeros(1, np.int32))
    N = np.array([[0, 0, 1.0]], np.float32)
    wo = np.asarray(wo, np.float32)[None]
    R = reflect(wo, N)
    val = material_term(pm, N, R, wi[None])  # (1, n, 3)
    return val[0].mean(0) * 2 * np.pi


def test_lambert_reflects_its_albedo():
    got = hemisphere_integral({"base_color": (0.5, 0.25, 1.0), "specular": 0.0}, [0, 0, 1])
    assert np.allclose(got, [0.5, 0.25, 1.0], rtol=0.01)


@pytest.mark.parametrize("roughness", [0.3, 0.5, 0.8])
def test_glossy_lobe_never_creates_energy(roughness):
    row = {"base_color": (0, 0, 0), "metallic": 0.0, "specular": 1.0, "roughness": roughness}
    got = hemisphere_integral(row, [0, 0, 1])
    # the normalised Phong lobe times cos integrates to at most 1 (exactly 1 only if cos = 1)
    assert np.all(got <= 1.0 + 0.01) and np.all(got > 0.5)


def test_metal_reflects_its_base_colour_and_no_diffuse():
    t = MaterialTable(ml.Materials.make([{"base_color": (0.9, 0.6, 0.3), "metallic": 1.0, "specular": 0.04}]))
    assert np.allclose(t.kd, 0) and np.allclose(t.ks, [[0.9, 0.6, 0.3]])


def test_exponent_falls_with_roughness():
    e = phong_exponent(np.linspace(0.05, 1, 20))
    assert np.all(np.diff(e) <= 0) and e[-1] == 0
