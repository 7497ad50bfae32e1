"""Cycles' Normal Map node at shading points: the shading normal bent by a texture.

Tangent space (Cycles' `svm_node_normal_map`): the colour c becomes n = 2c − 1 and the new
normal is normalize(n_x T + n_y B + n_z N) with N the interpolated (unnormalised) smooth
normal, T the interpolated MikkTSpace tangent of the node's UV map and B = sign · N × T; world
space takes n itself. Strength s ≠ 1 mixes: normalize(N + (N' − N) s). Cycles builds the frame
in object space and transforms the result; here T and N are already in world space, which is
the same for rotations and uniform scales (non-uniform scales bend the result slightly).
"""
from __future__ import annotations

import numpy as np

from .textures import interpolate, points


def bend(scene, mat, prim, bary, N, Ns):
    """(shading normals (K, 3), (K,) bool where a map applied) for points of materials `mat` on
    triangles `prim` at `bary`: `N` (unit, front-face side, float64) where no Normal Map
    applies, the mapped normal where one does; Ns (K, 3) is the unnormalised interpolated
    smooth normal."""
    inputs = [b for b in scene.materials.inputs if b.target == "normal"]
    mapped = np.zeros(len(N), bool)
    if not inputs:
        return N, mapped
    N = N.copy()
    for b in inputs:  # a loop over the scene's normal maps, vectorised over the points
        at = np.nonzero(mat == b.material)[0]
        if not len(at):
            continue
        data = (scene.tex_coords, scene.colors, scene.materials.textures)
        n = 2 * b.color(points(data, prim[at], bary[at])) - 1
        base = N[at]
        if b.space == "TANGENT":
            t4 = interpolate(scene.tangents[b.tangents], prim[at], bary[at])  # (k, 4)
            T, sign = t4[:, :3], t4[:, 3:4]
            nrm = Ns[at]
            B = sign * np.cross(nrm, T)
            new = n[:, 0:1] * T + n[:, 1:2] * B + n[:, 2:3] * nrm
        else:
            new = n
        ln = np.linalg.norm(new, axis=1, keepdims=True)
        new = np.where(ln > 1e-12, new / np.maximum(ln, 1e-30), base)
        if b.strength != 1:
            mixed = base + (new - base) * max(b.strength, 0.0)
            lm = np.linalg.norm(mixed, axis=1, keepdims=True)
            new = np.where(lm > 1e-12, mixed / np.maximum(lm, 1e-30), base)
        N[at] = new
        mapped[at] = True
    return N, mapped


GGX, NONE, CHIANG = 1, 0, 2  # Scene.materials.bump_model


def shadowing(Ns, N, wi, model, Ng=None):
    """Cycles' `bump_shadowing_term` for points whose shading normal N a map bent away from the
    smooth normal Ns (both (K, 3), unit): (diffuse factor, valid) shaped like wi's leading axes
    ((K, L) for wi (K, L, 3), (K,) for (K, 3)); `model` (K,) per point (Scene bump_model):
    - Blender 5 (after Conty Estevez et al. 2019): light from the other side of Ns than N leaves
      (valid False: no lobe takes it); with Bump Map Correction (GGX) the diffuse lobe is
      shadowed as a GGX microsurface of α² = tan²∠(N, Ns)/8 seen at ∠(Ns, wi), which keeps the
      bumps from lighting up past the terminator; without it (NONE), nothing more;
    - Blender 4 with Bump Map Correction (CHIANG, Chiang et al. 2019): the diffuse lobe times
      g = (Ng·wi)/((N·wi)(Ng·N)) smoothed (−g³ + g² + g below 1), Ng the geometric normal.
    Exactly 1 where N is Ns."""
    two = wi.ndim == 2
    w = wi[:, None, :] if two else wi
    model = np.asarray(model)[:, None]
    cos_si = np.einsum("kd,kld->kl", Ns, w)
    cos_sn = np.sum(Ns * N, axis=1)[:, None]
    cos_ni = np.einsum("kd,kld->kl", N, w)
    valid = cos_si * cos_sn * cos_ni >= 0
    cos_d = np.minimum(np.abs(cos_sn), 1.0)
    cos_i = np.abs(cos_si)
    tan2_d = 1 / np.maximum(cos_d * cos_d, 1e-12) - 1
    a2 = np.clip(0.125 * tan2_d, 0, 1)
    tan2_i = np.maximum(1 / np.maximum(cos_i * cos_i, 1e-12) - 1, 0)
    g1 = 1 / (1 + 0.5 * (np.sqrt(1 + a2 * tan2_i) - 1))
    flat = (cos_d >= 1 - 1e-7) | (model != GGX)
    factor = np.where(valid, np.where(flat, 1.0, np.where(cos_i < 1e-6, 0.0, g1)), 0.0)
    old = model == CHIANG
    if Ng is not None and np.any(old):
        g = np.einsum("kd,kld->kl", Ng, w) / np.where(np.abs(cos_ni) > 1e-12, cos_ni, 1e-12)
        g = g / np.where(np.abs(np.sum(Ng * N, axis=1)) > 1e-12, np.sum(Ng * N, axis=1), 1e-12)[:, None]
        term = np.where(g >= 1, 1.0, np.where(g < 0, 0.0, -g ** 3 + g * g + g))
        unbent = cos_d >= 1 - 1e-7
        factor = np.where(old, np.where(unbent, 1.0, term), factor)
        valid = np.where(old, True, valid)
    return (factor[:, 0], valid[:, 0]) if two else (factor, valid)
