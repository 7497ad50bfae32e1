"""Whether a finished render's own figures show that its method failed, said to the user.

Each method knows where it breaks down, from what it measured while rendering:
- lightcuts: a pixel whose cut reached the maximum has neither met the error threshold nor
  saved anything over brute force; over a large share of the image (CUT_FULL_SHARE) the light is
  mostly blocked in ways the bounds cannot see (a room lit through a window: its sun and sky).
- multidimensional lightcuts: the same share of pixels whose cut of (gather, light) pairs hit
  the maximum — one cut covers all the pixel's gather points, so many samples want a larger one
  (dof_motion at the defaults, a window: 44% at 32 samples; the error 8.2% there, 7.7% at 4 000).
- MRCS: its Error AOV estimates the relative standard error per pixel; its RMS weighted by
  brightness, each pixel's counted at most ERROR_CAP (the variance model blows up at a few
  pixels: on window_room 1% of them predict thousands), above MRCS_ERROR says the columns are
  too few for the scene's shadows (many lights, each casting its own). Measured at the defaults,
  half resolution: hall 0.203 (MRCS fails there: 0.31× Cycles at equal error), window_room 0.132
  (MRCS is the automatic choice there: 2.3×), kitchen 0.042, Cornell box 0.029, tableau 0.028 —
  the margins on either side are thin.
"""
from __future__ import annotations

import numpy as np

from .lighttree import LUMA

CUT_FULL_SHARE = 0.25
MRCS_ERROR = 0.15
ERROR_CAP = 0.5


def figures(method: str, frame, settings, cut_full=None) -> dict:
    """The figures the verdict rests on, for the stats. `cut_full` (h, w): where the method says
    its cut was full (mdlc, whose CutSize adds its glossy vertices' cut to its gather points')."""
    if method in ("lightcuts", "mdlc"):
        shaded = frame.cut_size > 0
        cap = settings.max_cut
        if method == "mdlc":
            from .mdlc import max_pairs
            cap = max_pairs(settings)
        full = ((frame.cut_size >= cap) if cut_full is None else (cut_full > 0)) & shaded
        return {"cut_full_share": float(full.sum() / max(int(shaded.sum()), 1))}
    if method == "mrcs":
        y = np.maximum(frame.rgb.astype(np.float64) @ LUMA, 0)
        e = np.where(np.isfinite(frame.error), frame.error, ERROR_CAP)
        e = np.minimum(e, ERROR_CAP).astype(np.float64)
        w = float(np.sum(y * y))
        return {"predicted_error": float(np.sqrt(np.sum((e * y) ** 2) / w)) if w > 0 else 0.0}
    return {}


def warnings(method: str, found: dict, settings) -> list[str]:
    out = []
    share = found.get("cut_full_share", 0.0)
    if share >= CUT_FULL_SHARE and method == "mdlc":
        from .mdlc import max_pairs
        out.append(f"the multidimensional cut reached its maximum ({max_pairs(settings)} pairs: Max Cut × "
                   f"√{settings.samples} gather samples, more with glossy gather points) at "
                   f"{100 * share:.0f}% of pixels: raise Max Cut "
                   "for the error threshold to hold there")
    elif share >= CUT_FULL_SHARE:
        out.append(f"lightcuts' cut reached its maximum ({settings.max_cut}) at {100 * share:.0f}% of "
                   "pixels: there it is neither within the error threshold nor faster than brute force, "
                   "as where most light is blocked (a room lit through a window); render with MRCS, "
                   "or raise Max Cut")
    err = found.get("predicted_error", 0.0)
    if err > MRCS_ERROR:
        out.append(f"MRCS's own error estimate is {100 * err:.0f}% (relative standard error, weighted by "
                   f"brightness): {settings.columns} columns are too few for this scene's shadows; "
                   "render with lightcuts, or raise Columns")
    return out
