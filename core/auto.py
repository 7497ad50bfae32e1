"""The automatic settings: what a user gets who switches the engine on and presses F12.

A `Settings` field left as None (the default) is chosen here, from the scene and the method;
a field the user set is kept as it is. `resolve` returns the settings the render uses and the
choices it made (name → value), which the render reports in its stats, the command line's
summary line and the Render Properties panel.

- **method**: lightcuts, unless a pilot shows it degenerating: its cut is measured at
  PILOT_PIXELS pixels (a jittered grid, with the render's own lights and trees, kept when
  lightcuts is kept), and where the mean reaches PILOT_FULL of the maximum cut *and* at least
  PILOT_DARK of the cut's clusters are dark (bound > 0, estimate 0: light the bounds cannot rule
  out but that is occluded, as the sun and sky outside a room lit through a window), MRCS
  renders instead (with its own budget): it pays for visibility per sampled row, not per
  cluster. Measured on the bundled scenes at the defaults (mean pilot cut of at most 1 000, dark
  share; equal-quality speed-up over Cycles in relative RMSE and HDR-FLIP): window_room 990,
  0.87 (MRCS 3.93× / 0.97×, lightcuts 0.68×: its cut at the maximum, most of it the occluded sun
  and sky); kitchen 610, 0.57 (lightcuts 2.56% in 42 s, 6.26× / 1.08×; MRCS 4.83% in 17 s,
  4.10× / 0.77×: lightcuts wins both, so PILOT_FULL lies between the two, at 0.8 — at 0.5 it sent
  the kitchen to MRCS); hall 640, 0.43 (many lights, each with its own shadows: lightcuts 4.39×,
  MRCS 0.55×); Cornell box 319, 0.31; tableau 393, 0.44; glossy 349, 0.32; uplit_room 308,
  0.20. Lightcuts' cost grows with the logarithm of the light count and its Error AOV is a
  certificate; brute force is the reference, never chosen. Where the camera has depth of field
  or something moves over the shutter, multidimensional lightcuts (mdlc.py, 32 gather samples
  over lens, shutter and pixel): one sample per pixel leaves such a picture noisy. Measured on
  dof_motion at the defaults: lightcuts 17.6% relative RMSE in 42 s (0.01× Cycles at equal
  error), mdlc 1.29% in 154 s (0.08×).
- **lights** (the total point-light budget): for lightcuts 300K with indirect light, 100K
  without (soft shadows of area lights, environment light); MRCS renders every light at each of
  its rows, so 100K and 30K; brute force 10K. Measured on the Cornell box (issue 15): lightcuts at
  300K lights unclamped reached 4.9% in less time than 10K lights clamped with compensation (6.7%).
- **indirect share**: 0.8 of the budget for VPLs; when the scene's direct lights are exact (points
  without radius, suns without angle) they need fewer than their share, and VPLs take the rest.
- **clamp**: a bound on one VPL's contribution relative to the light the VPLs around it carry —
  the irradiance one VPL j may give is at most CLAMP_RATIO times the flux density of the VPLs
  near it, E_j ≤ CLAMP_RATIO · Φ̄ n_j, with n_j the VPLs per m² there and Φ̄ their mean flux
  (`local_density`: groups of GROUP VPLs consecutive in Morton order, their box's two largest
  extents as the area). Bounded by its own flux instead, a VPL brighter than its neighbours
  4 mm from the kitchen's wall lit the wall under it 29× too bright (relative RMSE at seed 2
  5.35%, 3.41% with the group's; 14× there). As a
  bound on cos φ / d² that is CLAMP_RATIO · π · n_j · Φ̄ / Φ_j: it rises with the VPL count, so
  the clamped region (d below 1 / √(CLAMP_RATIO π n_j), a fixed share of the spacing) and the bias
  shrink as the budget grows — a fixed cos/d² clamp keeps its bias whatever the budget — and
  it follows the light where it is: a room lit through a window has dense VPLs on the sunlit
  floor and sparse ones in its corners, and a scene-wide mean would clamp neither well. MRCS
  renders the image from its columns' lights, each scaled to stand for its cluster, so its
  VPLs are clamped as a set of `columns` would be (the density × columns / VPLs), and each
  representative no looser than its own cluster's flux density (`mrcs.cluster_clamps`). The
  settings report the median of the VPLs' clamps.
- **glossy samples**: GLOSSY_SAMPLES eye paths per glossy shading point (glossy.py; a mirror
  takes one), and SIGHT_PER_PATH sight rays per path (rays only, no cut: on the reflections
  scene's polished floor beside the copper sphere 0, 64 and 256 sight rays left 109%, 29% and
  16% relative RMSE in the same time, 17–19 s for the crop). Paths against time
  (`bench/glossy_paths.py`, lightcuts at the defaults, whole frames, idle machine): glossy 4 /
  8 / 16 paths 6.13% / 4.37% / 3.07% in 89 / 142 / 245 s (error² × time 0.33 / 0.27 / 0.23),
  reflections 17.4% / 12.1% / 9.1% in 50 / 78 / 129 s (1.51 / 1.14 / 1.07): the camera's own
  cut is a fixed cost the paths share, so 4 paths spent too little beside it; 16 buys a little
  more per second than 8 and takes 1.7× as long.
- **most glossy samples**: MAX_FACTOR × GLOSSY_SAMPLES (64) paths and 8× the sight rays where a
  pixel's neighbours' first round was noisy (adaptive.py; sight rays up to 32× where a small
  highlight is bright beside the light around it); with Glossy Samples set, none more unless
  asked. Measured there: reflections 11.9% → 7.8% in 31.7 → 34.7 s, error² × time 2.1×
  better; glossy unchanged (4.41%: its paths are not noisy enough to take more).
- **sharp lobes**: GGX α below SHARP_ALPHA (roughness 0.1) takes the lights that rays can see
  from its paths (glossy.py). Measured on crops of the reflections scene, lightcuts at the
  defaults, relative RMSE with the line at α = 0 / 0.005 / 0.01 / 0.03 / 0.1: gold sphere
  (α 0.0025) 16 / 12 / 12 / 13 / 13%; silver (α 0.0225) 42 / 21 / 21 / 46 / 43%; copper
  (α 0.09) 34 / 34 / 34 / 34 / 77%; floor reflecting the gold sphere 24 / 5.7 / 5.7 / 5.7 /
  6.0%: lobes narrower than about the spacing of an area light's samples are served better by
  rays, wider ones by the lights.
- **sharp lobes at path vertices**: PATH_SHARP_ALPHA (every lobe) past the camera's vertex — the
  light a path vertex gathers is averaged over the pixel's paths, so the sight rays' and paths'
  noise costs less there than a cut over the lights (the rays are cheap, and a cut over an area
  light's samples through a narrow lobe is noisy and large). The core on the bundled scenes'
  exports, lightcuts at the defaults, side by side against the camera's line everywhere:
  reflections 7.80% → 4.82% relative RMSE, 22.7 → 21.6 s; glossy 4.41% → 3.28%, 35.4 → 39.5 s
  (error² × time 2.8× and 1.6× better); at 0.1 (roughness 0.32) glossy 3.96% in 36.2 s. A line set by hand
  (Sharp Alpha) holds at every vertex; with more than glossy.UNSEEN_PATH_MAX lights no ray can
  see, the camera's line (each sharp vertex sums those by brute force).
- **compensation**: rays that give back what the clamp removed, only where the clamped region is
  wider than COMPENSATE_ABOVE of the scene's size (at the automatic budgets it is a few mm in a
  room, below a pixel: the bias is not worth rays), and never for MRCS, whose compensation rays
  gather by lightcuts: on the kitchen at the defaults MRCS with 8 rays gave 11.09% relative RMSE
  in 45.5 s (0.83× Cycles at equal error), without them 11.17% in 26.0 s (1.45×).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

BUDGET = {  # (with indirect light, direct light only)
    "lightcuts": (300_000, 100_000),
    "mrcs": (100_000, 30_000),
    "brute": (10_000, 10_000),
}
INDIRECT_SHARE = 0.8
CLAMP_RATIO = 1.0
GROUP = 16
COMPENSATE_ABOVE = 0.01
COMPENSATION_RAYS = 8
DEFAULT_METHOD = "lightcuts"
PILOT_PIXELS = 256
PILOT_FULL = 0.8
PILOT_DARK = 0.5
GLOSSY_SAMPLES = 8
SIGHT_PER_PATH = 16
SHARP_ALPHA = 0.01
PATH_SHARP_ALPHA = 1.0
ROUGH_ALPHA = 0.25  # GGX α (roughness 0.5) from which VPLs light a glossy lobe and it takes no paths


def local_density(pos: np.ndarray):
    """VPLs per m² around each VPL: groups of GROUP consecutive in Morton order, their box's two
    largest extents as the area. Returns (density (n,), the group order, group starts)."""
    from .lighttree import morton_code
    n = len(pos)
    p = np.asarray(pos, np.float64)
    order = np.argsort(morton_code(p), kind="stable")
    starts = np.arange(0, n, GROUP)
    q = p[order]
    ext = np.sort(np.maximum.reduceat(q, starts) - np.minimum.reduceat(q, starts), axis=1)
    count = np.diff(np.append(starts, n))
    floor = (1e-4 * max(float(np.ptp(p, axis=0).max()), 1e-6)) ** 2
    density = np.empty(n)
    density[order] = np.repeat(count / np.maximum(ext[:, 2] * ext[:, 1], floor), count)
    return density, order, starts


def clamp_field(pos: np.ndarray, ratio: float = None):
    """The automatic clamp anywhere (cos φ / d², 1/m²): that of the VPL nearest along the Morton
    order of the VPLs `pos` — what compensation needs at the surfaces its rays hit, where a VPL
    there would have been clamped (one scene-wide value over-compensates where VPLs crowd and
    the clamp is looser, under-compensates where they are sparse). Returns points → clamps."""
    from .lighttree import morton_code
    ratio = CLAMP_RATIO if ratio is None else ratio
    p = np.asarray(pos, np.float64)
    density, order, _ = local_density(p)  # in the order of the VPLs' Morton codes
    lo, hi = p.min(0), p.max(0)
    code, clamp = morton_code(p)[order], ratio * np.pi * density[order]

    def at(points):
        q = np.clip(np.asarray(points, np.float64), lo, hi)
        c = morton_code(np.vstack([q, lo, hi]))[:len(q)]
        i = np.clip(np.searchsorted(code, c), 0, len(code) - 1)
        return clamp[i]
    return at


def local_clamp(pos: np.ndarray, ratio: float = None, luma: np.ndarray | None = None) -> np.ndarray:
    """Per-VPL clamps (cos φ / d², 1/m²) from the local VPL density (see the module's note); with
    the VPLs' luminances, each bounded by its group's mean flux rather than its own."""
    ratio = CLAMP_RATIO if ratio is None else ratio
    n = len(pos)
    if n == 0:
        return np.zeros(0, np.float32)
    density, order, starts = local_density(pos)
    out = ratio * np.pi * density
    if luma is not None:
        y = np.asarray(luma, np.float64)[order]
        count = np.diff(np.append(starts, n))
        mean = np.repeat(np.add.reduceat(y, starts) / count, count)
        factor = np.empty(n)
        factor[order] = np.where(y > 0, mean / np.maximum(y, 1e-300), 1.0)
        out = out * factor
    return out.astype(np.float32)


def clamp_radius(clamp: float) -> float:
    """Distance below which a VPL facing the receiver is clamped (m); 0 without a clamp."""
    return 1 / math.sqrt(clamp) if clamp > 0 else 0.0


def resolve(scene, settings):
    """(settings with every automatic field filled in, {field: chosen value})."""
    chosen = {}
    s = settings
    if s.method is None or s.method == "auto":
        blur = scene.camera is not None and scene.camera.aperture_radius > 0 or scene.motion is not None
        method = "mdlc" if blur else DEFAULT_METHOD
        s = dataclasses.replace(s, method=method)
        chosen["method"] = method
        if blur:
            chosen["method_reason"] = ("depth of field or motion blur: gather samples over the lens and "
                                       "shutter")
    if s.lights is None:
        with_gi, direct = BUDGET.get(s.method, BUDGET["lightcuts"])
        s = dataclasses.replace(s, lights=with_gi if s.bounces > 0 else direct)
        chosen["lights"] = s.lights
    if s.samples is None:  # one gather point a pixel would make mdlc lightcuts
        from .mdlc import SAMPLES
        s = dataclasses.replace(s, samples=SAMPLES if s.method == "mdlc" else 1)
        if s.method == "mdlc":
            chosen["samples"] = SAMPLES
    if s.indirect_fraction is None:
        s = dataclasses.replace(s, indirect_fraction=INDIRECT_SHARE if s.bounces > 0 else 0.0)
        chosen["indirect_fraction"] = s.indirect_fraction
    glossy_auto = s.glossy_samples is None
    if s.glossy_samples is None:
        s = dataclasses.replace(s, glossy_samples=GLOSSY_SAMPLES)
        if s.glossy_bounces > 0:
            chosen["glossy_samples"] = s.glossy_samples
    if s.glossy_max_samples is None:  # none more with Glossy Samples set: they are what was asked
        from .adaptive import MAX_FACTOR
        s = dataclasses.replace(s, glossy_max_samples=MAX_FACTOR * s.glossy_samples if glossy_auto
                                else s.glossy_samples)
        if s.glossy_bounces > 0 and glossy_auto:
            chosen["glossy_max_samples"] = s.glossy_max_samples
    if s.sight_samples is None:
        s = dataclasses.replace(s, sight_samples=SIGHT_PER_PATH * s.glossy_samples)
    if s.path_sharp_alpha is None:  # a line set by hand holds at every vertex
        line = PATH_SHARP_ALPHA if s.sharp_alpha is None else s.sharp_alpha
        s = dataclasses.replace(s, path_sharp_alpha=line)
    if s.sharp_alpha is None:
        s = dataclasses.replace(s, sharp_alpha=SHARP_ALPHA)
    if s.rough_alpha is None:
        s = dataclasses.replace(s, rough_alpha=ROUGH_ALPHA)
    return s, chosen


def resolve_clamp(scene, settings, vpl_pos, chosen: dict, luma=None):
    """Clamp and compensation, once the VPLs are known (render.make_lights): (settings, per-VPL
    clamps or None for the settings' one). Brute force is the exact sum over the lights: never
    clamped unless the user asks."""
    s = settings
    per_vpl = None
    if s.clamp is None:
        clamp = 0.0
        if s.method != "brute" and len(vpl_pos):
            # MRCS renders the image from `columns` lights, each standing for its cluster: its
            # spikes are those of a set that sparse, so it is clamped as one
            share = min(1.0, s.columns / len(vpl_pos)) if s.method == "mrcs" else 1.0
            # MRCS draws its representatives ∝ their light: by their group's mean flux the
            # bright ones it favours are clamped below what they stand for, so a representative
            # is bounded by its cluster's flux density instead (`mrcs.cluster_clamps`; with the
            # mean here too, uplit_room 26.8% → 29.1%, the window room 8.6% → 8.9%)
            per_vpl = local_clamp(vpl_pos, CLAMP_RATIO * share, None if s.method == "mrcs" else luma)
            clamp = round(float(np.median(per_vpl)), 3)
        s = dataclasses.replace(s, clamp=clamp)
        chosen["clamp"] = s.clamp
    if s.compensation is None:
        wide = s.clamp > 0 and clamp_radius(s.clamp) > COMPENSATE_ABOVE * scene.size
        wide = wide and s.method != "mrcs"
        s = dataclasses.replace(s, compensation=COMPENSATION_RAYS if wide else 0)
        chosen["compensation"] = s.compensation
    return s, per_vpl


def pilot_cut(ctx, tally=None) -> float:
    """Lightcuts' mean cut at PILOT_PIXELS pixels of the render (its forest stays cached);
    `tally` collects the cut's dark share (lightcuts.cut_points)."""
    from . import lightcuts, sampling
    from .mrcs import _row_points
    # over the whole frame, so a render border gets the method of the full frame
    pts = _row_points(ctx, PILOT_PIXELS, sampling.rng(ctx.settings.seed, 0, "auto/pilot"), True)
    if len(pts) == 0:
        return 0.0
    _, size, _, _ = lightcuts.cut_points(ctx, pts, lightcuts.forest(ctx), tally=tally)
    return float(size.mean())


def fallback(scene, settings, original, chosen: dict, method: str):
    """The settings resolved again for `method`: what was chosen for the first method is chosen
    anew (the user's own values stay); `chosen` is updated to match."""
    s = dataclasses.replace(settings, method=method)
    for name in ("lights", "indirect_fraction", "clamp", "compensation"):
        if name in chosen:
            setattr(s, name, getattr(original, name))
            chosen.pop(name)
    s, more = resolve(scene, s)
    chosen.update(more, method=method)
    return s
