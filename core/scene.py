"""The scene as the core sees it: flat NumPy arrays in Blender world space (Z up, metres).

Nothing here knows about Blender. The add-on's exporter fills a `Scene`; tests build them by hand.
Light *sources* are kept as Blender describes them (point, spot, area, sun, emissive triangles,
a uniform world); `lights.build_light_set` turns them into point lights of the three kinds.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Materials:
    """One row per material. The BRDF model is described in `materials.py`."""

    base_color: np.ndarray  # (M, 3) linear RGB albedo
    metallic: np.ndarray  # (M,)
    roughness: np.ndarray  # (M,) Blender's perceptual roughness
    specular: np.ndarray  # (M,) reflectance at normal incidence of the dielectric layer (F0)
    emission: np.ndarray  # (M, 3) emitted radiance, W/(m² sr), both faces (as Cycles)
    names: list[str] = field(default_factory=list)
    specular_tint: np.ndarray | None = None  # (M, 3) Principled Specular Tint (white: none)
    multiscatter: np.ndarray | None = None  # (M,) bool: Multiscatter GGX (Blender's default)
    # Images (textures.Texture) and what they drive (textures.TextureInput, by material index)
    textures: list = field(default_factory=list)
    inputs: list = field(default_factory=list)
    # (M,) int8, how Cycles shadows a bent normal's diffuse lobe (normal_map.shadowing): with Bump
    # Map Correction (the default) 1 in Blender 5, 2 in Blender 4; 0 with it off
    bump_model: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.base_color)
        if self.specular_tint is None:
            self.specular_tint = np.ones((n, 3), np.float32)
        if self.multiscatter is None:
            self.multiscatter = np.ones(n, bool)
        if self.bump_model is None:
            self.bump_model = np.ones(n, np.int8)

    @staticmethod
    def make(rows: list[dict], textures: list | None = None) -> "Materials":
        """Build from dicts with keys name, base_color, metallic, roughness, specular, emission,
        specular_tint, multiscatter, and "textures": a list of `textures.TextureInput` keyword
        dicts without the material (their `texture` indexes `textures`)."""
        from .textures import TextureInput
        if not rows:
            rows = [default_material()]
        f = np.float32
        return Materials(
            base_color=np.array([r.get("base_color", (0.8, 0.8, 0.8)) for r in rows], f).reshape(-1, 3),
            metallic=np.array([r.get("metallic", 0.0) for r in rows], f),
            roughness=np.array([r.get("roughness", 0.5) for r in rows], f),
            specular=np.array([r.get("specular", 0.0) for r in rows], f),
            emission=np.array([r.get("emission", (0.0, 0.0, 0.0)) for r in rows], f).reshape(-1, 3),
            names=[str(r.get("name", f"material{i}")) for i, r in enumerate(rows)],
            specular_tint=np.array([r.get("specular_tint", (1.0, 1.0, 1.0)) for r in rows], f).reshape(-1, 3),
            multiscatter=np.array([bool(r.get("multiscatter", True)) for r in rows], bool),
            bump_model=np.array([int(r.get("bump_model", 1)) for r in rows], np.int8),
            textures=list(textures or []),
            inputs=[TextureInput(material=i, **b) for i, r in enumerate(rows) for b in r.get("textures", ())],
        )

    def __len__(self) -> int:
        return len(self.base_color)


def default_material(name: str = "default") -> dict:
    """Cycles' look for a surface without a material: grey diffuse, albedo 0.8."""
    return {"name": name, "base_color": (0.8, 0.8, 0.8), "metallic": 0.0, "roughness": 0.5,
            "specular": 0.0, "emission": (0.0, 0.0, 0.0)}


@dataclass
class Camera:
    """Blender's camera model. `matrix` is camera-to-world (the camera looks down its local -Z)."""

    matrix: np.ndarray  # (4, 4)
    type: str = "PERSP"  # 'PERSP' or 'ORTHO'
    lens: float = 50.0  # focal length, mm
    sensor_width: float = 36.0  # mm
    sensor_height: float = 24.0  # mm
    sensor_fit: str = "AUTO"  # 'AUTO', 'HORIZONTAL', 'VERTICAL'
    ortho_scale: float = 6.0
    shift_x: float = 0.0
    shift_y: float = 0.0
    clip_start: float = 0.1
    clip_end: float = 100.0
    # Depth of field (a thin round lens, as Cycles): aperture radius in metres (0 = pinhole)
    # and the focus distance along the view axis.
    aperture_radius: float = 0.0
    focus_distance: float = 10.0
    # The pixel filter gather samples are spread by (pixel_filter.py): Blender's Film panel
    pixel_filter: str = "BOX"
    filter_width: float = 1.0


@dataclass
class PointLight:
    position: np.ndarray  # (3,)
    power: np.ndarray  # (3,) W, colour × energy
    radius: float = 0.0
    soft_falloff: bool = True  # Cycles: soft falloff ⇒ a disk facing the receiver, else a sphere
    # A spot is a point light with a cone; `spot_axis` is the direction it shines along.
    spot_axis: np.ndarray | None = None
    spot_size: float = np.pi  # full cone angle, radians
    spot_blend: float = 0.0
    visible_glossy: bool = True  # seen in mirror reflections (its ray visibility), with a radius


@dataclass
class AreaLight:
    position: np.ndarray  # (3,) centre
    axis_u: np.ndarray  # (3,) world vector of the full size along local X (scale included)
    axis_v: np.ndarray  # (3,) world vector of the full size along local Y
    normal: np.ndarray  # (3,) unit, the emitting side (local -Z)
    power: np.ndarray  # (3,) W
    shape: str = "SQUARE"  # SQUARE, RECTANGLE, DISK, ELLIPSE
    visible_glossy: bool = True  # its shape seen in mirror reflections (its ray visibility)

    @property
    def area(self) -> float:
        a = float(np.linalg.norm(np.cross(self.axis_u, self.axis_v)))
        return a * (np.pi / 4.0 if self.shape in ("DISK", "ELLIPSE") else 1.0)


@dataclass
class SunLight:
    direction: np.ndarray  # (3,) unit, from the scene towards the sun
    strength: np.ndarray  # (3,) irradiance at normal incidence, W/m², colour × strength
    angle: float = 0.0  # angular diameter, radians
    visible_glossy: bool = True  # its disk seen in mirror reflections, with an angle


@dataclass
class World:
    """The world's radiance: a uniform colour, or an equirectangular map (Blender's convention).

    `image` (H, W, 3) is radiance already times strength, row 0 at the *top* (+Z); `rotation`
    maps a world direction to the direction the map is looked up with (the Mapping node).
    `plate` (height, width, 3), if given, is what the camera sees of the world at each pixel's
    centre, row 0 at the top (rendered by Blender for worlds it evaluates: a map blurs a sharp
    horizon); camera rays that miss read it instead of the map."""

    color: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))  # radiance, colour × strength
    transparent: bool = False  # film transparent: camera rays that miss show alpha 0 and no colour
    image: np.ndarray | None = None
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    plate: np.ndarray | None = None
    visible_glossy: bool = True  # seen in mirror reflections (the world's ray visibility)

    @property
    def is_black(self) -> bool:
        if self.image is not None:
            return not np.any(self.image > 0)
        return not np.any(np.asarray(self.color) > 0)

    def radiance(self, directions: np.ndarray) -> np.ndarray:
        """World radiance (K, 3) seen along unit world directions (K, 3)."""
        if self.image is None:
            return np.broadcast_to(np.asarray(self.color, np.float32), (len(directions), 3))
        u, v = equirect_uv(np.asarray(directions, np.float64) @ np.asarray(self.rotation, np.float64).T)
        h, w = self.image.shape[:2]
        # Bilinear, as Cycles' default 'Linear' interpolation: wraps around in u, clamps in v.
        return bilinear(self.image, u * w - 0.5, (1 - v) * h - 0.5, wrap_x=True)

    def seen(self, directions: np.ndarray, xs: np.ndarray, ys: np.ndarray, jitter: np.ndarray | None):
        """What camera rays that miss see (K, 3): rays through pixels (xs, ys) at `jitter` (K, 2)
        in the pixel (None: its centre) along unit directions (K, 3). From the plate when there
        is one, bilinear between pixel centres; else `radiance`."""
        if self.plate is None:
            return self.radiance(directions)
        h, w = self.plate.shape[:2]
        if jitter is None:
            return self.plate[np.clip(ys, 0, h - 1), np.clip(xs, 0, w - 1)].astype(np.float32)
        return bilinear(self.plate, xs + jitter[:, 0] - 0.5, ys + jitter[:, 1] - 0.5, wrap_x=False)


def bilinear(img: np.ndarray, x: np.ndarray, y: np.ndarray, wrap_x: bool) -> np.ndarray:
    """img (H, W, C) at texel coordinates (x, y) (texel centres at integers), bilinear: x wraps
    around or clamps, y clamps. (K, C) float32."""
    h, w = img.shape[:2]
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    if wrap_x:
        xa, xb = np.mod(x0, w), np.mod(x0 + 1, w)
    else:
        xa, xb = np.clip(x0, 0, w - 1), np.clip(x0 + 1, 0, w - 1)
    ya, yb = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
    top = img[ya, xa] * (1 - fx) + img[ya, xb] * fx
    bottom = img[yb, xa] * (1 - fx) + img[yb, xb] * fx
    return (top * (1 - fy) + bottom * fy).astype(np.float32)


def equirect_uv(d: np.ndarray):
    """Blender's equirectangular mapping: u = 0.5 − atan2(y, x)/2π, v = 0.5 + asin(z)/π
    (v = 1 at +Z, u = 0.5 along +X)."""
    u = np.mod(0.5 - np.arctan2(d[:, 1], d[:, 0]) / (2 * np.pi), 1.0)
    v = 0.5 + np.arcsin(np.clip(d[:, 2], -1, 1)) / np.pi
    return u, v


def equirect_directions(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The inverse of equirect_uv."""
    phi = (0.5 - u) * 2 * np.pi
    theta = (v - 0.5) * np.pi  # elevation
    c = np.cos(theta)
    return np.stack([c * np.cos(phi), c * np.sin(phi), np.sin(theta)], axis=1)


DEFAULT_TERMINATOR = 0.1  # Blender's Object → Shading → Shadow Terminator → Geometry Offset


@dataclass
class Scene:
    vertices: np.ndarray  # (T, 3, 3) float32 world-space triangle corners
    normals: np.ndarray  # (T, 3, 3) float32 world-space shading normals per corner
    material: np.ndarray  # (T,) int32 index into materials
    materials: Materials
    camera: Camera | None
    width: int
    height: int
    points: list[PointLight] = field(default_factory=list)
    areas: list[AreaLight] = field(default_factory=list)
    suns: list[SunLight] = field(default_factory=list)
    world: World = field(default_factory=World)
    # Render border in pixels of the full frame: (x0, y0, x1, y1), row 0 = top, exclusive ends.
    border: tuple[int, int, int, int] | None = None
    frame: int = 1
    warnings: list[str] = field(default_factory=list)
    # (T,) per triangle: its object's Shadow Terminator Geometry Offset (terminator.py)
    terminator: np.ndarray | None = None
    # Texture coordinates per triangle corner, (T, 3, 3) float32 each (a UV map has z = 0):
    # what the materials' TextureInput.coords index
    tex_coords: list = field(default_factory=list)
    # MikkTSpace tangents per corner, (T, 3, 4) float32 each: world xyz and the bitangent sign
    # (what a Normal Map's TextureInput.tangents indexes)
    tangents: list = field(default_factory=list)
    # Colour attributes (vertex colours) per corner, (T, 3, 4) float32 linear RGBA each
    colors: list = field(default_factory=list)
    # What moves over the shutter with motion blur on (motion.Motion), or None
    motion: object = None

    def __post_init__(self):
        self.vertices = np.ascontiguousarray(self.vertices, np.float32).reshape(-1, 3, 3)
        if self.normals is None or len(self.normals) != len(self.vertices):
            self.normals = np.repeat(face_normals(self.vertices)[:, None, :], 3, axis=1)
        self.normals = np.ascontiguousarray(self.normals, np.float32).reshape(-1, 3, 3)
        self.material = np.ascontiguousarray(self.material, np.int32).reshape(-1)
        if self.terminator is not None:
            self.terminator = np.ascontiguousarray(self.terminator, np.float32).reshape(-1)
        self.tex_coords = [np.ascontiguousarray(c, np.float32).reshape(-1, 3, 3) for c in self.tex_coords]
        self.tangents = [np.ascontiguousarray(c, np.float32).reshape(-1, 3, 4) for c in self.tangents]
        self.colors = [np.ascontiguousarray(c, np.float32).reshape(-1, 3, 4) for c in self.colors]

    def terminator_offsets(self) -> np.ndarray:
        """(T,) per-triangle geometry offsets; Blender's default, 0.1, where none were given
        for the current triangles."""
        t = self.terminator
        if t is None or len(t) != len(self.vertices):
            return np.full(len(self.vertices), DEFAULT_TERMINATOR, np.float32)
        return t

    @property
    def triangle_count(self) -> int:
        return len(self.vertices)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box of the geometry (and of the lights and camera, so empty scenes work)."""
        pts = [self.vertices.reshape(-1, 3)]
        pts += [p.position[None] for p in self.points] + [a.position[None] for a in self.areas]
        if self.camera is not None:
            pts.append(np.asarray(self.camera.matrix, np.float64)[:3, 3][None])
        allp = np.concatenate([np.asarray(p, np.float64).reshape(-1, 3) for p in pts])
        if len(allp) == 0:
            return np.zeros(3), np.ones(3)
        return allp.min(axis=0), allp.max(axis=0)

    @property
    def size(self) -> float:
        """The scene's diagonal, in metres; the scale for ray offsets and 'far away'."""
        lo, hi = self.bounds()
        return float(max(np.linalg.norm(hi - lo), 1e-3))

    def corner_data(self):
        """(texture coordinates, colour attributes, textures): what shader expressions read."""
        return self.tex_coords, self.colors, self.materials.textures

    def emissive_triangles(self) -> np.ndarray:
        """Indices of triangles whose material emits (or whose emission is textured)."""
        emits = np.any(self.materials.emission > 0, axis=1)
        if self.materials.inputs:
            emits = emits.copy()
            emits[[b.material for b in self.materials.inputs if b.target == "emission"]] = True
        return np.nonzero(emits[self.material])[0] if len(self.material) else np.zeros(0, np.int64)


def face_normals(vertices: np.ndarray) -> np.ndarray:
    """Unit geometric normals (counter-clockwise winding); zero for degenerate triangles."""
    v = np.asarray(vertices, np.float64).reshape(-1, 3, 3)
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0).astype(np.float32)


def clean_geometry(vertices, normals, material, *extra):
    """Drop triangles that cannot be hit or shaded: non-finite corners and zero area.

    Returns the kept arrays (vertices, normals, material, then each per-triangle array of
    `extra`) and how many were dropped. Shading normals that are zero or not
    finite are replaced by the face normal, so interpolation never yields NaN.
    """
    v = np.asarray(vertices, np.float32).reshape(-1, 3, 3)
    n = np.asarray(normals, np.float32).reshape(-1, 3, 3)
    finite = np.all(np.isfinite(v.reshape(len(v), -1)), axis=1)
    with np.errstate(all="ignore"):
        cross = np.cross((v[:, 1] - v[:, 0]).astype(np.float64), (v[:, 2] - v[:, 0]).astype(np.float64))
        area2 = np.linalg.norm(cross, axis=1)
        scale = np.max(np.abs(v.reshape(len(v), -1)), axis=1).astype(np.float64) + 1e-30
    # Relative test: a sliver whose area is at float32 round-off of its size is degenerate.
    keep = finite & np.isfinite(area2) & (area2 > 1e-12 * scale * scale)
    v, n, m = v[keep], n[keep], np.asarray(material, np.int32).reshape(-1)[keep]
    fn = face_normals(v)
    nlen = np.linalg.norm(n, axis=2)
    bad = ~np.isfinite(nlen) | (nlen < 1e-8)
    if np.any(bad):
        n = n.copy()
        n[bad] = np.repeat(fn[:, None, :], 3, axis=1)[bad]
        nlen = np.linalg.norm(n, axis=2)
    n = n / nlen[..., None]
    kept = tuple(np.asarray(e).reshape(len(keep), *np.shape(e)[1:])[keep] for e in extra)
    return (v, n.astype(np.float32), m, *kept, int(np.count_nonzero(~keep)))
