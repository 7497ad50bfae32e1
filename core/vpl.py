"""Indirect light as virtual point lights (instant radiosity, Keller 1997).

Light paths start on every light source, as many as its share of the power. Each path carries
flux Φ (RGB, watts). Where it hits a surface it leaves an oriented VPL there: the surface
reflects Φ diffusely, a Lambertian emitter of intensity Φ ⊙ kd / π along its normal. The path
then continues in a cosine-distributed direction with flux Φ ⊙ kd / q, surviving Russian
roulette with probability q = max(kd) (at most 1, at least 5%). A VPL at the k-th hit lights the
scene with k-bounce indirect light, so paths stop after the scene's diffuse bounce count.

Glossy transport of indirect light is not modelled, on either end, which is what Cycles renders
with Glossy bounces at 0: a VPL is left by the diffuse part of a surface only, and at a glossy
*receiver* with glossy bounces left VPL light is reflected by the diffuse lobe only (direct light
still gets the full BRDF; the eye paths of glossy.py bring the rest), but by rough dielectric
lobes, which take no eye paths; with none left, as Cycles lets it in there: along its diffuse
draws, weighed by both lobes (`materials.indirect_share`). This also keeps VPLs free of the
glossy spikes a point light makes on a shiny surface.

Emission per source (power into the scene, as `lights.source_powers`):
- point / spot: from its centre, uniform over the sphere (a spot within its cone, times the mask);
- area light: uniform over its shape, cosine-distributed about its normal;
- emissive triangles: ∝ power, either face, cosine-distributed;
- sun, world, environment map: parallel rays through a disk of the scene's bounding radius
  perpendicular to the direction, flux = radiance × disk area / pdf.
"""
from __future__ import annotations

import numpy as np

from . import sampling
from .textures import emission_at, triangle_emission
from .lights import LightSet, allocate, source_key, source_powers, spot_attenuation, EnvironmentDistribution

MIN_SURVIVAL = 0.05


def _point_paths(src, n, gen):
    pos = np.asarray(src.position, np.float64)
    power = np.asarray(src.power, np.float64)
    uv = sampling.r2(n, gen)
    if src.spot_axis is not None and src.spot_size < np.pi - 1e-6:
        cos_half = float(np.cos(src.spot_size / 2))
        local = sampling.square_to_cone(uv, cos_half)
        d = local @ sampling.frame_from(src.spot_axis).T
        smooth = 1.0 / max((1 - cos_half) * src.spot_blend, 1e-6)
        att = spot_attenuation(local[:, 2], cos_half, smooth)
        solid = 2 * np.pi * (1 - cos_half)
        flux = power[None] / (4 * np.pi) * (solid / n) * att[:, None]
    else:
        d = sampling.square_to_sphere(uv)
        flux = np.tile(power / n, (n, 1))
    return np.tile(pos, (n, 1)), d, flux


def _area_paths(src, n, gen):
    uv = sampling.r2(n, gen)
    local = sampling.square_to_disk(uv) * 0.5 if src.shape in ("DISK", "ELLIPSE") else uv - 0.5
    p = (np.asarray(src.position, np.float64) + local[:, :1] * np.asarray(src.axis_u)
         + local[:, 1:] * np.asarray(src.axis_v))
    normal = np.tile(np.asarray(src.normal, np.float64), (n, 1))
    d = sampling.cosine_hemisphere(gen.random((n, 2)), normal)
    return p, d, np.tile(np.asarray(src.power, np.float64) / n, (n, 1))


def _emissive_paths(scene, tris, n, gen):
    v = scene.vertices[tris].astype(np.float64)
    cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(2 * area, 1e-30)[:, None]
    L = triangle_emission(scene, tris)
    weight = area * L.mean(axis=1)
    pick = sampling.stratified_choice(weight, n, gen)
    b = sampling.square_to_triangle(gen.random((n, 2)))
    vp = v[pick]
    p = vp[:, 0] + b[:, :1] * (vp[:, 1] - vp[:, 0]) + b[:, 1:] * (vp[:, 2] - vp[:, 0])
    side = np.where(gen.random(n) < 0.5, -1.0, 1.0)[:, None]
    d = sampling.cosine_hemisphere(gen.random((n, 2)), normal[pick] * side)
    prob = weight[pick] / weight.sum()
    Lp = emission_at(scene.materials, scene.corner_data(), scene.material[tris[pick]], tris[pick], b)
    # Each face emits π·L·area; a face is chosen with probability 1/2.
    flux = 2 * np.pi * Lp * (area[pick] / (n * prob))[:, None]
    return p, d, flux


def _parallel_paths(scene, towards, radiance_area, gen):
    """Rays arriving from unit directions `towards` (n, 3) through a disk of the scene's radius."""
    lo, hi = scene.bounds()
    c = (lo + hi) / 2
    R = max(float(np.linalg.norm(hi - lo)) / 2, 1e-3)
    n = len(towards)
    disk = sampling.square_to_disk(gen.random((n, 2))) * R
    frames = np.cross(np.where(np.abs(towards[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]), towards)
    frames /= np.linalg.norm(frames, axis=1, keepdims=True)
    other = np.cross(towards, frames)
    o = c + towards * (2 * R) + disk[:, :1] * frames + disk[:, 1:] * other
    return o, -towards, radiance_area * (np.pi * R * R)


def _sun_paths(scene, src, n, gen):
    if src.angle > 0:
        local = sampling.square_to_cone(sampling.r2(n, gen), float(np.cos(src.angle / 2)))
        d = local @ sampling.frame_from(src.direction).T
    else:
        d = np.tile(np.asarray(src.direction, np.float64), (n, 1))
    return _parallel_paths(scene, d, np.tile(np.asarray(src.strength, np.float64) / n, (n, 1)), gen)


def _world_paths(scene, world, n, gen):
    if world.image is not None:
        d, L, pdf = EnvironmentDistribution(world).sample(n, gen)
        return _parallel_paths(scene, d, L / (pdf[:, None] * n), gen)
    d = sampling.square_to_sphere(sampling.r2(n, gen))
    power = np.tile(np.asarray(world.color, np.float64) * 4 * np.pi / n, (n, 1))
    return _parallel_paths(scene, d, power, gen)


def starts(scene, n_paths: int):
    """Light paths per source, ∝ its power: (kind, source, paths, the source's key)."""
    sources = source_powers(scene)
    if not sources or n_paths < 1:
        return []
    counts = allocate([s[2] for s in sources], [True] * len(sources), n_paths)
    return [(kind, src, n, source_key(scene, kind, src)) for (kind, src, _, _), n in zip(sources, counts)]


def emit(scene, plan, seed: int, purpose: str):
    """Light-path starts of `plan` (`starts`): origins, unit directions, flux (RGB). Each source
    draws from its own stream (its key), so path k of a source starts the same way whatever the
    other sources are; for points, area lights, suns and uniform worlds also whatever the source's
    own path count (prefix-stable draws), while emissive triangles and environment maps stratify
    their choice over the count."""
    out = []
    for kind, src, n, key in plan:
        gen = sampling.rng(seed, key, f"{purpose}/{kind}")
        if kind == "point":
            out.append(_point_paths(src, n, gen))
        elif kind == "area":
            out.append(_area_paths(src, n, gen))
        elif kind == "emission":
            out.append(_emissive_paths(scene, src, n, gen))
        elif kind == "sun":
            out.append(_sun_paths(scene, src, n, gen))
        elif kind == "world":
            out.append(_world_paths(scene, src, n, gen))
    if not out:
        z = np.zeros((0, 3))
        return z, z, z
    return tuple(np.concatenate([o[i] for o in out]) for i in range(3))


def trace(scene, tracer, table, n_paths: int, bounces: int, seed: int,
          purpose: str = "vpl/paths") -> LightSet:
    """Trace n_paths light paths for up to `bounces` diffuse bounces; the VPLs they leave."""
    return trace_plan(scene, tracer, table, starts(scene, n_paths), bounces, seed, purpose)[0]


def trace_plan(scene, tracer, table, plan, bounces: int, seed: int, purpose: str):
    """The VPLs of the light paths of `plan` (`starts`), and how many each source left (list).
    A path's random numbers at each bounce (roulette, direction) are its own — drawn per source
    and indexed by the path, not by its place among the paths still alive — so a path that
    never meets a moved object leaves the same VPLs (flicker, tests/test_stability.py)."""
    f = np.float32
    plan = [p for p in plan if p[2] > 0]
    if bounces < 1 or not plan or tracer.triangle_count == 0:
        return LightSet(), [0] * len(plan)
    o, d, flux = emit(scene, plan, seed, purpose)
    source = np.repeat(np.arange(len(plan)), [n for _, _, n, _ in plan])
    path = np.arange(len(o))
    pos, nrm, inten, left = [], [], [], []
    eps = tracer.epsilon
    for b in range(bounces):  # a loop over bounce depth, vectorised over paths
        if len(o) == 0:
            break
        U = np.concatenate([sampling.rng(seed, key, f"{purpose}/{kind}/{b}").random((n, 3))
                            for kind, _, n, key in plan])
        prim, dist, bu, bv = tracer.intersect(o.astype(f), d.astype(f))
        hit = prim >= 0
        o, d, flux, prim, dist, path = o[hit], d[hit], flux[hit], prim[hit], dist[hit], path[hit]
        bary = np.stack([bu[hit], bv[hit]], 1)
        p = o + d * dist[:, None].astype(np.float64)
        tri = scene.vertices[prim].astype(np.float64)
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        n[np.sum(n * d, axis=1) > 0] *= -1  # face the arriving path
        kd = table.diffuse_albedo(scene.material[prim], prim, bary).astype(np.float64)
        keep = np.any(kd > 0, axis=1) & np.any(flux > 0, axis=1)
        pos.append(p[keep])
        left.append(source[path[keep]])
        nrm.append(n[keep])
        inten.append(flux[keep] * kd[keep] / np.pi)
        q = np.clip(kd.max(axis=1), MIN_SURVIVAL, 1.0)
        u = U[path]
        survive = keep & (u[:, 0] < q)
        o = p[survive] + n[survive] * eps
        d = sampling.cosine_hemisphere(u[survive, 1:], n[survive])
        flux = flux[survive] * kd[survive] / q[survive, None]
        path = path[survive]
    counts = np.bincount(np.concatenate(left), minlength=len(plan)).tolist() if left else [0] * len(plan)
    if not pos:
        return LightSet(), counts
    I = np.concatenate(inten)
    return LightSet(ori_pos=np.concatenate(pos).astype(f), ori_normal=np.concatenate(nrm).astype(f),
                    ori_I=I.astype(f), ori_indirect=np.ones(len(I), f)), counts


PILOT_PATHS = 2000  # light paths of the pilot that measures VPLs per path, in all
PILOT_LEAST = 64  # and per source at least (or its whole share, if smaller)


def build(scene, tracer, table, count: int, bounces: int, seed: int) -> LightSet:
    """About `count` VPLs, shared among the sources ∝ power: a pilot of each source's light
    paths measures its VPLs per path, then each source traces the paths that yield its share on
    average. Per source, so a light that moves (or hides in a closed box) does not change the
    other sources' VPLs (flicker, tests/test_stability.py)."""
    if count < 1 or bounces < 1:
        return LightSet()
    share = [p for p in starts(scene, count) if p[2] > 0]
    pilot = [(k, src, min(n, max(PILOT_LEAST, n * PILOT_PATHS // count)), key) for k, src, n, key in share]
    _, left = trace_plan(scene, tracer, table, pilot, bounces, seed, "vpl/pilot")
    plan = [(k, src, max(1, int(round(n * m / max(c, 1e-3 * m)))), key)
            for (k, src, n, key), (_, _, m, _), c in zip(share, pilot, left)]
    return trace_plan(scene, tracer, table, plan, bounces, seed, "vpl/paths")[0]
