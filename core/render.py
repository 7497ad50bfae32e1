"""The one entry point: `render(scene, settings, progress, cancelled) -> Frame`.

Tiles of pixels are traced from the camera; each tile's shading points go to the chosen
integrator with the scene's point lights. Progress and cancellation are checked per tile (and
inside the integrators, per block, so a cancel is honoured within a fraction of a second).
"""
from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, asdict, replace
from types import SimpleNamespace

import numpy as np

from . import (adaptive, auto, brute, cutout, diagnose, glossy, lightcuts, mdlc, memory, motion, mrcs,
               pixel_filter, sampling, vpl, workers)
from .camera import eye_rays, shade_hits
from .frame import Frame
from .lights import build_light_set, LightSet
from .materials import MaterialTable
from .scene import Scene
from .tracer import Tracer, default_threads

# method → what shades a batch of points with it; multidimensional lightcuts renders its tiles
# itself (mdlc.render_tile) and shades the other points (glossy path vertices, compensation)
# with lightcuts
METHODS = {"brute": brute.integrate, "lightcuts": lightcuts.integrate, "mrcs": mrcs.integrate,
           "mdlc": lightcuts.integrate}


class RenderError(Exception):
    """A problem with the scene or the settings, said in one line for the user."""


Cancelled = brute.Cancelled


@dataclass
class Settings:
    """What a render is asked to do. None (and method "auto") = chosen by `auto.resolve` from
    the scene; the stats say what was chosen."""

    method: str = "auto"
    threshold: float = 0.02  # lightcuts' relative error threshold ε
    max_cut: int = 1000
    lights: int | None = None  # the total point-light budget
    bounces: int = 0  # indirect diffuse bounces (0 = direct light only)
    glossy_bounces: int = 0  # glossy bounces of eye paths (glossy.py; 0 = reflections of direct light only)
    glossy_samples: int | None = None  # paths per glossy shading point
    glossy_max_samples: int | None = None  # paths per glossy camera point where they are noisy (adaptive.py)
    sight_samples: int | None = None  # rays per glossy camera point for light seen along its lobe
    sharp_alpha: float | None = None  # GGX α below which a lobe sees lights along its paths (glossy.py)
    path_sharp_alpha: float | None = None  # the same line at a path's later vertices (glossy.py)
    rough_alpha: float | None = None  # GGX α from which VPLs light a lobe and it takes no paths (glossy.py)
    indirect_fraction: float | None = None  # share of the light budget spent on indirect VPLs
    clamp: float | None = None  # VPL clamp: the most cos φ/d² (1/m²) a VPL may give, 0 = off
    compensation: int | None = None  # bias compensation samples per pixel for clamped VPLs (0 = off)
    rows: int = 300  # MRCS
    columns: int = 900  # MRCS
    samples: int | None = None  # gather samples per pixel (automatic: 1; multidimensional lightcuts 32)
    seed: int = 0
    threads: int = 0  # 0 = every core
    processes: bool | None = None  # tiles in worker processes (None: when the render is large enough)
    tile_size: int = 64

    def validate(self) -> "Settings":
        if self.method not in METHODS and self.method != "auto":
            known = ", ".join(["auto"] + sorted(METHODS))
            raise RenderError(f"method {self.method!r} is not available (available: {known})")
        if self.lights is not None and not self.lights >= 1:
            raise RenderError(f"the light budget must be at least 1, got {self.lights}")
        if not (self.threshold > 0):
            raise RenderError(f"the error threshold must be positive, got {self.threshold}")
        if self.rows < 1 or self.columns < 1:
            raise RenderError(f"rows and columns must be at least 1, got {self.rows} and {self.columns}")
        if self.max_cut < 1:
            raise RenderError(f"the maximum cut size must be at least 1, got {self.max_cut}")
        if self.bounces < 0 or self.glossy_bounces < 0:
            raise RenderError(f"bounces must be 0 or more, got {min(self.bounces, self.glossy_bounces)}")
        if self.glossy_samples is not None and self.glossy_samples < 1:
            raise RenderError(f"glossy samples must be at least 1, got {self.glossy_samples}")
        if self.glossy_max_samples is not None and self.glossy_max_samples < 1:
            raise RenderError(f"the most glossy samples must be at least 1, got {self.glossy_max_samples}")
        if self.sight_samples is not None and self.sight_samples < 0:
            raise RenderError(f"mirror sight samples must be 0 or more, got {self.sight_samples}")
        if self.indirect_fraction is not None and not 0 <= self.indirect_fraction < 1:
            raise RenderError(f"the indirect fraction must be in [0, 1), got {self.indirect_fraction}")
        if (self.clamp or 0) < 0 or (self.compensation or 0) < 0:
            raise RenderError("clamp and compensation samples must be 0 or more")
        if self.samples is not None and self.samples < 1:
            raise RenderError(f"gather samples must be at least 1, got {self.samples}")
        if self.tile_size < 1:
            raise RenderError(f"the tile size must be at least 1, got {self.tile_size}")
        return self


@dataclass
class Context:
    """What an integrator needs besides its shading points."""

    scene: Scene
    settings: Settings
    tracer: Tracer
    lights: LightSet
    materials: MaterialTable
    far: float
    cancelled: callable
    pool: ThreadPoolExecutor | None = None
    threads: int = 1
    stats: dict = field(default_factory=dict)
    _cache: dict = field(default_factory=dict)
    n_vpl: int = 0  # how many of the lights are VPLs (compensation applies to them)
    auto_clamp: bool = False  # the VPLs' clamps are automatic, from their local density (auto.py)
    tile_pixels: np.ndarray | None = None  # full-frame pixel index of each pixel of the current tile
    sample: int = 0  # which of the pixel's gather samples is being rendered

    def cache(self, name, make):
        """Per-render data an integrator builds once (light trees), on first use."""
        if name not in self._cache:
            t0 = time.perf_counter()
            self._cache[name] = make()
            self.stats[f"{name}_seconds"] = round(time.perf_counter() - t0, 4)
        return self._cache[name]

    def chunks(self, n, size, least=128):
        """Slices of range(n), at most `size` long, and at least one per thread when each would
        still hold `least` items (so a small last tile keeps every core busy)."""
        k = max(-(-n // size), min(self.threads, n // least))
        edges = np.linspace(0, n, k + 1).astype(np.int64) if k else np.zeros(1, np.int64)
        return [slice(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]

    def map(self, fn, items):
        """fn over items on every core, results in item order (so sums are deterministic)."""
        if self.pool is None or len(items) <= 1:
            return [fn(i) for i in items]
        return list(self.pool.map(fn, items))


def make_lights(scene, settings, tracer, table, chosen=None):
    """Direct point lights, plus indirect VPLs when bounces > 0: the budget split between them
    by `indirect_fraction` (when that is automatic, the VPLs also take what exact direct lights
    leave of their share), then the clamp (`auto.resolve_clamp`). Seeded by (seed, the scene's
    content), never by frame or tile. Returns (lights, VPL count, the settings resolved)."""
    chosen = {} if chosen is None else chosen
    budget = settings.lights
    n_ind = int(round(budget * settings.indirect_fraction)) if settings.bounces > 0 else 0
    direct = build_light_set(scene, max(1, budget - n_ind), settings.seed)
    unseen = glossy.count_unseen(direct) if settings.glossy_bounces else 0
    if settings.sharp_alpha and unseen > glossy.UNSEEN_MAX:
        settings = replace(settings, sharp_alpha=0.0, path_sharp_alpha=0.0)  # brute force would cost more
        chosen["sharp_alpha"] = chosen["path_sharp_alpha"] = 0.0
    elif (settings.path_sharp_alpha or 0) > (settings.sharp_alpha or 0) and unseen > glossy.UNSEEN_PATH_MAX:
        settings = replace(settings, path_sharp_alpha=settings.sharp_alpha)  # every path vertex: too many
        chosen["path_sharp_alpha"] = settings.sharp_alpha
    if n_ind and "indirect_fraction" in chosen and len(direct) < budget - n_ind:
        n_ind = budget - len(direct)
    vpls = LightSet()
    if n_ind:
        vpls = vpl.build(scene, tracer, table, n_ind, settings.bounces, settings.seed)
    settings, per_vpl = auto.resolve_clamp(scene, settings, vpls.ori_pos, chosen,
                                           vpls.ori_I.astype(np.float64) @ glossy.LUMA)
    if len(vpls) == 0:
        return direct, 0, settings
    if per_vpl is not None:
        vpls.ori_clamp = per_vpl
    elif settings.clamp > 0:
        vpls.ori_clamp = np.full(len(vpls.ori_I), settings.clamp, np.float32)
    return LightSet.concat([direct, vpls]), len(vpls), settings


def compensate(points, pixel_ids, ctx, purpose=None):
    """Bias compensation for clamped VPLs (Kollig & Keller 2004), one level: from each shading
    point, cosine-distributed rays find the surfaces y that light it; where the clamp cut the
    coupling cos_y/d² down to b (with the automatic clamp, that of the VPLs at y), the share
    max(0, 1 − b d²/cos_y) of y's outgoing radiance (its light from every point light, by brute
    force or, for the scalable methods, by lightcuts) is added back, times kd."""
    s = ctx.settings
    S = s.compensation
    K = len(points)
    if purpose is None:
        purpose = "compensation" if ctx.sample == 0 else f"compensation/{ctx.sample}"
    else:
        purpose = f"compensation/{purpose}"
    u = sampling.pixel_random(s.seed, purpose, pixel_ids[points.pixel], 2 * S)
    rep = np.repeat(np.arange(K), S)
    uv = u.reshape(K * S, 2)
    N = points.N[rep].astype(np.float64)
    d = sampling.cosine_hemisphere(uv, N)
    eps = ctx.tracer.epsilon
    o = points.P[rep] + points.Ng[rep] * eps
    prim, dist, bu, bv = ctx.tracer.intersect(o.astype(np.float32), d.astype(np.float32))
    hit, ys = shade_hits(ctx.scene, prim, bu, bv, o.astype(np.float32), d.astype(np.float32), dist)
    if len(ys) == 0:
        return np.zeros((K, 3)), 0
    cos_y = np.abs(np.sum(ys.Ng * d[ys.pixel], axis=1))
    b = s.clamp
    if ctx.auto_clamp and ctx.n_vpl:  # the clamp a VPL at y would have had (auto.clamp_field)
        vpl = ctx.lights.ori_indirect > 0
        share_m = min(1.0, s.columns / ctx.n_vpl) if s.method == "mrcs" else 1.0
        b = ctx.cache("clamp_field", lambda: auto.clamp_field(ctx.lights.ori_pos[vpl],
                                                             auto.CLAMP_RATIO * share_m))(ys.P)
    share = np.maximum(0.0, 1 - b * dist[ys.pixel].astype(np.float64) ** 2 / np.maximum(cos_y, 1e-9))
    keep = share > 0
    out = np.zeros((K, 3))
    rays = 0
    if np.any(keep):
        sel = np.nonzero(keep)[0]
        sub = ys.take(sel)
        # y's light by brute force under brute force, by lightcuts under the scalable methods
        gather = METHODS["brute"] if s.method == "brute" else METHODS["lightcuts"]
        L, _, _, rays = gather(sub, ctx)
        L += ctx.materials.emission_at(sub)
        owner = rep[sub.pixel]
        kd = ctx.materials.shade(points).kd.astype(np.float64)
        np.add.at(out, owner, kd[owner] * L * (share[sel] / S)[:, None])
    return out, rays + len(d)


def shade(pts, ctx, purpose=None):
    """Light reflected at shading points by the render's method, plus bias compensation:
    (rgb (K, 3), cut size, error, rays). `purpose` keys the compensation rays' random numbers
    (None: the camera's vertex)."""
    c, cs, e, r = METHODS[ctx.settings.method](pts, ctx)
    x, r2 = shade_extras(pts, ctx, purpose)
    return c + x, cs, e, r + r2


def shade_extras(pts, ctx, purpose=None):
    """What `shade` adds to the method's light: the sharp lobes' light from lights no ray sees
    (`glossy.unseen_specular`) and bias compensation. rgb (K, 3), rays."""
    s = ctx.settings
    c, r = np.zeros((len(pts), 3)), 0
    if ctx.materials.may_be_sharp() and glossy.any_unseen(ctx.lights):
        pm = ctx.materials.shade(pts)
        u, r3 = glossy.unseen_specular(pts, pm, ctx)
        c, r = c + u, r + r3
    if s.compensation and s.clamp > 0 and ctx.n_vpl:
        comp, r2 = compensate(pts, ctx.tile_pixels, ctx, purpose)
        c = c + comp
        r += r2
    return c, r


def _eye_samples(scene, settings, pixel_ids):
    """(jitter, lens, instant) per gather sample for a tile's pixels. One sample: the pixel's
    centre (as the Cycles references are rendered), on a random lens point if the camera has an
    aperture. More: a Latin hypercube per pixel over the four dimensions (pixel x, y, lens u, v) —
    every dimension stratified into n strata, each used once — with the strata permuted per pixel
    by k ↦ (a·k + b) mod n (a coprime to n) and jittered inside, all from a hash of (seed,
    pixel): a jittered edge converges as 1/n, dimensions are decorrelated, no pixel sees
    another's pattern, and the result does not depend on tiles or threads. The pixel
    dimensions are spread by the camera's pixel filter (pixel_filter.py), as Cycles spreads
    its samples, so the image is filtered as Cycles filters it. With motion blur, time is a
    fifth dimension, stratified the same way (its own stream, so a still scene's samples are
    unchanged): `instant` (K,) is the motion instant each pixel's sample sees, else None."""
    n = settings.samples
    cam = scene.camera
    aperture = cam.aperture_radius > 0
    motion = scene.motion
    if n == 1:
        lens = None
        if aperture:
            lens = sampling.square_to_disk(sampling.pixel_random(settings.seed, "eye", pixel_ids, 2))
        yield None, lens, _instants(motion, sampling.pixel_random(settings.seed, "eye/time", pixel_ids, 1))
        return
    coprime = np.array([a for a in range(1, n) if math.gcd(a, n) == 1])  # a few thousand at most

    def permutation(purpose, dims):
        rnd = sampling.pixel_random(settings.seed, purpose, pixel_ids, 2 * dims)
        mult = coprime[np.minimum((rnd[:, :dims] * len(coprime)).astype(np.int64), len(coprime) - 1)]
        return mult, np.minimum((rnd[:, dims:] * n).astype(np.int64), n - 1)
    mult, off = permutation("eye", 4)
    if motion is not None:
        mult_t, off_t = permutation("eye/time", 1)
    for k in range(n):
        strata = (mult * k + off) % n
        u = (strata + sampling.pixel_random(settings.seed, f"eye/{k}", pixel_ids, 4)) / n
        jitter = 0.5 + pixel_filter.offsets(cam.pixel_filter, cam.filter_width, u[:, :2])
        instant = None
        if motion is not None:
            jit = sampling.pixel_random(settings.seed, f"eye/time/{k}", pixel_ids, 1)
            ut = ((mult_t * k + off_t) % n + jit) / n
            instant = _instants(motion, ut)
        yield jitter, (sampling.square_to_disk(u[:, 2:]) if aperture else None), instant


def _instants(motion, u):
    """The motion instant (K,) of times u (K, 1) in [0, 1) over the shutter; None: no motion."""
    if motion is None:
        return None
    return np.minimum((u[:, 0] * motion.count).astype(np.int64), motion.count - 1)


def _tiles(x0, y0, x1, y1, size):
    for ty in range(y0, y1, size):
        for tx in range(x0, x1, size):
            yield tx, ty, min(tx + size, x1), min(ty + size, y1)


def render_tile(ctx, tile):
    """One tile (x0, y0, x1, y1) of full-frame pixels: rgb (h, w, 3) float32, alpha, cut size and
    error (h, w), the shadow rays cast and the count of pixels that were not finite (set to 0).
    Runs in the render's process or in a worker process (`workers.py`): it depends on nothing
    but the context and the tile, so the image does not depend on which runs it. With motion
    blur the tile is rendered one instant at a time (`_passes`)."""
    if len(tile) > 4:
        return _more_paths(ctx, tile[:4], tile[4], tile[5])
    if ctx.settings.method == "mdlc":
        return mdlc.render_tile(ctx, tile)
    settings = ctx.settings
    tx0, ty0, tx1, ty1 = tile
    xs, ys = _tile_pixels(tile)
    out = {k: np.zeros((len(xs), 3) if k in ("rgb", "gloss", "sight_rgb") else len(xs), np.float64)
           for k in ("rgb", "cut", "err", "cover") + adaptive.FIRST}
    rays = 0
    for sel, jitter, lens in _each_pass(ctx, xs, ys):
        part, rays_j = _sample(ctx, xs[sel], ys[sel], jitter, lens)
        for k, x in part.items():
            np.add.at(out[k], sel, x)
        rays += rays_j
    n = settings.samples
    rgb, cut, err = out["rgb"] / n, out["cut"] / n, out["err"] / n
    bad = ~np.all(np.isfinite(rgb), axis=1)
    if np.any(bad):
        rgb[bad] = 0.0
    h, w = ty1 - ty0, tx1 - tx0
    f = np.float32
    paths = None
    if adaptive.wanted(settings):  # what the second round needs (adaptive.py): the paths' light and noise
        paths = {k: (out[k] / (n * n if k in ("gvar", "svar") else n)).reshape((h, w) + out[k].shape[1:])
                 for k in adaptive.FIRST}
    return (rgb.reshape(h, w, 3).astype(f), (out["cover"] / n).reshape(h, w).astype(f),
            cut.reshape(h, w).astype(f), err.reshape(h, w).astype(f), int(rays), int(bad.sum()), paths)


def _tile_pixels(tile):
    """A tile's pixels (x, y), row by row."""
    tx0, ty0, tx1, ty1 = tile
    ys, xs = np.mgrid[ty0:ty1, tx0:tx1]
    return xs.ravel(), ys.ravel()


def _each_pass(ctx, xs, ys):
    """The tile's passes (`_passes`): yields (its pixels' indices, jitter, lens) with the
    context set for them (the sample, the scene and tracer at its instant, its random keys), and
    puts the context back when done."""
    scene, tracer = ctx.scene, ctx.tracer
    ids = ys * scene.width + xs
    try:
        for j, sample, sel, key, jitter, lens in _passes(scene, ctx.settings, ids):
            ctx.sample = sample
            ctx.scene, ctx.tracer, ctx.tile_pixels = motion.scene_at(scene, j), tracer.at(j), key
            yield sel, jitter, lens
    finally:
        ctx.scene, ctx.tracer, ctx.tile_pixels = scene, tracer, ids


def _more_paths(ctx, tile, fp, fs):
    """The second round over a tile (adaptive.py): fp (h, w) times the first round's glossy
    paths per pixel, fs (h, w) times its sight rays, the first round's not repeated:
    ("paths", the new paths' mean light (h, w, 3), the new sight rays' mean light (h, w, 3), the
    new paths' vertices' mean cut (h, w), rays). The camera's points are traced again (and cut,
    where paths are added: their vertices' cuts are judged by that light), only at the pixels
    given more."""
    settings = ctx.settings
    tx0, ty0, tx1, ty1 = tile
    xs, ys = _tile_pixels(tile)
    fp, fs = np.asarray(fp).ravel(), np.asarray(fs).ravel()
    gloss, seen, gcut = np.zeros((len(xs), 3)), np.zeros((len(xs), 3)), np.zeros(len(xs))
    rays = 0
    for sel, jitter, lens in _each_pass(ctx, xs, ys):
        sel = np.arange(len(xs))[sel]
        mine = np.nonzero((fp[sel] > 1) | (fs[sel] > 1))[0]
        if len(mine) == 0:
            continue
        ctx.tile_pixels = ctx.tile_pixels[mine]
        pick = lambda a: None if a is None else a[mine]  # noqa: E731
        g, sg, gc, r = _sample_paths(ctx, xs[sel[mine]], ys[sel[mine]], pick(jitter), pick(lens),
                                     fp[sel[mine]], fs[sel[mine]])
        np.add.at(gloss, sel[mine], g)
        np.add.at(seen, sel[mine], sg)
        np.add.at(gcut, sel[mine], gc)
        rays += r
    n = settings.samples
    h, w = ty1 - ty0, tx1 - tx0
    return ("paths", (gloss / n).reshape(h, w, 3), (seen / n).reshape(h, w, 3), (gcut / n).reshape(h, w),
            int(rays))


def _sample_paths(ctx, xs, ys, jitter, lens, fp, fs):
    """One pass of the second round: the camera's points of (xs, ys) again, (fp − 1) × S more
    paths from their glossy lobes (numbered after the first round's S) and (fs − 1) × the sight
    rays (per entry): (the new paths' mean light, the new sight rays' mean light — each × the
    point's weight, per entry (n, 3) —, the paths' vertices' cut per entry, rays)."""
    s = ctx.settings
    pts, _, _ = camera_hits(ctx.scene, ctx.tracer, ctx.materials, xs, ys, jitter, lens)
    g, sg, gcut = np.zeros((len(xs), 3)), np.zeros((len(xs), 3)), np.zeros(len(xs))
    if len(pts) == 0:
        return g, sg, gcut, 0
    with glossy.sharpening(ctx, 1):
        pm = ctx.materials.shade(pts)
    paths = (fp[pts.pixel] - 1) * s.glossy_samples
    light, rays = np.zeros(len(pts)), 0
    some = np.nonzero(paths)[0]
    if len(some):  # the light the new paths' vertex cuts are judged by, as in the first round
        with glossy.sharpening(ctx, 1):
            c, _, _, rays = shade(pts.take(some), ctx)
        light[some] = c @ glossy.LUMA
    more = SimpleNamespace(paths=paths, sight=(fs[pts.pixel] - 1) * s.sight_samples, first=s.glossy_samples)
    m = adaptive.moments(len(pts))
    _, _, _, r = glossy.reflect(pts, pm, ctx, shade, light=light, more=more, moments=m)
    w = pts.weight[:, None]
    np.add.at(g, pts.pixel, m["paths"] * w)
    np.add.at(sg, pts.pixel, m["seen"] * w)
    np.add.at(gcut, pts.pixel, m["cut"])
    return g, sg, gcut, rays + r


def _second_round(settings, wide, first, region, stats):
    """The second round's jobs (adaptive.py), planned on the first round's frame `wide` and what
    its pixels kept (`first`): (x0, y0, x1, y1, paths factor (h, w), sight rays factor (h, w)) per
    tile of `region` with a pixel given more."""
    x0, y0, x1, y1 = region
    wx0, wy0 = wide.offset
    lum = wide.rgb.astype(np.float64) @ glossy.LUMA
    most = settings.glossy_max_samples // settings.glossy_samples
    inner = (slice(y0 - wy0, y1 - wy0), slice(x0 - wx0, x1 - wx0))
    fp = adaptive.plan(lum, first["gvar"], most, adaptive.PATH_NOISE, adaptive.PATH_LEVEL_NOISE)[inner]
    fs = adaptive.plan(lum, first["svar"], most, adaptive.SIGHT_NOISE, adaptive.SIGHT_LEVEL_NOISE,
                       level_most=adaptive.SIGHT_LEVEL_FACTOR * most)[inner]
    stats["glossy_more_paths_pixels"] = int(np.count_nonzero(fp > 1))
    stats["glossy_more_sight_pixels"] = int(np.count_nonzero(fs > 1))
    jobs = []
    for t in _tiles(x0, y0, x1, y1, settings.tile_size):
        at = slice(t[1] - y0, t[3] - y0), slice(t[0] - x0, t[2] - x0)
        if np.any(fp[at] > 1) or np.any(fs[at] > 1):
            jobs.append((*t, fp[at], fs[at]))
    return jobs


def _passes(scene, settings, ids):
    """A tile's passes: (motion instant, sample, pixels (indices into the tile), their random
    keys, jitter, lens). Without motion: one pass per gather sample over every pixel, keyed by
    pixel id. With motion: one pass per instant over every (pixel, sample) that sees it — batches
    as big as a sample's, not a sample's split T ways — keyed by pixel id + sample × the frame's
    pixel count (so sample 0 keeps the pixel id) under sample 0's purposes."""
    samples = list(_eye_samples(scene, settings, ids))
    if scene.motion is None:
        for k, (jitter, lens, _) in enumerate(samples):
            yield None, k, slice(None), ids, jitter, lens
        return
    instant = np.stack([x[2] for x in samples])  # (n, K)
    jitter = None if samples[0][0] is None else np.stack([x[0] for x in samples])
    lens = None if samples[0][1] is None else np.stack([x[1] for x in samples])
    for j in np.unique(instant):
        ks, ps = np.nonzero(instant == j)
        yield (int(j), 0, ps, ids[ps] + ks * (scene.width * scene.height),
               None if jitter is None else jitter[ks, ps], None if lens is None else lens[ks, ps])


def camera_hits(scene, tracer, materials, xs, ys, jitter, lens):
    """An eye ray per entry of (xs, ys) in `scene` (at one motion instant) traced by `tracer`:
    (the shading points where they hit, what the camera sees directly per entry — emitting
    surfaces, and the world where rays miss — (n, 3), and coverage (n,) for alpha)."""
    o, d, far = eye_rays(scene.camera, scene.width, scene.height, xs, ys, jitter, lens)
    prim, dist, u, v = tracer.intersect(o, d, far)
    hit, pts = shade_hits(scene, prim, u, v, o, d, dist)
    seen = np.zeros((len(xs), 3), np.float64)
    seen[pts.pixel] += materials.emission_at(pts)
    if not scene.world.transparent and not scene.world.is_black:
        miss = ~hit
        jm = None if jitter is None else jitter[miss]
        seen[miss] += scene.world.seen(d[miss], xs[miss], ys[miss], jm)
    return pts, seen, (hit | (not scene.world.transparent)).astype(np.float64)


def _sample(ctx, xs, ys, jitter, lens):
    """One pass: an eye ray per entry of (xs, ys) (the context set for them: ctx.scene at their
    instant, ctx.tile_pixels their random keys): ({rgb, cut, err, cover} per entry, rays)."""
    settings = ctx.settings
    pts, part, cover = camera_hits(ctx.scene, ctx.tracer, ctx.materials, xs, ys, jitter, lens)
    cut = np.zeros(len(xs), np.float64)
    err = np.zeros(len(xs), np.float64)
    rays = 0
    if len(pts):
        with glossy.sharpening(ctx, 1):
            c, cs, e, r = shade(pts, ctx)
            if settings.glossy_bounces:
                pm = ctx.materials.shade(pts)
        out = {"rgb": part, "cut": cut, "err": err, "cover": cover}
        if settings.glossy_bounces:
            moments = adaptive.moments(len(pts))
            g, gcut, gerr, r2 = glossy.reflect(pts, pm, ctx, shade, light=c @ glossy.LUMA, moments=moments)
            e = (e * (c @ glossy.LUMA) + gerr) / np.maximum((c + g) @ glossy.LUMA, 1e-30)
            c, cs, r = c + g, cs + gcut, r + r2
            if adaptive.wanted(settings):
                w, var = pts.weight, adaptive.variance_of_mean
                for k, x in (("gloss", moments["paths"] * w[:, None]),
                             ("sight_rgb", moments["seen"] * w[:, None]), ("gcut", moments["cut"]),
                             ("gvar", var(moments["path"], settings.glossy_samples)),
                             ("svar", var(moments["sight"], settings.sight_samples))):
                    out[k] = np.zeros((len(xs),) + x.shape[1:])
                    np.add.at(out[k], pts.pixel, x * (w * w if k in ("gvar", "svar") else 1.0))
        np.add.at(part, pts.pixel, c * pts.weight[:, None])
        np.add.at(cut, pts.pixel, cs)
        np.add.at(err, pts.pixel, e)
        rays += r
        return out, rays
    return {"rgb": part, "cut": cut, "err": err, "cover": cover}, rays


def render(scene: Scene, settings: Settings | None = None, progress=None, cancelled=None) -> Frame:
    """Render the scene (or its border region).

    `progress(fraction, tile, frame)` is called as each tile finishes, with the tile's rectangle
    (x0, y0, x1, y1) in full-frame pixels (row 0 at the top) and the frame filled so far, so a
    caller can show tiles as they land. `cancelled()` returning True stops the render by raising
    `Cancelled`."""
    settings = (settings or Settings()).validate()
    cancelled = cancelled or (lambda: False)
    if scene.camera is None:
        raise RenderError("the scene has no camera: add one and make it the scene's active camera")
    if scene.width < 1 or scene.height < 1:
        raise RenderError(f"the resolution {scene.width}×{scene.height} has no pixels")
    plate = scene.world.plate
    if plate is not None and plate.shape[:2] != (scene.height, scene.width):  # not this frame's
        scene = replace(scene, world=replace(scene.world, plate=None))  # the map, then
    asked = settings
    settings, chosen = auto.resolve(scene, settings)
    threads = settings.threads or default_threads()
    need, have = memory.estimate(scene, settings, threads), memory.available()
    if have and need > memory.SHARE * have:
        raise RenderError(f"{settings.method} with {settings.lights:,} lights at "
                          f"{scene.width}×{scene.height} "
                          f"would need about {need / 2**30:.1f} GiB of memory, and {have / 2**30:.1f} GiB "
                          "are free: lower the light budget (or the resolution, or MRCS's rows)")
    t_start = time.perf_counter()
    warnings = list(scene.warnings)
    x0, y0, x1, y1 = scene.border or (0, 0, scene.width, scene.height)
    x0, y0 = max(0, x0), max(0, y0)
    x1, y1 = min(scene.width, x1), min(scene.height, y1)
    if x1 <= x0 or y1 <= y0:
        raise RenderError("the render border is empty")
    adapt = adaptive.wanted(settings)
    # the first round's region: with a second one, the border's neighbourhood too (adaptive.py)
    wx0, wy0, wx1, wy1 = (adaptive.widened((x0, y0, x1, y1), scene.width, scene.height) if adapt
                          else (x0, y0, x1, y1))
    work = workers.work(settings, (x1 - x0) * (y1 - y0))
    size = workers.tile_size(settings, threads, wx1 - wx0, wy1 - wy0, work)
    tiles = list(_tiles(wx0, wy0, wx1, wy1, size))
    procs = None
    if workers.wanted(settings, threads, len(tiles), work):
        try:  # started now: the interpreters load while the lights are made
            procs = workers.Pool(min(threads, len(tiles)))
        except OSError as exc:
            warnings.append(f"worker processes could not start ({exc}): rendering on threads")
    tracer = Tracer(scene.vertices, scene.size, threads, cutout.of_scene(scene), scene.motion)
    pool = ThreadPoolExecutor(threads) if threads > 1 else None

    def light_context(settings):
        lights, n_vpl, settings = make_lights(scene, settings, tracer, table, chosen)
        return Context(scene, settings, tracer, lights, table, far=4 * scene.size, cancelled=cancelled,
                       pool=pool, threads=threads, n_vpl=n_vpl, auto_clamp="clamp" in chosen)
    try:
        t_lights = time.perf_counter()
        table = MaterialTable(scene.materials, scene.tex_coords, scene.colors)
        ctx = light_context(settings)
        if chosen.get("method") == "lightcuts" and len(ctx.lights):
            tally = {}
            cut = auto.pilot_cut(ctx, tally)
            dark = tally.get("dark", 0) / max(tally.get("inner", 0), 1)
            if cut >= auto.PILOT_FULL * settings.max_cut and dark >= auto.PILOT_DARK:
                chosen["method_reason"] = (f"lightcuts' cut at {auto.PILOT_PIXELS} pilot pixels: {cut:.0f} "
                                           f"of at most {settings.max_cut}, {100 * dark:.0f}% of it occluded")
                ctx = light_context(auto.fallback(scene, ctx.settings, asked, chosen, "mrcs"))
        settings, lights, n_vpl = ctx.settings, ctx.lights, ctx.n_vpl
        t_lights = time.perf_counter() - t_lights
        rays = 0
        if procs is not None:
            if settings.method == "mrcs" and len(lights):  # its clusters, once, on every core here
                rays += ctx.cache("mrcs", lambda: mrcs.prepare(ctx)).pop("row_rays", 0)
            scalable = (settings.method in ("lightcuts", "mdlc")
                        or (settings.method == "mrcs" and settings.compensation))
            cache = dict(ctx._cache)
            trees = cache.pop("forest", None)
            if trees is not None and lightcuts.forest_bytes(trees) <= workers.SEND_TREES:
                cache["forest"] = trees  # the pilot's: sent, not built again (else built there)
            try:
                procs.init({"scene": scene, "settings": settings, "lights": lights, "n_vpl": n_vpl,
                            "cache": cache, "forest": bool(scalable and len(lights))})
            except workers.WorkerError as exc:
                warnings.append(f"worker processes did not start, rendering on threads: {exc}")
                procs.close()
                procs = None
    except BaseException:
        if procs is not None:
            procs.close()
        if pool is not None:
            pool.shutdown(wait=True)
        tracer.close()
        raise
    frame = Frame.empty(x1 - x0, y1 - y0, (x0, y0))
    wide = (frame if (wx0, wy0, wx1, wy1) == (x0, y0, x1, y1)  # the first round's region
            else Frame.empty(wx1 - wx0, wy1 - wy0, (wx0, wy0)))
    first = {k: np.zeros((wy1 - wy0, wx1 - wx0) + ((3,) if k in ("gloss", "sight_rgb") else ()),
                         np.float64 if k in ("gvar", "svar") else np.float32) if adapt else None
             for k in adaptive.FIRST}
    done = 0
    share = 0.9 if adapt else 1.0  # of the progress bar, for the first round

    def land(tile, result):
        nonlocal rays, done, nonfinite_pixels
        tx0, ty0, tx1, ty1 = tile
        rgb, alpha, cut, err, r, nonfinite, paths = result
        sy, sx = slice(ty0 - wy0, ty1 - wy0), slice(tx0 - wx0, tx1 - wx0)
        wide.rgb[sy, sx], wide.alpha[sy, sx] = rgb, alpha
        wide.cut_size[sy, sx], wide.error[sy, sx] = cut, err
        if paths is not None:
            for k, v in paths.items():
                if first.get(k) is None:  # a method's own per-pixel figure (mdlc's cut_full)
                    first[k] = np.zeros((wy1 - wy0, wx1 - wx0) + v.shape[2:], v.dtype)
                first[k][sy, sx] = v
        rays += r
        nonfinite_pixels += nonfinite
        done += 1
        inner = max(tx0, x0), max(ty0, y0), min(tx1, x1), min(ty1, y1)
        if inner[2] > inner[0] and inner[3] > inner[1]:
            dy, dx = slice(inner[1] - y0, inner[3] - y0), slice(inner[0] - x0, inner[2] - x0)
            wy, wx = slice(inner[1] - wy0, inner[3] - wy0), slice(inner[0] - wx0, inner[2] - wx0)
            for a, b in ((frame.rgb, wide.rgb), (frame.alpha, wide.alpha), (frame.cut_size, wide.cut_size),
                         (frame.error, wide.error)):
                a[dy, dx] = b[wy, wx]
            if progress is not None:
                progress(share * done / len(tiles), inner, frame)

    def land_paths(job, result):
        """A tile's second round: the glossy light the mean over both rounds' paths."""
        nonlocal rays
        tx0, ty0, tx1, ty1, fp, fs = job
        _, g2, s2, gcut2, r = result
        dy, dx = slice(ty0 - y0, ty1 - y0), slice(tx0 - x0, tx1 - x0)
        wy, wx = slice(ty0 - wy0, ty1 - wy0), slice(tx0 - wx0, tx1 - wx0)
        w, ws = (fp - 1) / fp, ((fs - 1) / fs)[..., None]  # the new samples' share of all
        rgb = (frame.rgb[dy, dx] + w[..., None] * (g2 - first["gloss"][wy, wx])
               + ws * (s2 - first["sight_rgb"][wy, wx]))
        ok = np.all(np.isfinite(rgb), axis=2)
        frame.rgb[dy, dx] = np.where(ok[..., None], rgb, frame.rgb[dy, dx])
        frame.cut_size[dy, dx] += (w * (gcut2 - first["gcut"][wy, wx])).astype(np.float32)
        rays += r
        paths_done.append(1)
        if progress is not None:
            progress(share + (1 - share) * len(paths_done) / len(jobs), (tx0, ty0, tx1, ty1), frame)

    nonfinite_pixels = 0
    try:
        todo = tiles
        if procs is not None:
            try:
                procs.run(tiles, land, cancelled)
                ctx.stats.update(procs.stats)
                todo = []
            except workers.WorkerError as exc:
                if not (exc.startup and done == 0):
                    raise RenderError(str(exc)) from None
                warnings.append(f"worker processes did not start, rendering on threads: {str(exc)[:300]}")
                procs.close()
                procs = None
        for tile in todo:
            if cancelled():
                raise Cancelled()
            land(tile, render_tile(ctx, tile))
        t_more = time.perf_counter()
        paths_done = []
        jobs = _second_round(settings, wide, first, (x0, y0, x1, y1), ctx.stats) if adapt else []
        if jobs and procs is not None:
            try:
                procs.run(jobs, land_paths, cancelled)
                jobs_left = []
            except workers.WorkerError as exc:
                raise RenderError(str(exc)) from None
        else:
            jobs_left = jobs
        for job in jobs_left:
            if cancelled():
                raise Cancelled()
            land_paths(job, render_tile(ctx, job))
        if adapt:
            ctx.stats["glossy_more_seconds"] = round(time.perf_counter() - t_more, 4)
    finally:
        if procs is not None:
            procs.close()
        if pool is not None:
            pool.shutdown(wait=True)
        tracer.close()
    if nonfinite_pixels:
        warnings.append(f"{nonfinite_pixels} pixels came out NaN or infinite and were set to black: "
                        "please report the scene")
    full = first.get("cut_full")
    found = diagnose.figures(settings.method, frame, settings,
                             None if full is None else full[y0 - wy0:y1 - wy0, x0 - wx0:x1 - wx0])
    warnings += diagnose.warnings(settings.method, found, settings)
    seconds = time.perf_counter() - t_start
    npx = frame.width * frame.height
    frame.stats = {
        "method": settings.method, "width": frame.width, "height": frame.height,
        "seconds": round(seconds, 4), "light_seconds": round(t_lights, 4),
        "lights": len(lights), "vpls": n_vpl,
        "lights_by_kind": {k: lights.count(k) for k in ("omni", "oriented", "directional")},
        "shadow_rays": int(rays), "shadow_rays_per_pixel": rays / max(npx, 1),
        "mean_cut_size": float(frame.cut_size.mean()) if npx else 0.0,
        "max_cut_size": float(frame.cut_size.max()) if npx else 0.0,
        "triangles": scene.triangle_count,
        "motion_instants": scene.motion.count if scene.motion is not None else 0,
        "threads": threads, "processes": len(procs.procs) if procs else 0,
        "workers_context": ("file" if procs.shared else "pipes") if procs else None,
        "settings": asdict(settings), "automatic": chosen, **found, **ctx.stats,
        "warnings": warnings,
    }
    return frame
