"""Glossy and mirror reflections: eye paths through the specular lobes (Cycles' Glossy bounces).

Light reaches a glossy lobe two ways, and each is counted once:

- **direct light** (point lights, and the samples of area lights, emitters, suns and the world)
  through the lights, as the methods evaluate it (the full BRDF; next-event estimation), but
  for sharp lobes (below);
- **indirect light** (what other surfaces reflect) through eye paths: from a shading point with a
  glossy lobe, `samples` directions drawn from the lobe's distribution of visible normals (Heitz
  2018); where a path hits a surface y, y's *reflected* light — every light, by the render's
  method, plus bias compensation — times the path throughput F·G2/G1 (the BRDF × cosine over
  the pdf) is added, over the samples. y's own emission is direct light and is not added. At a y
  with a glossy lobe the path goes on (one direction), up to the scene's glossy bounces. VPL
  light reaches a glossy lobe through its diffuse part only (vpl.py), so VPLs never count
  glossy indirect light a second time — except at a **rough** lobe (below), and where no glossy
  bounce is left (the camera's vertex at Glossy 0, a path's last): there Cycles' diffuse draws
  alone bring indirect light, weighed by both lobes (`materials.indirect_share`).
- a **rough** lobe (a dielectric one, no metal in it, with GGX α ≥ `rough_alpha`, automatic
  0.25 = roughness 0.5; only with glossy bounces) takes no eye paths: the VPLs light its glossy
  part as they light its diffuse part, in every method and in the bounds (`bounds.ROUGH`), so
  its indirect light is counted once, by the VPLs. Measured (`bench/rough_line.py`: a room lit
  only indirectly, plastic and metal spheres at roughness 0.3–0.8, against Cycles): on plastic
  the VPLs' error falls below the paths' from roughness 0.5 (2.65% / 1.85% / 2.27% at 0.5 / 0.6
  / 0.8 against 2.85% / 2.84% / 3.29%; at 0.3 / 0.4 3.03% / 3.05% against 2.50% / 2.93%), the
  mean ~1% lower. Metals stay with paths: lit by VPLs they came out 22–27% dark at every
  roughness — in Cycles a glossy bounce does not use up a diffuse one, so a glossy lobe sees one
  diffuse bounce deeper than the VPLs reach; a dielectric lobe's few % make that ~1%.
- a **mirror** (α² ≤ 1e-7) has no lobe for lights (Cycles evaluates none either), so its one
  path (the mirror direction, throughput F) also adds what it sees directly: emitting surfaces,
  area lights' shapes, point lights with a radius (a disk of radiance P/(4π²r²) facing the
  path), the disk of a sun with an angle, and the world — each as its glossy ray visibility
  says. A point light of radius 0 and a sun of angle 0 stay invisible, as in Cycles.
- a **sharp** lobe (GGX α below `sharp_alpha`, automatic 0.01 = roughness 0.1; measured in
  auto.py) is narrower than the spacing of an area light's samples: through the lights its
  highlight is a few points, each a spike. So where its paths go on (depth ≤ glossy bounces)
  it is treated as a mirror with a lobe: its paths add what they see directly, and the lights
  reach it through the diffuse lobe only — except lights no ray can see (a point light of
  radius 0, a sun of angle 0, Glossy visibility off), which reach the lobe by brute force
  (`unseen_specular`; each is one light — with more than UNSEEN_MAX of them, as under a world
  hidden from glossy rays, the render has no sharp lobes). At the last depth a sharp lobe is a
  glossy lobe. Past the camera's vertex the line is `path_sharp_alpha` (automatic: every lobe,
  auto.py): there a vertex's light is averaged over its pixel's paths, and rays are cheaper than
  a cut; a point the camera sees through mirrors only keeps the camera's line (`sharp_line`).
- **sight rays**: what a glossy camera point sees directly through mirrors and sharp lobes (a
  polished floor seeing a light's shape in a mirror, a sharp lobe seeing an area light) is
  the noisiest part of its paths and the cheapest: rays, no cut. `sight` estimates it with its
  own `sight_samples` directions per point (automatic: 16 per path), following each through
  mirrors and sharp lobes; the eye paths from that point leave that part out (`quiet`). Deeper
  glossy vertices get sight_samples / samples rays each (one path's share).
- **a second round** (adaptive.py): where a camera point's neighbours' paths or sight rays
  were noisy, it takes more of each (`reflect`'s and `sight`'s `more`; a mirror's, at the point
  it shows), and its estimate is the mean over both rounds.
- **primary points**: what the camera sees through mirrors only is sampled as the camera's own
  points are (`samples` paths, all the sight rays): a mirror's path is one direction, so one
  path at the sphere it shows would leave those pixels samples-times noisier.

Cost: every path vertex is one more shading point for the method (a cut, a column sum, a row
of brute force), so a glossy pixel costs about 1 + samples pixels — less with lightcuts, whose
vertex cuts are judged by ε of the pixel's light over the path's throughput (`reflect`): a
dielectric's paths carry a few % of what they meet, so their cuts can be coarse (glossy scene at
the defaults: 137 s → 80 s, relative RMSE 6.14% both; reflections 59 s → 42 s, 33.8% both).
Multidimensional lightcuts takes every vertex as a gather point instead (`collect`): a pixel's
vertices share one cut (mdlc.py).
Path sampling noise is not in
the Error AOV: each vertex's own error (the lightcuts certificate of its cut, MRCS's estimate)
is added, weighted by its throughput, to the pixel's.
"""
from __future__ import annotations

from contextlib import contextmanager
from types import SimpleNamespace

import numpy as np

from . import sampling
from .camera import shade_hits
from .lighttree import LUMA
from .brute import visible_pairs
from .lights import incident_pairs, intensities, spot_attenuation
from .materials import glossy_term, lobe_fresnel, smith_lambda
from .textures import emission_at

SIGHT_RAYS_PER_BATCH = 1 << 18  # sight rays traced together: (rays, 3) arrays of a few MB


def sample_lobe(pm, wo: np.ndarray, u: np.ndarray, Ng: np.ndarray | None = None, weights: bool = True):
    """A direction wi (K, 3) per point from its specular lobe and the throughput (K, 3) it
    carries: lobe × cosine / pdf. Glossy lobes: GGX's visible normals (Heitz 2018), throughput
    F_w(wo·h) · G2/G1(wo) (D and the cosines cancel); mirrors: the mirror direction, F_w(wo·N).
    u (K, 2) in [0, 1), or (K, E, 2) for E directions per point (then (K, E, 3) out; the frames
    are built once per point); Ng (K, 3) the geometric normals, if any. Points with neither
    lobe, and directions below the lobe's normal or the face, get throughput 0. weights=False:
    (wi, whether the direction is valid) only, for rays whose throughput most callers never
    need."""
    flat = u.ndim == 2
    u = u[:, None] if flat else u
    N = pm.n_spec.astype(np.float64)
    wo = np.asarray(wo, np.float64)
    t, b = sampling.tangent_frames(N)
    # per component, not stacked (K, E, 3) arrays: a third less time for paths' single directions,
    # a third of it for sight rays' many (bench: 500K paths 190 → 126 ms, 1M rays 104 → 35 ms)
    l0, l1, l2 = (np.einsum("kd,kd->k", wo, x) for x in (t, b, N))  # wo in the frame
    a = np.where(pm.mirror, 0.0, pm.alpha.astype(np.float64))
    v0, v1, v2 = a * l0, a * l1, l2
    inv = 1 / np.maximum(np.sqrt(v0 * v0 + v1 * v1 + v2 * v2), 1e-30)
    v0, v1, v2 = v0 * inv, v1 * inv, v2 * inv
    lensq = v0 * v0 + v1 * v1
    inv = 1 / np.sqrt(np.maximum(lensq, 1e-30))
    deg = lensq <= 1e-20
    t10, t11 = np.where(deg, 1.0, -v1 * inv), np.where(deg, 0.0, v0 * inv)  # t1 = (t10, t11, 0)
    t20, t21, t22 = -v2 * t11, v2 * t10, v0 * t11 - v1 * t10  # t2 = v × t1
    if not weights:  # directions for rays only: float32 halves the memory traffic of (K, E)
        t, b, N = (x.astype(np.float32) for x in (t, b, N))
        l0, l1, l2, a, v0, v1, v2, t10, t11, t20, t21, t22 = (x.astype(np.float32) for x in (
            l0, l1, l2, a, v0, v1, v2, t10, t11, t20, t21, t22))
        u = u.astype(np.float32)
    col = lambda x: x[:, None]  # noqa: E731  (K,) → (K, 1), against the (K, E) samples
    r, phi = np.sqrt(u[..., 0]), np.float32(2 * np.pi) * u[..., 1]  # (K, E) from here on
    p1, p2 = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1 + col(v2))
    p2 = (1 - s) * np.sqrt(np.maximum(1 - p1 * p1, 0)) + s * p2
    p3 = np.sqrt(np.maximum(1 - p1 * p1 - p2 * p2, 0))
    n0 = p1 * col(t10) + p2 * col(t20) + p3 * col(v0)
    n1 = p1 * col(t11) + p2 * col(t21) + p3 * col(v1)
    n2 = p2 * col(t22) + p3 * col(v2)
    m0, m1, m2 = col(a) * n0, col(a) * n1, np.maximum(n2, 0)
    inv = 1 / np.maximum(np.sqrt(m0 * m0 + m1 * m1 + m2 * m2), 1e-30)
    mir = col(pm.mirror)
    m0, m1, m2 = np.where(mir, 0, m0 * inv), np.where(mir, 0, m1 * inv), np.where(mir, 1, m2 * inv)  # N
    c = col(l0) * m0 + col(l1) * m1 + col(l2) * m2
    w0, w1, w2 = 2 * c * m0 - col(l0), 2 * c * m1 - col(l1), 2 * c * m2 - col(l2)
    wi = (w0[..., None] * t[:, None] + w1[..., None] * b[:, None] + w2[..., None] * N[:, None])
    lobe = pm.glossy | pm.mirror | getattr(pm, "sharp", False)
    ok = col(lobe) & (w2 > 0) & col(l2 > 0)
    if Ng is not None:  # below the face itself: the path would leave through it
        g = np.asarray(Ng, wi.dtype)
        ok &= wi[..., 0] * col(g[:, 0]) + wi[..., 1] * col(g[:, 1]) + wi[..., 2] * col(g[:, 2]) > 0
    if not weights:
        return (wi[:, 0], ok[:, 0]) if flat else (wi, ok)
    a2 = col(a * a)
    lam_o = smith_lambda(col(l2), a2)
    lam_i = smith_lambda(np.maximum(w2, 1e-12), a2)
    gg = np.where(mir, 1.0, (1 + lam_o) / (1 + lam_o + lam_i))
    F = lobe_fresnel(pm, np.clip(c, 0, 1))
    thr = np.where(ok[..., None], F * gg[..., None], 0.0)
    return (wi[:, 0], thr[:, 0]) if flat else (wi, thr)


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


def _seen(ctx, o, d, hit, dist, prim, bary):
    """What rays o + t·d leaving a mirror see directly (K, 3): light shapes, the emission of the
    surface they hit (on triangles `prim` at `bary`, per hit in hit order) and the world where
    they escape."""
    direct, stopped = seen_lights(ctx.scene, o, d, np.where(hit, dist, np.inf))
    direct[hit] += emission_at(ctx.scene.materials, ctx.materials.scene_data, ctx.scene.material[prim],
                               prim, bary)
    w = ctx.scene.world
    away = np.nonzero(~hit & ~stopped)[0]
    if len(away) and w.visible_glossy and not w.is_black:
        direct[away] += w.radiance(d[away])
    return direct


@contextmanager
def sharpening(ctx, depth: int):
    """Shade the vertices of path depth `depth` with sharp lobes where their paths go on (depth ≤
    glossy bounces): there a lobe narrower than `sharp_alpha` (at the camera's vertex) or
    `path_sharp_alpha` (deeper) takes the lights that rays can see from its paths instead (see the
    module's note); at the last depth every lobe takes them all."""
    table = ctx.materials
    before = table.sharp_alpha, table.rough_alpha, table.exhausted
    s = ctx.settings
    line = s.sharp_alpha if depth <= 1 or s.path_sharp_alpha is None else s.path_sharp_alpha
    table.sharp_alpha = (line or 0.0) if depth <= s.glossy_bounces else 0.0
    # without glossy bounces no lobe takes indirect light (Cycles' Glossy 0): none is rough
    table.rough_alpha = s.rough_alpha if s.glossy_bounces and s.rough_alpha else np.inf
    # past the last glossy bounce indirect light arrives along the diffuse lobe's draws only
    table.exhausted = depth > s.glossy_bounces  # (materials.indirect_share)
    try:
        yield
    finally:
        table.sharp_alpha, table.rough_alpha, table.exhausted = before


UNSEEN_MAX = 1024  # more lights that no ray sees (a world hidden from glossy rays): no sharp lobes
UNSEEN_PATH_MAX = 16  # more than these: path vertices keep the camera's line (each would sum them all)
UNSEEN_PAIRS = 1 << 18  # (sharp point, unseen light) pairs evaluated together


def count_unseen(ls) -> int:
    """How many lights no glossy ray can see (`unseen_specular`)."""
    return int(np.sum(ls.omni_unseen > 0) + np.sum(ls.dir_unseen > 0)
               + np.sum((ls.ori_unseen > 0) & (ls.ori_indirect == 0)))


def any_unseen(ls) -> bool:
    """Whether any light is one no glossy ray can see (`unseen_specular`)."""
    return bool(np.any(ls.omni_unseen) or np.any(ls.dir_unseen)
                or np.any((ls.ori_unseen > 0) & (ls.ori_indirect == 0)))


def unseen_specular(pts, pm, ctx):
    """The sharp lobes' light from the lights no ray can see (point lights of radius 0, suns of
    angle 0, Glossy visibility off): rgb (K, 3) and the shadow rays, every such light at every
    sharp point (they are few: each is one light)."""
    rgb = np.zeros((len(pts), 3))
    sharp = np.nonzero(pm.sharp)[0]
    if not len(sharp):
        return rgb, 0
    ls, rays = ctx.lights, 0
    ps = pm.take(sharp)
    ps.glossy = np.ones(len(sharp), bool)
    kinds = (("omni", ls.omni_unseen), ("oriented", ls.ori_unseen), ("directional", ls.dir_unseen))
    for kind, unseen in kinds:
        lights = np.nonzero(unseen > 0)[0]
        if kind == "oriented":
            lights = lights[ls.ori_indirect[lights] == 0]
        if not len(lights):
            continue
        step = max(1, UNSEEN_PAIRS // len(lights))
        for a in range(0, len(sharp), step):  # batches of about UNSEEN_PAIRS pairs
            rows = np.arange(a, min(a + step, len(sharp)))
            rays += _unseen_batch(pts, ps, sharp, rows, kind, lights, ctx, rgb)
    return rgb, rays


def _unseen_batch(pts, ps, sharp, rows, kind, lights, ctx, rgb):
    """`unseen_specular` for the sharp points `sharp[rows]` (ps: their materials) and `lights` of
    one kind, added into rgb; returns the shadow rays cast."""
    ls = ctx.lights
    k = np.repeat(rows, len(lights))
    li = np.tile(lights, len(rows))
    wi, dist, G = incident_pairs(ls, kind, li, pts.P[sharp[k]], ctx.far)
    f = glossy_term(ps.take(k), pts.wo[sharp[k]], wi[:, None, :])[:, 0] * G[:, None]
    live = np.nonzero(np.any(f > 0, axis=1))[0]
    if not len(live):
        return 0
    nl = ls.ori_normal[li[live]] if kind == "oriented" else None
    vis = visible_pairs(ctx, pts, sharp[k[live]], wi[live], dist[live], light_normal=nl)
    I = intensities(ls, kind, slice(None))[li[live]].astype(np.float64)
    np.add.at(rgb, sharp[k[live]], f[live] * I * vis[:, None])
    return len(live)


def _seeing_materials(ctx):
    """(M,) bool: materials whose lobes see light directly along their paths (mirrors, and lobes
    that are sharp at the current `sharp_alpha`)."""
    t = ctx.materials
    return t.mirror | (t.glossy & (t.alpha < t.sharp_alpha))


def sight(pts, pm, idx, ctx, depth: int = 1, rays_each: int | None = None, path=None, moments=None,
          more: bool = False):
    """Light seen directly from glossy points `idx` at path depth `depth` (K, 3), and the rays
    cast: `rays_each` (default `sight_samples`) lobe directions per point — per path, numbered
    `path` (K,), where a pixel has several such points — each followed while it meets lobes that
    see light directly (mirrors, sharp lobes; their own lobe directions), up to the glossy bounces.
    Along each ray from such a lobe — and from the point itself if its lobe is sharp — what the
    ray sees is added: light shapes, emitters, the world. This is the noisiest part of a glossy
    path (a polished floor sees a light's shape in a mirror along few directions) and the
    cheapest (rays only, no cut), so it gets its own, larger, sample count; the eye paths
    (`reflect`) leave it out. `moments` (K, 2), when given, gets each point's Σx and Σx² over its
    rays, x a ray's luminance (adaptive.py); `more`: rays of a second round, their random numbers
    apart from the first's."""
    s = ctx.settings
    E = s.sight_samples if rays_each is None else rays_each
    out = np.zeros((len(pts), 3))
    if not len(idx) or not E:
        return out, 0
    with sharpening(ctx, depth + 1):
        seeing_mat = _seeing_materials(ctx)
    if not np.any(pm.sharp[idx]) and (s.glossy_bounces - depth < 1 or not np.any(seeing_mat)):
        return out, 0
    rays = 0
    step = max(1, SIGHT_RAYS_PER_BATCH // E)
    for a in range(0, len(idx), step):  # batches of about SIGHT_RAYS_PER_BATCH rays
        rays += _sight_batch(pts, pm, idx[a:a + step], ctx, out, depth, E, path, moments, more)
    return out, rays


def _sight_batch(pts, pm, idx, ctx, out, depth, E, path, moments=None, more=False):
    """`sight` for points idx (at path depth `depth`, E rays each), added into out (and their
    moments); returns the rays cast."""
    s = ctx.settings
    purpose = f"glossy-sight/{ctx.sample}" + (f"/at{depth}" if depth > 1 else "") + ("/more" if more else "")
    pixels = ctx.tile_pixels[pts.pixel[idx]]
    if path is None:
        u = sampling.pixel_random(s.seed, purpose, pixels, 2 * E)
    else:  # one set of E per path: columns path·E … path·E + E − 1 of the pixel's
        j = (np.asarray(path[idx], np.int64)[:, None] * E + np.arange(E)).ravel()
        u = sampling.pixel_random_pair(s.seed, purpose + "/paths", np.repeat(pixels, E), j)
    u = u.reshape(len(idx), E, 2)
    lobe = SimpleNamespace(n_spec=pm.n_spec[idx], alpha=pm.alpha[idx], mirror=pm.mirror[idx],
                           glossy=pm.glossy[idx] | pm.sharp[idx])
    wi, ok = sample_lobe(lobe, pts.wo[idx], u, pts.Ng[idx], weights=False)
    at_point, k = np.nonzero(ok)
    owner, wi, u = idx[at_point], wi[at_point, k], u[at_point, k]
    per_ray = np.zeros((len(idx), E)) if moments is not None else None
    wo, Ng = pts.wo[owner], pts.Ng[owner].astype(np.float64)
    o = pts.P[owner].astype(np.float64)
    thr = None  # the first segment's throughput: only for the rays that need it
    sees = pm.sharp[owner]  # whether what each ray meets is this term's light
    rays = 0
    for bounce in range(1, s.glossy_bounces - depth + 2):
        if thr is not None:
            live = np.nonzero(np.any(thr > 0, axis=1))[0]
            owner, wi, thr, o, Ng, sees, k, at_point = (x[live] for x in (owner, wi, thr, o, Ng, sees, k,
                                                                         at_point))
        if not len(owner):
            break
        ro, rd = (o + Ng * ctx.tracer.epsilon).astype(np.float32), wi.astype(np.float32)
        prim, dist, bu, bv = ctx.tracer.intersect(ro, rd)
        rays += len(ro)
        hit = prim >= 0
        go_on = np.zeros(len(ro), bool)
        if depth + bounce <= s.glossy_bounces:
            with sharpening(ctx, depth + bounce):
                go_on[hit] = _seeing_materials(ctx)[ctx.scene.material[prim[hit]]]
        if thr is None:
            need = np.nonzero(sees | go_on)[0]
            thr = np.zeros((len(ro), 3))
            thr[need] = sample_lobe(pm.take(owner[need]), wo[need], u[need], Ng[need])[1]
        if np.any(sees):
            w = np.nonzero(sees)[0]
            ph = hit[w]
            seen = _seen(ctx, ro[w], rd[w], ph, dist[w], prim[w][ph], np.stack([bu[w][ph], bv[w][ph]], 1))
            np.add.at(out, owner[w], thr[w] * seen / E)
            if per_ray is not None:
                np.add.at(per_ray, (at_point[w], k[w]), (thr[w] * seen) @ LUMA)
        at = np.nonzero(go_on)[0]
        if not len(at):
            break
        _, ys = shade_hits(ctx.scene, prim[at], bu[at], bv[at], ro[at], rd[at], dist[at], shadows=False)
        with sharpening(ctx, depth + bounce):
            pm_y = ctx.materials.shade(ys)
        Ng = ys.Ng.astype(np.float64)
        owner, k, at_point = owner[at], k[at], at_point[at]
        uy = sampling.pixel_random_pair(s.seed, f"{purpose}/{bounce}",
                                        ctx.tile_pixels[pts.pixel[owner]], k)
        wi, t = sample_lobe(pm_y, ys.wo, uy, Ng)
        thr, o = thr[at] * t, ys.P.astype(np.float64)
        sees = pm_y.mirror | pm_y.sharp
    if per_ray is not None:
        moments[idx] += np.stack([per_ray.sum(axis=1), (per_ray * per_ray).sum(axis=1)], axis=1)
    return rays


def _deeper(collect, owner, weight):
    """`reflect`'s `collect` for the next depth's vertices (None for None): their owners and
    weights carried back to the points this depth's paths left, `owner` and `weight` per path."""
    if collect is None:
        return None
    return lambda q, pm_q, o, w, purpose: collect(q, pm_q, owner[o], w * weight[o], purpose)


def reflect(pts, pm, ctx, integrate, depth: int = 1, path=None, quiet=None, light=None, primary=None,
            more=None, moments=None, collect=None):
    """Glossy indirect light at points `pts` (with `pm` their materials, shaded at this depth):
    rgb (K, 3), the cut sizes of the path vertices (K,), their throughput-weighted absolute
    errors (K,) and the rays cast. `integrate(points, ctx, purpose)` shades a vertex (the
    method, plus compensation); depth 1 is the camera's vertex. A *primary* point — the camera's,
    or one the camera sees through mirrors only (`primary`, (K,) bool; None: all, at depth 1) —
    takes `samples` paths per glossy lobe, one per mirror, and its sight rays (`sight`): a mirror's
    path is one direction, so what it shows is sampled as the camera would sample it (in the
    reflections scene the spheres seen in the mirror were the noisiest pixels, one path each);
    other vertices continue each path once. `path` (K,) is each point's path number within its
    pixel (None at depth 1), which keeps every path's random numbers its own; `quiet` (K,) where
    what a point's path sees directly is counted by an earlier point's sight rays instead.
    `light` (K,): the luminance each point's pixel is judged by, in the point's units (its own
    estimate at the camera); a vertex's cut is refined to ε of its pixel's light over the path's
    throughput, so each depth's cuts add at most ε of the pixel's light over all its paths, not
    ε of each vertex's own light.

    For a second round (adaptive.py), `moments` is a dict of (K, …) arrays filled for the primary
    points — and, through a mirror, for the camera point that sees them (× the mirror's
    throughput): "paths" their paths' mean light, "seen" their sight rays' mean light, "path" and
    "sight" Σx and Σx² over those samples (x a sample's luminance), "cut" the paths' vertices' mean
    cut. `more` (a namespace of (K,) `paths` and `sight` counts and the first round's `first`
    paths) makes this call that second round: primary points take those many more paths and sight
    rays (numbered after the first round's), a mirror's path adds none of its own light, and only
    `moments` holds the result.

    `collect(points, materials, owner, weight, purpose)`, when given, takes this depth's vertices
    instead of `integrate` (which may then be None): multidimensional lightcuts clusters them
    with their pixel's gather points (mdlc.py), `weight` (n, 3) their throughput × path share and `owner` the point each
    leaves; it returns what the cut will not count (rgb, rays). Deeper vertices go to it too,
    their weight the whole path's and `owner` the point at this depth their path left."""
    s = ctx.settings
    K = len(pts)
    rgb, cut, err = np.zeros((K, 3)), np.zeros(K), np.zeros(K)
    seeing = pm.mirror | pm.sharp  # lobes whose paths add the light they see directly
    lobe = (pm.glossy & ~pm.rough) | seeing  # a rough lobe takes its light from the VPLs
    if depth > s.glossy_bounces or not np.any(lobe):
        return rgb, cut, err, 0
    S = max(1, s.glossy_samples or 1)
    primary = np.ones(K, bool) if primary is None else primary
    quiet = np.zeros(K, bool) if quiet is None else quiet
    idx = np.nonzero(lobe)[0]
    # sight rays: a primary point's, and fewer (one path's share) at every other vertex whose
    # light seen through mirrors would otherwise be one path's; their paths leave that light out
    # (a sharp lobe on a quiet path is already followed by the rays that made it quiet)
    mine = ((pm.glossy & ~pm.rough) | (pm.sharp & ~quiet)) & bool(s.sight_samples)  # rough: all VPLs
    if more is None:
        seen, rays = sight(pts, pm, np.nonzero(mine & primary)[0], ctx, depth,
                           moments=None if moments is None else moments["sight"])
    else:  # the second round's sight rays, one batch per count
        seen, rays = np.zeros((K, 3)), 0
        for level in np.unique(more.sight[mine & primary & (more.sight > 0)]):
            got, r = sight(pts, pm, np.nonzero(mine & primary & (more.sight == level))[0], ctx, depth,
                           rays_each=int(level), more=True)
            seen, rays = seen + got, rays + r
    if moments is not None:
        moments["seen"] += seen
    if path is not None and np.any(mine & ~primary):
        seen2, rays2 = sight(pts, pm, np.nonzero(mine & ~primary)[0], ctx, depth,
                             max(1, s.sight_samples // S), path)
        seen, rays = seen + seen2, rays + rays2
    quiet = quiet | mine
    if more is None:
        count = np.where(primary[idx] & ~pm.mirror[idx], S, 1)
    else:  # a mirror's one path again where what it shows takes more
        again = (more.paths[idx] > 0) | (more.sight[idx] > 0)
        count = np.where(primary[idx], np.where(pm.mirror[idx], again, more.paths[idx]), 1).astype(np.int64)
    owner = np.repeat(idx, count)
    start = np.cumsum(count) - count
    path_no = np.arange(len(owner)) - np.repeat(start, count)
    if more is not None:
        path_no = np.where(primary[owner] & ~pm.mirror[owner], path_no + more.first, path_no)
    if path is not None:  # a path going on keeps its number
        path_no = np.where(primary[owner], path_no, path[owner])
    share = 1.0 / np.repeat(count, count)
    quiet_child = mine[owner] | (quiet[owner] & seeing[owner])
    primary_child = primary[owner] & pm.mirror[owner]
    pixels = ctx.tile_pixels[pts.pixel[owner]]
    u = sampling.pixel_random_pair(s.seed, f"glossy/{ctx.sample}/{depth}", pixels, path_no)
    sub = pm.take(owner)
    wi, thr = sample_lobe(sub, pts.wo[owner], u, pts.Ng[owner].astype(np.float64))
    live = np.nonzero(np.any(thr > 0, axis=1))[0]
    if len(live) == 0:
        return rgb + seen, cut, err, rays
    owner, path_no, share, wi, thr = owner[live], path_no[live], share[live], wi[live], thr[live]
    quiet_child, primary_child = quiet_child[live], primary_child[live]
    # a second round's mirror: what it shows is sampled again, not its own light
    again = np.zeros(len(owner), bool) if more is None else primary_child
    direct = seeing[owner] & ~quiet[owner] & ~again
    eps = ctx.tracer.epsilon
    o = (pts.P[owner] + pts.Ng[owner] * eps).astype(np.float32)
    d = wi.astype(np.float32)
    prim, dist, bu, bv = ctx.tracer.intersect(o, d)
    hit, ys = shade_hits(ctx.scene, prim, bu, bv, o, d, dist)
    L = np.zeros((len(o), 3))
    rays += len(o)
    mine_paths = primary[owner] & ~pm.mirror[owner]  # paths whose light is a primary point's estimate
    if len(ys):
        ys.pixel, at = pts.pixel[owner[ys.pixel]], ys.pixel  # pixel of the tile; path of this level
        if light is not None:
            ys.scale = light[owner[at]] / np.maximum(thr[at] @ LUMA, 1e-30)
        pc = primary_child[at]
        if depth + 1 <= s.glossy_bounces and s.path_sharp_alpha != s.sharp_alpha and np.any(pc):
            # what the camera sees through mirrors is sampled as its own points are: its line too
            ys.sharp_line = np.where(pc, s.sharp_alpha or 0.0, s.path_sharp_alpha or 0.0).astype(np.float32)
        with sharpening(ctx, depth + 1):
            pm_y = ctx.materials.shade(ys)
            c, cs, e = np.zeros((len(ys), 3)), np.zeros(len(ys)), np.zeros(len(ys))
            # a pure mirror reflects no light from the lights
            lit = np.nonzero((pm_y.glossy | pm_y.sharp | np.any(pm_y.kd > 0, axis=1)) & ~again[at])[0]
            r = 0
            if len(lit):
                q, purpose = ys.take(lit), f"glossy/{ctx.sample}/{depth}"
                if collect is None:
                    c[lit], cs[lit], e[lit], r = integrate(q, ctx, purpose)
                else:  # the vertices are gather points of their pixels' cut: here only the rest
                    j = at[lit]
                    c[lit], r = collect(q, pm_y.take(lit), owner[j], thr[j] * share[j, None], purpose)
        child_m = child_more = None
        if moments is not None and np.any(pc):
            child_m = {k: np.zeros((len(ys),) + v.shape[1:]) for k, v in moments.items()}
        if more is not None:
            o_at = owner[at]
            child_more = SimpleNamespace(paths=np.where(pc, more.paths[o_at], 0),
                                         sight=np.where(pc, more.sight[o_at], 0), first=more.first)
        deeper = _deeper(collect, owner[at], thr[at] * share[at, None])
        c2, cs2, e2, r2 = reflect(ys, pm_y, ctx, integrate, depth + 1, path_no[at], quiet_child[at], ys.scale,
                                  pc, child_more, child_m, deeper)
        L[at] = c + c2
        np.add.at(cut, owner[at], (cs + cs2) * share[at])
        w_y = (thr[at] @ LUMA) * share[at]
        np.add.at(err, owner[at], w_y * (e * (c @ LUMA) + e2))
        rays += r + r2
        if child_m is not None:  # what a mirror shows is its camera point's to sample again
            j = np.nonzero(pc)[0]
            o_j, t = owner[at[j]], thr[at[j]]
            tl = (t @ LUMA)[:, None]
            for k, f in (("paths", t), ("seen", t), ("path", np.hstack([tl, tl * tl])),
                         ("sight", np.hstack([tl, tl * tl])), ("cut", 1.0)):
                np.add.at(moments[k], o_j, child_m[k][j] * f)
        if moments is not None:
            m = np.nonzero(mine_paths[at])[0]
            np.add.at(moments["cut"], owner[at[m]], ((cs + cs2) * share[at])[m])
    if np.any(direct):  # what a mirror or a sharp lobe sees directly: the lights it has no lobe for
        mi = np.nonzero(direct)[0]
        hit_rows = np.searchsorted(np.nonzero(hit)[0], mi[hit[mi]])
        L[mi] += _seen(ctx, o[mi], d[mi], hit[mi], dist[mi], ys.prim[hit_rows], ys.bary[hit_rows])
    np.add.at(rgb, owner, thr * L * share[:, None])
    if moments is not None:
        m = np.nonzero(mine_paths)[0]
        x = (thr[m] * L[m]) @ LUMA
        np.add.at(moments["paths"], owner[m], (thr * L * share[:, None])[m])
        np.add.at(moments["path"], owner[m], np.stack([x, x * x], axis=1))
    return rgb + seen, cut, err, rays
