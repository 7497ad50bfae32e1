"""Matrix row-column sampling (Hašan, Pellacini and Bala 2007).

The image is a matrix A, one row per pixel, one column per light; it is the sum of the columns.
1. Rows: r pixels, one in each cell of a jittered grid over the rendered region, computed fully
   (every light, with shadow rays): the reduced matrix R (r × m), in luminance.
2. Columns are clustered on their reduced columns ρ_j: about two thirds of the clusters by
   importance (centres drawn ∝ ‖ρ_j‖, every column to the nearest centre direction ρ̂), the rest
   by splitting the costliest cluster, cost(C) = Σ_{i,j∈C} ‖ρ_i‖‖ρ_j‖‖ρ̂_i − ρ̂_j‖² =
   2(W² − ‖Σ w ρ̂‖²), at the weighted median of a random projection. Above 64 rows, ρ̂ are
   projected onto 64 random directions first (Johnson–Lindenstrauss). Columns the rows see
   alike (within TIE of the best centre) go to the nearest of those centres in place: a sun's
   directions share one reduced column wherever it shines, and by similarity alone they all
   joined one centre (window room: 2 443 of 6 575 in one cluster, a hard-edged sun patch).
3. Per cluster one light j is drawn ∝ ‖ρ_j‖ and its full column rendered, scaled by
   Σ_C ‖ρ‖ / ‖ρ_j‖: a Monte Carlo estimate, unbiased for the given lights. The columns are
   rendered by brute force over the c representatives, so VPL clamping and the rest apply as is.

Dark columns: lights no sampled row sees (‖ρ_j‖ = 0) would never be drawn, losing what they give
unsampled pixels. They get clusters of their own, a tenth of the columns at most, shared among
the kinds of light by their dark counts, each kind's in contiguous runs along a Morton order of
its positions (directions for distant lights: never mixed with positions), with representatives
drawn ∝ intensity (weight Σ_C Y(I)/Y(I_j)): still unbiased, just noisier there. Most dark
lights light nothing the camera sees (a room lit through a window: the VPLs outside, the sky
behind its walls), a few light slivers no row fell on; mixed, a cluster of ~850 sky directions
drew one that a sliver saw and lit it as 850 (lines and wedges along the walls). So a probe
(`probe`) tests each dark light at a few of PROBE_ROWS × r more pixels, for PROBE_SHARE of the
rows' shadow rays, and those it sees light a pixel get all but UNSEEN_SHARE of the dark
clusters (window room at the defaults, seeds 0 / 1 / 2: 3 175 of 77 810 dark lights seen;
relative RMSE 13.5 / 9.0 / 10.7% → 7.1 / 7.4 / 8.2%, pixels off by more than half the mean
0.48 / 0.29 / 0.37% → 0.06 / 0.19 / 0.25%, 11.8 → 14.0 s; with UNSEEN_SHARE 0.5 7.6 / 7.5 /
8.4%, 0.14 / 0.18 / 0.26%; with PROBE_SHARE 0.25 7.3 / 22.4 / 8.3%, a cluster of the unseen
lit a wall; kitchen 4.9 / 4.6% → 4.8 / 4.6%, 16.7 → 18.0 s). What the probe did not see either
still lights slivers (the bundled window room: 1 562 of 73 700 unseen lights lit one of 1 937
rows computed with every light, 0.5% of the image's light, up to 30% of a pixel's), and a
representative there stood for thousands: a sky direction lit the ceiling's edge as 8 000 (80%
relative RMSE at seed 2). So an unseen representative stands for at most UNSEEN_SCALE times its
own light: drawn ∝ intensity, a lamp among dim VPLs keeps its weight, a crowd of equal members
counts little — biased by at most what the unseen give (window room seeds 0 / 1 / 2: 8.6 / 7.7 /
80.2% → 8.6 / 7.4 / 9.0%).

Clamp: with the automatic one (auto.py) a VPL may give at most CLAMP_RATIO × the flux density
of the VPLs around it; a representative stands for its cluster, so it may give at most that of
its cluster, whose flux spreads over the area its VPLs cover (`cluster_clamps`; never looser
than the set-wide clamp auto.py gives MRCS's VPLs). A representative drawn with a scale above
its cluster's flux, or standing for a sparse cluster, lit its near field as a spot (Cornell box,
seeds 0 / 1 / 2: 9.7 / 9.5 / 13.7% → 9.4 / 8.4 / 8.4%).

Error AOV: the estimator's standard error relative to the estimate, per pixel. The variance of
cluster C's term at a pixel is modelled as v_C x_C², x_C the pixel's value of C's column and v_C
the cluster's relative variance, Σ_i Var_iC / Σ_i B_iC² over rows i (B_iC = Σ_{j∈C} A_ij, and
Var_iC = T_C Σ_{j∈C} A_ij²/p_j − B_iC² for draws ∝ p_j, T_C = Σ_C p). The clusters are built to
be coherent on the sampled rows, so those rows understate the variance elsewhere (measured: 2 SE
held the actual error on 65% of pixels): v_C is measured on VALIDATION × r more rows, drawn
independently and used for nothing else, which also sees dark clusters; with glossy surfaces in
view, glossy and diffuse pixels get a v_C each, from their own held-out rows (a highlight slides
across a cluster's members where diffuse light does not: on a near-mirror floor one v_C for both
predicted 0.14× the actual RMSE, one per class 0.44×). Pixel SE = √(Σ_C v_C x_C²)
(the columns' squared luminances summed in the column pass). Measured over 20 seeds
(tests/test_mrcs.py): the actual error is within 1/2/3 SE on 72%/92%/96% of pixels — the errors
are heavier-tailed than a Gaussian (a rare bright column), so 2 SE covers less than 95%.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from . import brute, sampling
from .auto import CLAMP_RATIO, local_density
from .brute import visible_pairs
from .camera import eye_rays, shade_hits
from .lights import LightSet, incident_pairs, kind_offsets
from .lighttree import LUMA, morton_code

PROJECT_DIM = 64
VALIDATION = 0.25  # held-out rows, as a share of the rows, that measure the clusters' variance
CLASS_ROWS = 8  # fewest validation rows of a class (glossy, diffuse) that measure its own variance
PROBE_ROWS = 4  # the dark lights' probe: pixels, as a multiple of the rows, …
PROBE_SHARE = 0.5  # … and shadow rays, as a share of the rows' (module docstring, dark columns)
PROBE_PAIRS = 1 << 21  # (point, light) pairs probed at a time
UNSEEN_SHARE = 0.1  # of the dark clusters, for the lights the probe did not see either
UNSEEN_SCALE = 16  # at most this many times its own light an unseen representative stands for


def _intensity_luma(ls):
    return np.concatenate([ls.omni_I, ls.ori_I, ls.dir_E]).astype(np.float64) @ LUMA


def _positions(ls):
    return np.concatenate([ls.omni_pos, ls.ori_pos, ls.dir_dir]).astype(np.float64)


def sample_rows(ctx, r, gen, full_frame=False):
    """Pixels of a jittered grid of about r cells over the region (or the whole frame)."""
    sc = ctx.scene
    x0, y0, x1, y1 = (0, 0, sc.width, sc.height) if full_frame or not sc.border else sc.border
    w, h = x1 - x0, y1 - y0
    gx = max(1, min(w, int(round(np.sqrt(r * w / h)))))
    gy = max(1, min(h, int(round(r / gx))))
    cx, cy = np.meshgrid(np.arange(gx), np.arange(gy))
    cx, cy = cx.ravel(), cy.ravel()
    u = gen.random((len(cx), 2))
    px = x0 + np.minimum(((cx + u[:, 0]) * w / gx).astype(np.int64), w - 1)
    py = y0 + np.minimum(((cy + u[:, 1]) * h / gy).astype(np.int64), h - 1)
    return px, py


def row_matrix(ctx, pts):
    """Luminance of every light at the row points, with visibility: (r, m) float32, rays, and
    which rows are glossy (r,) bool."""
    pm = ctx.materials.shade(pts)
    offsets = kind_offsets(ctx.lights)
    m = len(ctx.lights)
    R = np.zeros((len(pts), m), np.float32)
    kdl = (pm.kd / np.pi).astype(np.float64) * LUMA  # (K, 3)
    rays = 0
    for kind, sl in brute.light_slices(ctx.lights, brute.LIGHTS_PER_BLOCK):
        W, spec, I, r = brute.block_terms(ctx, pts, pm, kind, sl)
        lum = W * (kdl @ I.T)
        if spec is not None:
            lum[pm.glossy] += np.einsum("kld,ld->kl", spec.astype(np.float64), I * LUMA)
        o = offsets[kind][0]
        R[:, o + sl.start:o + sl.stop] = lum
        rays += r
    return R, rays, pm.glossy


def cluster(R, c, gen, where=None):
    """Cluster the columns of R (r, m) into at most c clusters of lit columns: labels (m,), -1
    for dark columns, and the number of clusters. `where` (m, 4): each light's place
    (`_places`), which breaks ties between centres the rows cannot tell apart."""
    w = np.sqrt(np.einsum("km,km->m", R, R, dtype=np.float64))
    lit = np.nonzero(w > 0)[0]
    labels = np.full(R.shape[1], -1, np.int64)
    if len(lit) == 0:
        return labels, 0, w
    # ρ̂ (n, d) in float32: the directions only steer the clustering (the estimate's weights are w)
    Rl = R[:, lit]
    if R.shape[0] > PROJECT_DIM:  # project the columns first, then normalise: one (64 × r) product
        G = (gen.normal(size=(PROJECT_DIM, R.shape[0])) / np.sqrt(PROJECT_DIM)).astype(np.float32)
        X = np.ascontiguousarray((G @ Rl).T)
    else:
        X = np.ascontiguousarray(Rl.T)
    X /= np.maximum(np.sqrt(np.einsum("nd,nd->n", X, X)), np.float32(1e-30))[:, None]
    wl = w[lit]
    c = min(c, len(lit))
    c1 = max(1, (2 * c) // 3)
    centres = gen.choice(len(lit), size=c1, replace=False, p=wl / wl.sum())
    lab = _nearest(X, centres, None if where is None else where[lit])
    lab[centres] = np.arange(c1)
    k = c1
    order = np.argsort(lab, kind="stable")
    bounds_ = np.searchsorted(lab[order], np.arange(c1 + 1))
    sums = np.zeros((c, X.shape[1]))
    W = np.zeros(c)
    sums[:c1] = np.add.reduceat(wl[order, None] * X[order], bounds_[:-1], axis=0)  # every centre has itself
    W[:c1] = np.bincount(lab, weights=wl, minlength=c1)
    cost = np.full(c, -np.inf)
    cost[:c1] = 2 * (W[:c1] ** 2 - np.einsum("kd,kd->k", sums[:c1], sums[:c1]))
    members = [order[bounds_[i]:bounds_[i + 1]] for i in range(c1)]  # per cluster, split as we go
    while k < c:  # one split per new cluster: a loop over clusters, vectorised over columns
        big = int(np.argmax(cost[:k]))
        mem = members[big]
        if len(mem) < 2 or cost[big] <= 0:
            break
        proj = X[mem] @ gen.normal(size=X.shape[1])
        srt = np.argsort(proj)
        cw = np.cumsum(wl[mem][srt])
        cut = int(np.clip(np.searchsorted(cw, cw[-1] / 2), 1, len(mem) - 1))
        members[big], moved = mem[srt[:cut]], mem[srt[cut:]]
        members.append(moved)
        lab[moved] = k
        for cl in (big, k):
            m_ = members[cl]
            sums[cl] = wl[m_] @ X[m_]
            W[cl] = wl[m_].sum()
            cost[cl] = 2 * (W[cl] ** 2 - sums[cl] @ sums[cl])
        k += 1
    labels[lit] = lab
    return labels, k, w


TIE = 1e-3  # reduced-column cosines closer than this are a tie, broken by where the lights are
CHUNK = 4096  # columns assigned at a time (an (n, c) similarity matrix)


def _places(ls):
    """(m, 4) float64 where each light is, for tie-breaking: positions over the extent of the
    lights', directions as unit vectors, and in the fourth column the kind (0: a position,
    1: a direction), which keeps the two apart."""
    pos = _positions(ls)
    n_pos = len(ls.omni_pos) + len(ls.ori_pos)
    out = np.zeros((len(pos), 4))
    if n_pos:
        p = pos[:n_pos]
        out[:n_pos, :3] = (p - p.min(0)) / max(float(np.ptp(p, axis=0).max()), 1e-12)
    out[n_pos:, :3] = pos[n_pos:]
    out[n_pos:, 3] = 1.0
    return out


def _nearest(X, centres, where):
    """Each row of X (n, d) to the centre of most similar direction; with `where`, among the
    centres within TIE of the best, to the nearest in place: columns the rows see alike (a sun's
    directions, lights no row separates) split by where they are instead of all going to the
    first centre."""
    C = X[centres].T
    if where is None:
        return np.argmax(X @ C, axis=1)
    G, kind_c = where[centres, :3], where[centres, 3]
    g2 = np.einsum("cd,cd->c", G, G)
    out = np.empty(len(X), np.int64)
    for a in range(0, len(X), CHUNK):
        S = X[a:a + CHUNK] @ C
        best = np.argmax(S, axis=1)
        near = (S >= S[np.arange(len(S)), best][:, None] - TIE) & (where[a:a + CHUNK, 3:] == kind_c[None, :])
        n = near.sum(axis=1)  # centres of the column's own kind within TIE of the best
        tied = np.nonzero((n > 1) | ((n == 1) & ~near[np.arange(len(S)), best]))[0]
        if len(tied):
            d2 = g2[None, :] - 2 * (where[a + tied, :3] @ G.T)  # float64: a sun's directions are 1e-5 apart
            best[tied] = np.argmin(np.where(near[tied], d2, np.inf), axis=1)
        out[a:a + CHUNK] = best
    return out


def _pick(labels, weight, n_clusters, gen):
    """One member per cluster, ∝ weight: (member index, cluster total weight)."""
    idx = np.nonzero(labels >= 0)[0]
    order = idx[np.lexsort((idx, labels[idx]))]
    lab = labels[order]
    wts = weight[order]
    starts = np.searchsorted(lab, np.arange(n_clusters))
    ends = np.searchsorted(lab, np.arange(n_clusters), side="right")
    keep = ends > starts
    cum = np.cumsum(wts)
    before = np.where(starts > 0, cum[np.maximum(starts - 1, 0)], 0.0)
    total = cum[ends - 1] - before
    u = before + gen.random(n_clusters) * total
    pos = np.clip(np.searchsorted(cum, u, side="right"), starts, ends - 1)
    return order[pos[keep]], total[keep]


def _row_points(ctx, r, gen, full_frame=False):
    """The shading points of about r rows on a jittered grid over the region (or the frame)."""
    px, py = sample_rows(ctx, r, gen, full_frame)
    o, d, far = eye_rays(ctx.scene.camera, ctx.scene.width, ctx.scene.height, px, py)
    prim, dist, u, v = ctx.tracer.intersect(o, d, far)
    return shade_hits(ctx.scene, prim, u, v, o, d, dist)[1]


def _dark_labels(ls, dark, c, seen=None):
    """c clusters of the dark columns: per kind of light (a direction and a position are not
    neighbours), c shared among the kinds by their dark counts, each kind's columns in runs of
    equal count along a Morton order of their positions (directions for distant lights). With
    `seen` (per dark column: the probe saw it light a pixel), the seen and the unseen are pooled
    apart, the unseen taking UNSEEN_SHARE of the clusters."""
    labels = np.full(len(ls), -1, np.int64)
    if seen is not None and seen.any() and not seen.all():
        c_unseen = max(1, int(round(c * UNSEEN_SHARE)))
        lab_s = _dark_labels(ls, dark[seen], max(1, c - c_unseen))
        lab_u = _dark_labels(ls, dark[~seen], c_unseen)
        return np.where(lab_u >= 0, lab_u + lab_s.max() + 1, lab_s)
    offs = kind_offsets(ls)
    per = {kind: dark[slice(*np.searchsorted(dark, [a, b]))] for kind, (a, b) in offs.items()}  # sorted
    per = {k: v for k, v in per.items() if len(v)}
    counts = np.array([len(v) for v in per.values()], np.float64)
    share = np.maximum(1, np.floor(c * counts / counts.sum())).astype(np.int64)
    share = np.minimum(share, counts.astype(np.int64))
    start = 0
    for (kind, idx), ck in zip(per.items(), share):
        order = idx[np.argsort(morton_code(_positions(ls)[idx]), kind="stable")]
        labels[order] = start + np.arange(len(order)) * ck // len(order)
        start += ck
    return labels


def probe(ctx, dark, n_points, budget, gen):
    """Which of the dark lights (sorted global indices) light a pixel of n_points more (a
    jittered grid), each tested at budget / len(dark) of them drawn at random — a sparse row
    pass: a pair counts where the light faces the point, the point faces the light, and a shadow
    ray gets through. Returns (seen per dark light, shadow rays)."""
    seen = np.zeros(len(dark), bool)
    pts = _row_points(ctx, n_points, gen)
    if len(pts) == 0 or len(dark) == 0:
        return seen, 0
    ls = ctx.lights
    per = int(max(1, min(len(pts), budget // len(dark))))
    step = max(1, PROBE_PAIRS // per)
    rays = 0
    for kind, (lo, hi) in kind_offsets(ls).items():
        a0, a1 = np.searchsorted(dark, [lo, hi])
        for a in range(a0, a1, step):  # a loop over chunks of PROBE_PAIRS pairs, one kind each
            j = np.repeat(np.arange(a, min(a + step, a1)), per)  # index into dark
            k = gen.integers(0, len(pts), len(j))
            local = dark[j] - lo
            wi, dist, G = incident_pairs(ls, kind, local, np.take(pts.P, k, axis=0), ctx.far)
            cos = np.einsum("nd,nd->n", np.take(pts.N, k, axis=0), wi)
            live = np.nonzero((G > 0) & (cos > 0))[0]
            if len(live) == 0:
                continue
            nrm = ls.ori_normal[local[live]] if kind == "oriented" else None
            vis = visible_pairs(ctx, pts, k[live], wi[live], dist[live], light_normal=nrm)
            seen[j[live][vis]] = True
            rays += len(live)
    return seen, rays


def cluster_variance(Rv, labels, p, totals, fallback):
    """Each cluster's relative variance v_C = Σ_i Var_iC / Σ_i B_iC² over the rows Rv (r, m),
    for the estimator that draws j ∈ C with probability p_j / T_C and scales it by T_C / p_j:
    Var_iC = T_C Σ_{j∈C} Rv_ij² / p_j − B_iC², B_iC = Σ_{j∈C} Rv_ij. Clusters no row sees get
    `fallback`."""
    k = len(totals)
    member = np.nonzero(labels >= 0)[0]
    order = member[np.argsort(labels[member], kind="stable")]
    lab = labels[order]
    starts = np.searchsorted(lab, np.arange(k))
    Rf = Rv[:, order].astype(np.float64)
    A = np.add.reduceat(Rf * Rf / np.maximum(p[order], 1e-300), starts, axis=1)
    B = np.add.reduceat(Rf, starts, axis=1)
    var = (totals[None, :] * A - B * B).sum(axis=0)
    b2 = np.einsum("ik,ik->k", B, B)
    return np.where(b2 > 0, var / np.maximum(b2, 1e-300), fallback).clip(0)


def class_variance(Rv, labels, p, totals, whole):
    """cluster_variance on one class of rows; `whole` (the variance over all rows) where the class
    has too few rows to measure it."""
    return cluster_variance(Rv, labels, p, totals, whole) if len(Rv) >= CLASS_ROWS else whole


def prepare(ctx):
    """The c weighted representative lights, and each one's relative variance."""
    s = ctx.settings
    ls = ctx.lights
    gen = sampling.rng(s.seed, 0, "mrcs")
    pts = _row_points(ctx, s.rows, gen)
    t0 = time.perf_counter()
    R, rays, _ = row_matrix(ctx, pts)
    t_rows = time.perf_counter() - t0
    dark_all = np.all(R == 0, axis=0)
    n_dark = int(dark_all.sum())
    c_dark = 0 if n_dark == 0 else max(1, min(s.columns // 10, n_dark))
    labels, k, w = cluster(R, max(1, s.columns - c_dark), gen, _places(ls))
    reps, totals = _pick(labels, w, k, gen)
    scale = totals / np.maximum(w[reps], 1e-300)
    prob = w.copy()  # what each column is drawn in proportion to
    fallback = cluster_variance(R, labels, prob, totals, 0.0)  # on the rows it was clustered on
    n_seen = 0
    if c_dark:
        dark = np.nonzero(dark_all)[0]
        t_probe = time.perf_counter()
        seen, prays = probe(ctx, dark, PROBE_ROWS * s.rows, int(PROBE_SHARE * len(pts) * len(ls)), gen)
        rays += prays
        t_rows += time.perf_counter() - t_probe  # (the clustering's time is what remains)
        n_seen = int(seen.sum())
        dl = _dark_labels(ls, dark, c_dark, seen)
        y = _intensity_luma(ls)
        dreps, dtot = _pick(dl, y, int(dl.max()) + 1, gen)
        reps = np.concatenate([reps, dreps])
        dscale = dtot / np.maximum(y[dreps], 1e-300)
        unseen = ~seen[np.searchsorted(dark, dreps)]
        dscale[unseen] = np.minimum(dscale[unseen], UNSEEN_SCALE)
        scale = np.concatenate([scale, dscale])
        labels = np.where(dl >= 0, dl + k, labels)
        prob[dark] = y[dark]
        totals = np.concatenate([totals, dtot])
        fallback = np.concatenate([fallback, np.zeros(len(dtot))])
    reduced = subset(ls, reps, scale)
    if ctx.auto_clamp:
        reduced.ori_clamp = cluster_clamps(ls, labels, reps, scale)
    t_cluster = time.perf_counter() - t0 - t_rows
    # The clusters were built to be coherent on the rows, so the rows understate their variance
    # at other pixels: it is measured on VALIDATION of rows more, drawn independently.
    t1 = time.perf_counter()
    vpts = _row_points(ctx, max(8, int(round(s.rows * VALIDATION))), gen)
    Rv, vrays, glossy = row_matrix(ctx, vpts)
    v = cluster_variance(Rv, labels, prob, totals, fallback)
    if glossy.any():
        # a glossy pixel's highlight moves across a cluster's members where a diffuse pixel's
        # light does not: one variance per class, each measured on its own rows
        v = np.stack([class_variance(Rv[~glossy], labels, prob, totals, v),
                      class_variance(Rv[glossy], labels, prob, totals, v)], axis=1)
    t_rows += time.perf_counter() - t1
    # in the reduced light set's order (subset groups its lights by kind, keeping their order)
    ends = [e for _, e in kind_offsets(ls).values()]
    v = v[np.argsort(np.searchsorted(ends, reps, side="right"), kind="stable")]
    ctx.stats.update(mrcs_dark_lights=n_dark, mrcs_dark_seen=n_seen, mrcs_columns=len(reps),
                     mrcs_rows=len(pts), mrcs_validation_rows=len(vpts),
                     mrcs_rows_seconds=round(t_rows, 4), mrcs_cluster_seconds=round(t_cluster, 4))
    return {"lights": reduced, "columns": len(reps), "variance": v, "row_rays": rays + vrays}


def cluster_clamps(ls, labels, reps, scale):
    """The oriented representatives' clamps (cos φ / d², in `subset`'s order) when the VPLs'
    clamps are automatic. auto.py bounds one VPL's irradiance by CLAMP_RATIO × the flux density
    of the VPLs around it; a representative stands for its cluster, whose flux Σ_C Φ spreads over
    the area its VPLs cover, A_C = Σ_C 1/n_j, so its scaled light is bounded by CLAMP_RATIO ×
    Σ_C Φ / A_C, and never looser than the set-wide clamp they have: a large or sparse cluster's
    representative, or one drawn with a scale above its cluster's flux, gets a tighter one."""
    a, b = kind_offsets(ls)["oriented"]
    sel = (reps >= a) & (reps < b)
    ri, rs = reps[sel] - a, scale[sel]
    out = ls.ori_clamp[ri].astype(np.float64)
    vpl = np.nonzero(ls.ori_indirect > 0)[0]
    is_vpl = ls.ori_indirect[ri] > 0
    if len(vpl) == 0 or not is_vpl.any():
        return out.astype(np.float32)
    inv = 1.0 / (CLAMP_RATIO * np.pi * local_density(ls.ori_pos[vpl])[0])  # its area / (CLAMP_RATIO·π)
    lab = labels[vpl + a]
    ok = lab >= 0
    n = int(labels.max()) + 1
    y = ls.ori_I.astype(np.float64) @ LUMA
    flux = np.bincount(lab[ok], y[vpl][ok], n)
    area = np.bincount(lab[ok], inv[ok], n)
    c = labels[reps[sel]]
    new = flux[c] / np.maximum(y[ri] * rs * area[c], 1e-300)
    out[is_vpl] = np.minimum(out, new)[is_vpl]
    return out.astype(np.float32)


def subset(ls: LightSet, idx: np.ndarray, scale: np.ndarray) -> LightSet:
    """The lights `idx` (global column order: omni, oriented, directional), intensities × scale."""
    offsets = kind_offsets(ls)
    parts = {}
    for kind, (a, b) in offsets.items():
        sel = (idx >= a) & (idx < b)
        parts[kind] = (idx[sel] - a, scale[sel])
    f = np.float32
    (oi, os_), (ri, rs), (di, ds) = parts["omni"], parts["oriented"], parts["directional"]
    return LightSet(
        omni_pos=ls.omni_pos[oi], omni_I=(ls.omni_I[oi] * os_[:, None]).astype(f), omni_axis=ls.omni_axis[oi],
        omni_cos=ls.omni_cos[oi], omni_smooth=ls.omni_smooth[oi], omni_soft2=ls.omni_soft2[oi],
        omni_unseen=ls.omni_unseen[oi],
        ori_pos=ls.ori_pos[ri], ori_normal=ls.ori_normal[ri], ori_I=(ls.ori_I[ri] * rs[:, None]).astype(f),
        ori_clamp=ls.ori_clamp[ri], ori_indirect=ls.ori_indirect[ri], ori_unseen=ls.ori_unseen[ri],
        dir_dir=ls.dir_dir[di], dir_E=(ls.dir_E[di] * ds[:, None]).astype(f), dir_unseen=ls.dir_unseen[di])


def integrate(points, ctx):
    """Returns rgb (K, 3), cut size (K,) = columns, relative standard error (K,), shadow rays."""
    K = len(points)
    if K == 0 or len(ctx.lights) == 0:
        return np.zeros((K, 3)), np.zeros(K, np.float32), np.zeros(K, np.float32), 0
    prep = ctx.cache("mrcs", lambda: prepare(ctx))
    sub = dataclasses.replace(ctx, lights=prep["lights"])
    rgb, _, squares, rays = brute.integrate(points, sub, square_weights=prep["variance"])
    y = rgb @ LUMA
    err = np.where(y > 0, np.sqrt(squares) / np.maximum(y, 1e-300), 0.0).astype(np.float32)
    rays += prep.pop("row_rays", 0)  # the rows' shadow rays, counted with the first tile
    return rgb, np.full(K, prep["columns"], np.float32), err, rays
