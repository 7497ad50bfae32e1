"""Multidimensional lightcuts (Walter et al. 2006): per pixel, one cut over (gather, light) pairs.

A pixel's gather points are its eye samples' hits — spread by the pixel filter, the lens and
the shutter (`render._eye_samples`), each weighing 1/n of the pixel. Per pixel they are clustered
in a gather tree (`GatherTree`), the lights in the light trees (`lightcuts.Forest`); the pixel is
the sum over every gather point × every light, and a cut through the product of the two trees
splits those pairs into (gather node G, light node L) clusters, each estimated from one
representative pair, as lightcuts estimates a light node from its representative:
W_G · M(g) G(g, c_L) V(g, j_L) ⊙ I_L, g the gather node's representative point (chosen ∝ weight),
j_L the light node's representative, c_L its centroid (`lightcuts._evaluate`).

Bound: W_G times the most any light of L gives any point of G — the light's box grown by the
gather box's half-extents (their Minkowski sum: every l − g, seen from the gather box's centre,
lies in it), the receiver cosine over the gather node's cone of normals, and the largest albedo
of its points per channel (`bounds.bound_rows` with `cone`). Pairs whose bound passes ε of the
pixel's running estimate are refined, on the side with the larger extent (the gather box's
diagonal against the light box's; a distant light's cone angle × the scene's size); the child
that keeps the representative pair keeps its visibility, so a refinement costs one shadow ray.
The cut's sum is within its summed bounds of the exact sum over all pairs: the Error AOV is
that certificate over the estimate, as with lightcuts.

Gather points with a glossy, sharp or mirror lobe are not clustered (each is its own root): the
glossy bound takes one mirror direction. The vertices of the glossy eye paths (glossy.reflect;
one path per gather point where the samples outnumber Glossy Samples) are gather points too, in
a second cut per pixel whose ε is taken of the pixel's whole light (`_vertex_cut`): each weighs
its path's throughput × its share of the pixel, the largest channel as the cluster weight W (so
the bounds' albedo stands) and the colour as a tint of its terms; their representatives are
drawn ∝ weight. What is not a (gather, light) pair is added per gather point as the other
methods add it: emission and the world seen directly, what the glossy paths see directly, and
bias compensation for clamped VPLs (one ray from each of the first `compensation` samples of a
pixel; at every path vertex). Time: every gather point carries its motion instant, and its
shadow rays trace the world at that instant (`brute._occluded`); lights are where the frame has
them (motion.py).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import glossy, lightcuts, motion, sampling
from .bounds import (BETA, H, N, NODE_ROWS, RAD, bound_rows, node_rows, receiver_columns, receiver_rows,
                     whole_rows)
from .brute import Cancelled
from .camera import ShadingPoints
from .lighttree import LUMA
from .materials import PointMaterial, reflect

SAMPLES = 32  # gather samples per pixel when the method is chosen with Gather Samples at 1
# A pair is refined while its bound passes this share of ε × the pixel's estimate. The pixel's
# error is a sum over gather and light clusters both; at ε itself (Cornell box 48², 8 samples, 1
# bounce, 3 000 lights) 90.5% of pixels were within ε of brute force over the same gather
# points (lightcuts' per-pixel target: 95%); at 0.5 ε 95.9% (40²: 95.4%, within 2ε 98.5%); at
# 0.35 ε 98.1% (40²: 96.8%, 2ε 99.9%), the cut 383 pairs instead of 194 (0.25 ε: 98.9%, 477).
REFINE = 0.35
# A pixel's pairs err with random signs, so their errors add as √pairs: past PAIRS_SPREAD pairs
# each one's share of ε shrinks as 1/√(pairs / PAIRS_SPREAD). dof_motion 64² window, 32
# samples, 3 000 lights, against brute force over the same gather points: without it 87.2% of
# pixels within ε (95.5% within 2ε), cut 506, 8.6 s — the misses were the big cuts on curved,
# self-shadowing spheres (under 400 pairs 99.9% within ε); with 100 and the cut allowed to grow
# (max cut 4 000 / 16 000) 98.0% / 98.7% within ε, 99.7% / 100% within 2ε, cut 1 225 / 1 437,
# 16 / 19 s; with 25, 100% / 100%, cut 3 433, 44 s. Lightcuts per gather point: 97.4%, 77 s.
# With one gather point a pixel the cut is lightcuts' and is left as it is (with the rule, its
# cut ran to Max Cut at every pixel of dof_motion).
PAIRS_SPREAD = 100
PIXELS_PER_JOB = 1024  # pixels whose cuts run together (memory: up to max cut pairs each)


def max_pairs(settings) -> int:
    """A pixel's most (gather, light) pairs: Max Cut × √(gather samples). Lightcuts allows Max
    Cut per gather point; a pixel's n points share one cut here, and its pairs' errors add as
    √n (see PAIRS_SPREAD), so √n of Max Cut keeps the threshold reachable where lightcuts' is."""
    return int(round(settings.max_cut * np.sqrt(max(1, settings.samples or 1))))


def gather_cap(settings, gpix, clusterable, npix) -> np.ndarray:
    """Each pixel's most pairs (npix,): Max Cut × (√ its clustered gather points + its unclustered
    ones), at least `max_pairs`: a point with a glossy lobe is its own root, a lightcut of its
    own, and gets what lightcuts gives one. (With `max_pairs` for every pixel, the `glossy`
    scene's cut was at its maximum at 59% of its pixels.)"""
    clustered = np.bincount(gpix[clusterable], minlength=npix)
    alone = np.bincount(gpix[~clusterable], minlength=npix)
    cap = np.rint(settings.max_cut * (np.sqrt(clustered) + alone)).astype(np.int64)
    return np.maximum(cap, max_pairs(settings))


def full_rows(forest) -> np.ndarray:
    """(NODE_ROWS, nodes) bound rows of every node, leaves included: with a gather cluster a
    single light is no longer exact, so it gets a bound too."""
    parts = [node_rows(t.lo, t.hi, t.axis, t.cos_cone, t.intensity, t.soft2, t.clamp, t.all_indirect,
                       reach=t.reach) for t in forest.trees.values()]
    return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1) if parts else \
        np.zeros((NODE_ROWS, 0), np.float32)


@dataclass
class GatherTree:
    """Gather nodes of a batch of pixels, leaves first (leaf i is gather point i). All (m, ...)."""

    left: np.ndarray  # child ids, -1 for leaves
    right: np.ndarray
    weight: np.ndarray  # W: the node's share of its pixel
    pixel: np.ndarray  # the pixel it belongs to
    table: np.ndarray  # (POINT_ROWS, m) bound rows: box centre, cone axis, largest albedo / π, …
    half: np.ndarray  # (3, m) the box's half-extents (0 at leaves)
    cone: np.ndarray  # (m,) the normals' cone half-angle (0 at leaves)
    ident: np.ndarray  # (m,) uint32: a hash naming the node from its pixel's content (tile-free)
    roots: np.ndarray  # every root (one per pixel's clustered points, one per unclustered point)
    # A node's points are a run of `order` (pixel, then Morton order: pairs join neighbours), at
    # positions start[i] ≤ p < end[i]; `pos` each point's position.
    order: np.ndarray
    start: np.ndarray
    end: np.ndarray
    pos: np.ndarray
    # (m + 1,) float64 the weights summed along `order` (cw[p]: of order[:p]) where a pixel's
    # points weigh differently (glossy path vertices), else None
    cw: np.ndarray | None = None
    # (K, 3) float32 each point's colour of weight (its largest channel 1: the bounds' albedo
    # stands), else None
    tint: np.ndarray | None = None


def _morton(p: np.ndarray, pix: np.ndarray) -> np.ndarray:
    """30-bit Morton codes of points (k, 3) over their pixel's bounding box: a spatially coherent
    order within each pixel, which depends on nothing but the pixel's own points."""
    lo = np.full((pix.max() + 1 if len(pix) else 0, 3), np.inf)
    hi = np.full_like(lo, -np.inf)
    np.minimum.at(lo, pix, p)
    np.maximum.at(hi, pix, p)
    lo, hi = lo[pix], hi[pix]
    q = ((p - lo) / np.maximum(hi - lo, 1e-12) * 1023).astype(np.int64)
    code = np.zeros(len(p), np.int64)
    for bit in range(10):  # a loop over bits, vectorised over points
        for a in range(3):
            code |= ((q[:, a] >> bit) & 1) << (3 * bit + a)
    return code


def build_gather(pts, pm, weight, pix, keys, clusterable, tint=None) -> GatherTree:
    """Gather trees over points `pts` (materials `pm`, weights (K,), tile pixel (K,), random keys
    (K,), colours of weight `tint` (K, 3) ≤ 1 or None): per pixel a binary tree over its
    clusterable points, built bottom-up a level at a time for every pixel at once (neighbours in
    Morton order pair up; an odd one waits a level)."""
    K = len(pts)
    P, Nn = pts.P.astype(np.float64), pts.N.astype(np.float64)
    kd = pm.kd.astype(np.float64) / np.pi
    R = reflect(pts.wo.astype(np.float64), pm.n_spec.astype(np.float64))
    leaf_rows = receiver_rows(pts.P, pts.N, R, pm)
    lo, hi, axis, cone = [P], [P], [Nn], [np.zeros(K)]
    alb, W, pixel = [kd], [weight.astype(np.float64)], [pix]
    left, right = [np.full(K, -1, np.int64)], [np.full(K, -1, np.int64)]
    cl = np.nonzero(clusterable)[0]
    roots = [np.nonzero(~clusterable)[0]]
    level = cl[np.lexsort((_morton(P[cl], pix[cl]) if len(cl) else np.zeros(0, np.int64), pix[cl]))]
    run_order = np.concatenate([level, roots[0]])  # the unclustered points: runs of one, at the end
    pos = np.empty(K, np.int64)
    pos[run_order] = np.arange(K)
    run_lo, run_hi = [pos.copy()], [pos + 1]  # each node's run of `order`
    count = K
    cat = lambda xs: np.concatenate(xs)  # noqa: E731
    while len(level):
        lp = np.concatenate(pixel)[level]
        start = np.r_[True, lp[1:] != lp[:-1]]
        first = np.maximum.accumulate(np.where(start, np.arange(len(level)), 0))
        rank = np.arange(len(level)) - first
        size = np.bincount(np.cumsum(start) - 1)[np.cumsum(start) - 1]  # points of the pixel at this level
        done = size == 1
        roots.append(level[done])
        a_i = np.nonzero(~done & (rank % 2 == 0) & (rank + 1 < size))[0]
        if len(a_i) == 0:
            break
        a, b = level[a_i], level[a_i + 1]
        LO, HI, AX, CO, AL, WW, PX, RL, RH = (cat(x) for x in (lo, hi, axis, cone, alb, W, pixel,
                                                               run_lo, run_hi))
        wa, wb = WW[a], WW[b]
        lo.append(np.minimum(LO[a], LO[b]))
        hi.append(np.maximum(HI[a], HI[b]))
        m = AX[a] * wa[:, None] + AX[b] * wb[:, None]
        ln = np.linalg.norm(m, axis=1)
        ax = np.where(ln[:, None] > 1e-9, m / np.maximum(ln, 1e-30)[:, None], AX[a])
        ang = lambda x: np.arccos(np.clip(np.sum(ax * x, axis=1), -1, 1))  # noqa: E731
        co = np.minimum(np.maximum(ang(AX[a]) + CO[a], ang(AX[b]) + CO[b]), np.pi)
        axis.append(ax)
        cone.append(np.where(ln > 1e-9, co, np.pi))
        alb.append(np.maximum(AL[a], AL[b]))
        W.append(wa + wb)
        pixel.append(PX[a])
        run_lo.append(RL[a])
        run_hi.append(RH[b])
        left.append(a)
        right.append(b)
        new = np.arange(count, count + len(a))
        count += len(a)
        # the next level, in order: each pair's parent where the pair stood, odd ones as they are
        lone = np.nonzero(~done & (rank % 2 == 0) & (rank + 1 >= size))[0]
        order = np.argsort(np.concatenate([a_i, lone]), kind="stable")
        level = np.concatenate([new, level[lone]])[order]
    LO, HI, AX, CO, AL = (cat(x) for x in (lo, hi, axis, cone, alb))
    table = np.empty((leaf_rows.shape[0], count), np.float32)
    table[:, :K] = leaf_rows
    inner = slice(K, count)
    centre, half = (LO + HI) / 2, (HI - LO) / 2
    from .bounds import ALPHA, KD, NR, P as PR, R as RR, ROUGH, SPEC_D, SPEC_K, VIEW, VPL_Q
    table[PR, inner], table[N, inner], table[RR, inner], table[NR, inner] = (
        centre[K:].T, AX[K:].T, AX[K:].T, AX[K:].T)
    table[KD, inner] = AL[K:].T
    table[ALPHA, inner], table[SPEC_K, inner], table[ROUGH, inner] = 1, 0, 0  # diffuse only
    table[SPEC_D:VIEW + 1, inner] = 0
    table[VPL_Q, inner] = 0
    half32 = np.zeros((3, count), np.float32)
    half32[:, inner] = half[K:].T
    start, end = cat(run_lo), cat(run_hi)
    # named by the first point of its run and its point count: only its pixel's content (tile-free),
    # and distinct within the pixel (nodes sharing a first point are nested, of different counts)
    with np.errstate(over="ignore"):
        first = np.asarray(keys, np.uint64).astype(np.uint32)[run_order[start]]
        ident = sampling._mix32(sampling._mix32(first) + (end - start).astype(np.uint32))
    # the clustered points' runs: whether each pixel's weigh the same (else draws go by weight)
    w, o = np.asarray(weight, np.float64)[run_order[:len(cl)]], run_order[:len(cl)]
    same = np.all((w[1:] == w[:-1]) | (pix[o[1:]] != pix[o[:-1]]))
    cw = None if same else np.r_[0.0, np.cumsum(np.asarray(weight, np.float64)[run_order])]
    return GatherTree(left=cat(left), right=cat(right), weight=cat(W), pixel=cat(pixel),
                      table=table, half=half32, cone=CO.astype(np.float32), ident=ident, roots=cat(roots),
                      order=run_order, start=start, end=end, pos=pos, cw=cw,
                      tint=None if tint is None else np.asarray(tint, np.float32))


def _draw(gt, node, light):
    """Per (gather node, representative light): a number in [0, 1) hashed from the node and the
    light, so a gather node's representative differs from light cluster to light cluster (one
    shared point would make every cluster's error the same sign)."""
    with np.errstate(over="ignore"):
        h = sampling._mix32(gt.ident[node] ^ sampling._mix32(np.asarray(light, np.uint64).astype(np.uint32)))
    return (h >> np.uint32(8)).astype(np.float64) / float(1 << 24)


def representatives(gt, node, light):
    """The representative gather point (a leaf) of each (gather node, representative light),
    drawn ∝ weight among the node's points: uniformly along their run of `order` where a pixel's
    gather points weigh the same (1/n each), else where the draw falls in their summed weights.
    When the gather side is refined the child holding it keeps the pair's representative (and
    its visibility) and needs no draw (`cut_pixels`)."""
    node = np.asarray(node, np.int64)
    s, e = gt.start[node], gt.end[node]
    u = _draw(gt, node, light)
    if gt.cw is None:
        p = s + (u * (e - s)).astype(np.int64)
    else:
        lo, hi = gt.cw[s], gt.cw[e]
        p = np.maximum(np.searchsorted(gt.cw, lo + u * (hi - lo), side="right") - 1, s)
    return gt.order[np.minimum(p, e - 1)]


def _rep_streams(gt, n_points, npix, streams):
    """Which of the light trees' draws of representatives each pixel uses, (npix,), and each
    gather point (its pixel's), as lightcuts.rep_streams does per shading point: one per pixel,
    since a pair's light representative picks its gather point. From a hash of the pixel's gather
    points' names (tile-free); (None, None) with one draw."""
    if streams == 1:
        return None, None
    low = np.full(npix, np.iinfo(np.uint32).max, np.uint32)
    np.minimum.at(low, gt.pixel[:n_points], gt.ident[:n_points])  # leaf i is gather point i
    with np.errstate(over="ignore"):
        pick = (sampling._mix32(low ^ np.uint32(0x85EBCA6B)) % np.uint32(streams)).astype(np.intp)
    return pick, pick[gt.pixel[:n_points]]


def _pair_bounds(gt, rows, forest, gnode, lnode, glossy_any, rep):
    """Per (gather node, light node) pair: W_G × the bound (n,), 0 where both are leaves; and
    where the light node may be evaluated at its centroid from the pair's representative gather
    point `rep` (lightcuts' `bounds.whole_rows`, on the same node rows; always at a leaf)."""
    out = np.zeros(len(gnode), np.float32)
    whole = forest.leaf[lnode]
    exact = (gt.left[gnode] < 0) & whole
    for kind, code in forest.kinds:
        sel = np.nonzero(~exact & (forest.kind[lnode] == code) if len(forest.kinds) > 1 else ~exact)[0]
        if len(sel) == 0:
            continue
        g = gnode[sel]
        X = receiver_columns(gt.table, g, glossy_any)
        Cn = np.take(rows, lnode[sel], axis=1)
        if forest.centroid:  # from the representatives' positions and normals: what it reads
            whole[sel] |= whole_rows(kind, np.take(gt.table[:N.stop], rep[sel], axis=1), Cn)
        if kind != "directional":  # the Minkowski sum of the light's box and the gather box
            Cn[H] += np.take(gt.half, g, axis=1)
            Cn[RAD] = np.sqrt(Cn[H.start] ** 2 + Cn[H.start + 1] ** 2 + Cn[H.start + 2] ** 2)
        cone = np.take(gt.cone, g)
        b = bound_rows(kind, X, Cn, glossy_any, spots=kind == "omni" and forest.spots, cone=cone)
        out[sel] = b * gt.weight[g].astype(np.float32)
    return out, whole


def _refine_gather(gt, forest, rows, gnode, lnode):
    """Per pair: refine the gather side (True) or the light side: the one whose spread changes the
    pair's terms more, as angles seen across the pair — a box's half-diagonal over the distance
    between the two centres, plus the gather node's cone of normals; a distant light's cone."""
    g_inner = gt.left[gnode] >= 0
    l_inner = ~forest.leaf[lnode]
    gh = np.take(gt.half, gnode, axis=1)
    h = np.take(rows[:BETA + 1], lnode, axis=1)  # centre, half-extents, radius, axis, cone: what it reads
    d = np.take(gt.table[0:3], gnode, axis=1) - h[0:3]
    dist = np.maximum(np.sqrt(np.sum(d * d, axis=0)), np.float32(1e-9))
    distant = forest.kind[lnode] == lightcuts.KIND_CODE["directional"]
    g_ang = np.where(distant, 0, np.sqrt(np.sum(gh * gh, axis=0)) / dist) + np.take(gt.cone, gnode)
    l_ang = np.where(distant, h[BETA], np.sqrt(np.sum(h[H] ** 2, axis=0)) / dist)
    return g_inner & (~l_inner | (g_ang > l_ang))


def cut_pixels(ctx, pts, pm, gt, npix, base=None, cap=None):
    """The product cut for every pixel of a batch: rgb (npix, 3), pairs in the cut (npix,),
    summed bounds / estimate (npix,), shadow rays. `base` (npix,): luminance the pixel already
    has from elsewhere, which ε is taken of too (its camera points' cut, for its path vertices);
    `cap` (npix,): each pixel's most pairs (default `max_pairs`)."""
    s = ctx.settings
    forest = lightcuts.forest(ctx)
    rows = ctx.cache("mdlc_rows", lambda: full_rows(forest))
    lroots = np.array(forest.roots, np.int64)
    groots = gt.roots
    # the wavefront's indices in int32 (children are written into these by `kept_and`): half
    # the bytes its compaction moves each round
    gnode = np.repeat(groots, len(lroots)).astype(np.int32)
    lnode = np.tile(lroots, len(groots)).astype(np.int32)
    pix = gt.pixel[gnode].astype(np.int32)
    vis = np.full(len(gnode), -1, np.int8)
    intensity = forest.intensity32

    stream_pix, stream_pts = _rep_streams(gt, len(pts), npix, forest.streams)

    def light_rep(lnode, pix):
        """The pairs' light representatives: of their pixel's draw (`_rep_streams`)."""
        return forest.reps_flat[lnode.astype(np.intp) * forest.streams
                                + (0 if stream_pix is None else stream_pix[pix])]

    def evaluate(gnode, lnode, vis, pt, whole):
        mgv, r = lightcuts._evaluate(ctx, pts, pm, forest, pt, lnode, vis, whole, stream_pts)
        out = mgv * intensity[lnode] * gt.weight[gnode].astype(np.float32)[:, None]
        return (out if gt.tint is None else out * gt.tint[pt]), r

    grep = representatives(gt, gnode, light_rep(lnode, pix)).astype(np.int32)  # each pair's gather point
    bound, whole = _pair_bounds(gt, rows, forest, gnode, lnode, pm.any_glossy, grep)
    est, rays = evaluate(gnode, lnode, vis, grep, whole)
    lum = est.astype(np.float64) @ LUMA
    total = np.bincount(pix, weights=lum, minlength=npix) + (0 if base is None else base)
    size = np.bincount(pix, minlength=npix)
    out_rgb, out_slack = np.zeros((npix, 3)), np.zeros(npix)

    def retire(mask):
        d = np.nonzero(mask)[0]
        if len(d):
            lightcuts.add_up(out_rgb, out_slack, pix[d], est[d], bound[d])
        return ~mask

    cap = max_pairs(s) if cap is None else cap
    depth = forest.depth + int(np.ceil(np.log2(max(2, s.samples)))) + 2  # of the product tree
    for _ in range(4 * depth + 8):  # rounds, not nodes
        if ctx.cancelled():
            raise Cancelled()
        # one gather point a pixel is lightcuts, whose ε holds without it (dof_motion: 100%)
        spread = np.sqrt(np.maximum(1.0, size / PAIRS_SPREAD)) if s.samples > 1 else 1.0
        want = (bound > REFINE * s.threshold * (total / spread)[pix]) & (bound > 0)
        busy = np.zeros(npix, bool)
        busy[pix[want]] = True
        busy &= size < cap
        # finished pixels' pairs go to the sums; the arrays are compacted once a round, below
        active = retire(~busy[pix])
        want &= active
        cand = np.nonzero(want)[0]
        cp = pix[cand]
        room = (cap if np.isscalar(cap) else cap[cp]) - size[cp]
        if np.any(np.bincount(cp, minlength=npix)[cp] > room):  # largest bounds first, within the budget
            order = np.lexsort((-bound[cand], cp))
            cand, cp, room = cand[order], cp[order], room[order]
            rank = np.arange(len(cand)) - np.searchsorted(cp, cp, side="left")
            cand = cand[rank < room]
            cp = pix[cand]
        if len(cand) == 0:
            gnode, lnode, pix, est, bound = (x[active] for x in (gnode, lnode, pix, est, bound))
            break
        keep = active
        keep[cand] = False
        g, l_ = gnode[cand], lnode[cand]
        on_g = _refine_gather(gt, forest, rows, g, l_)
        # children: on the gather side (same light), or on the light side (same gather node)
        ga, gb = np.where(on_g, gt.left[g], g), np.where(on_g, gt.right[g], g)
        la, lb = np.where(on_g, l_, forest.left[l_]), np.where(on_g, l_, forest.right[l_])
        # the child keeping the representative pair keeps its visibility
        keeps_a = np.where(on_g, gt.pos[grep[cand]] < gt.end[np.maximum(ga, 0)],
                           light_rep(np.maximum(la, 0), cp) == light_rep(l_, cp))
        kg = np.concatenate([np.where(keeps_a, ga, gb), np.where(keeps_a, gb, ga)])
        kl = np.concatenate([np.where(keeps_a, la, lb), np.where(keeps_a, lb, la)])
        kvis = np.concatenate([vis[cand], np.full(len(cand), -1, np.int8)])
        kpix = np.concatenate([cp, cp])
        # the keeping child's representative is its parent's; the other's is drawn afresh
        m = len(cand)
        krep = np.concatenate([grep[cand], representatives(gt, kg[m:], light_rep(kl[m:], cp))])
        nb, kwhole = _pair_bounds(gt, rows, forest, kg, kl, pm.any_glossy, krep)
        kest, r = evaluate(kg, kl, kvis, krep, kwhole)
        rays += r
        klum = kest.astype(np.float64) @ LUMA
        total += np.bincount(kpix, weights=klum, minlength=npix) - np.bincount(cp, weights=lum[cand],
                                                                              minlength=npix)
        size += np.bincount(cp, minlength=npix)
        kept = np.flatnonzero(keep)
        pairs = ((gnode, kg), (lnode, kl), (pix, kpix), (vis, kvis), (est, kest), (lum, klum), (bound, nb),
                 (grep, krep))
        gnode, lnode, pix, vis, est, lum, bound, grep = (lightcuts.kept_and(x, kept, y) for x, y in pairs)
    retire(np.ones(len(gnode), bool))
    return out_rgb, size.astype(np.float32), lightcuts.relative_error(out_rgb, out_slack), rays


def gather(ctx, xs, ys, ids):
    """The gather points of a tile's pixels: (points — `pixel` their own index, `instant` where
    the scene moves —, tile pixel (G,), sample number (G,), what the camera sees directly per
    pixel (summed over samples, (P, 3)), coverage per pixel (summed), rays)."""
    from .render import _passes, camera_hits
    scene, s = ctx.scene, ctx.settings
    npx = scene.width * scene.height
    seen = np.zeros((len(xs), 3))
    cover = np.zeros(len(xs))
    parts, pixels, samples = [], [], []
    everything = np.arange(len(xs))
    for j, k, sel, key, jitter, lens in _passes(scene, s, ids):
        idx = everything[sel]
        pts, direct, covered = camera_hits(motion.scene_at(scene, j), ctx.tracer.at(j), ctx.materials,
                                           xs[idx], ys[idx], jitter, lens)
        np.add.at(seen, idx, direct)
        np.add.at(cover, idx, covered)
        sample = np.full(len(pts), k) if j is None else (key[pts.pixel] - ids[idx[pts.pixel]]) // npx
        if j is not None:
            pts.instant = np.full(len(pts), j, np.int64)
        pixels.append(idx[pts.pixel])
        samples.append(sample)
        parts.append(pts)
    pts = ShadingPoints.concat(parts)
    pts.pixel = np.arange(len(pts))
    return pts, np.concatenate(pixels), np.concatenate(samples), seen, cover


def _per_instant(ctx, pts, fn):
    """[(idx, fn(points idx, idx))] over the points of each motion instant, with the context at
    that instant. `pts.pixel` is each point's index into the tile's random keys (ctx.tile_pixels:
    one per gather point), as `gather` numbers them, for a subset of them too."""
    if pts.instant is None:
        idx = np.arange(len(pts))
        return [(idx, fn(pts, idx))]
    scene, tracer, keys = ctx.scene, ctx.tracer, ctx.tile_pixels
    out = []
    try:
        for j in np.unique(pts.instant):
            idx = np.nonzero(pts.instant == j)[0]
            sub = pts.take(idx)
            sub.instant, sub.pixel = None, np.arange(len(idx))
            ctx.scene, ctx.tracer = motion.scene_at(scene, int(j)), tracer.at(int(j))
            ctx.tile_pixels = keys[pts.pixel[idx]]
            out.append((idx, fn(sub, idx)))
    finally:
        ctx.scene, ctx.tracer, ctx.tile_pixels = scene, tracer, keys
    return out


def render_tile(ctx, tile):
    """`render.render_tile` for multidimensional lightcuts."""
    from .render import compensate, shade_extras
    scene, s = ctx.scene, ctx.settings
    tx0, ty0, tx1, ty1 = tile
    ys, xs = np.mgrid[ty0:ty1, tx0:tx1]
    xs, ys = xs.ravel(), ys.ravel()
    ids = ys * scene.width + xs
    n = s.samples
    npx = scene.width * scene.height
    ctx.sample = 0
    pts, gpix, gsample, seen, cover = gather(ctx, xs, ys, ids)
    keys = ids[gpix] + gsample * npx  # each gather point's random numbers its own
    ctx.tile_pixels = keys
    rgb = seen.copy()
    cut = np.zeros(len(xs))
    err = np.zeros(len(xs))
    full = np.zeros(len(xs), bool)  # the gather points' cut at its most pairs (diagnose.py)
    rays = 0
    if len(pts) and len(ctx.lights):
        with glossy.sharpening(ctx, 1):
            pm = ctx.materials.shade(pts)
            lobe = pm.glossy | pm.mirror | pm.sharp
            w = np.full(len(pts), 1.0 / n)
            cap = gather_cap(s, gpix, ~lobe, len(xs))
            c, cut, e, rays = _cut_in_jobs(ctx, pts, pm, w, gpix, keys, ~lobe, len(xs), cap=cap)
            full = cut >= cap
        rgb += c * n  # sums of weights 1/n: the mean is taken below with the rest
        err = e * n
        extra = np.zeros((len(pts), 3))
        if ctx.materials.may_be_sharp() and glossy.any_unseen(ctx.lights):
            for idx, (u, r) in _per_instant(ctx, pts, lambda sub, idx: glossy.unseen_specular(
                    sub, pm.take(idx), ctx)):
                extra[idx] += u
                rays += r
        S = min(s.compensation or 0, n)
        if S and s.clamp > 0 and ctx.n_vpl:
            first = np.nonzero(gsample < S)[0]
            one = replace(s, compensation=1)
            ctx.settings = one
            try:
                sub = pts.take(first)
                comp_at = lambda q, idx: compensate(q, ctx.tile_pixels, ctx)  # noqa: E731
                for idx, (comp, r) in _per_instant(ctx, sub, comp_at):
                    extra[first[idx]] += comp * (n / S)
                    rays += r
            finally:
                ctx.settings = s
        if s.glossy_bounces and np.any(lobe):
            # every gather point with a lobe takes its paths (Glossy Samples per pixel, at least one
            # each) and its own sight rays: with fewer (a pixel's S paths from its first S points,
            # or its sight rays shared among its points), reflections went from 5.9% relative
            # RMSE to 12% (mdlc has no second round to find the noisy pixels, as the others have)
            take = np.nonzero(lobe)[0]
            per_point = max(1, int(round((s.glossy_samples or 1) / n)))
            ctx.settings = replace(s, glossy_samples=per_point)
            verts = []
            try:
                def paths(sub, idx):
                    with glossy.sharpening(ctx, 1):
                        q = ctx.materials.shade(sub)

                    def collect(v, pm_v, owner, weight, purpose):  # the paths' vertices, every depth
                        verts.append((v, pm_v, take[idx[owner]], weight))
                        return shade_extras(v, ctx, purpose)
                    # every vertex goes to `collect`: no vertex is integrated, none has a cut of its own
                    return glossy.reflect(sub, q, ctx, None, collect=collect)
                for idx, (g, _, _, r) in _per_instant(ctx, pts.take(take), paths):
                    extra[take[idx]] += g
                    rays += r
            finally:
                ctx.settings = s
            if verts:
                vc, vcut, ve, r = _vertex_cut(ctx, pts, verts, gpix, keys, c, n)
                rgb += vc * n
                cut += vcut
                err += n * ve
                rays += r
        np.add.at(rgb, gpix, extra)
    ctx.tile_pixels = ids
    rgb /= n
    err /= n
    bad = ~np.all(np.isfinite(rgb), axis=1)
    rgb[bad] = 0.0
    h, w_ = ty1 - ty0, tx1 - tx0
    f = np.float32
    return (rgb.reshape(h, w_, 3).astype(f), (cover / n).reshape(h, w_).astype(f),
            cut.reshape(h, w_).astype(f), err.reshape(h, w_).astype(f), int(rays), int(bad.sum()),
            {"cut_full": full.reshape(h, w_).astype(f)})


def _vertex_cut(ctx, pts, verts, gpix, keys, c, n):
    """The product cut over the glossy paths' vertices, per pixel, with ε of the pixel's light
    (its camera points' cut `c` included): `verts` [(points, materials, owner gather point,
    weight (k, 3) = path throughput × share)], each vertex weighing 1/n of that, its largest
    channel the cluster weight, the colour its tint: a pixel's vertices share one cut, where a
    lightcut each would refine every path alone. rgb (npix, 3), pairs, summed bounds over the
    pixel's light, rays."""
    V = ShadingPoints.concat([v for v, *_ in verts])
    pm = PointMaterial.concat([m for _, m, *_ in verts])
    owner = np.concatenate([o for *_, o, _ in verts])
    weight = np.concatenate([w for *_, w in verts])
    V.pixel, V.scale = np.arange(len(V)), None
    if pts.instant is not None:
        V.instant = pts.instant[owner]
    top = np.maximum(weight.max(axis=1), 1e-30)
    # random keys of their own: the owner's, past every gather point's, by rank among its vertices
    order = np.argsort(owner, kind="stable")
    so = owner[order]
    rank = np.empty(len(owner), np.int64)
    rank[order] = np.arange(len(owner)) - np.searchsorted(so, so, side="left")
    span = ctx.scene.width * ctx.scene.height * n
    vkeys = keys[owner] + (rank + 1) * span
    npix = len(c)
    lobe = pm.glossy | pm.mirror | pm.sharp
    # as many pairs as lightcuts would give the pixel's vertices (Max Cut each): near a light
    # whose samples each need a pair, the camera points' cap left a reflection's pixels 11× too
    # bright (reflections: relative RMSE 5.06% → 5.86%)
    per_pixel = np.bincount(gpix[owner], minlength=npix)
    cap = np.maximum(max_pairs(ctx.settings), ctx.settings.max_cut * per_pixel)
    rgb, cut, e, rays = _cut_in_jobs(ctx, V, pm, top / n, gpix[owner], vkeys, ~lobe, npix,
                                     tint=weight / top[:, None], base=c @ LUMA, cap=cap)
    slack = np.where(e < 1e30, e * (rgb @ LUMA), 0)  # of the vertices' own estimate: made the pixel's
    rel = np.where(e < 1e30, slack / np.maximum((c + rgb) @ LUMA, 1e-30), e)
    return rgb, cut, rel, rays


def _cut_in_jobs(ctx, pts, pm, w, gpix, keys, clusterable, npix, tint=None, base=None, cap=None):
    """`cut_pixels` over PIXELS_PER_JOB pixels at a time, each job with its own gather trees, so
    a job's wavefront stays within max cut pairs per pixel of a few hundred pixels (with a cap
    per pixel, `cap` (npix,): as many pixels as hold PIXELS_PER_JOB × `max_pairs` pairs). A
    pixel's result does not depend on its job (its tree and cut are its own)."""
    rgb, cut, err, rays = np.zeros((npix, 3)), np.zeros(npix, np.float32), np.zeros(npix, np.float32), 0
    order = np.argsort(gpix, kind="stable")  # keeps each pixel's gather points in their order
    if cap is None:
        bounds = np.r_[np.arange(0, npix, PIXELS_PER_JOB), npix]
    else:
        budget = PIXELS_PER_JOB * max_pairs(ctx.settings)
        job = (np.cumsum(cap) - cap) // budget  # a pixel's job: how many budgets the pixels before it fill
        bounds = np.r_[0, np.nonzero(np.diff(job))[0] + 1, npix]
    edges = np.searchsorted(gpix[order], bounds)
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        idx = order[edges[k]:edges[k + 1]]
        if len(idx) == 0:
            continue
        sub, sub_pm = pts.take(idx), pm.take(idx)
        gt = build_gather(sub, sub_pm, w[idx], gpix[idx] - a, keys[idx], clusterable[idx],
                          None if tint is None else tint[idx])
        c, cs, e, r = cut_pixels(ctx, sub, sub_pm, gt, b - a, None if base is None else base[a:b],
                                 None if cap is None else cap[a:b])
        rgb[a:b], cut[a:b], err[a:b] = c, cs, e
        rays += r
    return rgb, cut, err, rays

