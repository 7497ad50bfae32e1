"""Image textures read at shading points, as Cycles' Image Texture node reads them.

A `Texture` keeps an image as Blender stores it — 8-bit bytes or floats, row 0 at the bottom
(v = 0) — so a 4K RGBA byte image costs 64 MiB, not the 256 MiB of float32. A lookup is
Cycles' (`kernel/svm/image.h`): texel coordinates x·W − ½ (Linear: four taps, bilinear) or
⌊x·W⌋ (Closest), the extension wrapping (Repeat), clamping (Extend), mirroring (Mirror) or
reading transparent black outside the image (Clip); bytes that encode sRGB are converted to
linear *after* interpolation, as Cycles does for textures it keeps compressed as sRGB.

A `TextureInput` binds a texture to one input of one material: which output (Color, or Alpha),
how a colour becomes a number (Blender's Color → Float: the scene-linear luminance, or one
channel through a Separate Color node), the coordinates (an index into the scene's
per-corner texture coordinates: a UV map, Generated or Object), and the Mapping node between
them as an affine map of those coordinates.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)  # Blender's default scene-linear luminance
# the inputs a texture can drive; "emission" is colour × strength (W/(m² sr))
TARGETS = ("base_color", "roughness", "metallic", "normal", "alpha", "emission")
EXTENSIONS = ("REPEAT", "EXTEND", "CLIP", "MIRROR")
INTERPOLATIONS = ("Linear", "Closest")


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, np.float32)
    lin = np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0.04045) + 0.055) / 1.055) ** 2.4)
    return lin.astype(np.float32)


@dataclass
class Texture:
    """An image: pixels (H, W, C), C in 1–4, uint8 (0–255) or float16/float32, row 0 at v = 0."""

    pixels: np.ndarray
    srgb: bool = False  # the values encode sRGB (8-bit colour images): linearised after lookup
    extension: str = "REPEAT"
    interpolation: str = "Linear"
    name: str = ""

    def __post_init__(self):
        p = np.asarray(self.pixels)
        if p.ndim == 2:
            p = p[..., None]
        if p.ndim != 3 or not 1 <= p.shape[2] <= 4 or p.shape[0] < 1 or p.shape[1] < 1:
            raise ValueError(f"texture '{self.name}': pixels must be (H, W, 1–4), not {p.shape}")
        if p.dtype != np.uint8:
            p = p.astype(np.float16 if p.dtype == np.float16 else np.float32)
        self.pixels = np.ascontiguousarray(p)
        if self.extension not in EXTENSIONS:
            raise ValueError(f"texture '{self.name}': extension {self.extension} is not one of {EXTENSIONS}")
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"texture '{self.name}': interpolation {self.interpolation} is not one of "
                             f"{INTERPOLATIONS}")

    @property
    def nbytes(self) -> int:
        return int(self.pixels.nbytes)

    def _index(self, i: np.ndarray, n: int):
        """Texel indices in range and whether each reads the image (Clip reads 0 outside it)."""
        if self.extension == "REPEAT":
            return np.mod(i, n), None
        if self.extension == "MIRROR":
            j = np.mod(i, 2 * n)
            return np.where(j >= n, 2 * n - 1 - j, j), None
        inside = (i >= 0) & (i < n) if self.extension == "CLIP" else None
        return np.clip(i, 0, n - 1), inside

    def _taps(self, ix, iy) -> np.ndarray:
        h, w = self.pixels.shape[:2]
        jx, ox = self._index(ix, w)
        jy, oy = self._index(iy, h)
        v = self.pixels[jy, jx].astype(np.float32)
        if self.pixels.dtype == np.uint8:
            v *= np.float32(1 / 255)
        if v.shape[1] in (1, 3):  # opaque inside the image (Cycles stores RGBA)
            v = np.concatenate([v, np.ones((len(v), 1), np.float32)], axis=1)
        if ox is not None:
            v *= (ox & oy)[:, None]
        return v

    def raw(self, xy: np.ndarray) -> np.ndarray:
        """The stored values at image coordinates xy (K, 2) ([0, 1]² covers the image),
        interpolated, before any colour conversion: (K, 2) grey and alpha or (K, 4) RGBA."""
        h, w = self.pixels.shape[:2]
        x = np.asarray(xy[:, 0], np.float64) * w
        y = np.asarray(xy[:, 1], np.float64) * h
        if self.interpolation == "Closest":
            return self._taps(np.floor(x).astype(np.int64), np.floor(y).astype(np.int64))
        x, y = x - 0.5, y - 0.5
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = (x - x0).astype(np.float32)[:, None], (y - y0).astype(np.float32)[:, None]
        x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
        bottom = self._taps(x0, y0) * (1 - fx) + self._taps(x0 + 1, y0) * fx
        top = self._taps(x0, y0 + 1) * (1 - fx) + self._taps(x0 + 1, y0 + 1) * fx
        return bottom * (1 - fy) + top * fy

    def rgba(self, values: np.ndarray, unassociate: bool = False) -> np.ndarray:
        """Values from `raw` (K, 2 or 4) → linear RGBA (K, 4); `unassociate` divides the colour
        by alpha where it is strictly between 0 and 1 (Cycles, when the Alpha output is used)."""
        rgb = np.repeat(values[:, :1], 3, axis=1) if values.shape[1] == 2 else values[:, :3]
        if unassociate:
            a = values[:, -1:]
            rgb = np.where((a > 0) & (a < 1), rgb / np.where(a > 0, a, 1), rgb)
        if self.srgb:
            rgb = srgb_to_linear(rgb)
        return np.concatenate([rgb, values[:, -1:]], axis=1).astype(np.float32)

    def sample(self, xy: np.ndarray, unassociate: bool = False) -> np.ndarray:
        """Linear RGBA (K, 4) at image coordinates xy (K, 2): the Image Texture node's Color and
        Alpha outputs."""
        return self.rgba(self.raw(xy), unassociate)

    def value_range(self, output: str, channel: int) -> tuple[float, float]:
        """Bounds on what `scalar` can return anywhere: interpolation is convex and the sRGB
        curve monotone, so each channel stays within its texels' range (Clip adds 0), and the
        luminance within the weighted sums of the channels' ends."""
        flat = self.pixels.reshape(-1, self.pixels.shape[2])
        ends = np.stack([flat.min(0), flat.max(0)]).astype(np.float32)
        if flat.dtype == np.uint8:
            ends *= np.float32(1 / 255)
        if ends.shape[1] in (1, 3):
            ends = np.concatenate([ends, np.ones((2, 1), np.float32)], axis=1)
        lo, hi = self.rgba(ends[:1]), self.rgba(ends[1:])
        if self.extension == "CLIP":
            lo = np.minimum(lo, 0)
        if output == "alpha":
            return float(lo[0, 3]), float(hi[0, 3])
        if channel >= 0:
            return float(lo[0, channel]), float(hi[0, channel])
        return float(lo[0, :3] @ LUMA), float(hi[0, :3] @ LUMA)


def scalar(rgba: np.ndarray, output: str, channel: int) -> np.ndarray:
    """A number per point from the node's outputs (K, 4): its Alpha, one colour channel, or the
    colour's luminance (Blender's implicit Color → Float)."""
    if output == "alpha":
        return rgba[:, 3]
    if channel >= 0:
        return rgba[:, channel]
    return rgba[:, :3] @ LUMA


@dataclass
class TextureInput:
    """A texture (or an expression of shader nodes, shader_nodes.py) driving one material input
    (see the module docstring). Without `expr`, the image `texture` read directly."""

    material: int
    target: str  # one of TARGETS
    texture: int = -1  # index into Materials.textures
    coords: int = 0  # index into Scene.tex_coords
    affine: np.ndarray = field(default_factory=lambda: np.eye(3, 4))  # the Mapping node (3, 4)
    output: str = "color"  # 'color' or 'alpha'
    channel: int = -1  # for a number: -1 the luminance, 0–2 a channel (Separate Color)
    unassociate: bool = False  # colour divided by alpha after lookup (see Texture.rgba)
    # target "normal" (a Normal Map node, normal_map.py): its strength, its space (TANGENT or
    # WORLD) and, in tangent space, the index into Scene.tangents of its UV map's tangents
    strength: float = 1.0
    space: str = "TANGENT"
    tangents: int = 0
    expr: object = None  # a shader_nodes.Node

    def __post_init__(self):
        from . import shader_nodes as sn
        if self.target not in TARGETS:
            raise ValueError(f"texture input target {self.target!r} is not one of {TARGETS}")
        self.affine = np.asarray(self.affine, np.float64).reshape(3, 4)
        if self.expr is None:
            if self.texture < 0:
                raise ValueError("a texture input needs a texture or an expression")
            alpha = self.output == "alpha"
            out = "alpha" if alpha else "color"
            node = sn.Image(self.texture, self.coords, self.affine, out, self.unassociate)
            self.expr = sn.Separate(node, self.channel) if self.channel >= 0 and not alpha else node

    def color(self, at) -> np.ndarray:
        return self.expr.color(at)

    def value(self, at) -> np.ndarray:
        return self.expr.value(at)


def interpolate(coords: np.ndarray, prim: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Per-corner values (T, 3, D) (coordinates, tangents, colours) at triangles prim (K,) and
    Embree barycentrics (K, 2): c0 (1 − u − v) + c1 u + c2 v, (K, D) float64."""
    c = coords[prim].astype(np.float64)
    u, v = bary[:, 0:1].astype(np.float64), bary[:, 1:2].astype(np.float64)
    return (1 - u - v) * c[:, 0] + u * c[:, 1] + v * c[:, 2]


def points(scene_data, prim, bary):
    """The evaluation context (shader_nodes.At) at points: scene_data = (coords, colours,
    textures) of the scene."""
    from .shader_nodes import At
    coords, colors, textures = scene_data
    return At(prim, bary, coords, colors, textures)


def evaluate(inputs, scene_data, mat, prim, bary, base, metallic, roughness):
    """The textured inputs at K points of materials `mat`: base (K, 3), metallic and roughness
    (K,) with each bound input replaced where its material is the point's. Copies."""
    base, metallic, roughness = base.copy(), metallic.copy(), roughness.copy()
    for b in inputs:  # a loop over the scene's texture bindings, vectorised over the points
        if b.target in ("normal", "alpha", "emission"):  # where points are made, rays cast, light read
            continue
        at = np.nonzero(mat == b.material)[0]
        if not len(at):
            continue
        p = points(scene_data, prim[at], bary[at])
        if b.target == "base_color":
            base[at] = np.maximum(b.color(p), 0)
        else:
            (metallic if b.target == "metallic" else roughness)[at] = np.clip(b.value(p), 0, 1)
    return base, metallic, roughness


def emission_at(materials, scene_data, mat, prim, bary) -> np.ndarray:
    """Emitted radiance (K, 3) at K points of materials `mat` (prim/bary None: the materials'
    own constants)."""
    L = np.asarray(materials.emission, np.float64)[mat]
    if prim is None:
        return L
    for b in materials.inputs:  # a loop over the emission bindings, vectorised over the points
        if b.target != "emission":
            continue
        at = np.nonzero(mat == b.material)[0]
        if len(at):
            L[at] = np.maximum(b.color(points(scene_data, prim[at], bary[at])), 0)
    return L


# Where a triangle's textured emission is read to weigh it among the emitters: its centroid and
# three inner points (the weights only steer sampling; each sample reads its own point)
_PROBES = np.array([[1 / 3, 1 / 3], [1 / 6, 1 / 6], [2 / 3, 1 / 6], [1 / 6, 2 / 3]])


def triangle_emission(scene, tris) -> np.ndarray:
    """(n, 3) mean emitted radiance of triangles `tris`: the constant, or for textured emission
    the mean at four probes plus 1% of the material's largest (so no emitting part is left
    without samples where the probes read dark)."""
    mat = scene.material[tris]
    L = np.asarray(scene.materials.emission, np.float64)[mat]
    bound = [b.material for b in scene.materials.inputs if b.target == "emission"]
    sel = np.nonzero(np.isin(mat, bound))[0]
    if not len(sel):
        return L
    k = len(_PROBES)
    prim = np.repeat(tris[sel], k)
    bary = np.tile(_PROBES, (len(sel), 1))
    est = emission_at(scene.materials, scene.corner_data(), np.repeat(mat[sel], k), prim, bary)
    est = est.reshape(len(sel), k, 3).mean(1)
    for m in np.unique(mat[sel]):
        rows = mat[sel] == m
        est[rows] += 0.01 * est[rows].max(0)
    L[sel] = est
    return L
