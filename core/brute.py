"""Brute force: every shading point × every light, one shadow ray each. The exact reference."""
from __future__ import annotations

import numpy as np

from .lights import light_slices, incident
from .materials import material_term

# Pairs per block: (points × lights) evaluated in one vectorised step (~100 bytes per pair).
PAIRS_PER_BLOCK = 1 << 19
LIGHTS_PER_BLOCK = 2048  # fixed, so each pixel's sum runs in the same order whatever the tile


class Cancelled(Exception):
    pass


def shade_block(ctx, P, N, Ng, wo, pm, kind, sl):
    """Shadowed contribution (K, 3) of lights `sl` of `kind` at K points; returns (rgb, rays)."""
    wi, dist, IG = incident(ctx.lights, kind, sl, P, ctx.far)
    c = material_term(pm, N, wo, wi) * IG
    live = np.any(c > 0, axis=2)
    k_idx, l_idx = np.nonzero(live)
    rays = len(k_idx)
    if rays:
        w = wi[k_idx, l_idx]
        side = np.sign(np.einsum("kd,kd->k", Ng[k_idx], w)).astype(np.float32)
        side[side == 0] = 1
        eps = ctx.tracer.epsilon
        org = P[k_idx] + Ng[k_idx] * (side * eps)[:, None]
        tmax = np.maximum(dist[k_idx, l_idx] * (1 - 1e-4) - 2 * eps, 0)
        blocked = ctx.tracer.occluded(org, w, tmax, parallel=False)
        c[k_idx[blocked], l_idx[blocked]] = 0
    return np.sum(c, axis=1, dtype=np.float64), rays


def integrate(points, ctx):
    """Returns rgb (K, 3) float64, cut size (K,), error (K,), shadow rays."""
    K = len(points)
    rgb = np.zeros((K, 3), np.float64)
    n_lights = len(ctx.lights)
    if K == 0 or n_lights == 0:
        return rgb, np.full(K, n_lights, np.float32), np.zeros(K, np.float32), 0
    pm_all = ctx.materials.shading(points.material, points.N, points.wo)
    kb = max(1, PAIRS_PER_BLOCK // LIGHTS_PER_BLOCK)
    jobs = [slice(i, min(i + kb, K)) for i in range(0, K, kb)]

    def job(ps):
        if ctx.cancelled():
            raise Cancelled()
        P, N, Ng = points.P[ps], points.N[ps], points.Ng[ps]
        pm = pm_all.take(ps)
        wo = points.wo[ps]
        out = np.zeros((len(P), 3), np.float64)
        rays = 0
        for kind, sl in light_slices(ctx.lights, LIGHTS_PER_BLOCK):
            if ctx.cancelled():
                raise Cancelled()
            c, r = shade_block(ctx, P, N, Ng, wo, pm, kind, sl)
            out += c
            rays += r
        return ps, out, rays

    total_rays = 0
    for ps, out, rays in ctx.map(job, jobs):
        rgb[ps] = out
        total_rays += rays
    return rgb, np.full(K, n_lights, np.float32), np.zeros(K, np.float32), total_rays
