"""Lightcuts (Walter et al. 2005): per pixel, a cut through the light trees.

A cut is a set of tree nodes covering every light once. A node (cluster) C is estimated as
M(c) G(c) V_j ⊙ I_C: the visibility V_j of its representative j (so a refinement still costs one
shadow ray), with the material and geometric terms evaluated at the cluster's centroid c — its
luminance-weighted mean position and mean (not unit) normal, or mean direction (`_estimate_at`).
j is one of the tree's REP_STREAMS draws, picked per shading point by a hash of its position
(`rep_streams`): with one draw for all, every pixel that keeps C in its cut errs the same way —
a patch of light or shade (the HDRI's soft shadows on tableau, ±5-10% over tens of pixels);
picked per point, the error is noise of the same size, which a viewer and HDR-FLIP see less.
The paper's estimate (eq. 2) takes M and G from j too; j is a random light of the cluster, so
its M·G errs to first order in j's offset from the centroid, the centroid's only to second
order. Measured (`bench/lightcuts_error.py`, ε = 2%): on 3 000 unoccluded point lights the
pixels within ε rose from 75% to 100% (p95 3.2% → 0.44%); on the Cornell box with 12K lights
from 86% to 96%. Where a cluster straddles a horizon (part of it behind the receiver's tangent
plane, or the receiver behind some of its emitters) the cosines' clamp at 0 biases the
centroid low (max(0, ·) is convex), so there the representative's own M·G is used. The
estimate never exceeds the bound (the centroid lies in the box, the mean normal in the cone),
so the Error AOV stays a certificate. Nodes are bounded by `bounds.bound_rows` (visibility ≤ 1).
Starting from the roots, nodes are replaced by their children until every node's bound is below
ε times the pixel's running estimate (luminance), or the cut reaches its maximum size.

Vectorised as a wavefront over all the shading points of a block: the cuts are flat arrays of
(point, node, the representative's visibility, estimate, bound). Each round refines *every* node
above its pixel's threshold at once (the paper refines the largest first; `strict=True` keeps
that order, one node per pixel per round, to measure the difference). A pixel whose cut would
pass TIGHT of the maximum refines, per round, only the bounds within TIER of its largest, and
at the limit only its largest: without that, pixels that hit the maximum spent it breadth-first
on small bounds (measured on the hall at ε = 0.5%, 160×120: RMSE against brute force 7.0%, more
than at ε = 2%; with it 1.7%). The child that shares its
parent's representative reuses the parent's visibility (its M·G is evaluated at its own
centroid, without a ray), so a refinement costs one new
shadow ray, and all of a round's rays go to Embree in one batch. Rounds ≈ tree depth. What one
representative's visibility cannot see is a partly occluded cluster — the error left where
shadows are complex (the hall, the pillars of tests/test_lightcuts.py).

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

from .bounds import NODE_ROWS, bound_rows, node_rows, receiver_columns, receiver_rows, whole_rows
from .brute import Cancelled, visible_pairs
from .lights import incident_at, incident_pairs, positions
from .lighttree import LUMA, build_all
from .materials import glossy_rows, reflect
from .normal_map import shadowing
from .sampling import content_random

KIND_CODE = {"omni": 0, "oriented": 1, "directional": 2}
POINTS_PER_JOB = 1024
TIGHT = 0.8  # … when its cut would pass this share of the maximum
TIER = 0.25  # per round, refine the bounds ≥ TIER × the point's largest (0: every bound over ε)
CENTROID = True  # evaluate a node's M·G at its centroid (False: at its representative, as the paper)


class Forest:
    """The light trees of a render, their nodes numbered in one table."""

    def __init__(self, lights, seed, pool=None, centroid=True):
        self.trees = build_all(lights, seed, pool)
        self.centroid = centroid
        offset = 0
        self.roots, self.offsets = [], {}
        fields = ("left", "right", "intensity", "reps")  # what the cut walks; the bounds get rows
        parts = {f: [] for f in fields + ("centre", "row")}
        kinds, rows, n_rows, normals = [], [], 0, []
        self.one_normal = None  # the oriented lights' normal when they share one
        for kind, t in self.trees.items():
            self.offsets[kind] = offset
            self.roots.append(offset)
            for f in fields:
                v = getattr(t, f)
                if f in ("left", "right") and offset:
                    v = np.where(v >= 0, v + offset, -1)
                parts[f].append(v)
            # where a node's M·G is evaluated (`_estimate_at`): its centroid and mean normal
            parts["centre"].append(np.ascontiguousarray(t.centre, np.float32))
            if kind == "oriented" and t.mean_normal.strides[0] == 0:  # one normal (an area light)
                self.one_normal = np.asarray(t.mean_normal[0], np.float32)
            normals.append(t.mean_normal if kind == "oriented" else np.zeros((1, 3)))
            # the bounds' inputs: float32 rows (NODE_ROWS, inner nodes), gathered per refinement;
            # leaves are exact (bound 0) and get no row
            inner = np.nonzero(t.left >= 0)[0]
            rows.append(node_rows(t.lo, t.hi, t.axis, t.cos_cone, t.intensity, t.soft2, t.clamp,
                                  t.all_indirect, idx=inner, reach=t.reach))
            row = np.full(t.size, -1, np.int32)
            row[inner] = np.arange(n_rows, n_rows + len(inner), dtype=np.int32)
            parts["row"].append(row)
            n_rows += len(inner)
            kinds.append(np.full(t.size, KIND_CODE[kind], np.int8))
            offset += t.size
        for f in fields + ("centre", "row"):  # one kind (the usual case): its arrays as they are
            p = parts[f]
            setattr(self, f, p[0] if len(p) == 1 else np.concatenate(p) if p else np.zeros(0))
        # a table of mean normals where the oriented lights have more than one, row-major (rows
        # are gathered: np.take copies a broadcast view whole, per call, and astype of one keeps
        # its column-major layout); zeros for other kinds' nodes
        self.normal = None
        if self.one_normal is None and "oriented" in self.trees:
            tables = [np.ascontiguousarray(np.broadcast_to(nrm, (t.size, 3)), np.float32)
                      for nrm, t in zip(normals, self.trees.values())]
            self.normal = tables[0] if len(tables) == 1 else np.concatenate(tables)
        self.bound_table = (rows[0] if len(rows) == 1 else np.concatenate(rows, axis=1) if rows
                            else np.zeros((NODE_ROWS, 0), np.float32))
        self.streams = self.reps.shape[1] if offset else 1
        self.reps_flat = self.reps.reshape(-1)  # node-major: node · streams + stream
        # what a cluster's estimate scales (once, not per job)
        self.intensity32 = self.intensity.astype(np.float32)
        self.kind = np.concatenate(kinds) if kinds else np.zeros(0, np.int8)
        self.leaf = self.left < 0 if offset else np.zeros(0, bool)
        self.size = offset
        self.kinds = [(k, KIND_CODE[k]) for k in self.trees]  # the kinds present
        self.depth = max((t.depth for t in self.trees.values()), default=0)
        omni = self.trees.get("omni")
        self.spots = omni is not None and bool(np.any(omni.reach < np.pi))


def forest_bytes(forest) -> int:
    """The bytes of a forest's arrays and its trees': what pickling it for a worker writes."""
    parts = [vars(forest)] + [vars(t) for t in forest.trees.values()]
    return sum(v.nbytes for d in parts for v in d.values() if isinstance(v, np.ndarray))


def _estimate_at(lights, forest, kind, light, nd, whole):
    """Where nodes nd are evaluated: at their centroids (mean position, mean normal — or mean
    direction) where `whole` (the node lies wholly in front of the receiver, `_bounds`), else at
    the representative (the paper's estimate). Where a cluster straddles a horizon the cosines'
    clamp at 0 biases the centroid low (max(0, ·) is convex); the representative is unbiased."""
    pos = np.take(forest.centre, nd, axis=0)
    nrm = None
    if kind == "oriented":
        nrm = (np.take(forest.normal, nd, axis=0) if forest.one_normal is None
               else np.tile(forest.one_normal, (len(nd), 1)))
    bad = np.nonzero(~whole)[0]
    if len(bad):
        pos[bad] = positions(lights, kind)[light[bad]]
        if nrm is not None:
            nrm[bad] = lights.ori_normal[light[bad]]
    return pos, nrm


def _evaluate(ctx, pts, pm, forest, pt, node, vis, whole, stream=None):
    """M·G (n, 3) of nodes at points pt, evaluated where `forest.centre` says (their centroids),
    times the visibility of their representatives. vis (n,) int8 is updated in place: 1 visible,
    0 occluded, -1 not yet traced (a shadow ray is cast where the node's M·G is not 0).
    `whole` (n,) bool: where the centroid may be used (`_bounds`).
    Returns M·G·V and the shadow rays cast."""
    mgv = np.zeros((len(pt), 3), np.float32)
    rays = 0
    todo = vis != 0  # a known-occluded representative: nothing to evaluate
    for kind, code in forest.kinds:
        sel = np.nonzero(todo & (forest.kind[node] == code) if len(forest.kinds) > 1 else todo)[0]
        if len(sel) == 0:
            continue
        p, nd = pt[sel], node[sel]
        light = forest.reps_flat[nd * forest.streams + (0 if stream is None else stream[p])]
        P, N = np.take(pts.P, p, axis=0), np.take(pts.N, p, axis=0)
        pos, nrm = _estimate_at(ctx.lights, forest, kind, light, nd, whole[sel])
        wi, dist, G = incident_at(ctx.lights, kind, light, pos, nrm, P, ctx.far)
        cos_i = np.maximum(np.einsum("nd,nd->n", N, wi), 0)
        valid = None
        if pts.Ns is not None:  # normal-mapped points (normal_map.shadowing)
            model = ctx.scene.materials.bump_model[pts.material[p]]
            bump, valid = shadowing(np.take(pts.Ns, p, axis=0), N, wi, model, np.take(pts.Ng, p, axis=0))
            cos_i = cos_i * bump
        m = np.take(pm.kd, p, axis=0) * (cos_i * G * np.float32(1 / np.pi))[:, None]
        if pm.any_glossy:
            gl = pm.glossy[p]
            if kind == "oriented":
                # VPL light: through the diffuse lobe only (vpl.py), but at rough lobes (glossy.py)
                # and, with no glossy bounce left, as Cycles (materials.indirect_share)
                gl = gl & ((ctx.lights.ori_indirect[light] == 0) | pm.vpl_lobe()[p])
            every = bool(gl.all())  # (a glossy tile: no gathers)
            g = slice(None) if every else np.nonzero(gl)[0]
            if every or len(g):
                wo = np.take(pts.wo, p[g], axis=0)
                if kind == "oriented" and pm.any_mis:  # (materials.indirect_share)
                    vpl = ctx.lights.ori_indirect[light[g]] > 0
                    lobe, share = glossy_rows(pm, p[g], wo, wi[g], N[g], vpl)
                else:
                    lobe, share = glossy_rows(pm, p[g], wo, wi[g]), None
                if valid is not None:
                    lobe = lobe * valid[g, None]
                mg = m if every else m[g]
                mg += lobe * G[g, None]
                if share is not None:
                    mg *= share[:, None]
                if not every:
                    m[g] = mg
        live = np.nonzero(np.any(m > 0, axis=1))[0]
        trace = live[vis[sel[live]] < 0]
        if len(trace):  # a shadow ray to the representative itself
            wr, dr, _ = incident_pairs(ctx.lights, kind, light[trace], P[trace], ctx.far)
            nl = ctx.lights.ori_normal[light[trace]] if kind == "oriented" else None
            vis[sel[trace]] = visible_pairs(ctx, pts, p[trace], wr, dr, light_normal=nl)
            rays += len(trace)
        mgv[sel[live]] = m[live] * vis[sel[live], None]
    return mgv, rays


def _bounds(point_table, glossy, forest, pt, node):
    """Bounds (n,) of nodes at points pt (0 for leaves), and where a node may be evaluated at its
    centroid: where it lies wholly in front of its point (`bounds.whole_rows`), nowhere when
    forest.centroid is False; always at leaves, whose centroid is their light."""
    out = np.zeros(len(pt), np.float32)
    whole = np.ones(len(pt), bool)
    inner = ~forest.leaf[node]
    for kind, code in forest.kinds:
        sel = np.nonzero(inner & (forest.kind[node] == code) if len(forest.kinds) > 1 else inner)[0]
        if len(sel) == 0:
            continue
        X = receiver_columns(point_table, pt[sel], glossy)  # rows: structure of arrays (bounds.py)
        Cn = np.take(forest.bound_table, forest.row[node[sel]], axis=1)
        out[sel] = bound_rows(kind, X, Cn, glossy, spots=kind == "omni" and forest.spots)
        whole[sel] = whole_rows(kind, X, Cn) if forest.centroid else False
    return out, whole


def cut_points(ctx, pts, forest, strict=False, tally=None):
    """Lightcuts at K shading points: rgb (K, 3), cut size (K,), relative error bound (K,), rays.
    `tally` (a dict, optional) counts the final cut's inner nodes ("inner") and those whose
    estimate is 0 though their bound is not ("dark": an occluded or back-facing representative),
    the automatic mode's pilot (auto.py)."""
    s = ctx.settings
    K = len(pts)
    pm = ctx.materials.shade(pts)
    R = reflect(pts.wo.astype(np.float64), pm.n_spec.astype(np.float64))
    point_table = receiver_rows(pts.P, pts.N, R, pm)
    roots = np.array(forest.roots, np.int64)
    scale = pts.scale  # a path vertex: ε of its pixel's light, not of its own (glossy.py)
    pt = np.repeat(np.arange(K), len(roots))
    node = np.tile(roots, K)
    vis = np.full(len(pt), -1, np.int8)
    bound, whole = _bounds(point_table, pm.any_glossy, forest, pt, node)
    stream = rep_streams(pts, forest, s.seed)
    mgv, rays = _evaluate(ctx, pts, pm, forest, pt, node, vis, whole, stream)
    intensity = forest.intensity32
    est = mgv * intensity[node]
    lum = est.astype(np.float64) @ LUMA
    total = np.bincount(pt, weights=lum, minlength=K)  # running estimate per point, kept up to date
    size = np.bincount(pt, minlength=K)
    out_rgb = np.zeros((K, 3))
    out_slack = np.zeros(K)

    def retire(mask):
        """Move the entries of finished points out of the wavefront into the sums."""
        d = np.nonzero(mask)[0]
        if tally is not None and len(d):
            inner = bound[d] > 0
            tally["inner"] = tally.get("inner", 0) + int(inner.sum())
            tally["dark"] = tally.get("dark", 0) + int((inner & (lum[d] <= 0)).sum())
        if len(d):
            add_up(out_rgb, out_slack, pt[d], est[d], bound[d])
        return ~mask

    for _ in range(4 * forest.depth + 8 if not strict else s.max_cut + 8):  # rounds, not nodes
        if ctx.cancelled():
            raise Cancelled()
        judge = total if scale is None else np.maximum(total, scale)
        want = (bound > s.threshold * judge[pt]) & ~forest.leaf[node]
        # A point is finished when none of its nodes needs refining or its cut is full; its
        # entries leave the wavefront, so later rounds cost only what is still being refined.
        busy = np.zeros(K, bool)
        busy[pt[want]] = True
        busy &= size < s.max_cut
        active = retire(~busy[pt])  # the arrays are compacted once a round, below
        want &= active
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
        if len(cand) == 0:  # nothing left to refine: what is still in the wavefront is final
            pt, est, lum, bound = pt[active], est[active], lum[active], bound[active]
            break
        keep = active
        keep[cand] = False
        parent = node[cand]
        a, b = forest.left[parent], forest.right[parent]
        cs = stream[pt[cand]]
        shares_a = forest.reps_flat[a * forest.streams + cs] == forest.reps_flat[parent * forest.streams + cs]
        same = np.where(shares_a, a, b)
        other = np.where(shares_a, b, a)
        cpt = pt[cand]
        # both children at their own centroids; `same` keeps its parent's visibility (traced
        # only if the parent's M·G was 0 and so was never traced), `other` casts one ray
        kpt, knode = np.concatenate([cpt, cpt]), np.concatenate([same, other])
        kvis = np.concatenate([vis[cand], np.full(len(cand), -1, np.int8)])
        nb, kwhole = _bounds(point_table, pm.any_glossy, forest, kpt, knode)
        new_mgv, r = _evaluate(ctx, pts, pm, forest, kpt, knode, kvis, kwhole, stream)
        rays += r
        kest = new_mgv * intensity[knode]
        klum = kest.astype(np.float64) @ LUMA
        total += (np.bincount(kpt, weights=klum, minlength=K)
                  - np.bincount(cpt, weights=lum[cand], minlength=K))
        size += np.bincount(cpt, minlength=K)
        kept = np.flatnonzero(keep)
        pt, node, vis, est, lum, bound = (kept_and(x, kept, y) for x, y in (
            (pt, kpt), (node, knode), (vis, kvis), (est, kest), (lum, klum), (bound, nb)))
    retire(np.ones(len(pt), bool))
    return out_rgb, size.astype(np.float32), relative_error(out_rgb, out_slack), rays


def rep_streams(pts, forest, seed):
    """Which draw of representatives (lighttree's `reps` columns) each shading point uses: a
    hash of its position, so neighbouring pixels see different representatives."""
    k = forest.streams
    if k == 1:
        return np.zeros(len(pts), np.intp)
    u = content_random(seed * 7919 + 17, pts.P)
    return np.minimum((u * k).astype(np.intp), k - 1)


def kept_and(x, kept, y):
    """x's entries at the indices `kept` followed by y's, written once into one new array: the
    cut's wavefront after a round (no temporary of the kept part, as x[keep] and a concatenation
    would make). Indices, found once for all the wavefront's arrays, not a mask: six masked
    compressions of 2M entries took 39 ms, six takes by one index array 18 ms."""
    n = len(kept)
    out = np.empty((n + len(y),) + x.shape[1:], x.dtype)
    np.take(x, kept, axis=0, out=out[:n])
    out[n:] = y
    return out


def add_up(rgb, slack, owner, est, bound):
    """Add finished cut entries (estimates (n, 3), bounds (n,)) into their owners' sums."""
    e = est.astype(np.float64)
    for c in range(3):
        rgb[:, c] += np.bincount(owner, weights=e[:, c], minlength=len(rgb))
    slack += np.bincount(owner, weights=bound, minlength=len(slack))


def relative_error(rgb, slack) -> np.ndarray:
    """The Error AOV: summed bounds over the estimate's luminance (float32); a black estimate
    with a positive bound has an unbounded relative error, reported as huge (1e30)."""
    lum = rgb @ LUMA
    err = np.where(lum > 0, slack / np.maximum(lum, 1e-30), np.where(slack > 0, 1e30, 0.0))
    return np.minimum(err, 1e30).astype(np.float32)


def forest(ctx) -> Forest:
    """The render's light trees, built on first use and kept in its context."""
    return ctx.cache("forest", lambda: Forest(ctx.lights, ctx.settings.seed, ctx.pool, CENTROID))


def integrate(points, ctx):
    """Returns rgb (K, 3) float64, cut size (K,), error (K,), shadow rays."""
    K = len(points)
    if K == 0 or len(ctx.lights) == 0:
        return np.zeros((K, 3)), np.zeros(K, np.float32), np.zeros(K, np.float32), 0
    trees = forest(ctx)
    jobs = ctx.chunks(K, POINTS_PER_JOB)

    def job(sl):
        sub = points.take(sl)
        return sl, cut_points(ctx, sub, trees)

    rgb = np.zeros((K, 3))
    cut = np.zeros(K, np.float32)
    err = np.zeros(K, np.float32)
    rays = 0
    for sl, (c, s, e, r) in ctx.map(job, jobs):
        rgb[sl], cut[sl], err[sl] = c, s, e
        rays += r
    return rgb, cut, err, rays
