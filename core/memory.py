"""The memory a render will need, estimated before anything is allocated, so a light budget or a
resolution that cannot fit is refused with the figure instead of ending in an out-of-memory kill.

Per light (tracemalloc's peaks on the uplit room with 300K lights, rounded up): the light
arrays and the VPL paths 149 B; lightcuts' forest 672 B at its build's peak, its bound table
included (2n nodes of boxes, cones, centroids, intensities, and the sort permutations), and
256 B more since every node keeps 8 draws of its representative (lighttree.REP_STREAMS; 64 B
kept, the rest the draws' scores while the tree is built). MRCS keeps its reduced
matrix of rows × (1 + held-out share) float32 luminances per light, and renders its columns as
a light set of their own. Per pixel: the frame (rgb, alpha, cut, error) and the tile buffers,
~0.1 KB, and with a second round of glossy paths (adaptive.py) its first round's frame and
what each pixel keeps for it, ~0.1 KB more. Tiles and cut wavefronts are bounded by the tile
size, not the scene. Textures are kept as stored (a 4K RGBA byte image is 64 MiB) and copied
into each worker process.
"""
from __future__ import annotations

import os

PER_LIGHT = 200
PER_LIGHT_TREE = 1000  # the forest with its bound table
TREE_PICKLE = 520  # the forest as handed to workers (handoff.py; the Cornell box, 300K lights: 149 MB)
PER_PIXEL = 100
SHARE = 0.8  # of the memory free now, the most a render may plan to use


def estimate(scene, settings, workers: int = 1) -> int:
    """Bytes the render will need at its peak (an estimate, rounded up), with `workers` worker
    processes that each hold the lights and their own light trees (workers.py)."""
    n = int(settings.lights)
    need = n * PER_LIGHT * (1 + workers) + scene.width * scene.height * PER_PIXEL
    from .adaptive import wanted
    if wanted(settings):
        need += scene.width * scene.height * PER_PIXEL
    if settings.method in ("lightcuts", "mdlc") or settings.compensation:
        need += n * PER_LIGHT_TREE * workers
        if workers > 1:  # the parent's own (the pilot's, auto.py), and the copy handed to the workers
            from .workers import SEND_TREES
            need += n * PER_LIGHT_TREE + min(n * TREE_PICKLE, SEND_TREES)
    if settings.method == "mrcs":
        from .mrcs import VALIDATION
        need += int(n * settings.rows * (1 + VALIDATION) * 4 * 2)  # the matrix and one working copy
    need += int(scene.triangle_count) * 200 * (1 + workers)  # Embree's BVH and the scene's arrays
    # textures and per-corner data: every worker holds its own copy of the scene
    need += (sum(t.nbytes for t in scene.materials.textures)
             + sum(int(c.nbytes) for c in scene.tex_coords + scene.tangents + scene.colors)) * workers
    return need


def available() -> int:
    """Bytes free now (Linux: MemAvailable), or 0 when the system does not say."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 0
