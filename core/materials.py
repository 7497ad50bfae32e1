"""The BRDF model: Lambert diffuse plus one normalised Phong lobe about the mirror direction.

    f(wi, wo) = kd / π  +  ks · (e + 2) / (2π) · max(0, wi · r)^e,     r = reflect(wo, N)

with kd = base_color · (1 − metallic) · (1 − F0), ks = F0 = mix(specular, base_color, metallic)
and the exponent e from Blender's roughness ρ: Cycles' GGX uses α = ρ², and a Blinn lobe of
exponent n ≈ 2/α² − 2 about the half vector is a Phong lobe of exponent n/4 about the mirror
direction (θ_r ≈ 2 θ_h near the peak), so e = (1/α² − 1) / 2, capped at `MAX_EXPONENT`.

Why this lobe: lightcuts needs an upper bound of the material term over a box of light
positions, and the Phong lobe has one of the form METHODS.md describes (the largest cosine to r
over the box, raised to e). Fresnel's angular variation and GGX's shadowing are not modelled.
The material term returned here already includes the receiver's cosine max(0, N · wi).
"""
from __future__ import annotations

import numpy as np

MAX_EXPONENT = 10000.0
# Below this roughness the lobe is a near-mirror that point lights cannot sample; the exponent cap
# keeps it finite. Rougher than MIN_GLOSSY_ROUGHNESS..1 is the range the model is meant for.


def phong_exponent(roughness: np.ndarray) -> np.ndarray:
    a2 = np.maximum(np.asarray(roughness, np.float64), 1e-3) ** 4  # α² with α = ρ²
    return np.clip((1.0 / a2 - 1.0) / 2.0, 0.0, MAX_EXPONENT).astype(np.float32)


class MaterialTable:
    """Per-material BRDF coefficients, gathered per shading point by index."""

    def __init__(self, materials):
        base = np.asarray(materials.base_color, np.float32)
        metal = np.asarray(materials.metallic, np.float32)[:, None]
        spec = np.asarray(materials.specular, np.float32)[:, None]
        f0 = spec * (1 - metal) + base * metal
        self.kd = base * (1 - metal) * (1 - spec)  # (M, 3)
        self.ks = f0.astype(np.float32)  # (M, 3)
        self.exponent = phong_exponent(materials.roughness)  # (M,)
        self.glossy = np.any(self.ks > 0, axis=1)  # (M,)
        self.emission = np.asarray(materials.emission, np.float32)

    def shading(self, mat_idx: np.ndarray) -> "PointMaterial":
        return PointMaterial(self.kd[mat_idx], self.ks[mat_idx], self.exponent[mat_idx], self.glossy[mat_idx])


class PointMaterial:
    """BRDF coefficients of K shading points."""

    def __init__(self, kd, ks, exponent, glossy):
        self.kd, self.ks, self.exponent, self.glossy = kd, ks, exponent, glossy
        self.any_glossy = bool(np.any(glossy))

    def take(self, idx):
        return PointMaterial(self.kd[idx], self.ks[idx], self.exponent[idx], self.glossy[idx])


def reflect(wo: np.ndarray, n: np.ndarray) -> np.ndarray:
    return 2 * np.sum(wo * n, axis=-1, keepdims=True) * n - wo


def material_term(pm: PointMaterial, N: np.ndarray, R: np.ndarray | None, wi: np.ndarray,
                  rows: np.ndarray | None = None) -> np.ndarray:
    """f(wi, wo) · max(0, N·wi), RGB, for unit directions wi (K, L, 3) or (K, 3).

    N and R (the mirror directions) are per shading point, broadcast over the light axis.
    Returns float32 (K, L, 3) or (K, 3).
    """
    two_d = wi.ndim == 2
    if two_d:
        wi = wi[:, None, :]
    cos = np.maximum(np.einsum("kd,kld->kl", N, wi), 0.0)
    out = cos[..., None] * (pm.kd[:, None, :] / np.float32(np.pi))
    if pm.any_glossy and R is not None:
        cr = np.maximum(np.einsum("kd,kld->kl", R, wi), 0.0)
        e = pm.exponent[:, None]
        with np.errstate(under="ignore"):
            lobe = np.where(cr > 0, cr ** e, 0.0) * ((e + 2) / np.float32(2 * np.pi)) * cos
        out = out + lobe[..., None] * pm.ks[:, None, :]
    out = out.astype(np.float32, copy=False)
    return out[:, 0, :] if two_d else out
