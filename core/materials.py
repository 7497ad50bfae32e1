"""The BRDF model: Lambert diffuse plus one GGX microfacet lobe (Cycles' Principled BSDF, simplified).

    f(wi, wo) = kd / π  +  F(wo·h) · D(h) · G2(wi, wo) / (4 (N·wi)(N·wo)),     h = (wi + wo)/|wi + wo|

with kd = base_color · (1 − metallic) · (1 − F_dielectric(N·wo)): diffuse sits under the dielectric
coat and gets what the coat does not reflect towards the viewer. D is GGX with α = roughness² (Cycles' mapping),
G2 Smith's height-correlated masking-shadowing. F mixes, by metallic, the exact dielectric Fresnel
of the IOR that gives the dielectric F0 (Cycles' Principled uses the real Fresnel equations) and
Schlick's curve from the base colour for metal. Cycles' default "Multiscatter GGX" keeps the
energy single scattering loses; that is approximated by Turquin's compensation: the lobe times
1 + F0 (1 − E)/E, with E(N·wo, α) the single-scattering albedo, tabulated once by quadrature.
Not modelled: the coat's exact (roughness-dependent) albedo, and anisotropy.
The material term returned here already includes the receiver's cosine:

    M(wi) = f · (N·wi) = kd/π · (N·wi) + F · D · G2 · C / (4 (N·wo)),   C the compensation.

An upper bound over a box of light positions exists (lightcuts needs one): reflection about h is a
rotation by π, so the angle between wi and the mirror direction r is at most twice the angle
between h and N; D falls with that angle, so D(θ_h ≥ ∠(wi, r)/2) bounds it, with G2 ≤ 1, F ≤ 1,
and N·wo and C fixed per shading point.
"""
from __future__ import annotations

import numpy as np

MIN_ALPHA = 1e-3  # below this the lobe is a mirror that point lights cannot sample


def ggx_alpha(roughness: np.ndarray) -> np.ndarray:
    return np.maximum(np.asarray(roughness, np.float32) ** 2, MIN_ALPHA).astype(np.float32)


def fresnel_dielectric(cos, eta):
    """Unpolarised Fresnel reflectance of a dielectric of relative IOR eta ≥ 1, from outside."""
    c = np.abs(cos)
    g2 = eta * eta - 1 + c * c
    g = np.sqrt(np.maximum(g2, 0))
    a = (g - c) / np.maximum(g + c, 1e-12)
    b = (c * (g + c) - 1) / np.maximum(c * (g - c) + 1, 1e-12)
    return np.where(g2 > 0, 0.5 * a * a * (1 + b * b), 1.0)


def eta_from_f0(f0):
    r = np.sqrt(np.clip(f0, 0, 0.999))
    return (1 + r) / (1 - r)


_ALBEDO = None


def _albedo_table():
    """E(μo, α): directional albedo of the single-scattering GGX lobe with F = 1, on a 32×32 grid
    (μo in [0.02, 1], α in [0, 1]), by midpoint quadrature over the hemisphere of wi."""
    global _ALBEDO
    if _ALBEDO is None:
        mus = np.linspace(0.02, 1, 32)
        alphas = np.linspace(0, 1, 32)
        n = 192
        ct = (np.arange(n) + 0.5) / n  # cos θi, uniform in solid angle
        ph = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
        CT, PH = np.meshgrid(ct, ph, indexing="ij")
        st = np.sqrt(1 - CT * CT)
        wi = np.stack([st * np.cos(PH), st * np.sin(PH), CT], -1).reshape(-1, 3)
        table = np.ones((32, 32))
        for i, mu in enumerate(mus):  # 32 × 32 small quadratures, once per process
            wo = np.array([np.sqrt(1 - mu * mu), 0, mu])
            h = wi + wo
            h /= np.linalg.norm(h, axis=1, keepdims=True)
            for j, al in enumerate(alphas):
                a2 = max(al * al, 0.0025)  # α below 0.05 loses no energy worth modelling
                g2 = 1 / (1 + smith_lambda(wi[:, 2], a2) + smith_lambda(mu, a2))
                val = ggx_d(h[:, 2], a2) * g2 / (4 * mu)  # f·cos_i with F = 1
                table[i, j] = min(val.mean() * 2 * np.pi, 1.0)
        _ALBEDO = (mus, alphas, table)
    return _ALBEDO


def single_scatter_albedo(mu, alpha):
    mus, alphas, table = _albedo_table()
    x = np.interp(np.clip(mu, mus[0], 1), mus, np.arange(32))
    y = np.interp(np.clip(alpha, 0, 1), alphas, np.arange(32))
    x0, y0 = np.minimum(x.astype(int), 30), np.minimum(y.astype(int), 30)
    fx, fy = x - x0, y - y0
    t = table
    return ((1 - fx) * (1 - fy) * t[x0, y0] + fx * (1 - fy) * t[x0 + 1, y0]
            + (1 - fx) * fy * t[x0, y0 + 1] + fx * fy * t[x0 + 1, y0 + 1])


class MaterialTable:
    """Per-material BRDF coefficients, gathered per shading point by index."""

    def __init__(self, materials):
        base = np.asarray(materials.base_color, np.float32)
        metal = np.asarray(materials.metallic, np.float32)[:, None]
        spec = np.asarray(materials.specular, np.float32)[:, None]
        f0 = spec * (1 - metal) + base * metal
        self.kd = base * (1 - metal) * (1 - spec)  # (M, 3), at normal incidence
        self.base, self.metal = base, metal
        self.ks = f0.astype(np.float32)  # (M, 3) reflectance at normal incidence
        self.metal_f0 = (base * metal).astype(np.float32)  # (M, 3) Schlick part
        self.dielectric = (1 - metal[:, 0]).astype(np.float32)  # (M,) weight of the dielectric part
        self.eta = eta_from_f0(spec[:, 0]).astype(np.float32)  # (M,)
        self.alpha = ggx_alpha(materials.roughness)  # (M,)
        self.glossy = np.any(self.ks > 0, axis=1)  # (M,)
        self.emission = np.asarray(materials.emission, np.float32)

    def shading(self, mat_idx: np.ndarray, N: np.ndarray, wo: np.ndarray) -> "PointMaterial":
        """Coefficients at K shading points with shading normals N and view directions wo."""
        m = mat_idx
        pm = PointMaterial(self.kd[m], self.ks[m], self.metal_f0[m], self.dielectric[m], self.eta[m],
                           self.alpha[m], self.glossy[m], np.ones(len(m), np.float32))
        if pm.any_glossy:
            mu = np.sum(N * wo, axis=1)
            E = single_scatter_albedo(mu, pm.alpha)
            f_avg = np.mean(pm.ks, axis=1)
            pm.compensation = (1 + f_avg * (1 - E) / np.maximum(E, 1e-3)).astype(np.float32)
            # Diffuse sits under the dielectric coat: it gets what the coat does not reflect.
            coat = pm.dielectric * fresnel_dielectric(np.clip(mu, 0, 1), pm.eta)
            pm.kd = (self.base[m] * (1 - self.metal[m]) * (1 - coat)[:, None]).astype(np.float32)
        return pm


class PointMaterial:
    """BRDF coefficients of K shading points."""

    FIELDS = ("kd", "ks", "metal_f0", "dielectric", "eta", "alpha", "glossy", "compensation")

    def __init__(self, kd, ks, metal_f0, dielectric, eta, alpha, glossy, compensation):
        self.kd, self.ks, self.metal_f0, self.dielectric, self.eta = kd, ks, metal_f0, dielectric, eta
        self.alpha, self.glossy, self.compensation = alpha, glossy, compensation
        self.any_glossy = bool(np.any(glossy))

    def take(self, idx):
        return PointMaterial(*(getattr(self, f)[idx] for f in self.FIELDS))


def reflect(wo: np.ndarray, n: np.ndarray) -> np.ndarray:
    return 2 * np.sum(wo * n, axis=-1, keepdims=True) * n - wo


def ggx_d(cos_h, a2):
    t = cos_h * cos_h * (a2 - 1) + 1
    return a2 / (np.float32(np.pi) * t * t)


def smith_lambda(cos_t, a2):
    c2 = np.maximum(cos_t * cos_t, 1e-12)
    return 0.5 * (np.sqrt(1 + a2 * (1 - c2) / c2) - 1)


def cosine(N: np.ndarray, wi: np.ndarray) -> np.ndarray:
    """max(0, N·wi) (K, L) for shading normals N (K, 3) and directions wi (K, L, 3)."""
    c = np.einsum("kd,kld->kl", N, wi)
    return np.maximum(c, 0.0, out=c)


def glossy_term(pm: PointMaterial, N: np.ndarray, wo: np.ndarray, wi: np.ndarray, cos_i: np.ndarray) -> np.ndarray:
    """The GGX lobe's share of the material term, F · D · G2 · C / (4 N·wo), RGB (K, L, 3)."""
    cos_o = np.sum(N * wo, axis=1)[:, None]  # (K, 1)
    h = wi + wo[:, None, :]
    hl = np.maximum(np.sqrt(np.einsum("kld,kld->kl", h, h)), 1e-12)
    cos_h = np.einsum("kd,kld->kl", N, h) / hl
    cos_d = np.einsum("kd,kld->kl", wo, h) / hl  # wo·h = wi·h
    a2 = (pm.alpha * pm.alpha)[:, None]
    g2 = 1.0 / (1.0 + smith_lambda(cos_i, a2) + smith_lambda(cos_o, a2))
    spec = ggx_d(np.maximum(cos_h, 0), a2) * g2 * (pm.compensation[:, None] / (4 * np.maximum(cos_o, 1e-4)))
    spec = np.where((cos_i > 0) & (cos_o > 0) & pm.glossy[:, None], spec, 0.0)
    cd = np.clip(cos_d, 0, 1)
    schlick = (1 - cd) ** 5
    m0 = pm.metal_f0[:, None, :]
    f = (m0 + (1 - m0 - pm.dielectric[:, None, None]) * schlick[..., None]
         + (pm.dielectric[:, None] * fresnel_dielectric(cd, pm.eta[:, None]))[..., None])
    return (spec[..., None] * f).astype(np.float32)


def material_term(pm: PointMaterial, N: np.ndarray, wo: np.ndarray, wi: np.ndarray) -> np.ndarray:
    """f(wi, wo) · max(0, N·wi), RGB, for unit directions wi (K, L, 3) or (K, 3).

    N and wo are per shading point (K, 3), broadcast over the light axis. Returns float32.
    """
    two_d = wi.ndim == 2
    if two_d:
        wi = wi[:, None, :]
    cos_i = cosine(N, wi)
    out = cos_i[..., None] * (pm.kd[:, None, :] / np.float32(np.pi))
    if pm.any_glossy:
        out = out + glossy_term(pm, N, wo, wi, cos_i)
    out = out.astype(np.float32, copy=False)
    return out[:, 0, :] if two_d else out
