"""The automatic settings: what a user gets who switches the engine on and presses F12.

A `Settings` field left as None (the default) is chosen here, from the scene and the method;
a field the user set is kept as it is. `resolve` returns the settings the render uses and the
choices it made (name → value), which the render reports in its stats, the command line's
summary line and the Render Properties panel.

- **method**: lightcuts. Its cost grows with the logarithm of the light count and its Error AOV
  is a certificate; MRCS is faster where the image is a low-rank matrix, but nothing tells that
  before rendering, and where it is not (many lights, each with its own shadows) its estimate
  is noisy without saying so in a bound. Brute force is the reference, never chosen.
- **lights** (the total point-light budget): for lightcuts 300K with indirect light, 100K
  without (soft shadows of area lights, environment light); MRCS renders every light at each of
  its rows, so 100K and 30K; brute force 10K. Measured on the Cornell box (issue 15): lightcuts at
  300K lights unclamped reached 4.9% in less time than 10K lights clamped with compensation (6.7%).
- **indirect share**: 0.8 of the budget for VPLs; when the scene's direct lights are exact (points
  without radius, suns without angle) they need fewer than their share, and VPLs take the rest.
- **clamp**: a bound on one VPL's contribution relative to the light the VPLs carry — the
  irradiance one VPL may give is at most CLAMP_RATIO times the mean irradiance of the whole VPL
  set spread over the scene's surfaces, E_j ≤ CLAMP_RATIO · N Φ_j / A. As a bound on
  cos φ cos θ / d² that is CLAMP_RATIO · π · N / A: it rises with the VPL count, so the clamped
  region (d below √(A / (CLAMP_RATIO π N))) and the bias shrink as the budget grows, where a
  fixed cos/d² clamp would keep its bias whatever the budget.
- **compensation**: rays that give back what the clamp removed, only where the clamped region is
  wider than COMPENSATE_ABOVE of the scene's size (at the automatic budgets it is a few mm in a
  room, below a pixel: the bias is not worth rays).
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
COMPENSATE_ABOVE = 0.01
COMPENSATION_RAYS = 8
DEFAULT_METHOD = "lightcuts"


def surface_area(scene) -> float:
    """One-sided area of the scene's triangles (m²)."""
    if scene.triangle_count == 0:
        return 0.0
    v = np.asarray(scene.vertices, np.float64)
    return float(0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1).sum())


def clamp_for(scene, n_vpl: int) -> float:
    """The relative clamp as a cos/d² bound (1/m²) for n_vpl VPLs (0 when there are none)."""
    area = surface_area(scene)
    if n_vpl < 1 or area <= 0:
        return 0.0
    return CLAMP_RATIO * math.pi * n_vpl / area


def clamp_radius(scene, clamp: float) -> float:
    """Distance below which a VPL facing the receiver is clamped (m); 0 without a clamp."""
    return 1 / math.sqrt(clamp) if clamp > 0 else 0.0


def resolve(scene, settings):
    """(settings with every automatic field filled in, {field: chosen value})."""
    chosen = {}
    s = settings
    if s.method is None or s.method == "auto":
        s = dataclasses.replace(s, method=DEFAULT_METHOD)
        chosen["method"] = DEFAULT_METHOD
    if s.lights is None:
        with_gi, direct = BUDGET.get(s.method, BUDGET["lightcuts"])
        s = dataclasses.replace(s, lights=with_gi if s.bounces > 0 else direct)
        chosen["lights"] = s.lights
    if s.indirect_fraction is None:
        s = dataclasses.replace(s, indirect_fraction=INDIRECT_SHARE if s.bounces > 0 else 0.0)
        chosen["indirect_fraction"] = s.indirect_fraction
    return s, chosen


def resolve_clamp(scene, settings, n_vpl: int, chosen: dict):
    """Clamp and compensation, once the VPL count is known (render.make_lights). Brute force
    is the exact sum over the lights: never clamped unless the user asks."""
    s = settings
    if s.clamp is None:
        s = dataclasses.replace(s, clamp=0.0 if s.method == "brute" else round(clamp_for(scene, n_vpl), 6))
        chosen["clamp"] = s.clamp
    if s.compensation is None:
        wide = s.clamp > 0 and clamp_radius(scene, s.clamp) > COMPENSATE_ABOVE * scene.size
        s = dataclasses.replace(s, compensation=COMPENSATION_RAYS if wide else 0)
        chosen["compensation"] = s.compensation
    return s
