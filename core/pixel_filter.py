"""Blender's pixel filter, as Cycles samples it: where a gather sample lands around its pixel.

Cycles draws each sample's offset from the pixel centre, x and y independently, from a 1-D
filter profile (filter importance sampling: every sample weighs 1), by an inverted CDF of the
profile (intern/cycles/scene/film.cpp, `filter_table`):
- BOX: uniform over the pixel whatever the width (Blender sets its width to 1 px; measured, see
  blend_scenes/cycles_reference.py);
- GAUSSIAN: exp(−2 (6v / 3w)²) over |v| ≤ 1.5 w, w the Film panel's width (σ = w/4);
- BLACKMAN_HARRIS: the four-term Blackman–Harris window over |v| ≤ w (Blender's default, 1.5 px).
"""
from __future__ import annotations

import numpy as np

TABLE = 1024  # profile samples; the CDF is inverted by linear interpolation between them
KINDS = ("BOX", "GAUSSIAN", "BLACKMAN_HARRIS")


def support(kind: str, width: float) -> float:
    """Half-width (px) of the profile."""
    if kind == "BOX":
        return 0.5
    if kind == "GAUSSIAN":
        return 1.5 * width
    if kind == "BLACKMAN_HARRIS":
        return width
    raise ValueError(f"unknown pixel filter {kind!r}; one of {', '.join(KINDS)}")


def profile(kind: str, width: float, v: np.ndarray) -> np.ndarray:
    """The filter's 1-D weight at offsets v (px), 0 outside its support (not normalised)."""
    r = support(kind, width)
    v = np.asarray(v, np.float64)
    inside = np.abs(v) <= r
    if kind == "BOX":
        w = np.ones_like(v)
    elif kind == "GAUSSIAN":
        w = np.exp(-2.0 * (6.0 * v / (3.0 * width)) ** 2)
    else:
        t = 2 * np.pi * (v / (2 * width) + 0.5)
        w = 0.35875 - 0.48829 * np.cos(t) + 0.14128 * np.cos(2 * t) - 0.01168 * np.cos(3 * t)
    return np.where(inside, np.maximum(w, 0.0), 0.0)


def offsets(kind: str, width: float, u: np.ndarray) -> np.ndarray:
    """Offsets (px) from the pixel centre, distributed by the profile, of uniform numbers u in
    [0, 1) (any shape; each axis of a sample takes its own)."""
    r = support(kind, width)
    if kind == "BOX" or r <= 0:
        return (np.asarray(u, np.float64) - 0.5) * (2 * r)
    v = np.linspace(-r, r, TABLE + 1)
    f = profile(kind, width, v)
    cdf = np.concatenate([[0.0], np.cumsum((f[1:] + f[:-1]) / 2)])
    cdf /= cdf[-1]
    return np.interp(u, cdf, v)
