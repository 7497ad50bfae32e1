"""Alpha cut-outs: surfaces whose Principled Alpha comes from a texture, which rays pass where
the alpha is below one half.

Cycles blends a surface of alpha a with what lies behind it (a·surface + (1 − a)·behind) and
lets shadows through by (1 − a). Cut-out textures (leaves, fences, decals) hold 0 or 1 almost
everywhere, where the two agree; here every ray — camera, shadow, glossy, VPL path — passes a hit
whose alpha is below ½ and stops at one above, so a fractional alpha is rounded (the exporter
warns when a texture holds much of it). The alpha is read as the material inputs are
(textures.py): the node's Alpha output, one channel, or the colour's luminance.
"""
from __future__ import annotations

import numpy as np

from .textures import points

THRESHOLD = 0.5


def of_scene(scene):
    """The Tracer's `cutout` for a scene: (transparent(prim, u, v), (T,) bool), or None when no
    material has a textured alpha."""
    inputs = [b for b in scene.materials.inputs if b.target == "alpha"]
    if not inputs or not len(scene.material):
        return None
    mats = np.zeros(len(scene.materials), bool)
    mats[[b.material for b in inputs]] = True
    data, material = (scene.tex_coords, scene.colors, scene.materials.textures), scene.material

    def transparent(prim, u, v):
        mat = material[prim]
        alpha = np.ones(len(prim), np.float32)
        for b in inputs:  # a loop over the cut-out materials, vectorised over the hits
            at = np.nonzero(mat == b.material)[0]
            if len(at):
                alpha[at] = b.value(points(data, prim[at], np.stack([u[at], v[at]], 1)))
        return alpha < THRESHOLD

    return transparent, mats[material]
