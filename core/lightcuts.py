"""Lightcuts (Walter et al. 2005): per pixel, a cut through the light trees.

A cut is a set of tree nodes covering every light once. A node (cluster) C is estimated with its
representative j as  M_j G_j V_j ⊙ I_C,  and bounded by `bounds.bound_rows` (visibility ≤ 1).
Starting from the roots, nodes are replaced by their children until every node's bound is below
ε times the pixel's running estimate (luminance), or the cut reaches its maximum size.

Vectorised as a wavefront over all the shading points of a block: the cuts are flat arrays of
(point, node, M·G·V of the representative, estimate, bound). Each round refines *every* node
above its pixel's threshold at once (the paper refines the largest first; `strict=True` keeps
that order, one node per pixel per round, to measure the difference). A pixel whose cut would
pass TIGHT of the maximum refines, per round, only the bounds within TIER of its largest, and
at the limit only its largest: without that, pixels that hit the maximum spent it breadth-first
on small bounds (measured on the hall at ε = 0.5%, 160×120: RMSE against brute force 7.0%, more
than at ε = 2%; with it 1.7%). The child that shares its
parent's representative reuses the parent's visibility and M·G, so a refinement costs one new
shadow ray, and all of a round's rays go to Embree in one batch. Rounds ≈ tree depth.

Threads: jobs of POINTS_PER_JOB points run on the render's pool, but two threads gain almost
nothing (measured: 2 × 2048 points 0.19 s serial, 0.18-0.21 s on 2 threads): py-spy shows the
GIL held ~60% of a job's time, in operations NumPy runs without releasing it — bincount,
matmul and einsum over (n, 3), ufunc.at, reduceat — each fast alone, but together the bulk of
a round's bookkeeping. The bounds and Embree, alone, do scale (bounds 2.0×, evaluation 1.7×).

AOVs: CutSize = nodes in the pixel's final cut; Error = Σ bounds / estimate (the certificate).
Leaves are exact (their representative is their light), so their bound is 0.
"""
from __future__ import annotations

import numpy as np

from .bounds import NODE_ROWS, bound_rows, node_rows, point_rows
from .brute import Cancelled, visible_pairs
from .lights import incident_pairs
from .lighttree import LUMA, build_all
from .materials import cosine, glossy_term

KIND_CODE = {"omni": 0, "oriented": 1, "directional": 2}
POINTS_PER_JOB = 1024
TIGHT = 0.8  # … when its cut would pass this share of the maximum
TIER = 0.25  # per round, refine the bounds ≥ TIER × the point's largest (0: every bound over ε)


class Forest:
    """The light trees of a render, their nodes numbered in one table."""

    def __init__(self, lights, seed, pool=None):
        self.trees = build_all(lights, seed, pool)
        offset = 0
        self.roots, self.offsets = [], {}
        fields = ("left", "right", "intensity", "rep")  # what the cut walks; the bounds get rows
        parts = {f: [] for f in fields}
        kinds, rows = [], []
        for kind, t in self.trees.items():
            self.offsets[kind] = offset
            self.roots.append(offset)
            for f in fields:
                v = getattr(t, f)
                if f in ("left", "right") and offset:
                    v = np.where(v >= 0, v + offset, -1)
                parts[f].append(v)
            # the bounds' inputs: float32 rows (NODE_ROWS, nodes), gathered per refinement
            rows.append(node_rows(t.lo, t.hi, t.axis, t.cos_cone, t.luminance, t.soft2, t.clamp, t.all_indirect))
            kinds.append(np.full(t.size, KIND_CODE[kind], np.int8))
            offset += t.size
        for f in fields:  # one kind (the usual case): its arrays as they are
            p = parts[f]
            setattr(self, f, p[0] if len(p) == 1 else np.concatenate(p) if p else np.zeros(0))
        self.bound_table = np.concatenate(rows, axis=1) if rows else np.zeros((NODE_ROWS, 0), np.float32)
        self.kind = np.concatenate(kinds) if kinds else np.zeros(0, np.int8)
        self.leaf = self.left < 0 if offset else np.zeros(0, bool)
        self.size = offset
        self.depth = max((t.depth for t in self.trees.values()), default=0)


def _evaluate(ctx, pts, pm, forest, pt, node):
    """M·G·V (n, 3) of the nodes' representatives at points pt, and the shadow rays cast."""
    n = len(pt)
    mgv = np.zeros((n, 3), np.float32)
    rays = 0
    for kind, code in KIND_CODE.items():
        sel = np.nonzero(forest.kind[node] == code)[0]
        if len(sel) == 0:
            continue
        p, light = pt[sel], forest.rep[node[sel]]
        P, N, wo = pts.P[p], pts.N[p], pts.wo[p]
        wi, dist, G = incident_pairs(ctx.lights, kind, light, P, ctx.far)
        cos_i = cosine(N, wi[:, None, :])[:, 0]
        m = (pm.kd[p] / np.float32(np.pi)) * cos_i[:, None]
        gl = pm.glossy[p]
        if kind == "oriented":
            gl = gl & (ctx.lights.ori_indirect[light] == 0)  # VPL light: diffuse lobe only (vpl.py)
        if np.any(gl):
            g = np.nonzero(gl)[0]
            m[g] += glossy_term(pm.take(p[g]), N[g], wo[g], wi[g][:, None, :], cos_i[g][:, None])[:, 0]
        c = m * G[:, None]
        live = np.nonzero(np.any(c > 0, axis=1))[0]
        if len(live):
            vis = visible_pairs(ctx, P[live], pts.Ng[p[live]], wi[live], dist[live])
            mgv[sel[live]] = c[live] * vis[:, None]
            rays += len(live)
    return mgv, rays


def _bounds(point_table, glossy, forest, pt, node):
    out = np.zeros(len(pt), np.float32)
    inner = ~forest.leaf[node]
    for kind, code in KIND_CODE.items():
        sel = np.nonzero(inner & (forest.kind[node] == code))[0]
        if len(sel) == 0:
            continue
        X = np.take(point_table, pt[sel], axis=1)  # rows: structure of arrays (bounds.py)
        Cn = np.take(forest.bound_table, node[sel], axis=1)
        out[sel] = bound_rows(kind, X, Cn, glossy)
    return out


def cut_points(ctx, pts, forest, strict=False):
    """Lightcuts at K shading points: rgb (K, 3), cut size (K,), relative error bound (K,), rays."""
    s = ctx.settings
    K = len(pts)
    pm = ctx.materials.shading(pts.material, pts.N, pts.wo)
    N64 = pts.N.astype(np.float64)
    R = 2 * np.sum(pts.wo * N64, axis=1, keepdims=True) * N64 - pts.wo
    cos_o = np.sum(pts.N * pts.wo, axis=1)
    spec_k = np.where(pm.glossy & (cos_o > 0), pm.compensation / (4 * np.maximum(cos_o, 1e-4)), 0.0)
    point_table = point_rows(pts.P, pts.N, R, pm.kd.max(axis=1) / np.pi, pm.alpha, spec_k)
    roots = np.array(forest.roots, np.int64)
    pt = np.repeat(np.arange(K), len(roots))
    node = np.tile(roots, K)
    mgv, rays = _evaluate(ctx, pts, pm, forest, pt, node)
    intensity = forest.intensity.astype(np.float32)
    est = mgv * intensity[node]
    lum = est.astype(np.float64) @ LUMA
    bound = _bounds(point_table, pm.any_glossy, forest, pt, node)
    total = np.bincount(pt, weights=lum, minlength=K)  # running estimate per point, kept up to date
    size = np.bincount(pt, minlength=K)
    out_rgb = np.zeros((K, 3))
    out_slack = np.zeros(K)

    def retire(mask):
        """Move the entries of finished points out of the wavefront into the sums."""
        d = np.nonzero(mask)[0]
        if len(d):
            e = est[d].astype(np.float64)
            for c in range(3):
                out_rgb[:, c] += np.bincount(pt[d], weights=e[:, c], minlength=K)
            out_slack[:] += np.bincount(pt[d], weights=bound[d], minlength=K)
        return ~mask

    for _ in range(4 * forest.depth + 8 if not strict else s.max_cut + 8):  # rounds, not nodes
        if ctx.cancelled():
            raise Cancelled()
        want = (bound > s.threshold * total[pt]) & ~forest.leaf[node]
        # A point is finished when none of its nodes needs refining or its cut is full; its
        # entries leave the wavefront, so later rounds cost only what is still being refined.
        busy = np.zeros(K, bool)
        busy[pt[want]] = True
        busy &= size < s.max_cut
        keep = retire(~busy[pt])
        pt, node, mgv, est, lum, bound, want = (x[keep] for x in (pt, node, mgv, est, lum, bound, want))
        if not np.any(want):
            break
        cand = np.nonzero(want)[0]
        cp = pt[cand]
        if TIER > 0 and not strict:
            # close to the paper's largest-first order where the budget is short: a point that
            # would pass TIGHT × the maximum cut refines only the bounds within a factor TIER of
            # its largest one this round
            n_c = np.bincount(cp, minlength=K)
            tight = (size + n_c) > TIGHT * s.max_cut
            if np.any(tight[cp]):
                top = np.zeros(K)
                np.maximum.at(top, cp, bound[cand])
                cand = cand[~tight[cp] | (bound[cand] >= TIER * top[cp])]
                cp = pt[cand]
        room = s.max_cut - size[cp]  # each refinement adds one node to the cut
        if strict or np.any(np.bincount(cp, minlength=K)[cp] > room):
            # largest bound first within each point, up to the point's remaining budget
            order = np.lexsort((-bound[cand], cp))
            cand, cp, room = cand[order], cp[order], room[order]
            first = np.searchsorted(cp, cp, side="left")
            rank = np.arange(len(cand)) - first
            take = (rank < room) & ((rank == 0) if strict else True)
            cand = cand[take]
        if len(cand) == 0:
            break
        keep = np.ones(len(pt), bool)
        keep[cand] = False
        parent = node[cand]
        a, b = forest.left[parent], forest.right[parent]
        shares_a = forest.rep[a] == forest.rep[parent]
        same = np.where(shares_a, a, b)
        other = np.where(shares_a, b, a)
        cpt = pt[cand]
        new_mgv, r = _evaluate(ctx, pts, pm, forest, cpt, other)
        rays += r
        est_same, est_other = mgv[cand] * intensity[same], new_mgv * intensity[other]
        lum_same, lum_other = est_same.astype(np.float64) @ LUMA, est_other.astype(np.float64) @ LUMA
        total += np.bincount(cpt, weights=lum_same + lum_other - lum[cand], minlength=K)
        size += np.bincount(cpt, minlength=K)
        nb = _bounds(point_table, pm.any_glossy, forest, np.concatenate([cpt, cpt]), np.concatenate([same, other]))
        pt = np.concatenate([pt[keep], cpt, cpt])
        node = np.concatenate([node[keep], same, other])
        mgv = np.concatenate([mgv[keep], mgv[cand], new_mgv])
        est = np.concatenate([est[keep], est_same, est_other])
        lum = np.concatenate([lum[keep], lum_same, lum_other])
        bound = np.concatenate([bound[keep], nb])
    retire(np.ones(len(pt), bool))
    rgb = out_rgb
    lum = rgb @ LUMA
    slack = out_slack
    # a black estimate with a positive bound has an unbounded relative error: report it as huge
    err = np.where(lum > 0, slack / np.maximum(lum, 1e-30), np.where(slack > 0, 1e30, 0.0))
    return rgb, size.astype(np.float32), np.minimum(err, 1e30).astype(np.float32), rays


def integrate(points, ctx):
    """Returns rgb (K, 3) float64, cut size (K,), error (K,), shadow rays."""
    K = len(points)
    if K == 0 or len(ctx.lights) == 0:
        return np.zeros((K, 3)), np.zeros(K, np.float32), np.zeros(K, np.float32), 0
    forest = ctx.cache("forest", lambda: Forest(ctx.lights, ctx.settings.seed, ctx.pool))
    jobs = ctx.chunks(K, POINTS_PER_JOB)

    def job(sl):
        sub = points.take(sl)
        return sl, cut_points(ctx, sub, forest)

    rgb = np.zeros((K, 3))
    cut = np.zeros(K, np.float32)
    err = np.zeros(K, np.float32)
    rays = 0
    for sl, (c, s, e, r) in ctx.map(job, jobs):
        rgb[sl], cut[sl], err[sl] = c, s, e
        rays += r
    return rgb, cut, err, rays
