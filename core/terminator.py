"""Shadow-ray origins off smooth-shaded triangles, as Cycles places them (the shadow terminator).

A smooth (interpolated) normal says the surface is curved where its triangles are flat. A
shadow ray that leaves a flat triangle at a grazing angle towards a light the shading normal
faces hits the next triangle of the curved surface: the faceted "terminator" shadow. Cycles
(`shadow_ray_offset`, Hanika 2021) starts such rays from the point lifted onto the curved
surface the corner normals describe: a parabolic patch through the corners, bounded by a local
linear envelope (`lift`). The lift is applied in full while the light is within the object's
Shadow Terminator Geometry Offset (cos, default 0.1) of the shading or geometric horizon and
fades out above it (`origins`). Flat-shaded triangles (corner normals equal to the face's) are
never lifted.
"""
from __future__ import annotations

import numpy as np


def lift(V: np.ndarray, Nc: np.ndarray, bu: np.ndarray, bv: np.ndarray, Ng: np.ndarray) -> np.ndarray:
    """Cycles' `shadow_ray_smooth_surface_offset` (K, 3): corners V (K, 3, 3), corner normals Nc
    (K, 3, 3), barycentrics (bu, bv) of the hit (weights 1 − bu − bv, bu, bv), Ng the side the
    ray leaves from (K, 3)."""
    V, Nc, Ng = (np.asarray(a, np.float64) for a in (V, Nc, Ng))
    w = np.stack([1 - bu - bv, bu, bv], 1).astype(np.float64)[..., None]  # (K, 3, 1)
    P = np.sum(V * w, 1)
    n = np.sum(Nc * w, 1)  # not normalised, as in Cycles
    d = lambda a, b: np.einsum("kd,kd->k", a, b)  # noqa: E731
    u, v = w[:, 0, 0], w[:, 1, 0]
    a = d(Nc[:, 2] - Nc[:, 0], V[:, 0] - V[:, 2])
    b = d(Nc[:, 2] - Nc[:, 1], V[:, 1] - V[:, 2])
    c = d(Nc[:, 1] - Nc[:, 0], V[:, 1] - V[:, 0])
    h = a * u * (u - 1) + (a + b + c) * u * v + b * v * (v - 1)  # the parabolic patch
    front = d(n, Ng) > 0
    sgn = np.where(front, 1.0, -1.0)
    hs = []
    for i in range(3):  # the three corners' linear envelopes
        j, k = (i + 1) % 3, (i + 2) % 3
        e = np.maximum(np.maximum(sgn * d(V[:, j] - V[:, i], Nc[:, i]),
                                  sgn * d(V[:, k] - V[:, i], Nc[:, i])), 0)
        hs.append(np.maximum(sgn * d(V[:, i] - P, Nc[:, i]) + e, 0))
    hmin = np.minimum(np.minimum(hs[0], hs[1]), hs[2])
    h = np.where(front, np.maximum(hmin, 0.5 * h), np.minimum(-hmin, 0.5 * h))
    return (n * h[:, None]).astype(np.float32)


def amount(NL: np.ndarray, NgL: np.ndarray, cutoff: np.ndarray) -> np.ndarray:
    """How much of the lift a ray gets (0–1): in full near either horizon, none above the cutoff.
    NL = |N·L| and NgL = Ng·L on the light's side (Cycles' transition, `shadow_ray_offset`)."""
    c = np.maximum(cutoff, 1e-12)
    near = np.clip(2 - (NgL + NL) / c, 0, 1)
    far = np.clip(1 - NgL / c, 0, 1)
    return np.where(cutoff > 0, np.where(NL < cutoff, near, far), 0).astype(np.float32)
