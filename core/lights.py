"""Point lights of the three kinds, and the conversion of Blender's light sources into them.

Kinds (METHODS.md): omni (G = 1/d², an optional spot cone), oriented (G = max(cos φ, 0)/d²) and
directional (G = 1). Intensities are RGB, in Cycles' units (see DESIGN.md, measured):

- point / spot of power P: intensity P/4π W/sr in total. With a radius and soft falloff (Cycles'
  default) Cycles treats the light as a disk of that radius facing the receiver, radiance
  P/(4π² r²): on axis at distance d it gives E = P/(4π(d² + r²)). Points drawn in a ball with
  density ∝ 1/√(r² − s²) project onto *every* plane as a uniform disk of radius r, so they cast
  that disk's penumbra from any side; their spread in depth makes the mean of 1/t² exceed 1/d² by
  r²/4d² (to second order), so each gets the softened term G = 1/(t² + 5r²/4), which matches the
  disk's 1/(d² + r²) to second order in r/d. Without soft falloff it is a sphere of uniform radiance
  P/(4π² r²): oriented lights on its surface. A spot's cone attenuation is smoothstep((cos θ −
  cos(size/2)) / ((1 − cos(size/2)) · blend)), evaluated per point light.
- area light of power P and area A: a one-sided Lambertian emitter of radiance P/(πA); N oriented
  lights of intensity P/(πN) each, stratified over the square, rectangle, disk or ellipse.
- sun of strength S and angular diameter α: N directions uniform within the cone α/2, S/N each.
- emissive triangles of radiance L (both faces, as Cycles): points ∝ power, one oriented light per
  face at each point.
- uniform world of radiance L: N directions over the sphere (spherical Fibonacci), 4πL/N each.

A light budget splits across sources in proportion to the power they bring into the scene; a
point light without radius or a sun without angle is exactly one light.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import sampling
from .textures import emission_at, triangle_emission
from .scene import Scene

KINDS = ("omni", "oriented", "directional")
NO_CONE = -2.0  # spot_cos for a light without a cone: every direction passes


@dataclass
class LightSet:
    omni_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    omni_I: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    omni_axis: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    omni_cos: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))  # cos(size/2)
    omni_smooth: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))  # 1/((1-cos)·blend)
    omni_soft2: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))  # G = 1/(d² + soft2)
    ori_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    ori_normal: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    ori_I: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    ori_clamp: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))  # max cos φ/d²; inf = none
    # 1 for VPLs, 0 otherwise
    ori_indirect: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    dir_dir: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))  # towards the light
    dir_E: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    # 1 where no glossy ray can see the source — a point light of radius 0, a sun of angle 0, Glossy
    # ray visibility off — so sharp lobes take it from the lights, as every other lobe (glossy.py)
    omni_unseen: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    ori_unseen: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    dir_unseen: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))

    def count(self, kind: str) -> int:
        return len({"omni": self.omni_I, "oriented": self.ori_I, "directional": self.dir_E}[kind])

    def __len__(self) -> int:
        return sum(self.count(k) for k in KINDS)

    def __post_init__(self):
        if len(self.ori_clamp) != len(self.ori_I):  # unclamped unless said otherwise
            self.ori_clamp = np.full(len(self.ori_I), np.inf, np.float32)
        if len(self.ori_indirect) != len(self.ori_I):  # direct light unless said otherwise
            self.ori_indirect = np.zeros(len(self.ori_I), np.float32)
        for kind, n in (("omni", len(self.omni_I)), ("ori", len(self.ori_I)), ("dir", len(self.dir_E))):
            if len(getattr(self, kind + "_unseen")) != n:  # seen by glossy rays unless said otherwise
                setattr(self, kind + "_unseen", np.zeros(n, np.float32))

    @staticmethod
    def concat(parts: list["LightSet"]) -> "LightSet":
        out = LightSet()
        for name in out.__dataclass_fields__:
            arrays = [getattr(p, name) for p in parts]
            # one part (one light source): its arrays as they are, not a copy
            joined = arrays[0] if len(arrays) == 1 else np.concatenate(arrays)
            setattr(out, name, np.ascontiguousarray(joined, np.float32))
        return out


def spot_attenuation(cos_angle, spot_cos, spot_smooth):
    """Cycles' spot mask for the cosine between the spot axis and the direction to the receiver."""
    x = np.clip((cos_angle - spot_cos) * spot_smooth, 0.0, 1.0)
    return np.where(spot_cos <= NO_CONE, 1.0, x * x * (3 - 2 * x))


def _lum(rgb) -> float:
    return float(np.mean(np.maximum(np.asarray(rgb, np.float64), 0)))


def _ball_radius(u: np.ndarray) -> np.ndarray:
    """Inverse CDF of the radius for density ∝ 1/√(1 − s²) in the unit ball: s = sin θ with
    CDF(θ) = (θ − sin θ cos θ) / (π/2)."""
    theta = np.linspace(0, np.pi / 2, 2049)
    cdf = (theta - np.sin(theta) * np.cos(theta)) / (np.pi / 2)
    return np.sin(np.interp(u, cdf, theta))


def _point_lights(src, n: int, gen) -> LightSet:
    power = np.asarray(src.power, np.float64)
    pos = np.asarray(src.position, np.float64)
    has_cone = src.spot_axis is not None and src.spot_size < np.pi - 1e-6
    if has_cone:
        axis = np.asarray(src.spot_axis, np.float64)
        axis = axis / np.linalg.norm(axis)
        cos_half = float(np.cos(src.spot_size / 2))
        smooth = 1.0 / max((1 - cos_half) * src.spot_blend, 1e-6)
    else:
        axis, cos_half, smooth = np.array([0, 0, -1.0]), NO_CONE, 0.0
    soft2 = 0.0
    if src.radius <= 0 or n <= 1:
        p = pos[None]
        n = 1
        soft2 = src.radius ** 2 if src.radius > 0 and (src.soft_falloff or has_cone) else 0.0
    elif src.soft_falloff or has_cone:
        h = sampling.halton3(n, gen)
        p = pos + sampling.square_to_sphere(h[:, :2]) * (src.radius * _ball_radius(h[:, 2]))[:, None]
        soft2 = 1.25 * src.radius ** 2
    else:  # a sphere of uniform radiance: oriented lights on its surface
        nrm = sampling.square_to_sphere(sampling.r2(n, gen))
        f = np.float32
        return LightSet(ori_pos=(pos + src.radius * nrm).astype(f), ori_normal=nrm.astype(f),
                        ori_I=np.tile(power / (np.pi * n), (n, 1)).astype(f),
                        ori_unseen=np.full(n, float(not src.visible_glossy), f))
    f = np.float32
    unseen = float(src.radius <= 0 or not src.visible_glossy)
    return LightSet(omni_pos=p.astype(f), omni_I=np.tile(power / (4 * np.pi * n), (n, 1)).astype(f),
                    omni_axis=np.tile(axis, (n, 1)).astype(f), omni_cos=np.full(n, cos_half, f),
                    omni_smooth=np.full(n, smooth, f), omni_soft2=np.full(n, soft2, f),
                    omni_unseen=np.full(n, unseen, f))


def _area_lights(src, n: int, gen) -> LightSet:
    uv = sampling.r2(n, gen)
    if src.shape in ("DISK", "ELLIPSE"):
        local = sampling.square_to_disk(uv) * 0.5
    else:
        local = uv - 0.5
    u = np.asarray(src.axis_u, np.float64)
    v = np.asarray(src.axis_v, np.float64)
    c = np.asarray(src.position, np.float64)
    f = np.float32
    p = np.empty((n, 3), f)
    for a in range(3):  # a loop over the axes, vectorised over lights: (n,) float64 temporaries
        p[:, a] = c[a] + local[:, 0] * u[a] + local[:, 1] * v[a]
    return LightSet(ori_pos=p, ori_normal=np.tile(np.asarray(src.normal, f), (n, 1)),
                    ori_I=np.tile((np.asarray(src.power, np.float64) / (np.pi * n)).astype(f), (n, 1)),
                    ori_unseen=np.full(n, float(not src.visible_glossy), f))


def _sun_lights(src, n: int, gen) -> LightSet:
    if src.angle <= 0 or n <= 1:
        d, n = np.asarray(src.direction, np.float64)[None], 1
    else:
        local = sampling.square_to_cone(sampling.r2(n, gen), float(np.cos(src.angle / 2)))
        d = local @ sampling.frame_from(src.direction).T
    f = np.float32
    E = np.tile(np.asarray(src.strength, np.float64) / n, (n, 1)).astype(f)
    return LightSet(dir_dir=d.astype(f), dir_E=E,
                    dir_unseen=np.full(n, float(src.angle <= 0 or not src.visible_glossy), f))


class EnvironmentDistribution:
    """Importance sampling of an equirectangular map: pixels ∝ luminance × solid angle, then a
    uniform point inside the pixel. pdf is per steradian, in world directions."""

    def __init__(self, world):
        img = np.asarray(world.image, np.float64)
        self.h, self.w = img.shape[:2]
        self.world = world
        elev = (0.5 - (np.arange(self.h) + 0.5) / self.h) * np.pi  # row 0 = top
        self.pixel_sr = (2 * np.pi / self.w) * (np.pi / self.h) * np.cos(elev)  # (H,)
        weight = np.maximum(img.mean(axis=2), 0) * self.pixel_sr[:, None]
        self.total = float(weight.sum())
        self.weight = weight.reshape(-1)

    def sample(self, n: int, gen):
        """n world directions (n, 3), their radiance (n, 3) and pdf (n,) per steradian."""
        from .scene import equirect_directions
        idx = sampling.stratified_choice(self.weight, n, gen)
        row, col = idx // self.w, idx % self.w
        jitter = gen.random((n, 2))
        u = (col + jitter[:, 0]) / self.w
        v = 1 - (row + jitter[:, 1]) / self.h
        d_map = equirect_directions(u, v)
        d = d_map @ np.asarray(self.world.rotation, np.float64)  # Rᵀ·d: the map rotates world directions
        L = np.asarray(self.world.image, np.float64)[row, col]
        pdf = self.weight[idx] / self.total / self.pixel_sr[row]
        return d, L, pdf


def _environment_lights(world, n: int, gen) -> LightSet:
    d, L, pdf = EnvironmentDistribution(world).sample(n, gen)
    f = np.float32
    return LightSet(dir_dir=d.astype(f), dir_E=(L / (pdf[:, None] * n)).astype(f),
                    dir_unseen=np.full(n, float(not world.visible_glossy), f))


def _world_lights(world, n: int, gen) -> LightSet:
    if world.image is not None:
        return _environment_lights(world, n, gen)
    # Spherical Fibonacci points, randomly rotated: near-uniform and stratified.
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = 2 * np.pi * k / ((1 + 5**0.5) / 2) + 2 * np.pi * gen.random()
    s = np.sqrt(np.maximum(0, 1 - z * z))
    d = np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)
    q, _ = np.linalg.qr(gen.normal(size=(3, 3)))
    d = d @ q.T
    f = np.float32
    E = np.tile(np.asarray(world.color, np.float64) * 4 * np.pi / n, (n, 1)).astype(f)
    return LightSet(dir_dir=d.astype(f), dir_E=E,
                    dir_unseen=np.full(n, float(not world.visible_glossy), f))


def _emissive_lights(scene: Scene, tris: np.ndarray, n_points: int, gen) -> LightSet:
    v = scene.vertices[tris].astype(np.float64)
    cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(2 * area, 1e-30)[:, None]
    L = triangle_emission(scene, tris)
    weight = area * np.mean(L, axis=1)
    pick = sampling.stratified_choice(weight, n_points, gen)
    b = sampling.square_to_triangle(sampling.r2(n_points, gen))
    vp = v[pick]
    p = vp[:, 0] + b[:, :1] * (vp[:, 1] - vp[:, 0]) + b[:, 1:] * (vp[:, 2] - vp[:, 0])
    prob = weight[pick] / weight.sum()
    Lp = emission_at(scene.materials, scene.corner_data(), scene.material[tris[pick]], tris[pick], b)
    # One sample stands for area/(n·p) of surface; an oriented light's intensity is L·area.
    I = Lp * (area[pick] / (n_points * prob))[:, None]
    f = np.float32
    return LightSet(ori_pos=np.concatenate([p, p]).astype(f),
                    ori_normal=np.concatenate([normal[pick], -normal[pick]]).astype(f),
                    ori_I=np.concatenate([I, I]).astype(f))


def source_powers(scene: Scene) -> list[tuple[str, object, float, bool]]:
    """(kind, source, power into the scene in W, extended?) for every light source."""
    R = scene.size / 2
    out = []
    for p in scene.points:
        frac = 1.0 if p.spot_axis is None else (1 - np.cos(min(p.spot_size, np.pi) / 2)) / 2
        out.append(("point", p, _lum(p.power) * max(frac, 1e-3), p.radius > 0))
    for a in scene.areas:
        out.append(("area", a, _lum(a.power), True))
    for s in scene.suns:
        out.append(("sun", s, _lum(s.strength) * np.pi * R * R, s.angle > 0))
    tris = scene.emissive_triangles()
    if len(tris):
        v = scene.vertices[tris].astype(np.float64)
        area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
        L = np.mean(triangle_emission(scene, tris), axis=1)
        out.append(("emission", tris, float(2 * np.pi * np.sum(area * L)), True))
    if not scene.world.is_black:
        w = scene.world
        if w.image is not None:
            radiance = EnvironmentDistribution(w).total / (4 * np.pi)  # mean radiance over the sphere
        else:
            radiance = _lum(w.color)
        out.append(("world", w, radiance * np.pi * 4 * np.pi * R * R, True))
    return [o for o in out if o[2] > 0]


def allocate(powers: list[float], extended: list[bool], budget: int) -> list[int]:
    """Point lights per source: 1 for each point-like source, the rest ∝ power (at least 1)."""
    counts = [1] * len(powers)
    ext = [i for i, e in enumerate(extended) if e]
    rest = max(budget - (len(powers) - len(ext)), len(ext))
    total = sum(powers[i] for i in ext)
    for i in ext:
        counts[i] = max(1, int(round(rest * powers[i] / total))) if total > 0 else 1
    return counts


def source_key(scene: Scene, kind: str, src) -> int:
    """What one source's point lights and light paths are seeded with besides the seed: that
    source's own content, never the frame or the rest of the scene. A still scene gives the same
    lights on every frame; where one object or light moves, every other source keeps its samples,
    so the image changes only where the light does (tests/test_stability.py)."""
    if kind == "point":
        parts = [np.asarray(src.position, np.float64), np.asarray(src.power, np.float64),
                 np.array([src.radius, src.spot_size, src.spot_blend, src.soft_falloff], np.float64)]
        if src.spot_axis is not None:
            parts.append(np.asarray(src.spot_axis, np.float64))
    elif kind == "area":
        parts = [np.asarray(x, np.float64)
                 for x in (src.position, src.axis_u, src.axis_v, src.normal, src.power)]
        parts.append(np.frombuffer(src.shape.encode(), np.uint8))
    elif kind == "sun":
        parts = [np.asarray(src.direction, np.float64), np.asarray(src.strength, np.float64),
                 np.array([src.angle], np.float64)]
    elif kind == "emission":
        parts = [scene.vertices[src], triangle_emission(scene, src)]
    else:
        parts = [np.asarray(src.color, np.float32)]
        if src.image is not None:
            parts += [np.asarray(src.image[::7, ::7], np.float32), np.asarray(src.rotation, np.float64)]
    return sampling.content_key(np.frombuffer(kind.encode(), np.uint8), *parts)


def build_light_set(scene: Scene, budget: int, seed: int = 0) -> LightSet:
    """Turn every light source of the scene into point lights, `budget` in all (approximately)."""
    sources = source_powers(scene)
    counts = allocate([s[2] for s in sources], [s[3] for s in sources], max(1, int(budget)))
    parts = []
    for (kind, src, _, _), n in zip(sources, counts):
        gen = sampling.rng(seed, source_key(scene, kind, src), f"lights/{kind}")
        if kind == "point":
            parts.append(_point_lights(src, n, gen))
        elif kind == "area":
            parts.append(_area_lights(src, n, gen))
        elif kind == "sun":
            parts.append(_sun_lights(src, n, gen))
        elif kind == "emission":
            parts.append(_emissive_lights(scene, src, max(1, n // 2), gen))
        elif kind == "world":
            parts.append(_world_lights(src, n, gen))
    return LightSet.concat(parts) if parts else LightSet()


def intensities(ls: LightSet, kind: str, sl: slice) -> np.ndarray:
    """RGB intensity (L, 3) of lights `sl` of one kind (irradiance for directional lights)."""
    return {"omni": ls.omni_I, "oriented": ls.ori_I, "directional": ls.dir_E}[kind][sl]


def incident(ls: LightSet, kind: str, sl: slice, P: np.ndarray, far: float):
    """Unshadowed incident geometry from lights `sl` of one kind at points P (K, 3).

    Returns wi (K, L, 3) unit directions to the lights, dist (K, L) shadow-ray lengths, and
    G (K, L) the geometric term (times the spot mask); the light's RGB intensity is
    `intensities(ls, kind, sl)`, so an unshadowed contribution is M · G · I.
    """
    if kind == "directional":
        d = ls.dir_dir[sl]
        K, L = len(P), len(d)
        wi = np.broadcast_to(d[None], (K, L, 3))
        return wi, np.full((K, L), far, np.float32), np.ones((K, L), np.float32)
    pos = ls.omni_pos[sl] if kind == "omni" else ls.ori_pos[sl]
    wi = pos[None, :, :] - P[:, None, :]
    d2 = np.einsum("kld,kld->kl", wi, wi)
    np.maximum(d2, np.float32(1e-20), out=d2)
    dist = np.sqrt(d2)
    wi /= dist[..., None]
    if kind == "omni":
        g = 1.0 / (d2 + ls.omni_soft2[sl][None])
        if np.any(ls.omni_cos[sl] > NO_CONE):
            c = -np.einsum("kld,ld->kl", wi, ls.omni_axis[sl])
            g *= spot_attenuation(c, ls.omni_cos[sl][None], ls.omni_smooth[sl][None])
    else:
        g = -np.einsum("kld,ld->kl", wi, ls.ori_normal[sl])
        np.maximum(g, 0.0, out=g)
        g /= d2
        clamp = ls.ori_clamp[sl]
        if np.isfinite(clamp).any():  # VPL clamping (see vpl.py)
            np.minimum(g, clamp[None], out=g)
    return wi, dist, g.astype(np.float32, copy=False)


def positions(ls: LightSet, kind: str) -> np.ndarray:
    """The lights' positions of one kind (their directions, for directional lights)."""
    return {"omni": ls.omni_pos, "oriented": ls.ori_pos, "directional": ls.dir_dir}[kind]


def incident_pairs(ls: LightSet, kind: str, idx: np.ndarray, P: np.ndarray, far: float):
    """Like `incident`, for n (point, light) pairs: lights `idx` of one kind at points P (n, 3).
    Returns wi (n, 3), dist (n,), G (n,)."""
    if kind == "directional":
        return ls.dir_dir[idx], np.full(len(idx), far, np.float32), np.ones(len(idx), np.float32)
    normal = ls.ori_normal[idx] if kind == "oriented" else None
    return incident_at(ls, kind, idx, positions(ls, kind)[idx], normal, P, far)


def incident_at(ls: LightSet, kind: str, idx: np.ndarray, pos: np.ndarray, normal: np.ndarray | None,
                P: np.ndarray, far: float):
    """`incident_pairs` for lights `idx` moved to positions `pos` (n, 3) — for directional lights
    a direction whose length scales G — and, for oriented lights, given emitter normals `normal`
    (n, 3), whose length also scales G; every other property (softening, spot cone, clamp) is
    the light's own. Lightcuts evaluates a cluster this way at its centroid (lightcuts.py)."""
    if kind == "directional":
        ln = np.sqrt(np.einsum("nd,nd->n", pos, pos))
        return pos / np.maximum(ln, 1e-30)[:, None], np.full(len(idx), far, np.float32), ln.astype(np.float32)
    wi = pos - P
    d2 = np.maximum(np.einsum("nd,nd->n", wi, wi), np.float32(1e-20))
    dist = np.sqrt(d2)
    wi /= dist[:, None]
    if kind == "omni":
        g = 1.0 / (d2 + ls.omni_soft2[idx])
        cone = ls.omni_cos[idx]
        if np.any(cone > NO_CONE):
            c = -np.einsum("nd,nd->n", wi, ls.omni_axis[idx])
            g = g * spot_attenuation(c, cone, ls.omni_smooth[idx])
    else:
        g = np.maximum(-np.einsum("nd,nd->n", wi, normal), 0.0) / d2
        g = np.minimum(g, ls.ori_clamp[idx])
    return wi, dist, g.astype(np.float32)


def kind_offsets(ls: LightSet) -> dict:
    """(start, end) of each kind's lights in the global light order (KINDS order)."""
    off, out = 0, {}
    for k in KINDS:
        out[k] = (off, off + ls.count(k))
        off += ls.count(k)
    return out


def light_slices(ls: LightSet, block: int):
    """(kind, slice) blocks covering every light, in a fixed order."""
    for kind in KINDS:
        n = ls.count(kind)
        for i in range(0, n, block):
            yield kind, slice(i, min(i + block, n))
