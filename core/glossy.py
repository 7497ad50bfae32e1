"""Glossy and mirror reflections: eye paths through the specular lobes (Cycles' Glossy bounces).

Light reaches a glossy lobe two ways, and each is counted once:

- **direct light** (point lights, and the samples of area lights, emitters, suns and the world)
  through the lights, as the methods evaluate it (the full BRDF; next-event estimation);
- **indirect light** (what other surfaces reflect) through eye paths: from a shading point with a
  glossy lobe, `samples` directions drawn from the lobe's distribution of visible normals (Heitz
  2018); where a path hits a surface y, y's *reflected* light — every light, by the render's
  method, plus bias compensation — times the path throughput F·G2/G1 (the BRDF × cosine over
  the pdf) is added, over the samples. y's own emission is direct light and is not added. At a y
  with a glossy lobe the path goes on (one direction), up to the scene's glossy bounces. VPL
  light reaches a glossy lobe through its diffuse part only (vpl.py), so VPLs never count
  glossy indirect light a second time.
- a **mirror** (α² ≤ 1e-7) has no lobe for lights (Cycles evaluates none either), so its one
  path (the mirror direction, throughput F) also adds what it sees directly: emitting surfaces,
  area lights' shapes, point lights with a radius (a disk of radiance P/(4π²r²) facing the
  path), the disk of a sun with an angle, and the world — each as its glossy ray visibility
  says. A point light of radius 0 and a sun of angle 0 stay invisible, as in Cycles.

Cost: every path vertex is one more shading point for the method (a cut, a column sum, a row
of brute force), so a glossy pixel costs about 1 + samples pixels. Path sampling noise is not in
the Error AOV: each vertex's own error (the lightcuts certificate of its cut, MRCS's estimate)
is added, weighted by its throughput, to the pixel's.
"""
from __future__ import annotations

import numpy as np

from . import sampling
from .camera import shade_hits
from .lighttree import LUMA
from .lights import spot_attenuation
from .materials import lobe_fresnel, smith_lambda

def sample_lobe(pm, wo: np.ndarray, u: np.ndarray, Ng: np.ndarray | None = None):
    """A direction wi (K, 3) per point from its specular lobe and the throughput (K, 3) it
    carries: lobe × cosine / pdf. Glossy lobes: GGX's visible normals (Heitz 2018), throughput
    F_w(wo·h) · G2/G1(wo) (D and the cosines cancel); mirrors: the mirror direction, F_w(wo·N).
    u (K, 2) in [0, 1); Ng (K, 3) the geometric normals, if any. Points with neither lobe, and
    directions below the lobe's normal or the face, get throughput 0."""
    N = pm.n_spec.astype(np.float64)
    wo = np.asarray(wo, np.float64)
    t, b = sampling.tangent_frames(N)
    lo = np.stack([np.sum(wo * t, 1), np.sum(wo * b, 1), np.sum(wo * N, 1)], 1)
    a = np.where(pm.mirror, 0.0, pm.alpha.astype(np.float64))
    vh = np.stack([a * lo[:, 0], a * lo[:, 1], lo[:, 2]], 1)
    vh /= np.maximum(np.linalg.norm(vh, axis=1, keepdims=True), 1e-30)
    lensq = vh[:, 0] ** 2 + vh[:, 1] ** 2
    inv = 1 / np.sqrt(np.maximum(lensq, 1e-30))
    t1 = np.stack([-vh[:, 1] * inv, vh[:, 0] * inv, 0 * inv], 1)
    t1 = np.where((lensq > 1e-20)[:, None], t1, [[1.0, 0, 0]])
    t2 = np.cross(vh, t1)
    r, phi = np.sqrt(u[:, 0]), 2 * np.pi * u[:, 1]
    p1, p2 = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1 + vh[:, 2])
    p2 = (1 - s) * np.sqrt(np.maximum(1 - p1 * p1, 0)) + s * p2
    nh = p1[:, None] * t1 + p2[:, None] * t2 + np.sqrt(np.maximum(1 - p1 * p1 - p2 * p2, 0))[:, None] * vh
    m = np.stack([a * nh[:, 0], a * nh[:, 1], np.maximum(nh[:, 2], 0)], 1)
    m /= np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-30)
    m = np.where(pm.mirror[:, None], [[0, 0, 1.0]], m)  # a mirror reflects about N itself
    c = np.sum(lo * m, 1)
    wi_l = 2 * c[:, None] * m - lo
    wi = wi_l[:, :1] * t + wi_l[:, 1:2] * b + wi_l[:, 2:] * N
    a2 = a * a
    g = np.where(pm.mirror, 1.0, (1 + smith_lambda(lo[:, 2], a2))
                 / (1 + smith_lambda(lo[:, 2], a2) + smith_lambda(np.maximum(wi_l[:, 2], 1e-12), a2)))
    F = lobe_fresnel(pm, np.clip(c, 0, 1)[:, None])[:, 0]
    ok = (pm.glossy | pm.mirror) & (wi_l[:, 2] > 0) & (lo[:, 2] > 0)
    if Ng is not None:  # below the face itself: the path would leave through it
        ok &= np.sum(wi * Ng, 1) > 0
    return wi, np.where(ok[:, None], F * g[:, None], 0.0)


def seen_lights(scene, o: np.ndarray, d: np.ndarray, tmax: np.ndarray):
    """Radiance (K, 3) of the light shapes that glossy rays o + t·d (0 < t < tmax) see: area
    lights (one-sided, P/(πA)), point and spot lights with a radius (P/(4π²r²), the spot's mask
    towards the ray's origin), and suns with an angle where the ray escapes (tmax = inf); and
    where a shape stopped the ray (K,) bool: the world behind it is not seen (as Cycles with no
    transparent bounces, the references' setting)."""
    out = np.zeros((len(o), 3))
    o, d = np.asarray(o, np.float64), np.asarray(d, np.float64)
    tmax0 = tmax
    for a in scene.areas:
        if not a.visible_glossy:
            continue
        n = np.asarray(a.normal, np.float64)
        den = d @ n
        t = ((np.asarray(a.position, np.float64) - o) @ n) / np.where(den < 0, den, -1.0)
        front = (den < 0) & (t > 0) & (t < tmax)
        q = o + d * t[:, None] - np.asarray(a.position, np.float64)
        u, v = np.asarray(a.axis_u, np.float64), np.asarray(a.axis_v, np.float64)
        x, y = 2 * (q @ u) / (u @ u), 2 * (q @ v) / (v @ v)  # in [-1, 1] over the shape
        inside = x * x + y * y <= 1 if a.shape in ("DISK", "ELLIPSE") else (np.abs(x) <= 1) & (np.abs(y) <= 1)
        hit = front & inside
        out[hit] += np.asarray(a.power, np.float64) / (np.pi * a.area)
        tmax = np.where(hit, t, tmax)
    for p in scene.points:
        if p.radius <= 0 or not p.visible_glossy:
            continue
        c = np.asarray(p.position, np.float64) - o
        t = np.sum(c * d, 1)
        miss2 = np.sum(c * c, 1) - t * t
        hit = (t > 0) & (t < tmax) & (miss2 <= p.radius ** 2)
        L = np.asarray(p.power, np.float64) / (4 * np.pi ** 2 * p.radius ** 2)
        if p.spot_axis is not None and p.spot_size < np.pi - 1e-6:
            axis = np.asarray(p.spot_axis, np.float64)
            axis = axis / np.linalg.norm(axis)
            cos_half = float(np.cos(p.spot_size / 2))
            mask = spot_attenuation(-d @ axis, cos_half, 1 / max((1 - cos_half) * p.spot_blend, 1e-6))
            out[hit] += L * mask[hit, None]
        else:
            out[hit] += L
        tmax = np.where(hit, t, tmax)
    stopped = np.isfinite(tmax) & ~np.isfinite(tmax0)
    escaped = ~np.isfinite(tmax)
    for s in scene.suns:
        if s.angle <= 0 or not s.visible_glossy:
            continue
        cos_half = np.cos(s.angle / 2)
        hit = escaped & (d @ np.asarray(s.direction, np.float64) >= cos_half)
        out[hit] += np.asarray(s.strength, np.float64) / (2 * np.pi * (1 - cos_half))
    return out, stopped


def reflect(pts, pm, ctx, integrate, depth: int = 1, path=None):
    """Glossy indirect light at points `pts` (with `pm` their materials): rgb (K, 3), the cut
    sizes of the path vertices (K,), their throughput-weighted absolute errors (K,) and the rays
    cast. `integrate(points, ctx, purpose)` shades a vertex (the method, plus compensation);
    depth 1 is the camera's vertex: `samples` paths per glossy point, one per mirror; deeper
    vertices continue each path once. `path` (K,) is each point's path number within its pixel
    (None at depth 1), which keeps every path's random numbers its own."""
    s = ctx.settings
    K = len(pts)
    rgb, cut, err = np.zeros((K, 3)), np.zeros(K), np.zeros(K)
    lobe = pm.glossy | pm.mirror
    if depth > s.glossy_bounces or not np.any(lobe):
        return rgb, cut, err, 0
    S = max(1, s.glossy_samples or 1)
    idx = np.nonzero(lobe)[0]
    if depth == 1:
        count = np.where(pm.mirror[idx], 1, S)
        owner = np.repeat(idx, count)
        first = np.cumsum(count) - count
        path_no = np.arange(len(owner)) - np.repeat(first, count)
        share = 1.0 / np.repeat(count, count)
    else:
        owner, path_no, share = idx, path[idx], np.ones(len(idx))
    pixels = ctx.tile_pixels[pts.pixel[owner]]
    u = sampling.pixel_random(s.seed, f"glossy/{ctx.sample}/{depth}", pixels, 2 * S)
    u = np.stack([u[np.arange(len(owner)), 2 * path_no], u[np.arange(len(owner)), 2 * path_no + 1]], 1)
    sub = pm.take(owner)
    wi, thr = sample_lobe(sub, pts.wo[owner], u, pts.Ng[owner].astype(np.float64))
    live = np.nonzero(np.any(thr > 0, axis=1))[0]
    if len(live) == 0:
        return rgb, cut, err, 0
    owner, path_no, share, wi, thr = owner[live], path_no[live], share[live], wi[live], thr[live]
    mirror = sub.mirror[live]
    eps = ctx.tracer.epsilon
    o = (pts.P[owner] + pts.Ng[owner] * eps).astype(np.float32)
    d = wi.astype(np.float32)
    prim, dist, bu, bv = ctx.tracer.intersect(o, d)
    hit, ys = shade_hits(ctx.scene, prim, bu, bv, o, d, dist)
    L = np.zeros((len(o), 3))
    rays = len(o)
    if len(ys):
        ys.pixel, at = pts.pixel[owner[ys.pixel]], ys.pixel  # pixel of the tile; path of this level
        pm_y = ctx.materials.shading(ys.material, ys.N, ys.wo, ys.Ng)
        c, cs, e = np.zeros((len(ys), 3)), np.zeros(len(ys)), np.zeros(len(ys))
        lit = np.nonzero(pm_y.glossy | np.any(pm_y.kd > 0, axis=1))[0]  # a pure mirror reflects no light
        r = 0
        if len(lit):
            c[lit], cs[lit], e[lit], r = integrate(ys.take(lit), ctx, f"glossy/{ctx.sample}/{depth}")
        c2, cs2, e2, r2 = reflect(ys, pm_y, ctx, integrate, depth + 1, path_no[at])
        L[at] = c + c2
        np.add.at(cut, owner[at], (cs + cs2) * share[at])
        w_y = (thr[at] @ LUMA) * share[at]
        np.add.at(err, owner[at], w_y * (e * (c @ LUMA) + e2))
        rays += r + r2
    if np.any(mirror):  # what a mirror sees directly (direct light, no lobe for it at the point)
        mi = np.nonzero(mirror)[0]
        direct, stopped = seen_lights(ctx.scene, o[mi], d[mi], np.where(hit[mi], dist[mi], np.inf))
        on = np.nonzero(hit[mi])[0]
        if len(on):
            hit_rows = np.searchsorted(np.nonzero(hit)[0], mi[on])
            direct[on] += ctx.materials.emission[ys.material[hit_rows]]
        w = ctx.scene.world
        away = np.nonzero(~hit[mi] & ~stopped)[0]
        if len(away) and w.visible_glossy and not w.is_black:
            direct[away] += w.radiance(d[mi[away]])
        L[mi] += direct
    np.add.at(rgb, owner, thr * L * share[:, None])
    return rgb, cut, err, rays
