"""Upper bounds of a light cluster's contribution at a shading point (visibility bounded by 1).

For a receiver x and a cluster with bounding box B (positions; for directional lights a cone of
directions) the bound is  M̄ · Ḡ · Y(I_C),  with Y the luminance of the cluster's total
intensity, M̄ the largest material term (max over RGB channels) over every direction towards B,
and Ḡ the largest geometric term:

- omni:        Ḡ = 1 / (d_min² + soft²_min)          (the spot mask is bounded by 1);
- oriented:    Ḡ = min(cos̄ / d_min², clamp_max), cos̄ bounding the emitter cosine over the cone;
- directional: Ḡ = 1.

Angles to the box use its bounding sphere (centre c, radius r, seen from x at distance D): every
direction from x into the sphere lies within asin(r/D) of the direction to c, so the angle
between a fixed axis and those directions is at least ∠(axis, c − x) − asin(r/D). That gives
the receiver cosine bound, the emitter cosine bound (minus the normal cone's half-angle) and the
glossy lobe's: the angle between h and N is at least half the angle between wi and the mirror
direction (materials.py), so D_GGX is bounded at that half-angle, with G2 ≤ 1 and F ≤ 1.
The box itself gives a second bound on those cosines, tight for flat clusters (an area light, a
wall of VPLs): over the box, a·(p − x) is at most a·(c − x) + Σ|a_i| h_i (its support function,
h the half-extents), and d_min ≤ |p − x| ≤ d_max, so cos ≤ that / d_min (or / d_max when it is
negative); a normal cone of half-angle β turns an angle bound acos k into acos k − β. Each cosine
takes the smaller of its two bounds.
Luminance is a positive weighting of RGB, so Y(M ⊙ G I) ≤ max_c(M_c) · G · Y(I) for each light
and the sum over the cluster follows. Inputs may be float32 (as lightcuts passes them): the
result is raised by MARGIN to cover rounding.
"""
from __future__ import annotations

import numpy as np

from .materials import ggx_d

HALF_PI = np.pi / 2
# Lightcuts evaluates bounds in float32 (2.5-3× faster than float64 here); a bound is raised by
# this relative margin, far above float32's rounding (6e-8 per operation, a few dozen operations).
MARGIN = 1 + 1e-4


def _angle(a: np.ndarray, v: np.ndarray, vlen: np.ndarray) -> np.ndarray:
    """Angle between unit vectors a (n, 3) and vectors v (n, 3) of length vlen."""
    c = np.einsum("nd,nd->n", a, v) / np.maximum(vlen, 1e-30)
    return np.arccos(np.clip(c, -1.0, 1.0))


def box_distance2(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    d = np.maximum(np.maximum(lo - x, x - hi), 0.0)
    return np.einsum("nd,nd->n", d, d)


def support_cos(a, v, h, dmin, far):
    """Upper bound of cos∠(a, (c + u) − x) over offsets |u_i| ≤ h_i, v = c − x: the largest
    a·(p − x) over the box, z, divided by the least distance when z ≥ 0 and by the largest when
    z < 0 (1 where the box touches x)."""
    z = np.einsum("nd,nd->n", a, v) + np.einsum("nd,nd->n", np.abs(a), h)
    dmax = np.sqrt(np.einsum("nd,nd->n", v, v)) + np.sqrt(np.einsum("nd,nd->n", h, h))
    k = np.where(z >= 0, z / np.maximum(dmin, 1e-30), z / np.maximum(dmax, 1e-30))
    return np.where(far, np.clip(k, -1.0, 1.0), 1.0)


def cluster_bound(kind: str, x, N, wo, R, kd_max, spec, lo, hi, axis, cos_cone, lum, soft2, clamp,
                  all_indirect):
    """Upper bound (n,) of the luminance a cluster sends to receivers, pair by pair.

    x, N, wo, R (n, 3): receiver position, shading normal, view and mirror directions;
    kd_max (n,): max-channel diffuse albedo / π; spec: None, or (alpha (n,), comp_over_4cos_o (n,))
    for glossy receivers (comp · 1/(4 N·wo), 0 where not glossy); the rest are the nodes' fields.
    """
    if kind == "directional":
        # the cone of directions: its axis and half-angle play the box's part
        half = np.arccos(np.clip(cos_cone, -1, 1))
        theta_n = np.maximum(_angle(N, axis, np.ones(len(x))) - half, 0.0)
        theta_r = np.maximum(_angle(R, axis, np.ones(len(x))) - half, 0.0)
        G = np.ones(len(x))
    else:
        c = (lo + hi) * 0.5
        r = np.linalg.norm(hi - lo, axis=1) * 0.5
        v = c - x
        D = np.sqrt(np.einsum("nd,nd->n", v, v))
        inside = D <= r
        spread = np.where(inside, np.pi, np.arcsin(np.clip(r / np.maximum(D, 1e-30), 0, 1)))
        theta_n = np.maximum(_angle(N, v, D) - spread, 0.0)
        theta_r = np.maximum(_angle(R, v, D) - spread, 0.0)
        d2 = box_distance2(x, lo, hi)
        h = (hi - lo) * 0.5
        dmin = np.sqrt(d2)
        far = dmin > 1e-12
        if kind == "omni":
            with np.errstate(divide="ignore"):
                G = 1.0 / (d2 + soft2)
        else:
            # emitter side: directions from the box to x, against the normal cone
            theta_l = np.maximum(_angle(axis, -v, D) - spread - np.arccos(np.clip(cos_cone, -1, 1)), 0.0)
            cos_l = np.where(theta_l < HALF_PI, np.cos(theta_l), 0.0)
            # emitter cosine from the box: the axis is at least acos(k) from every direction to x,
            # so a normal in the cone is at least acos(k) − β from it
            k = support_cos(axis, -v, h, dmin, far)
            theta_k = np.arccos(k) - np.arccos(np.clip(cos_cone, -1, 1))
            cone_k = np.where(theta_k < HALF_PI, np.cos(np.maximum(theta_k, 0.0)), 0.0)
            cos_l = np.maximum(np.minimum(cos_l, cone_k), 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                G = np.where(cos_l > 0, cos_l / d2, 0.0)
            G = np.minimum(G, clamp)
    cos_n = np.where(theta_n < HALF_PI, np.cos(theta_n), 0.0)
    if kind != "directional":
        cos_n = np.maximum(np.minimum(cos_n, support_cos(N, v, h, dmin, far)), 0.0)
    M = kd_max * cos_n
    if spec is not None:
        alpha, k = spec
        a2 = alpha * alpha
        lobe = ggx_d(np.cos(np.minimum(theta_r, np.pi) / 2), a2) * k
        lobe = np.where((cos_n > 0) & ~all_indirect, lobe, 0.0)
        M = M + lobe
    with np.errstate(invalid="ignore", over="ignore"):
        out = M * G * lum * MARGIN
    return np.where(M * lum > 0, out, 0.0)
