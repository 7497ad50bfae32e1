"""Cycles' Principled BSDF (Blender 4.x–5.x, `kernel/svm/closure.h`), reflection only.

Cycles builds the Principled BSDF as layers, top down, each attenuating the weight left for
the layers below it (coat, sheen, transmission and subsurface are not modelled: warned):

1. **metal**, weight m (Metallic): GGX with the F82-tint Fresnel — Schlick's curve from the
   base colour F0, dipped by Specular Tint around 82° — then the weight below is (1 − m);
2. **dielectric specular**, weight w = 1 − m: GGX with the real dielectric Fresnel of the IOR
   (after Specular IOR Level), remapped so it starts at F0 · Specular Tint ("generalized
   Schlick" with a negative exponent); it then attenuates what lies below by its *albedo* at
   the view direction, A(μo) = mix(F0·tint, 1, s(roughness, μo, IOR)), where s is the lobe's
   average Fresnel interpolation factor over the visible normals (Cycles' `ggx_gen_schlick_ior_s`
   table): w_below = w · (1 − max_rgb(darkening · A)). On a rough surface at a grazing view this
   is far from the smooth-surface Fresnel of μo (which tends to 1 and would leave no diffuse);
3. **diffuse**, Lambert, base colour × w_below.

Multiscatter GGX (Blender's default distribution) restores the energy single scattering loses:
each lobe is scaled by 1 + F_ms (1 − E)/E, with E(roughness, μo) the single-scattering albedo,
E_avg its cosine-weighted mean and F_ms = F_ss E_avg / (1 − F_ss (1 − E_avg)) the multi-bounce
Fresnel of the lobe's average single-scattering Fresnel F_ss (Kulla & Conty 2017, as Cycles'
`microfacet_ggx_preserve_energy`); "darkening" above is that scale over 1 + (1 − E)/E.

The three tables (E 32², E_avg 32, s 16³) are Cycles' definitions, computed here by quadrature
over the distribution of visible normals at Cycles' own grid nodes and read with its linear
interpolation (`_lut`). D is GGX with α = roughness², G2 Smith's height-correlated term; a lobe
with α² ≤ 1e-7 is a mirror, which Cycles does not evaluate for lights either.

The specular lobes use the shading normal raised so that the mirror direction stays above the
surface (`valid_specular_normal`, Cycles' `ensure_valid_specular_reflection`); the diffuse lobe
uses the shading normal itself. The material term returned here includes the receiver cosine:

    M(wi) = kd/π · max(0, N·wi) + D · G2 · F_w(wi·h) / (4 Nr·wo),
    F_w = m·C_m ⊙ F82 + w·C_d ⊙ F_dielectric,   C the multiscatter scales.

An upper bound over a box of light positions exists (lightcuts needs one): reflection about h is
a rotation by π, so the angle between wi and the mirror direction r is at most twice the angle
between h and Nr; D falls with that angle, so D(θ_h ≥ ∠(wi, r)/2) bounds it, with G2 ≤ 1, the
weights and 1/(4 Nr·wo) fixed per shading point, the metal's Fresnel ≤ 1 and the dielectric's
bounded at the widest angle between wo and h (`PointMaterial.lobe_bound_terms`, bounds.py).
"""
from __future__ import annotations

import functools

import numpy as np

from .shader_nodes import value_range

ALPHA2_MIRROR = 1e-7  # Cycles evaluates no lobe with α_x α_y at or below this (a mirror)
_QUAD = 32  # quadrature points per axis of the visible-normal sample square


def ggx_alpha(roughness: np.ndarray) -> np.ndarray:
    return (np.clip(np.asarray(roughness, np.float32), 0, 1) ** 2).astype(np.float32)


def fresnel_dielectric(cos, eta):
    """Unpolarised Fresnel reflectance of a dielectric of relative IOR eta, from outside."""
    c = np.abs(cos)
    g2 = eta * eta - 1 + c * c
    g = np.sqrt(np.maximum(g2, 0))
    a = (g - c) / np.maximum(g + c, 1e-12)
    b = (c * (g + c) - 1) / np.maximum(c * (g - c) + 1, 1e-12)
    return np.where(g2 > 0, 0.5 * a * a * (1 + b * b), 1.0)


def eta_from_f0(f0):
    """Cycles' `ior_from_F0` (F0 clamped to 0.99)."""
    r = np.sqrt(np.clip(f0, 0, 0.99))
    return (1 + r) / (1 - r)


def f0_from_eta(eta):
    return ((eta - 1) / (eta + 1)) ** 2


def fresnel_dielectric_fss(eta):
    """Mean single-scattering Fresnel of a dielectric, ∫ 2μ F(μ) dμ: Cycles' fit (Kulla & Conty)."""
    return (eta - 1) / (4.08567 + 1.00071 * eta)


def smith_lambda(cos_t, a2):
    c2 = np.maximum(cos_t * cos_t, 1e-12)
    return 0.5 * (np.sqrt(1 + a2 * (1 - c2) / c2) - 1)


def ggx_d(cos_h, a2):
    t = cos_h * cos_h * (a2 - 1) + 1
    with np.errstate(invalid="ignore", divide="ignore"):  # a mirror's 0/0, masked by its callers
        return a2 / (np.float32(np.pi) * t * t)


def _visible_normals(mu, alpha, n=_QUAD):
    """Quadrature of GGX's distribution of visible normals (Heitz 2018) seen from wi = (√(1−μ²),
    0, μ): for rough (R,) × mu (U,) the half vectors (R, U, n², 3) at the n² midpoints of the
    sample square (an area-preserving map of it onto the visible normals), and wi."""
    u = (np.arange(n) + 0.5) / n
    u1, u2 = (a.reshape(-1) for a in np.meshgrid(u, u, indexing="ij"))
    al = alpha[:, None, None]
    wi = np.stack([np.sqrt(1 - mu * mu), np.zeros_like(mu), mu], -1)  # (U, 3)
    s = np.stack([al * wi[None, :, None, 0], np.zeros((len(alpha), len(mu), 1)),
                  np.broadcast_to(wi[None, :, None, 2], (len(alpha), len(mu), 1))], -1)
    s /= np.linalg.norm(s, axis=-1, keepdims=True)  # the stretched view direction (R, U, 1, 3)
    # basis: T1 = (−s_y, s_x, 0)/|…| = (0, 1, 0) for a view in the x–z plane, T2 = s × T1
    t2x, t2z = -s[..., 2], s[..., 0]
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    p1, p2 = r * np.cos(phi), r * np.sin(phi)
    h = 0.5 * (1 + s[..., 2])
    p2 = (1 - h) * np.sqrt(np.maximum(1 - p1 * p1, 0)) + h * p2
    pz = np.sqrt(np.maximum(1 - p1 * p1 - p2 * p2, 0))
    nx = p2 * t2x + pz * s[..., 0]
    ny = np.broadcast_to(p1, nx.shape)
    nz = p2 * t2z + pz * s[..., 2]
    m = np.stack([al * nx, al * ny, np.maximum(nz, 0)], -1)
    m /= np.maximum(np.linalg.norm(m, axis=-1, keepdims=True), 1e-30)
    return m, wi


def _grid(n, lo=1e-4, hi=1.0):
    return np.clip(np.arange(n) / (n - 1), lo, hi)


@functools.lru_cache(maxsize=1)
def tables():
    """(E (32 mu, 32 rough), E_avg (32,), s (16 z, 16 mu, 16 rough)) on Cycles' nodes: roughness
    and μ at i/(n − 1) (at least 1e-4), the IOR axis z at k/15 (in [1e-4, 0.99]) with
    IOR = ior_from_F0(z⁴). E averages G2/G1(wi) over the visible normals (0 where the reflected
    direction falls below the surface), s averages the remapped Fresnel factor
    saturate((F(wi·h) − F0)/(1 − F0)) likewise; E_avg = ∫ 2μ E(μ) dμ (midpoint rule, 64 points).
    About a second, once per process."""
    def albedo(rough, mu):
        """(U,) mean of G2/G1(wi) over the visible normals at one roughness."""
        alpha = np.array([rough * rough])
        m, wi = _visible_normals(mu, alpha)
        c = np.einsum("rusd,ud->rus", m, wi)
        wo_z = 2 * c * m[..., 2] - wi[None, :, None, 2]
        li = smith_lambda(wi[None, :, None, 2], alpha[0] ** 2)
        lo = smith_lambda(np.maximum(wo_z, 1e-12), alpha[0] ** 2)
        return np.where(wo_z > 0, (1 + li) / (1 + li + lo), 0).mean(-1)[0]

    mu, mid = _grid(32), (np.arange(64) + 0.5) / 64
    rows = [albedo(r, np.concatenate([mu, mid])) for r in _grid(32)]  # one row per roughness node
    E = np.clip(np.array([r[:32] for r in rows]), 0, 1).T.copy()  # (mu, rough)
    E_avg = np.clip(np.array([(2 * mid * r[32:]).mean() for r in rows]), 0, 1)
    rough16 = _grid(16)
    m, wi = _visible_normals(_grid(16), rough16 * rough16)
    c = np.einsum("rusd,ud->rus", m, wi)
    valid = (2 * c * m[..., 2] - wi[None, :, None, 2]) > 0
    S = np.empty((16, 16, 16))
    for k, zk in enumerate(_grid(16, 1e-4, 0.99)):  # a loop over the 16 IORs, vectorised over the rest
        eta = eta_from_f0(zk ** 4)
        f0 = f0_from_eta(eta)
        s = np.clip((fresnel_dielectric(c, eta) - f0) / (1 - f0), 0, 1)
        S[k] = np.where(valid, s, 0).mean(-1).T  # (mu, rough)
    return E.astype(np.float32), E_avg.astype(np.float32), np.clip(S, 0, 1).astype(np.float32)


def _lut(table, *coords):
    """Cycles' `lookup_table_read_{1,2,3}D`: coords (x, y[, z]) in [0, 1] (clamped) over a table
    indexed [z][y][x], nodes at i/(n − 1), linear in each axis."""
    idx, wts = [], []
    for ax, c in enumerate(coords):  # at most three axes
        n = table.shape[table.ndim - 1 - ax]
        x = np.clip(np.asarray(c, np.float32), 0, 1) * (n - 1)
        i = np.minimum(x.astype(np.int32), n - 1)
        idx.append((i, np.minimum(i + 1, n - 1)))
        wts.append(x - i)
    out = 0
    for corner in range(1 << len(coords)):  # 2, 4 or 8 corners
        w, key = 1, []
        for ax in range(len(coords)):
            bit = (corner >> ax) & 1
            w = w * (wts[ax] if bit else 1 - wts[ax])
            key.append(idx[ax][bit])
        out = out + w * table[tuple(reversed(key))]
    return out


def single_scatter_albedo(mu, roughness):
    """E(μo, roughness): the single-scattering GGX albedo with F = 1 (Cycles' `ggx_E`)."""
    return _lut(tables()[0], roughness, mu)


def valid_specular_normal(Ng, wo, N):
    """Cycles' `ensure_valid_specular_reflection`: N raised towards Ng just enough that the mirror
    direction of wo lies above the surface (Ng·R ≥ min(0.9 Ng·wo, 0.01)); N where it already
    does. Ng faces the viewer. (K, 3) each."""
    Ng, wo, N = (np.asarray(a, np.float64) for a in (Ng, wo, N))
    R = 2 * np.sum(N * wo, 1, keepdims=True) * N - wo
    Iz = np.sum(wo * Ng, 1)
    thr = np.minimum(0.9 * Iz, 0.01)
    bad = np.sum(Ng * R, 1) < thr
    if not np.any(bad):
        return N.astype(np.float32)
    g, i, n, t, iz = Ng[bad], wo[bad], N[bad], thr[bad], Iz[bad]
    X = n - np.sum(n * g, 1, keepdims=True) * g
    xl = np.linalg.norm(X, axis=1, keepdims=True)
    X = np.where(xl > 1e-12, X / np.maximum(xl, 1e-30), n)
    ix = np.sum(i * X, 1)
    a = ix * ix + iz * iz
    b = 2 * (a + iz * t)
    c = (t + iz) ** 2
    root = np.sqrt(np.maximum(b * b - 4 * a * c, 0))
    nz2 = np.where(ix < 0, 0.25 * (b + root), 0.25 * (b - root)) / np.maximum(a, 1e-30)
    out = N.copy()
    out[bad] = np.sqrt(np.maximum(1 - nz2, 0))[:, None] * X + np.sqrt(np.clip(nz2, 0, 1))[:, None] * g
    return out.astype(np.float32)


def _metal_fresnel(base, tint):
    """The metal layer's F82-tint constants: (F0, b, mean Fresnel F_ss), b from Specular Tint so
    that F(cos 82°) is Schlick's value times the tint."""
    f0 = np.minimum(base, 1).astype(np.float32)
    k = 6 / 7
    k5 = k ** 5
    schlick82 = f0 * (1 - k5) + k5
    b = (schlick82 * (7 / (k5 * k)) * (1 - np.minimum(tint, 1))).astype(np.float32)
    return f0, b, (f0 + (1 - f0) / 21 - b / 126).astype(np.float32)


def _layers(m, alpha, has_f0):
    """(glossy, mirror, layered): a specular layer with a lobe, one without (a mirror: eye paths
    only), and any specular layer — metal, or a dielectric with F0 > 0 below metallic 1."""
    spec = (m > 0) | ((m < 1) & has_f0)
    lobe = alpha * alpha > ALPHA2_MIRROR
    return lobe & spec, ~lobe & spec, spec


class MaterialTable:
    """Per-material constants of the layered model, gathered per shading point by index; where
    a texture drives an input (textures.py), the model is built per point from its values."""

    def __init__(self, materials, coords=None, colors=None):
        f = np.float32
        base = np.maximum(np.asarray(materials.base_color, f), 0)
        m = np.clip(np.asarray(materials.metallic, f), 0, 1)
        f0 = np.clip(np.asarray(materials.specular, f), 0, 1)  # dielectric F0 after the level
        tint = np.maximum(np.asarray(materials.specular_tint, f), 0)
        self.tint = tint
        self.multi = np.asarray(materials.multiscatter, bool)
        self.base, self.metal = base, m
        self.roughness = np.clip(np.asarray(materials.roughness, f), 0, 1)
        self.alpha = ggx_alpha(self.roughness)
        self.eta = eta_from_f0(f0).astype(f)
        self.f0_real = f0_from_eta(self.eta).astype(f)
        self.has_f0 = f0 > 0  # IOR 1 (or Specular IOR Level 0): no dielectric layer
        self.f0t = np.clip(f0[:, None] * tint, 0, 1).astype(f)  # the remapped Fresnel's start
        self.z = np.sqrt((self.eta - 1) / (self.eta + 1)).astype(f)  # the s table's IOR axis
        s_ss = np.clip((fresnel_dielectric_fss(self.eta) - self.f0_real)
                       / np.maximum(1 - self.f0_real, 1e-6), 0, 1)
        self.fss_d = (self.f0t + (1 - self.f0t) * s_ss[:, None]).astype(f)
        self.metal_f0, self.metal_b, self.fss_m = _metal_fresnel(base, tint)
        self.textures = list(getattr(materials, "textures", None) or [])
        self.inputs = list(getattr(materials, "inputs", None) or [])
        self.coords = list(coords or [])
        self.scene_data = (self.coords, list(colors or []), self.textures)  # what expressions read
        self.textured = np.zeros(len(base), bool)
        self.textured[[b.material for b in self.inputs if b.target not in ("normal", "alpha")]] = True
        # Per material, what any of its points may be: textured inputs span their textures' ranges
        m_lo, m_hi, r_lo, r_hi = m.copy(), m.copy(), self.roughness.copy(), self.roughness.copy()
        for b in self.inputs:
            if b.target in ("metallic", "roughness"):
                lo, hi = np.clip(value_range(b.expr, self.textures), 0, 1)
                for arr_lo, arr_hi in ([(m_lo, m_hi)] if b.target == "metallic" else [(r_lo, r_hi)]):
                    arr_lo[b.material], arr_hi[b.material] = lo, hi
        g_hi, _, spec_hi = _layers(m_hi, ggx_alpha(r_hi), self.has_f0)
        g_lo, mirror_lo, spec_lo = _layers(m_lo, ggx_alpha(r_lo), self.has_f0)
        self.glossy = (g_hi | g_lo) & (spec_hi | spec_lo)
        self.mirror = mirror_lo & (spec_hi | spec_lo)
        self.layered = spec_hi | spec_lo  # materials that need the tables
        self.alpha = np.minimum(self.alpha, ggx_alpha(r_lo))  # the narrowest lobe a point may have
        self._E_avg = None
        self.sharp_alpha = 0.0  # lobes narrower than this are sharp at the points being shaded (glossy.py)
        self.rough_alpha = np.inf  # dielectric lobes this wide or wider: VPLs light them (glossy.py)
        self.exhausted = False  # no glossy bounce left at the points being shaded (`indirect_share`)
        # Diffuse albedo of a light path's bounce (VPLs), for Cycles with reflective caustics off
        # (the references' setting): after a diffuse bounce Cycles builds no specular closure,
        # so nothing attenuates the diffuse layer — base colour × (1 − metallic).
        self.kd = (base * (1 - m)[:, None]).astype(f)
        self.emission = np.asarray(materials.emission, f)
        self._materials = materials

    def emission_at(self, pts) -> np.ndarray:
        """Emitted radiance (K, 3) at shading points `pts`, textures read there."""
        from .textures import emission_at
        return emission_at(self._materials, self.scene_data, pts.material, pts.prim, pts.bary)

    @property
    def texture_bytes(self) -> int:
        return sum(t.nbytes for t in self.textures)

    def _inputs_at(self, i, prim, bary):
        """(base (K, 3), metallic, roughness) at K points of materials i: the materials' own
        values, or their textures' where a texture drives them (prim/bary None: no textures)."""
        base, m, rough = self.base[i], self.metal[i], self.roughness[i]
        if prim is None or not self.inputs or not np.any(self.textured[i]):
            return base, m, rough, False
        from .textures import evaluate
        t = np.nonzero(self.textured[i])[0]
        b, mm, r = evaluate(self.inputs, self.scene_data, i[t], prim[t], bary[t], base[t], m[t], rough[t])
        base, m, rough = base.copy(), m.copy(), rough.copy()
        base[t], m[t], rough[t] = b, mm, r
        return base, m, rough, True

    def diffuse_albedo(self, i, prim=None, bary=None) -> np.ndarray:
        """(K, 3) base colour × (1 − metallic) at K points: a light path's diffuse bounce."""
        base, m, _, textured = self._inputs_at(i, prim, bary)
        return (base * (1 - m)[:, None]).astype(np.float32) if textured else self.kd[i]

    @property
    def E_avg(self):
        """(M,) cosine-weighted single-scattering albedo; computed on first use (the tables
        take about a second, and a diffuse-only scene never needs them)."""
        if self._E_avg is None:
            self._E_avg = _lut(tables()[1], self.roughness).astype(np.float32)
        return self._E_avg

    def _scale(self, fss, E, E_avg):
        """Multiscatter scale 1 + F_ms (1 − E)/E (K, 3), and that over 1 + (1 − E)/E."""
        missing = ((1 - E) / np.maximum(E, 1e-4))[:, None]
        fms = fss * E_avg[:, None] / (1 - fss * (1 - E_avg[:, None]))
        scale = 1 + fms * missing
        return scale, scale / (1 + missing)

    def shade(self, pts) -> "PointMaterial":
        """The model at shading points `pts` (camera.ShadingPoints), textures read there."""
        return self.shading(pts.material, pts.N, pts.wo, pts.Ng, pts.prim, pts.bary, pts.sharp_line)

    def shading(self, mat_idx: np.ndarray, N: np.ndarray, wo: np.ndarray, Ng: np.ndarray | None = None,
                prim: np.ndarray | None = None, bary: np.ndarray | None = None,
                sharp_line: np.ndarray | None = None) -> "PointMaterial":
        """The model at K shading points: shading normals N, view directions wo and geometric
        normals Ng (facing the viewer; None: N is the geometric normal), on triangles prim at
        barycentrics bary (K, 2) where textures are read (None: the materials' own values);
        sharp_line (K,) each point's sharp line (None: `sharp_alpha`)."""
        i = mat_idx
        K = len(i)
        f = np.float32
        Nr = np.asarray(N, f) if Ng is None else valid_specular_normal(Ng, wo, N)
        cos_o = np.sum(Nr * wo, 1).astype(f)
        base, m, rough, textured = self._inputs_at(i, prim, bary)
        if textured:
            alpha = ggx_alpha(rough)
            glossy, mirror, layered = _layers(m, alpha, self.has_f0[i])
            metal_f0, metal_b, fss_m = _metal_fresnel(base, self.tint[i])
            E_avg = _lut(tables()[1], rough).astype(f) if np.any(layered) else None
        else:
            alpha, glossy, mirror, layered = self.alpha[i], self.glossy[i], self.mirror[i], self.layered[i]
            metal_f0, metal_b, fss_m = self.metal_f0[i], self.metal_b[i], self.fss_m[i]
            E_avg = self.E_avg[i] if np.any(layered) else None
        glossy = glossy & (cos_o > 0)
        sharp = glossy & (alpha < (self.sharp_alpha if sharp_line is None else sharp_line))
        glossy &= ~sharp
        w_m = np.zeros((K, 3), f)
        w_d = np.zeros((K, 3), f)
        below = (1 - m).astype(np.float64)  # what the dielectric layer passes to the diffuse one
        p_spec = np.zeros(K)  # the specular layers' albedo at wo: Cycles' sampling weight for them
        if np.any(layered):  # a mirror's layer attenuates the diffuse too
            mu = np.clip(cos_o, 0, 1)
            E = _lut(tables()[0], rough, mu)
            multi = self.multi[i][:, None]
            sm, dark_m = self._scale(fss_m, E, E_avg)
            w_m = np.where(multi, sm, 1) * m[:, None]
            sd, dark = self._scale(self.fss_d[i], E, E_avg)
            s = _lut(tables()[2], rough, mu, self.z[i])
            albedo = np.where(multi, dark, 1) * (self.f0t[i] + (1 - self.f0t[i]) * s[:, None])
            diel = self.has_f0[i] & (m < 1)
            below = np.where(diel, below * np.clip(1 - albedo.max(1), 0, 1), below)
            w_d = np.where(multi, sd, 1) * np.where(diel, 1 - m, 0)[:, None]
            metal_albedo = np.where(multi, dark_m, 1) * fss_m
            p_spec = np.where(diel, 1 - m, 0) * albedo.mean(1) + m * metal_albedo.mean(1)
        kd = (base * below[:, None]).astype(f)
        # Cycles with no glossy bounce left: indirect light only along the diffuse lobe's samples
        mis = np.full(K, -1, f)
        if self.exhausted:  # (no diffuse layer: no diffuse draws, no indirect light either way)
            p_diff = kd.mean(1)
            mis = np.where(glossy & (p_diff > 0), p_spec / np.maximum(p_diff, 1e-30), -1).astype(f)
        # rough: a wide dielectric lobe (no metal in it), lit by the VPLs instead of eye paths (glossy.py)
        wide = glossy & (alpha >= self.rough_alpha) & ~np.any(w_m > 0, axis=1)
        return PointMaterial(kd, alpha, glossy, Nr, cos_o, w_m.astype(f), w_d.astype(f),
                             metal_f0, metal_b, self.f0t[i], self.eta[i], self.f0_real[i],
                             mirror & (cos_o > 0), sharp, wide, mis)

    def may_be_sharp(self) -> bool:
        """Whether any material has a lobe that is sharp at the current `sharp_alpha`."""
        return bool(np.any(self.glossy & (self.alpha < self.sharp_alpha)))


class PointMaterial:
    """The model's coefficients at K shading points (see `MaterialTable.shading`)."""

    FIELDS = ("kd", "alpha", "glossy", "n_spec", "cos_o", "w_metal", "w_dielectric", "metal_f0", "metal_b",
              "f0t", "eta", "f0_real", "mirror", "sharp", "rough", "mis")

    def __init__(self, kd, alpha, glossy, n_spec, cos_o, w_metal, w_dielectric, metal_f0, metal_b, f0t, eta,
                 f0_real, mirror=None, sharp=None, rough=None, mis=None):
        self.kd, self.alpha, self.glossy, self.n_spec, self.cos_o = kd, alpha, glossy, n_spec, cos_o
        self.w_metal, self.w_dielectric = w_metal, w_dielectric
        self.metal_f0, self.metal_b = metal_f0, metal_b
        self.f0t, self.eta, self.f0_real = f0t, eta, f0_real
        self.mirror = np.zeros(len(kd), bool) if mirror is None else mirror  # a mirror lobe faces wo
        # a lobe too sharp for the lights' samples: no lobe for lights that glossy rays can see
        self.sharp = np.zeros(len(kd), bool) if sharp is None else sharp
        # a glossy lobe wide enough for VPL light (glossy.py): no eye paths
        self.rough = np.zeros(len(kd), bool) if rough is None else rough
        # where ≥ 0, no glossy bounce is left and indirect light takes the Cycles' rule of
        # `indirect_share`: the specular layers' sampling weight over the diffuse one's; −1 elsewhere
        self.mis = np.full(len(kd), -1, np.float32) if mis is None else mis
        self.any_glossy = bool(np.any(glossy))
        self.any_mis = bool(np.any(self.mis >= 0))
        self.any_metal = bool(np.any(w_metal > 0))

    def packed(self) -> np.ndarray:
        """(K, 27) float32 of what `glossy_rows` reads per point, built once: n_spec, glossy
        facing the view, α², 1 / (4 Nr·wo), Λ(wo), the visible-normal pdf's factor 1 / (4 Nr·wo
        (1 + Λ(wo))), η² − 1, the real F0, 1 / (1 − F0), f0t, the dielectric and metal weights'
        Fresnel constants, the pdf ratio `mis` (π P_s / P_d, or −1)."""
        if getattr(self, "_packed", None) is None:
            f = np.float32
            a2 = (self.alpha * self.alpha).astype(f)
            lam_o = smith_lambda(self.cos_o, a2).astype(f)
            k_spec = (1 / (4 * np.maximum(self.cos_o, f(1e-4)))).astype(f)
            mis = np.where(self.mis >= 0, self.mis * f(np.pi), -1)
            cols = [self.n_spec, self.glossy & (self.cos_o > 0), a2, k_spec, lam_o, k_spec / (1 + lam_o),
                    self.eta * self.eta - 1, self.f0_real, 1 / np.maximum(1 - self.f0_real, 1e-6),
                    self.f0t, self.w_dielectric, self.metal_f0, self.metal_b, self.w_metal, mis]
            self._packed = np.column_stack([np.asarray(c, f).reshape(len(self.kd), -1) for c in cols])
        return self._packed

    def vpl_q(self) -> np.ndarray:
        """(K,) bounds.VPL_Q: π (P_s/P_d) / (4 Nr·wo (1 + Λ(wo))) where no glossy bounce is left
        and the specular layers have weight, else 0."""
        return np.where(self.mis > 0, np.float32(np.pi) * self.mis / self._four(), 0).astype(np.float32)

    def vpl_lobe(self):
        """(K,) bool: indirect (VPL) light reaches the specular lobes — a rough lobe, or any lobe
        with no glossy bounce left (`indirect_share`). Built once: the cut asks every round."""
        if getattr(self, "_vpl_lobe", None) is None:
            self._vpl_lobe = self.rough | (self.mis >= 0)
        return self._vpl_lobe

    def _four(self):
        """4 Nr·wo (1 + Λ(wo)) per point (Nr·wo at least 1e-4): G2 ≤ 1 / (1 + Λ(wo)) over the
        lobe's 4 Nr·wo, and the visible-normal pdf's denominator."""
        lam_o = smith_lambda(self.cos_o, self.alpha * self.alpha)
        return 4 * np.maximum(self.cos_o, np.float32(1e-4)) * (1 + lam_o)

    def take(self, idx):
        return PointMaterial(*(getattr(self, f)[idx] for f in self.FIELDS))

    @staticmethod
    def concat(parts: list) -> "PointMaterial":
        return PointMaterial(*(np.concatenate([getattr(p, f) for p in parts]) for f in PointMaterial.FIELDS))

    def lobe_bound_terms(self):
        """The glossy bound's factors per point (bounds.py): the metal lobe's weight / (4 Nr·wo),
        its Fresnel bounded by 1; and the dielectric lobe's — its weight / (4 Nr·wo), the largest
        channel of f0t, the real F0 and η, from which the bound takes its Fresnel at the widest
        half-angle towards a cluster — with the angle between wo and the mirror direction. Smith's
        G2 = 1 / (1 + Λ(wi) + Λ(wo)) is bounded by 1 / (1 + Λ(wo)), fixed per point."""
        four = self._four()
        metal = np.where(self.glossy, self.w_metal.max(1) / four, 0)
        diel = np.where(self.glossy, self.w_dielectric.max(1) / four, 0)
        view = 2 * np.arccos(np.clip(self.cos_o, -1, 1))
        return metal, (diel, self.f0t.max(1), self.f0_real, self.eta, view)


def reflect(wo: np.ndarray, n: np.ndarray) -> np.ndarray:
    return 2 * np.sum(wo * n, axis=-1, keepdims=True) * n - wo


def cosine(N: np.ndarray, wi: np.ndarray) -> np.ndarray:
    """max(0, N·wi) (K, L) for shading normals N (K, 3) and directions wi (K, L, 3)."""
    c = np.einsum("kd,kld->kl", N, wi)
    return np.maximum(c, 0.0, out=c)


def glossy_term(pm: PointMaterial, wo: np.ndarray, wi: np.ndarray) -> np.ndarray:
    """The specular lobes' share of the material term, D · G2 · F_w / (4 Nr·wo), RGB (K, L, 3),
    for unit directions wi (K, L, 3); Nr = pm.n_spec."""
    Nr = pm.n_spec
    cos_o = pm.cos_o[:, None]  # (K, 1)
    cos_i = np.einsum("kd,kld->kl", Nr, wi)
    h = wi + wo[:, None, :]
    hl = np.maximum(np.sqrt(np.einsum("kld,kld->kl", h, h)), 1e-12)
    cos_h = np.einsum("kd,kld->kl", Nr, h) / hl
    cd = np.clip(np.einsum("kd,kld->kl", wo, h) / hl, 0, 1)  # wo·h = wi·h
    a2 = (pm.alpha * pm.alpha)[:, None]
    g2 = 1.0 / (1.0 + smith_lambda(cos_i, a2) + smith_lambda(cos_o, a2))
    spec = ggx_d(np.maximum(cos_h, 0), a2) * g2 / (4 * np.maximum(cos_o, 1e-4))
    spec = np.where((cos_i > 0) & (cos_o > 0) & pm.glossy[:, None], spec, 0.0)
    return (spec[..., None] * lobe_fresnel(pm, cd)).astype(np.float32)


def glossy_rows(pm: PointMaterial, idx: np.ndarray, wo: np.ndarray, wi: np.ndarray, N=None, share=None):
    """`glossy_term` for n (point, direction) rows at once — points idx (n,) of pm, their views wo
    and directions wi (n, 3) — from one gather of per-point constants (`PointMaterial.packed`),
    for the cut's inner loop: RGB (n, 3). With N (n, 3) the points' shading normals and `share`
    (n,) bool, also `indirect_share` where share, from the same half vectors and D (1
    elsewhere): returns (RGB, share (n,))."""
    f = np.float32
    X = np.take(pm.packed(), idx, axis=0)
    a2, k_spec, lam_o, k_pdf = X[:, 4], X[:, 5], X[:, 6], X[:, 7]
    cos_i = X[:, 0] * wi[:, 0] + X[:, 1] * wi[:, 1] + X[:, 2] * wi[:, 2]
    h = wi + wo
    hl = np.sqrt(h[:, 0] * h[:, 0] + h[:, 1] * h[:, 1] + h[:, 2] * h[:, 2])
    np.maximum(hl, f(1e-12), out=hl)
    cos_h = (X[:, 0] * h[:, 0] + X[:, 1] * h[:, 1] + X[:, 2] * h[:, 2]) / hl
    np.maximum(cos_h, 0, out=cos_h)
    cd = (wo[:, 0] * h[:, 0] + wo[:, 1] * h[:, 1] + wo[:, 2] * h[:, 2]) / hl
    np.clip(cd, 0, 1, out=cd)
    d = ggx_d(cos_h, a2)
    lit = (cos_i > 0) & (X[:, 3] > 0)  # X[:, 3]: glossy with cos_o > 0
    spec = np.where(lit, d * k_spec / (1 + smith_lambda(cos_i, a2) + lam_o), f(0))
    # the dielectric lobe's Fresnel, remapped from f0t (X[:, 8] η² − 1, 9 the real F0, 10 1/(1 − F0))
    c2 = cd * cd
    g = np.sqrt(np.maximum(X[:, 8] + c2, 0))
    a = (g - cd) / np.maximum(g + cd, f(1e-12))
    b = (cd * (g + cd) - 1) / np.maximum(cd * (g - cd) + 1, f(1e-12))
    fr = np.where(X[:, 8] + c2 > 0, f(0.5) * a * a * (1 + b * b), f(1))
    sd = np.clip((fr - X[:, 9]) * X[:, 10], 0, 1)
    f0t = X[:, 11:14]
    fres = X[:, 14:17] * (f0t + (1 - f0t) * sd[:, None])
    if pm.any_metal:
        one_c = 1 - cd
        s5 = (one_c * one_c) ** 2 * one_c
        f0m = X[:, 17:20]
        f82 = np.clip(f0m + (1 - f0m) * s5[:, None] - X[:, 20:23] * (cd * s5 * one_c)[:, None], 0, 1)
        fres += X[:, 23:26] * f82
    rgb = (spec[:, None] * fres).astype(f, copy=False)
    if N is None:
        return rgb
    out = np.ones(len(idx), f)
    v = np.nonzero(share & (X[:, 26] >= 0) & (cos_i > 0) & (a2 > 0))[0]
    if len(v):
        ps = X[v, 26] * k_pdf[v] * np.nan_to_num(d[v], nan=0.0, posinf=0.0)
        cos_n = np.maximum(np.einsum("nd,nd->n", N[v], wi[v]), 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[v] = np.where(ps > 0, cos_n / (cos_n + ps), 1)
    return rgb, out


def indirect_share(pm: PointMaterial, N: np.ndarray, wo: np.ndarray, wi: np.ndarray) -> np.ndarray:
    """The share (K, L) of the full material term by which indirect light arriving along wi reaches
    points with no glossy bounce left (pm.mis ≥ 0; 1 elsewhere). Cycles samples one closure there,
    ∝ its sampling weight (the diffuse layer's mean albedo P_d, the specular layers' P_s), then
    weighs the direction by every closure's term over their combined pdf; a path that drew a
    specular lobe ends (no glossy bounce left), so indirect light arrives by the diffuse draws
    only, in expectation (f_d + f_s) · m(wi) with m = P_d p_d / (P_d p_d + P_s p_s), p_d = cos/π
    and p_s GGX's visible-normal pdf D(h) / (4 cos_o (1 + Λ(wo))). Reaching its diffuse lobe
    whole and its specular lobe not at all instead, the tableau's blue plastic sphere (F0 0.04,
    roughness 0.35) came out 22% low in red (its smallest albedo) and 4% high in blue in the light
    the table gives its lower half, against Cycles at Glossy 0."""
    two_d = wi.ndim == 2
    if two_d:
        wi = wi[:, None, :]
    Nr = pm.n_spec
    cos_n = np.maximum(np.einsum("kd,kld->kl", N, wi), 0)
    cos_r = np.einsum("kd,kld->kl", Nr, wi)
    cos_o = np.maximum(pm.cos_o, 1e-4)[:, None]
    h = wi + wo[:, None, :]
    hl = np.maximum(np.sqrt(np.einsum("kld,kld->kl", h, h)), 1e-12)
    cos_h = np.maximum(np.einsum("kd,kld->kl", Nr, h) / hl, 0)
    a2 = (pm.alpha * pm.alpha)[:, None]
    pdf = ggx_d(cos_h, a2) / (4 * cos_o * (1 + smith_lambda(cos_o, a2)))
    q = np.maximum(pm.mis, 0)[:, None] * np.float32(np.pi)
    lobe = (cos_r > 0) & pm.glossy[:, None] & (pm.mis >= 0)[:, None] & (a2 > 0)
    ps = np.where(lobe, q * np.nan_to_num(pdf, nan=0.0, posinf=0.0), 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(ps > 0, cos_n / (cos_n + ps), 1).astype(np.float32)
    return out[:, 0] if two_d else out


def lobe_fresnel(pm: PointMaterial, cd: np.ndarray) -> np.ndarray:
    """F_w (K, L, 3): the specular lobes' weighted Fresnel at cos(wo, h) = cd (K, L)."""
    one_c = 1 - cd
    s5 = (one_c * one_c) ** 2 * one_c
    f0m, b = pm.metal_f0[:, None, :], pm.metal_b[:, None, :]
    f82 = np.clip(f0m + (1 - f0m) * s5[..., None] - b * (cd * s5 * one_c)[..., None], 0, 1)
    f0r = pm.f0_real[:, None]
    s = np.clip((fresnel_dielectric(cd, pm.eta[:, None]) - f0r) / np.maximum(1 - f0r, 1e-6), 0, 1)
    f0t = pm.f0t[:, None, :]
    fd = f0t + (1 - f0t) * s[..., None]
    return pm.w_metal[:, None, :] * f82 + pm.w_dielectric[:, None, :] * fd


def material_term(pm: PointMaterial, N: np.ndarray, wo: np.ndarray, wi: np.ndarray) -> np.ndarray:
    """f(wi, wo) · cos, RGB, for unit directions wi (K, L, 3) or (K, 3): the diffuse lobe about the
    shading normals N, the specular lobes about pm.n_spec. Returns float32."""
    two_d = wi.ndim == 2
    if two_d:
        wi = wi[:, None, :]
    cos_i = cosine(N, wi)
    out = cos_i[..., None] * (pm.kd[:, None, :] / np.float32(np.pi))
    if pm.any_glossy:
        out = out + glossy_term(pm, wo, wi)
    out = out.astype(np.float32, copy=False)
    return out[:, 0, :] if two_d else out
