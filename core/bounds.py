"""Upper bounds of a light cluster's contribution at a shading point (visibility bounded by 1).

For a receiver x and a cluster with bounding box B (positions; for directional lights a cone of
directions) the bound is  Ḡ · (cos̄ · Y(kd/π ⊙ I_C) + L̄ · Y(I_C)),  with Y the luminance, I_C the
cluster's total RGB intensity, cos̄ the largest receiver cosine and L̄ the largest glossy lobe
value over every direction towards B, and Ḡ the largest geometric term:

- omni:        Ḡ = 1 / (d_min² + soft²_min), times the spot mask's bound: 1, or 0 where every
               direction from the box to x lies beyond the widest spot half-angle (`reach`)
               off the cone of spot axes;
- oriented:    Ḡ = min(cos̄ / d_min², clamp_max), cos̄ bounding the emitter cosine over the cone;
- directional: Ḡ = 1.

Angles to the box use its bounding sphere (centre c, radius r, seen from x at distance D): every
direction from x into the sphere lies within asin(r/D) of the direction to c, so the angle
between a fixed axis and those directions is at least ∠(axis, c − x) − asin(r/D). That gives
the receiver cosine bound, the emitter cosine bound (minus the normal cone's half-angle) and the
glossy lobe's: the angle between h and N is at least half the angle between wi and the mirror
direction (materials.py), so D_GGX is bounded at that half-angle, with G2 ≤ 1. A metal's Fresnel is
bounded by 1; a dielectric's (F0 ≈ 0.04: a bound of 1 is 25× loose, and on a dark albedo it set the
cut — the textured scene's dark floor squares ran to the maximum cut) by its value at the smallest
wo·h = cos(γ/2), γ ≤ ∠(wo, r) + ∠(r, c − x) + asin(r/D) the widest angle between wo and wi: the
unpolarised Fresnel of η is quasi-convex in wo·h (falling, for η above ~4.6 rising again towards
F(1) = F0, checked on a fine grid up to η = 500), so over [cos(γ/2), 1] it peaks at an end, and the
remapped curve (clipped at F0) at the first.
The box itself gives a second bound on those cosines, tight for flat clusters (an area light, a
wall of VPLs): over the box, a·(p − x) is at most a·(c − x) + Σ|a_i| h_i (its support function,
h the half-extents), and d_min ≤ |p − x| ≤ d_max, so cos ≤ that / d_min (or / d_max when it is
negative); a normal cone of half-angle β turns an angle bound acos k into acos k − β. Each cosine
takes the smaller of its two bounds.
Luminance is linear, so the diffuse lobe's Y(kd/π cos G ⊙ I) ≤ cos̄ Ḡ Y(kd/π ⊙ I) for each light,
exactly in colour (a red wall under a blue cluster is bounded by little, not by max_c kd · Y(I):
on uplit_room, 160×120, 300K lights, 4 bounces, unclamped, the mean cut fell from 305 to 279);
the glossy lobe (its Fresnel tint ≤ 1 per channel) by L̄ Ḡ Y(I); the sum over the cluster
follows. Inputs may be float32 (as lightcuts passes them): the result is raised by MARGIN to
cover rounding.

Layout: the kernel `bound_rows` works on rows (structure of arrays: one contiguous float32 row
per component), which NumPy runs 1.5-2× faster than (n, 3) arrays with einsum; a node is stored
as its box's centre and half-extent (see `node_rows` on their rounding), bounding-sphere radius
and cone half-angle, precomputed once per tree
(`node_rows`). `cluster_bound` is the same kernel behind an (n, 3) interface.
"""
from __future__ import annotations

import numpy as np

from .lighttree import LUMA
from .materials import fresnel_dielectric, ggx_d

HALF_PI = np.float32(np.pi / 2)
# Lightcuts evaluates bounds in float32 (2.5-3× faster than float64 here); a bound is raised by
# this relative margin, far above float32's rounding (6e-8 per operation, a few dozen operations).
MARGIN = np.float32(1 + 1e-4)
# rows of a receiver: position, shading normal, mirror direction, diffuse albedo / π (RGB),
# GGX alpha, glossy factor (the lobes' weights / (4 Nr·wo), 0 where not glossy), the specular
# lobes' normal Nr (materials.valid_specular_normal), 1 where VPL light reaches the glossy lobe
# too (a rough lobe, glossy.py; no glossy bounce left, materials.indirect_share: its share ≤ 1);
# the dielectric lobe's weight / (4 Nr·wo) (SPEC_K then holds the metal's), the largest channel of
# its Fresnel's start f0t, the real F0 and η, and the angle between wo and the mirror direction
# (materials.PointMaterial.lobe_bound_terms)
P, N, R, KD, ALPHA, SPEC_K, NR = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), 12, 13, slice(14, 17)
ROUGH = 17
SPEC_D, F0T, F0R, ETA, VIEW = 18, 19, 20, 21, 22
# where no glossy bounce is left, π (P_s/P_d) / (4 Nr·wo (1 + Λ(wo))) (materials.indirect_share),
# 0 elsewhere: VPL light through the lobe is then also at most cos · F / (π P_s/P_d) — flat
VPL_Q = 23
POINT_ROWS = 24
DIFFUSE_ROWS = 12  # the rows a bound without glossy lobes reads (P, N, R, KD): `receiver_columns`
# rows of a node: box centre, half-extent, bounding-sphere radius, cone axis and half-angle,
# intensity's luminance terms (LUMA_c I_c, RGB), least softening, largest clamp, 1 if every
# light is a VPL, widest spot half-angle
C, H, RAD, AXIS, BETA, IY = slice(0, 3), slice(3, 6), 6, slice(7, 10), 10, slice(11, 14)
SOFT2, CLAMP, INDIRECT, REACH = 14, 15, 16, 17
NODE_ROWS = 18


def point_rows(x, n, r, kd, alpha, spec_k, n_spec=None, rough=None, dielectric=None,
               vpl_q=None) -> np.ndarray:
    """(POINT_ROWS, k) float32 rows of k receivers; kd (k, 3) diffuse albedo / π; n_spec
    defaults to n; rough (k,) bool, default none; `dielectric` (spec_d, f0t, f0_real, eta, view),
    (k,) each, or None: the glossy lobe's Fresnel bounded by 1 over all of spec_k; vpl_q (k,)
    the VPL_Q row (default 0)."""
    k = len(x)
    out = np.zeros((POINT_ROWS, k), np.float32)
    if dielectric is not None:
        out[SPEC_D:VIEW + 1] = np.asarray(dielectric, np.float32)
    out[P], out[N], out[R] = np.asarray(x).T, np.asarray(n).T, np.asarray(r).T
    out[NR] = np.asarray(n if n_spec is None else n_spec).T
    out[KD] = np.asarray(kd).T
    out[ALPHA] = 0 if alpha is None else alpha
    out[SPEC_K] = 0 if spec_k is None else spec_k
    out[ROUGH] = 0 if rough is None else rough
    out[VPL_Q] = 0 if vpl_q is None else vpl_q
    return out


def receiver_rows(x, n, r, pm) -> np.ndarray:
    """`point_rows` of shading points x (normals n, mirror directions r) with materials pm
    (materials.PointMaterial)."""
    metal, dielectric = pm.lobe_bound_terms()
    return point_rows(x, n, r, pm.kd * np.float32(1 / np.pi), pm.alpha, metal, pm.n_spec, pm.vpl_lobe(),
                      dielectric, pm.vpl_q())


def receiver_columns(table: np.ndarray, cols: np.ndarray, glossy: bool) -> np.ndarray:
    """The receivers' rows (POINT_ROWS, n) of columns `cols` of a point table, or only the first
    DIFFUSE_ROWS where no lobe is glossy: gathering the columns is much of a bound's cost, and a
    diffuse bound reads a third fewer rows."""
    return np.take(table if glossy else table[:DIFFUSE_ROWS], cols, axis=1)


def _at(x, idx):
    """x[idx] for an (m, …) array; for a constant view (a kind's unused field) its first entry."""
    x = np.asarray(x)
    if x.ndim and x.strides[0] == 0:
        return x[0]
    return x if idx is None else x[idx]


def node_rows(lo, hi, axis, cos_cone, intensity, soft2, clamp, all_indirect, idx=None,
              reach=None) -> np.ndarray:
    """(NODE_ROWS, k) float32 rows of nodes idx (default: all m), from their boxes (float64 or
    float32), cones and RGB intensities (m, 3); `reach` the omni nodes' widest spot half-angle
    (default π: no cone)."""
    m = len(lo) if idx is None else len(idx)
    out = np.empty((NODE_ROWS, m), np.float32)
    # Centre and half-extent in float64, rounded once to float32, one axis at a time: (m,) rows
    # stay below the allocator's mmap threshold for a million lights, so they reuse memory where
    # (m, 3) float64 temporaries would each be fresh pages (a third of this function's time).
    # Not padded: rounding c and h to float32 may move a face by half an ulp, so a light on a
    # face, seen at a grazing angle, may get a cosine bound of 0 where its cosine is ~1e-7 — an
    # absolute slip of that size, far below any threshold. Padding the box outwards instead made
    # every near-coplanar cluster (VPLs on the receiver's own wall, a few ulps off its plane)
    # unprovably "in front": +5% nodes on the Cornell box.
    r2 = np.zeros(m)
    lo_t, hi_t = np.asarray(lo).T, np.asarray(hi).T
    for a in range(3):  # a loop over the three axes, vectorised over nodes
        lo_a, hi_a = _at(lo_t[a], idx).astype(np.float64), _at(hi_t[a], idx).astype(np.float64)
        out[C.start + a] = (lo_a + hi_a) * 0.5
        hi_a -= lo_a
        hi_a *= 0.5
        out[H.start + a] = hi_a
        hi_a *= hi_a
        r2 += hi_a
    out[RAD] = np.sqrt(r2)
    ax = _at(axis, idx)
    out[AXIS] = ax.T if ax.ndim == 2 else ax[:, None]
    out[BETA] = np.arccos(np.clip(_at(cos_cone, idx), -1, 1))
    out[IY] = (np.asarray(_at(intensity, idx), np.float64) * LUMA).T
    out[SOFT2], out[CLAMP], out[INDIRECT] = (_at(x, idx) for x in (soft2, clamp, all_indirect))
    # rounded up: the test `angle < reach` must not drop a spot's edge
    out[REACH] = np.nextafter(np.float32(np.pi), np.float32(4)) if reach is None else \
        np.nextafter(np.asarray(_at(reach, idx), np.float32), np.float32(4))
    return out


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _acos_of(a, v, vlen):
    """Angle between unit rows a (3, n) and rows v (3, n) of length vlen."""
    return np.arccos(np.clip(_dot(a, v) / np.maximum(vlen, np.float32(1e-30)), -1, 1))


def _support_cos(a, v, h, dmin, dmax, far):
    """Upper bound of cos∠(a, p − x) over the box p ∈ c ± h, v = c − x: the largest a·(p − x)
    over the box, z, divided by the least distance when z ≥ 0 and by the largest when z < 0
    (1 where the box touches x)."""
    z = _dot(a, v) + _dot(np.abs(a), h)
    k = z / np.where(z >= 0, dmin, dmax)
    return np.where(far, np.clip(k, -1, 1), np.float32(1))


def _fresnel_bound(c, X):
    """The dielectric lobe's remapped Fresnel (materials.lobe_fresnel, its largest channel),
    bounded over half-vector cosines wo·h in [c, 1] (n,): its value at c (see the module's note),
    in float32, with 1e-6 added for rounding where F is near F0."""
    one = np.float32(1)
    F = fresnel_dielectric(c, X[ETA])  # float32 in, float32 out
    f0r, f0t = X[F0R], X[F0T]
    s = np.clip((F - f0r) / np.maximum(one - f0r, np.float32(1e-6)) + np.float32(1e-6), 0, 1)
    return np.maximum(f0t, f0t + (one - f0t) * s)


def _cos_capped(theta):
    """cos θ for θ < π/2, else 0 (θ ≥ 0)."""
    return np.where(theta < HALF_PI, np.cos(theta), np.float32(0))


def bound_rows(kind: str, X: np.ndarray, Cn: np.ndarray, glossy: bool, spots: bool = False,
               cone: np.ndarray | None = None) -> np.ndarray:
    """Upper bound (n,) float32 of the luminance each node sends to its receiver, pair by pair:
    X (POINT_ROWS, n) receivers and Cn (NODE_ROWS, n) nodes, float32 rows. `spots`: omni nodes
    may have spot cones (REACH < π), so the mask's bound is tested. `cone` (n,): receivers whose
    normals span a cone of that half-angle about N (a cluster of gather points, mdlc.py): each
    receiver-cosine angle bound is lowered by it (diffuse receivers only: the glossy terms take
    one normal)."""
    x, nrm, refl = X[P], X[N], X[R]
    axis, beta = Cn[AXIS], Cn[BETA]
    tiny = np.float32(1e-30)
    widen = np.float32(0) if cone is None else cone
    if kind == "directional":
        # the cone of directions: its axis and half-angle play the box's part
        one = np.ones(X.shape[1], np.float32)
        cos_n = _cos_capped(np.maximum(_acos_of(nrm, axis, one) - beta - widen, 0))
        if glossy:
            ang_r, spread_r = _acos_of(refl, axis, one), beta
            cos_g = _cos_capped(np.maximum(_acos_of(X[NR], axis, one) - beta, 0))
        G = one
    else:
        h, r = Cn[H], Cn[RAD]
        v = Cn[C] - x
        D = np.sqrt(_dot(v, v))
        spread = np.where(D <= r, np.float32(np.pi), np.arcsin(np.minimum(r / np.maximum(D, tiny), 1)))
        cos_n = _cos_capped(np.maximum(_acos_of(nrm, v, D) - spread - widen, 0))
        if glossy:
            ang_r, spread_r = _acos_of(refl, v, D), spread
        d = np.maximum(np.abs(v) - h, 0)
        d2 = _dot(d, d)
        dmin = np.sqrt(d2)
        dmax = D + r
        far = dmin > np.float32(1e-12)
        with np.errstate(divide="ignore", invalid="ignore"):
            if kind == "omni":
                G = np.float32(1) / (d2 + Cn[SOFT2])
                if spots:  # no spot of the cluster shines towards x: the mask is 0
                    off = _acos_of(axis, -v, D) - spread - beta
                    G = np.where((off < Cn[REACH]) | (D <= r), G, np.float32(0))
            else:
                # emitter side: the directions from the box to x against the normal cone, bounded
                # by the bounding sphere's angle and by the box's support function; each cosine
                # takes the smaller of its bounds
                cos_l = _cos_capped(np.maximum(_acos_of(axis, -v, D) - spread - beta, 0))
                theta_k = np.arccos(_support_cos(axis, -v, h, dmin, dmax, far)) - beta
                cos_l = np.minimum(cos_l, _cos_capped(np.maximum(theta_k, 0)))
                G = np.where(cos_l > 0, cos_l / d2, np.float32(0))
                G = np.minimum(G, Cn[CLAMP])
            support = _support_cos(nrm, v, h, dmin, dmax, far)
            if cone is not None:  # the support bound about the axis, then the cone's widening
                support = _cos_capped(np.maximum(np.arccos(support) - widen, 0))
            cos_n = np.maximum(np.minimum(cos_n, support), 0)
            if glossy:  # the specular lobes' own cosine, about Nr
                nr = X[NR]
                cos_g = _cos_capped(np.maximum(_acos_of(nr, v, D) - spread, 0))
                cos_g = np.minimum(cos_g, _support_cos(nr, v, h, dmin, dmax, far))
    kd, iy = X[KD], Cn[IY]
    M = cos_n * (kd[0] * iy[0] + kd[1] * iy[1] + kd[2] * iy[2])  # Y(kd/π ⊙ I) cos̄, exactly in colour
    if glossy:
        a2 = X[ALPHA] * X[ALPHA]
        theta_r = np.minimum(np.maximum(ang_r - spread_r, 0), np.float32(np.pi))
        gamma = np.minimum(ang_r + spread_r + X[VIEW], np.float32(np.pi))  # the widest ∠(wo, wi)
        fresnel = X[SPEC_K] + X[SPEC_D] * _fresnel_bound(np.cos(gamma * np.float32(0.5)), X)
        lobe = ggx_d(np.cos(theta_r * np.float32(0.5)), a2) * fresnel
        vpl_ok = (Cn[INDIRECT] == 0) | (X[ROUGH] > 0)  # VPL light reaches rough lobes only
        # … and with no glossy bounce left by the diffuse draws' share m = p_d / (p_d + q p_s):
        # f_s · m ≤ f_s p_d / (q p_s) = (cos/π) F G2 (1 + Λ(wo)) / q ≤ cos · F / (π q)
        q = X[VPL_Q]
        tight = (Cn[INDIRECT] > 0) & (q > 0)
        if np.any(tight):
            with np.errstate(divide="ignore", invalid="ignore"):
                flat = cos_n * fresnel / q
            lobe = np.where(tight, np.minimum(lobe, flat), lobe)
        M = M + np.where((cos_g > 0) & vpl_ok, lobe, np.float32(0)) * (iy[0] + iy[1] + iy[2])
    with np.errstate(invalid="ignore", over="ignore"):
        out = M * G * MARGIN
    return np.where(M > 0, out, np.float32(0)).astype(np.float32)


def whole_rows(kind: str, X: np.ndarray, Cn: np.ndarray) -> np.ndarray:
    """(n,) bool: the node lies wholly in front of its receiver — its box (or cone of directions)
    in front of the receiver's tangent plane and, for oriented lights, the receiver in front of
    every emitter (box and normal cone) — so no cosine is clamped at 0 inside it. Same rows as
    `bound_rows`."""
    nrm, axis, beta = X[N], Cn[AXIS], Cn[BETA]
    if kind == "directional":
        return np.arccos(np.clip(_dot(nrm, axis), -1, 1)) + beta < HALF_PI
    v, h = Cn[C] - X[P], Cn[H]
    ok = _dot(nrm, v) - _dot(np.abs(nrm), h) > 0
    if kind == "oriented":
        out = -_dot(axis, v)  # towards the receiver, along the cone's axis
        cone = beta > 0
        one = ok & ~cone  # one normal: the box's support function
        ok[one] = out[one] - _dot(np.abs(axis[:, one]), h[:, one]) > 0
        i = np.nonzero(ok & cone)[0]  # a cone of normals: only where the first test passed
        if len(i):
            vi = v[:, i]
            D, r = np.sqrt(_dot(vi, vi)), Cn[RAD][i]
            tiny = np.float32(1e-30)
            ang = (np.arccos(np.clip(out[i] / np.maximum(D, tiny), -1, 1))
                   + np.arcsin(np.minimum(r / np.maximum(D, tiny), 1)) + beta[i])
            ok[i] = (D > r) & (ang < HALF_PI)
    return ok


def cluster_bound(kind: str, x, N, wo, R, kd, spec, lo, hi, axis, cos_cone, intensity, soft2, clamp,
                  all_indirect, n_spec=None, reach=None, rough=None, vpl_q=None):
    """`bound_rows` for (n, 3) inputs: x, N, wo, R receiver position, shading normal, view and
    mirror directions; kd (n, 3) diffuse albedo / π; spec None, or (alpha (n,), spec_k (n,)[,
    dielectric]) (`point_rows`);
    the rest are the nodes' fields (box lo/hi, cone, RGB intensity (n, 3), …); n_spec the
    specular lobes' normal (default N); reach the omni nodes' widest spot half-angle; rough (n,)
    where VPL light reaches the specular lobes too (materials.PointMaterial.vpl_lobe); vpl_q (n,)
    the VPL_Q row (PointMaterial.vpl_q)."""
    alpha, k, dielectric = (tuple(spec) + (None,))[:3] if spec is not None else (None, None, None)
    X = point_rows(x, N, R, kd, alpha, k, n_spec, rough=rough, dielectric=dielectric, vpl_q=vpl_q)
    Cn = node_rows(lo, hi, axis, cos_cone, intensity, soft2, clamp, all_indirect, reach=reach)
    return bound_rows(kind, X, Cn, spec is not None, spots=reach is not None)
