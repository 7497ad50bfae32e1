"""Eye rays on Cycles' pixel grid, and the shading points where they hit.

Blender's model: the image plane's extent along the *fit* axis is sensor/lens (perspective, at
unit distance) or ortho_scale (orthographic); AUTO fits the sensor width to the larger image
side. Shift moves the plane by a fraction of that extent. Clipping is planar, along the view axis.
Pixel (x, y), row 0 at the top, is sampled at its centre, or at `jitter` within it. With an
aperture (depth of field) each ray starts at `lens` (a point of the unit disk) on a thin lens
and passes through the point the pinhole ray meets at the focus distance along the view axis —
Cycles' model.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import normal_map, terminator
from .scene import Camera


@dataclass
class ShadingPoints:
    """Surface points seen through pixels. All (K, ...) float32 unless noted."""

    P: np.ndarray  # positions
    Ng: np.ndarray  # geometric normal, flipped towards the viewer
    N: np.ndarray  # shading normal, flipped with Ng (it may still face away from Ng or the viewer)
    wo: np.ndarray  # unit direction towards the viewer
    material: np.ndarray  # (K,) int32
    pixel: np.ndarray  # (K,) int64 index into the tile's pixels
    weight: np.ndarray  # (K,) sample weight within its pixel (1 for one sample per pixel)
    # Shadow terminator (terminator.py): the lift of a shadow ray's origin leaving on the front
    # (viewer's) side and on the back side of Ng, and the cutoff (0: flat, never lifted).
    lift: np.ndarray | None = None  # (K, 3)
    lift_back: np.ndarray | None = None  # (K, 3)
    cutoff: np.ndarray | None = None  # (K,)
    # (K,) float64, or None: the luminance the point's light is judged against when larger than
    # its own (a glossy path vertex: its pixel's light over the path's weight; glossy.py)
    scale: np.ndarray | None = None
    prim: np.ndarray | None = None  # (K,) int32 the triangle, where textures are read
    bary: np.ndarray | None = None  # (K, 2) float32 Embree's barycentrics on it
    # (K, 3) the smooth normal where a normal map bent N (N itself elsewhere); None: no maps
    # (normal_map.shadowing)
    Ns: np.ndarray | None = None
    # (K,) int64 the motion instant each point lives at, where one batch mixes instants (the
    # gather points of multidimensional lightcuts); None: the context's tracer's
    instant: np.ndarray | None = None
    # (K,) float32 the GGX α below which each point's lobe is sharp, where a batch mixes the camera's
    # line and the paths' (glossy.reflect); None: the material table's `sharp_alpha`
    sharp_line: np.ndarray | None = None

    FIELDS = ("P", "Ng", "N", "wo", "material", "pixel", "weight", "lift", "lift_back", "cutoff", "scale",
              "prim", "bary", "Ns", "instant", "sharp_line")

    def __len__(self) -> int:
        return len(self.P)

    def take(self, idx) -> "ShadingPoints":
        return ShadingPoints(*(None if getattr(self, f) is None else getattr(self, f)[idx]
                               for f in self.FIELDS))

    @staticmethod
    def concat(parts: list) -> "ShadingPoints":
        """One batch of several (a field missing in some part is filled: Ns with N, others None)."""
        def field(f):
            have = [getattr(p, f) for p in parts]
            if all(x is None for x in have):
                return None
            if f == "Ns":
                have = [p.N if x is None else x for p, x in zip(parts, have)]
            if any(x is None for x in have):
                return None
            return np.concatenate(have)
        return ShadingPoints(*(field(f) for f in ShadingPoints.FIELDS))


def _plane_extent(cam: Camera, width: int, height: int) -> tuple[float, float]:
    """Half extents (x, y) of the image plane: at unit distance (persp) or in metres (ortho)."""
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if width >= height else "VERTICAL"
        sensor = cam.sensor_width
    else:
        sensor = cam.sensor_width if fit == "HORIZONTAL" else cam.sensor_height
    full = cam.ortho_scale if cam.type == "ORTHO" else sensor / cam.lens
    if fit == "HORIZONTAL":
        return full / 2, full / 2 * height / width
    return full / 2 * width / height, full / 2


def _fit_extent(cam: Camera, hx: float, hy: float) -> float:
    """The image plane's full extent along the fit axis: what shift is a fraction of."""
    if cam.sensor_fit == "AUTO":
        return 2 * max(hx, hy)
    return 2 * hx if cam.sensor_fit == "HORIZONTAL" else 2 * hy


def eye_rays(cam: Camera, width: int, height: int, xs: np.ndarray, ys: np.ndarray,
             jitter: np.ndarray | None = None, lens: np.ndarray | None = None):
    """World-space rays through pixels (xs, ys) of a width×height frame: through their centres,
    or at `jitter` (K, 2) from their corners, in pixels ([0, 1)² is within them; the pixel filter
    spreads gather samples beyond); from `lens` (K, 2), points of the unit disk,
    when the camera has an aperture.

    Returns origins (K,3), unit directions (K,3), and the far distance (K,) per ray; origins are
    already on the near clipping plane (pinhole) or on the lens.
    """
    hx, hy = _plane_extent(cam, width, height)
    fit_full = _fit_extent(cam, hx, hy)
    jx, jy = (0.5, 0.5) if jitter is None else (jitter[:, 0], jitter[:, 1])
    px = ((xs + jx) / width * 2 - 1) * hx + cam.shift_x * fit_full
    py = (1 - (ys + jy) / height * 2) * hy + cam.shift_y * fit_full
    m = np.asarray(cam.matrix, np.float64)
    rot, loc = m[:3, :3], m[:3, 3]
    k = len(px)
    if cam.type == "ORTHO":
        local_o = np.stack([px, py, np.zeros(k)], axis=1)
        local_d = np.tile([0.0, 0.0, -1.0], (k, 1))
    else:
        local_o = np.zeros((k, 3))
        local_d = np.stack([px, py, -np.ones(k)], axis=1)  # at unit view depth
    if lens is not None and cam.aperture_radius > 0:
        # Thin lens: aim at the pinhole ray's point at the focus depth, from a point on the lens.
        focus = local_o + local_d * cam.focus_distance
        local_o = local_o.copy()
        local_o[:, 0] += lens[:, 0] * cam.aperture_radius
        local_o[:, 1] += lens[:, 1] * cam.aperture_radius
        local_d = focus - local_o
    unit = local_d / np.linalg.norm(local_d, axis=1, keepdims=True)
    per_depth = 1.0 / np.maximum(-unit[:, 2], 1e-12)  # ray length per unit of view depth
    o_local = local_o + unit * (cam.clip_start * per_depth)[:, None]  # clipping is planar
    far = (cam.clip_end - cam.clip_start) * per_depth
    o = o_local @ rot.T + loc
    d = unit @ rot.T
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-30)
    return o.astype(np.float32), d.astype(np.float32), np.asarray(far, np.float32)


def project(cam: Camera, width: int, height: int, points: np.ndarray, matrix: np.ndarray | None = None):
    """Where world points (n, 3) land on the frame: pixel coordinates (n, 2), x to the right and y
    down from the frame's top-left corner (a pixel's centre at +0.5), the inverse of `eye_rays`'
    pinhole; NaN for points on or behind the camera's plane. `matrix` (4, 4): the camera-to-world
    to use instead of the camera's own (a moving camera at one instant)."""
    hx, hy = _plane_extent(cam, width, height)
    fit_full = _fit_extent(cam, hx, hy)
    m = np.asarray(cam.matrix if matrix is None else matrix, np.float64)
    rot = m[:3, :3] / np.maximum(np.linalg.norm(m[:3, :3], axis=0, keepdims=True), 1e-30)
    local = (np.asarray(points, np.float64) - m[:3, 3]) @ rot  # world → camera axes
    if cam.type == "ORTHO":
        px, py = local[:, 0], local[:, 1]
        px = np.where(local[:, 2] < 0, px, np.nan)
    else:
        depth = -local[:, 2]
        ok = depth > 1e-12
        px = np.where(ok, local[:, 0] / np.where(ok, depth, 1), np.nan)
        py = local[:, 1] / np.where(ok, depth, 1)
    px = px - cam.shift_x * fit_full
    py = py - cam.shift_y * fit_full
    return np.stack([(px / hx + 1) / 2 * width, (1 - py / hy) / 2 * height], axis=1)


def shade_hits(scene, prim, u, v, origins, directions, dist, shadows: bool = True
               ) -> tuple[np.ndarray, ShadingPoints]:
    """Shading points for the rays that hit. Returns (hit mask, points in pixel order).
    shadows=False: points that cast no shadow ray (a sight ray going on) get no lifted shadow
    origins (`terminator.lift`, a third of this function's time on the reflections scene)."""
    hit = prim >= 0
    idx = np.nonzero(hit)[0]
    t = prim[idx]
    tri = scene.vertices[t].astype(np.float64)
    bu = u[idx].astype(np.float64)[:, None]
    bv = v[idx].astype(np.float64)[:, None]
    P = origins[idx].astype(np.float64) + directions[idx].astype(np.float64) * dist[idx, None]
    Ng = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    Ng /= np.maximum(np.linalg.norm(Ng, axis=1, keepdims=True), 1e-30)
    nrm = scene.normals[t].astype(np.float64)
    Ns = (1 - bu - bv) * nrm[:, 0] + bu * nrm[:, 1] + bv * nrm[:, 2]
    ln = np.linalg.norm(Ns, axis=1, keepdims=True)
    N = np.where(ln > 1e-12, Ns / np.maximum(ln, 1e-30), Ng)  # Cycles: a zero normal is Ng
    material = scene.material[t]
    smooth_n = None
    if scene.tangents or scene.materials.inputs:
        bent, mapped = normal_map.bend(scene, material, t, np.concatenate([bu, bv], 1), N, Ns)
        if np.any(mapped):
            smooth_n, N = N, bent
    wo = -directions[idx].astype(np.float64)
    # Surfaces are two-sided, as in Cycles: a back face flips both normals, so the shading
    # normal keeps its side of the face (a custom normal may point into it).
    flip = np.sum(Ng * wo, axis=1) < 0
    Ng[flip] *= -1
    N[flip] *= -1
    if smooth_n is not None:
        smooth_n[flip] *= -1
    cutoff = scene.terminator_offsets()[t]
    smooth = (cutoff > 0) & np.any(np.abs(nrm - nrm[:, :1]) > 1e-6, axis=(1, 2))
    lift = np.zeros((len(idx), 3), np.float32)
    lift_back = np.zeros((len(idx), 3), np.float32)
    if shadows and np.any(smooth):
        s = np.nonzero(smooth)[0]
        args = (tri[s], nrm[s], bu[s, 0], bv[s, 0])
        lift[s] = terminator.lift(*args, Ng[s])
        lift_back[s] = terminator.lift(*args, -Ng[s])
    pts = ShadingPoints(
        P=P.astype(np.float32), Ng=Ng.astype(np.float32), N=N.astype(np.float32), wo=wo.astype(np.float32),
        material=material.astype(np.int32), pixel=idx.astype(np.int64),
        weight=np.ones(len(idx), np.float32), lift=lift, lift_back=lift_back,
        cutoff=np.where(smooth, cutoff, 0).astype(np.float32), prim=t.astype(np.int32),
        bary=np.stack([u[idx], v[idx]], 1).astype(np.float32),
        Ns=None if smooth_n is None else smooth_n.astype(np.float32))
    return hit, pts
