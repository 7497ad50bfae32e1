"""Brute force: every shading point × every light, one shadow ray each. The exact reference.

Per block of points × lights the scalar part (geometric term × receiver cosine × visibility) is
a (K, L) matrix W; the diffuse part of the image is then kd/π ⊙ (W @ I), a matrix product with
the lights' RGB intensities. Only glossy points need the per-pair RGB lobe.
"""
from __future__ import annotations

import numpy as np

from . import terminator
from .lighttree import LUMA
from .lights import incident, intensities, kind_offsets, light_slices
from .materials import cosine, glossy_term, indirect_share
from .normal_map import shadowing

# Pairs per block: (points × lights) evaluated in one vectorised step (~60 bytes per pair).
PAIRS_PER_BLOCK = 1 << 19
LIGHTS_PER_BLOCK = 2048  # fixed, so each pixel's sum runs in the same order whatever the tile


class Cancelled(Exception):
    pass


def shadow_origins(ctx, pts, k, w):
    """Origins (n, 3) of shadow rays from points k of `pts` in unit directions w (n, 3): off the
    surface by the ray epsilon along ±Ng, to the side the shading normal sees the light from
    (Cycles' rule; with Ng's own side a ray leaving a convex edge of a smooth mesh below the
    face's plane would start inside the mesh), and lifted off smooth-shaded triangles as Cycles
    does near the terminator (terminator.py)."""
    eps = ctx.tracer.epsilon
    Ng = np.take(pts.Ng, k, axis=0)
    nl = np.einsum("kd,kd->k", np.take(pts.N, k, axis=0), w)
    org = np.take(pts.P, k, axis=0) + Ng * np.where(nl < 0, -eps, eps).astype(np.float32)[:, None]
    if pts.cutoff is None:
        return org
    cut = np.take(pts.cutoff, k)
    s = np.nonzero(cut > 0)[0]
    if len(s):
        ks, back = k[s], nl[s] < 0  # Cycles: light behind the shading normal leaves from the back
        ngl = np.einsum("kd,kd->k", Ng[s], w[s])
        amt = terminator.amount(np.abs(nl[s]), np.where(back, -ngl, ngl), cut[s])
        lift = np.where(back[:, None], np.take(pts.lift_back, ks, axis=0), np.take(pts.lift, ks, axis=0))
        org[s] += lift * amt[:, None]
    return org


def visible_pairs(ctx, pts, k, w, dist, parallel=False, light_normal=None):
    """Visibility (n,) of n segments from points k of `pts` (`shadow_origins`) in unit directions
    w, of lengths dist, to lights there.

    Point and distant lights: traced from the point, shortened at the light by 1e-4 of the
    length and two ray epsilons (a point light may sit on a wall). Oriented lights (VPLs, samples
    of emitters and area lights; their normals `light_normal` (n, 3)) lie on surfaces, often in
    corners: traced from the light, lifted by the ray epsilon along its normal, to the point's
    shadow origin. Shortened at the light instead, a segment from outside a closed box to a VPL
    in its inside corner ends before the other wall and lets the light through (a light sealed in
    a cube lit the room outside by 2.3e-5 of its light)."""
    eps = ctx.tracer.epsilon
    org = shadow_origins(ctx, pts, k, w)
    if light_normal is None:
        tmax = dist * np.float32(1 - 1e-4) - np.float32(2 * eps)
        np.maximum(tmax, 0, out=tmax)
        return ~_occluded(ctx, pts, k, org, w, tmax, parallel)
    lamp = (np.take(pts.P, k, axis=0) + w * dist[:, None] + light_normal * np.float32(eps)).astype(np.float32)
    seg = org - lamp
    length = np.sqrt(np.einsum("nd,nd->n", seg, seg))
    seg /= np.maximum(length, np.float32(1e-30))[:, None]
    return ~_occluded(ctx, pts, k, lamp, seg, length * np.float32(1 - 1e-5), parallel)


def _occluded(ctx, pts, k, o, d, tmax, parallel):
    """The tracer's occlusion test, at each point's own motion instant where pts carry them."""
    if pts.instant is None:
        return ctx.tracer.occluded(o, d, tmax, parallel=parallel)
    return ctx.tracer.occluded_at(np.take(pts.instant, k), o, d, tmax, parallel=parallel)


def shadow_rays(ctx, pts, wi, dist, live, light_normal=None):
    """Visibility (K, L) of the pairs where `live`; other pairs are left False. light_normal
    (L, 3): the lights' normals, for oriented lights (`visible_pairs`)."""
    K, L = live.shape
    flat = np.flatnonzero(live)
    visible = np.zeros(K * L, bool)
    if len(flat):
        k = flat // L
        if wi.strides[0] == 0:  # directional lights: the same directions for every point
            w = np.take(wi[0], flat % L, axis=0)
        else:
            w = np.take(wi.reshape(-1, 3), flat, axis=0)
        nrm = None if light_normal is None else np.take(light_normal, flat % L, axis=0)
        visible[flat] = visible_pairs(ctx, pts, k, w, np.take(dist.reshape(-1), flat), light_normal=nrm)
    return visible.reshape(K, L), len(flat)


def block_terms(ctx, pts, pm, kind, sl):
    """Per-light terms of lights `sl` of `kind` at the K points `pts`, shadowed: the diffuse
    weight W (K, L) (G · cos · V; the diffuse contribution is kd/π ⊙ W I), the glossy points'
    RGB lobe times G · V (Kg, L, 3) or None, the lights' intensities I (L, 3) and the shadow
    rays cast."""
    wi, dist, G = incident(ctx.lights, kind, sl, pts.P, ctx.far)
    I = intensities(ctx.lights, kind, sl).astype(np.float64)
    cos_i = cosine(pts.N, wi)
    valid = None
    if pts.Ns is not None:  # normal-mapped points (normal_map.shadowing)
        bump, valid = shadowing(pts.Ns, pts.N, wi, ctx.scene.materials.bump_model[pts.material], pts.Ng)
        cos_i = cos_i * bump
    W = G * cos_i  # (K, L), the diffuse lobe's scalar weight
    glossy = pm.glossy
    live = W > 0
    spec = None
    has_vpls = kind == "oriented" and np.any(ctx.lights.ori_indirect[sl] > 0)
    if pm.any_glossy:
        pg = pm.take(glossy)
        spec = glossy_term(pg, pts.wo[glossy], wi[glossy])
        spec *= G[glossy][..., None]
        if valid is not None:
            spec *= valid[glossy][..., None]
        if has_vpls:  # VPL light reaches glossy receivers through the diffuse lobe only (vpl.py)
            direct = (1 - ctx.lights.ori_indirect[sl])[None, :, None]
            rough = pm.vpl_lobe()[glossy]
            if np.any(rough):  # … and rough lobes whole (glossy.py), or as Cycles with no glossy
                direct = np.where(rough[:, None, None], np.float32(1), direct)  # bounce left
            spec *= direct
            if pm.any_mis:  # (materials.indirect_share)
                g = np.nonzero(glossy)[0]
                share = indirect_share(pg, pts.N[g], pts.wo[g], wi[g])
                share = np.where(ctx.lights.ori_indirect[sl][None, :] > 0, share, np.float32(1))
                spec *= share[..., None]
                W[g] *= share
        live[glossy] |= np.any(spec > 0, axis=2)
    visible, rays = shadow_rays(ctx, pts, wi, dist, live,
                                ctx.lights.ori_normal[sl] if kind == "oriented" else None)
    W *= visible
    if spec is not None:
        spec *= visible[glossy][..., None]
    return W, spec, I, rays


def shade_block(ctx, pts, pm, kind, sl, square_weights=None):
    """Shadowed contribution (K, 3) of lights `sl` of `kind` at K points; returns (rgb, rays,
    squares): squares (K,) = Σ_l square_weights[l] · Y_l², Y_l light l's luminance at the point
    (None without weights). Weights of shape (n, 2) are per class: column 1 at glossy points."""
    W, spec, I, rays = block_terms(ctx, pts, pm, kind, sl)
    kd = (pm.kd / np.float32(np.pi)).astype(np.float64)
    rgb = kd * (W.astype(np.float64) @ I)
    if spec is not None:
        rgb[pm.glossy] += np.einsum("kld,ld->kd", spec.astype(np.float64), I)
    squares = None
    if square_weights is not None:
        Y = W * ((kd * LUMA) @ I.T)
        if spec is not None:
            Y[pm.glossy] += np.einsum("kld,ld->kl", spec.astype(np.float64), I * LUMA)
        squares = (Y * Y) @ square_weights
        if squares.ndim == 2:
            squares = np.where(pm.glossy, squares[:, 1], squares[:, 0])
    return rgb, rays, squares


def integrate(points, ctx, square_weights=None):
    """Returns rgb (K, 3) float64, cut size (K,), error (K,), shadow rays; with square_weights
    (one per light, in KINDS order) the error slot holds Σ_l square_weights[l] · Y_l² (K,)."""
    K = len(points)
    rgb = np.zeros((K, 3), np.float64)
    sq = np.zeros(K, np.float64)
    n_lights = len(ctx.lights)
    if K == 0 or n_lights == 0:
        sq = sq if square_weights is not None else np.zeros(K, np.float32)
        return rgb, np.full(K, n_lights, np.float32), sq, 0
    offset = {k: a for k, (a, _) in kind_offsets(ctx.lights).items()}
    pm_all = ctx.materials.shade(points)
    kb = max(1, PAIRS_PER_BLOCK // LIGHTS_PER_BLOCK)
    jobs = ctx.chunks(K, kb, least=16)

    def job(ps):
        if ctx.cancelled():
            raise Cancelled()
        sub = points.take(ps)
        pm = pm_all.take(ps)
        out = np.zeros((len(sub), 3), np.float64)
        squares = np.zeros(len(sub), np.float64)
        rays = 0
        for kind, sl in light_slices(ctx.lights, LIGHTS_PER_BLOCK):
            if ctx.cancelled():
                raise Cancelled()
            at = slice(offset[kind] + sl.start, offset[kind] + sl.stop)
            w = None if square_weights is None else square_weights[at]
            c, r, s2 = shade_block(ctx, sub, pm, kind, sl, w)
            out += c
            rays += r
            if s2 is not None:
                squares += s2
        return ps, out, squares, rays

    total_rays = 0
    for ps, out, squares, rays in ctx.map(job, jobs):
        rgb[ps] = out
        sq[ps] = squares
        total_rays += rays
    err = sq if square_weights is not None else np.zeros(K, np.float32)
    return rgb, np.full(K, n_lights, np.float32), err, total_rays
