"""The BRDF model: energy of the Lambert and GGX lobes, Fresnel, roughness mapping."""
import numpy as np
import pytest

import manylights as ml
from manylights.materials import (MaterialTable, fresnel_dielectric, eta_from_f0, ggx_alpha, material_term,
                                  single_scatter_albedo)


def hemisphere_integral(mat_row, mu_o, n_dirs=600_000, seed=0):
    """∫ f·cos dω over the hemisphere for a view at cos θo = mu_o, by Monte Carlo."""
    rng = np.random.default_rng(seed)
    z = rng.random(n_dirs)
    phi = 2 * np.pi * rng.random(n_dirs)
    s = np.sqrt(1 - z * z)
    wi = np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1).astype(np.float32)
    table = MaterialTable(ml.Materials.make([mat_row]))
    N = np.array([[0, 0, 1.0]], np.float32)
    wo = np.array([[np.sqrt(1 - mu_o ** 2), 0, mu_o]], np.float32)
    pm = table.shading(np.zeros(1, np.int32), N, wo)
    val = material_term(pm, N, wo, wi[None])  # (1, n, 3)
    return val[0].astype(np.float64).mean(0) * 2 * np.pi


def test_lambert_reflects_its_albedo():
    got = hemisphere_integral({"base_color": (0.5, 0.25, 1.0), "specular": 0.0}, 0.7)
    assert np.allclose(got, [0.5, 0.25, 1.0], rtol=0.01)


@pytest.mark.parametrize("roughness", [0.3, 0.5, 0.8, 1.0])
@pytest.mark.parametrize("mu", [0.2, 0.6, 1.0])
def test_white_metal_reflects_about_everything(roughness, mu):
    # F = 1 everywhere: single scattering loses energy, the multiscatter compensation restores it.
    row = {"base_color": (1, 1, 1), "metallic": 1.0, "roughness": roughness}
    got = hemisphere_integral(row, mu)
    assert np.all(got <= 1.03) and np.all(got >= 0.95), got


def test_single_scatter_albedo_falls_with_roughness_and_never_exceeds_one():
    a = np.linspace(0, 1, 11)
    e = single_scatter_albedo(np.full(11, 0.5), a)
    assert np.all(e <= 1) and np.all(np.diff(e) <= 1e-6) and e[0] > 0.98 and e[-1] < 0.9


def test_dielectric_fresnel():
    eta = eta_from_f0(np.float32(0.04))
    assert np.isclose(eta, 1.5, atol=1e-4)
    assert np.isclose(fresnel_dielectric(np.float32(1.0), eta), 0.04, atol=1e-4)
    assert np.isclose(fresnel_dielectric(np.float32(1e-6), eta), 1.0, atol=1e-2)


def test_plastic_conserves_energy():
    row = {"base_color": (1, 1, 1), "metallic": 0.0, "specular": 0.04, "roughness": 0.4}
    for mu in (0.2, 0.7, 1.0):
        assert np.all(hemisphere_integral(row, mu) <= 1.02)


def test_metal_has_no_diffuse():
    t = MaterialTable(ml.Materials.make([{"base_color": (0.9, 0.6, 0.3), "metallic": 1.0, "specular": 0.04}]))
    assert np.allclose(t.kd, 0) and np.allclose(t.ks, [[0.9, 0.6, 0.3]])


def test_alpha_is_roughness_squared():
    assert np.allclose(ggx_alpha(np.array([0.5, 1.0])), [0.25, 1.0])
