"""The BRDF model: energy of the Lambert and GGX lobes, Fresnel, layering, roughness mapping."""
import numpy as np
import pytest

import manylights as ml
from manylights.materials import (MaterialTable, fresnel_dielectric, eta_from_f0, ggx_alpha, glossy_term,
                                  material_term, single_scatter_albedo, tables, valid_specular_normal)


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
    r = np.linspace(0, 1, 11)
    e = single_scatter_albedo(np.full(11, 0.5), r)
    assert np.all(e <= 1) and np.all(np.diff(e) <= 1e-6) and e[0] > 0.98 and e[-1] < 0.9


def test_layering_tables_are_cycles_definitions():
    """The tables on Cycles' nodes: a mirror's s is the remapped Fresnel of its view angle, a
    mirror loses no energy, and s stays in [0, 1] and grows towards grazing views."""
    E, E_avg, S = tables()
    assert E.shape == (32, 32) and E_avg.shape == (32,) and S.shape == (16, 16, 16)
    assert np.allclose(E[:, 0], 1, atol=2e-3) and np.isclose(E_avg[0], 1, atol=2e-3)
    mu = np.clip(np.arange(16) / 15, 1e-4, 1)
    for k in (3, 8, 12):  # the IOR node k: F0 = (k/15)⁴
        f0 = (k / 15) ** 4
        s_mirror = np.clip((fresnel_dielectric(mu, eta_from_f0(f0)) - f0) / (1 - f0), 0, 1)
        assert np.allclose(S[k, :, 0], s_mirror, atol=2e-3)
    assert np.all((S >= 0) & (S <= 1)) and np.all(np.diff(S[:, 1:, :], axis=1) <= 1e-3)


def test_rough_dielectric_keeps_its_diffuse_at_grazing_views():
    """The layer below a rough specular coat is attenuated by what the rough lobe reflects, not
    by the smooth Fresnel of the view angle (which tends to 1 and left grazing floors dark)."""
    t = MaterialTable(ml.Materials.make([{"base_color": (0.8, 0.8, 0.8), "specular": 0.04,
                                          "roughness": 0.7}]))
    mu = np.array([1.0, 0.5, 0.1, 0.02])
    N = np.tile([0, 0, 1.0], (4, 1)).astype(np.float32)
    wo = np.stack([np.sqrt(1 - mu * mu), 0 * mu, mu], 1).astype(np.float32)
    kd = t.shading(np.zeros(4, np.int32), N, wo, N).kd[:, 0]
    assert np.all(kd > 0.8 * 0.8) and np.all(np.diff(kd) < 0), kd
    assert fresnel_dielectric(0.02, 1.5) > 0.8  # what the smooth coat would have reflected


def test_principled_furnace_neither_gains_nor_loses_much():
    """White base colour under uniform light, ∫ f cos dω over the hemisphere: measured 0.990–1.001
    (dielectric, IOR 1.5) and 0.987–1.005 (white metal) for roughness 0.3–1 and views down to
    μo = 0.05 (2M directions) — the layering's albedo estimate and the lobes' own energy agree to
    about 1%, as in Cycles. Asserted at [0.975, 1.015]: the uniform-direction quadrature's noise
    on the sharper lobes (roughness below 0.3 is left to the Cycles furnace render, whose
    sampling follows the lobe)."""
    for rough in (0.3, 0.5, 0.7, 1.0):
        for mu in (0.05, 0.3, 1.0):
            diel = hemisphere_integral({"base_color": (1, 1, 1), "specular": 0.04, "roughness": rough}, mu,
                                       n_dirs=1_000_000)
            metal = hemisphere_integral({"base_color": (1, 1, 1), "metallic": 1.0, "roughness": rough}, mu,
                                        n_dirs=1_000_000)
            assert np.all((diel <= 1.015) & (diel >= 0.975)), (rough, mu, diel)
            assert np.all((metal <= 1.015) & (metal >= 0.975)), (rough, mu, metal)


def test_specular_normal_keeps_the_mirror_direction_above_the_surface():
    rng = np.random.default_rng(0)
    n = 2000
    Ng = np.tile([0, 0, 1.0], (n, 1))
    wo = rng.normal(size=(n, 3))
    wo[:, 2] = np.abs(wo[:, 2])
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    N = Ng + rng.normal(size=(n, 3)) * 0.8
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    Nr = valid_specular_normal(Ng, wo, N).astype(np.float64)
    R = 2 * np.sum(Nr * wo, 1, keepdims=True) * Nr - wo
    thr = np.minimum(0.9 * wo[:, 2], 0.01)
    assert np.all(R[:, 2] >= thr - 1e-4) and np.allclose(np.linalg.norm(Nr, axis=1), 1, atol=1e-5)
    Rn = 2 * np.sum(N * wo, 1, keepdims=True) * N - wo
    ok = Rn[:, 2] >= thr
    assert np.allclose(Nr[ok], N[ok], atol=1e-6)  # untouched where the mirror direction was fine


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
    assert np.allclose(t.kd, 0) and np.allclose(t.metal_f0, [[0.9, 0.6, 0.3]])


def test_alpha_is_roughness_squared():
    assert np.allclose(ggx_alpha(np.array([0.5, 1.0])), [0.25, 1.0])


def _vndf_reflect(wo, alpha, u):
    """Directions (n, 3) reflected about GGX visible normals drawn for the view wo (3,) (Heitz
    2018, the sampling Cycles uses), in the frame whose z is the normal."""
    vh = np.array([alpha * wo[0], alpha * wo[1], wo[2]])
    vh /= np.linalg.norm(vh)
    t1 = np.array([-vh[1], vh[0], 0.0]) / max(np.hypot(vh[0], vh[1]), 1e-12)
    t2 = np.cross(vh, t1)
    r, phi = np.sqrt(u[:, 0]), 2 * np.pi * u[:, 1]
    a, b = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1 + vh[2])
    b = (1 - s) * np.sqrt(1 - a * a) + s * b
    nh = a[:, None] * t1 + b[:, None] * t2 + np.sqrt(np.maximum(0, 1 - a * a - b * b))[:, None] * vh
    ne = np.stack([alpha * nh[:, 0], alpha * nh[:, 1], np.maximum(nh[:, 2], 0)], 1)
    ne /= np.linalg.norm(ne, axis=1, keepdims=True)
    return 2 * (ne @ wo)[:, None] * ne - wo


PLASTIC = {"base_color": (0.1, 0.25, 0.6), "specular": 0.04, "roughness": 0.35}


ORANGE = {"base_color": (0.8, 0.5, 0.2), "specular": 0.08, "roughness": 0.6}
HALF_METAL = {"base_color": (0.9, 0.7, 0.4), "metallic": 0.5, "roughness": 0.3}


@pytest.mark.parametrize("row,mu", [(PLASTIC, 0.3), (PLASTIC, 0.9), (ORANGE, 0.5), (HALF_METAL, 0.6)])
def test_indirect_light_with_no_glossy_bounce_left_takes_the_diffuse_draws_share(row, mu):
    """With no glossy bounce left, Cycles draws one closure ∝ its sampling weight and a direction
    from its pdf, weighs it by every closure's term over their combined pdf, and ends the path if
    the draw was specular: indirect light along wi arrives with the diffuse draws' share of the
    combined pdf, P_d cos/π / (P_d cos/π + P_s p_s(wi)). Checked: the GGX pdf p_s written here
    against Cycles' sampler (visible normals, Heitz 2018, simulated): E[h / p_s] over its draws is
    ∫ h dω by uniform directions (h: radiance peaked about the mirror direction × cos; the two
    Monte Carlo estimates agree to ~0.5% at these counts, 3% allowed); then `indirect_share`
    equals that share at every direction (float32), lies in [0, 1], and is 1 where the rule is
    off. The weights P_d, P_s themselves are checked against Cycles (test_principled_cycles)."""
    from manylights.materials import ggx_d, indirect_share, smith_lambda
    table = MaterialTable(ml.Materials.make([row]))
    table.exhausted = True
    N = np.array([[0, 0, 1.0]], np.float32)
    wo = np.array([np.sqrt(1 - mu * mu), 0, mu])
    wo32 = wo[None].astype(np.float32)
    pm = table.shading(np.zeros(1, np.int32), N, wo32)
    alpha, ratio = float(pm.alpha[0]), float(pm.mis[0])
    assert ratio > 0

    def pdf_s(w):  # GGX reflection about visible normals: D(h) G1(wo) / (4 cos_o)
        h = w + wo
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        a2 = alpha * alpha
        return ggx_d(h[:, 2], a2) / (4 * mu * (1 + smith_lambda(np.float64(mu), a2)))

    mirror = np.array([-wo[0], 0, wo[2]])
    weight = lambda w: np.exp(8 * (w @ mirror - 1)) * np.maximum(w[:, 2], 0)  # noqa: E731
    rng = np.random.default_rng(0)
    n = 400_000
    ws = _vndf_reflect(wo, alpha, rng.random((n, 2)))
    up = ws[:, 2] > 0
    drawn = np.sum(weight(ws[up]) / pdf_s(ws[up])) / n
    z, phi = rng.random(n), 2 * np.pi * rng.random(n)
    wu = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], 1)
    assert drawn == pytest.approx(weight(wu).mean() * 2 * np.pi, rel=0.03)
    share = indirect_share(pm, N, wo32, wu[None].astype(np.float32))[0]
    want = (wu[:, 2] / np.pi) / (wu[:, 2] / np.pi + ratio * pdf_s(wu))
    assert np.allclose(share, want, rtol=1e-4, atol=1e-6)
    assert np.all((share >= 0) & (share <= 1)) and share.min() < 0.5
    table.exhausted = False
    off = table.shading(np.zeros(1, np.int32), N, wo32)
    assert np.all(indirect_share(off, N, wo32, wu[None].astype(np.float32)) == 1)


BRASS = {"base_color": (0.9, 0.7, 0.4), "metallic": 1.0, "roughness": 0.4}


@pytest.mark.parametrize("row", [PLASTIC, ORANGE, HALF_METAL, BRASS])
def test_the_cuts_row_form_of_the_lobe_is_the_lobe(row):
    """`glossy_rows` (the cut's inner loop: one gather of per-point constants, no lights axis)
    gives what `glossy_term` and `indirect_share` give, to float32 rounding, for random views,
    normals and directions (both hemispheres)."""
    from manylights.materials import glossy_rows, indirect_share
    rng = np.random.default_rng(1)
    table = MaterialTable(ml.Materials.make([row]))
    table.exhausted = True
    K, n = 64, 4000

    def unit(x):
        return (x / np.linalg.norm(x, axis=-1, keepdims=True)).astype(np.float32)
    N = unit(rng.normal(size=(K, 3)) * [0.3, 0.3, 1] + [0, 0, 1])
    wo = unit(rng.normal(size=(K, 3)) + 1.5 * N)
    pm = table.shading(np.zeros(K, np.int32), N, wo)
    idx = rng.integers(0, K, n)
    wi = unit(rng.normal(size=(n, 3)))
    share = rng.random(n) < 0.7
    rgb, got = glossy_rows(pm, idx, wo[idx], wi, N[idx], share)
    want = glossy_term(pm.take(idx), wo[idx], wi[:, None, :])[:, 0]
    want_share = np.where(share, indirect_share(pm.take(idx), N[idx], wo[idx], wi), 1)
    assert np.allclose(rgb, want, rtol=1e-4, atol=1e-6 * float(np.abs(want).max()))
    assert np.allclose(got, want_share, rtol=1e-4, atol=1e-6)
    assert np.array_equal(glossy_rows(pm, idx, wo[idx], wi), rgb)
