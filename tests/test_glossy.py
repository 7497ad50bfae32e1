"""Glossy eye paths (manylights.glossy): the lobe sampler against the BRDF, energy in a furnace,
mirrors, and glossy bounces 0 leaving the image as it was."""
import os
import sys

import numpy as np
import pytest

import manylights as ml
from manylights import auto, glossy
from manylights.materials import MaterialTable, glossy_term

sys.path.insert(0, os.path.dirname(__file__))
from hard_scenes import gloss  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def _points(mat, view_deg, n):
    """n copies of one shading point on the plane z = 0 seen from view_deg off its normal."""
    t = np.radians(view_deg)
    wo = np.tile([np.sin(t), 0.0, np.cos(t)], (n, 1)).astype(np.float32)
    N = np.tile([0, 0, 1.0], (n, 1)).astype(np.float32)
    table = MaterialTable(ml.Materials.make([mat]))
    return table.shading(np.zeros(n, np.int32), N, wo, N), wo, N


def _ggx_albedo(pm, wo, alpha, n, rng):
    """∫ lobe × cos dωi by sampling half vectors ∝ D·cos θh (the classic GGX sampler, not the
    visible normals the renderer draws from): an independent estimate of the lobe's albedo."""
    u = rng.random((n, 2))
    th = np.arctan(alpha * np.sqrt(u[:, 0] / (1 - u[:, 0])))
    ph = 2 * np.pi * u[:, 1]
    h = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], 1)
    c = np.sum(wo * h, 1)
    wi = 2 * c[:, None] * h - wo
    a2 = alpha * alpha
    d = a2 / (np.pi * (np.cos(th) ** 2 * (a2 - 1) + 1) ** 2)
    pdf = d * np.cos(th) / (4 * np.abs(c))
    f = glossy_term(pm, wo, wi[:, None, :].astype(np.float32))[:, 0].astype(np.float64)
    return np.mean(np.where((c > 0)[:, None], f / pdf[:, None], 0), axis=0)


MATERIALS = [({"base_color": (0.9, 0.6, 0.3), "metallic": 1.0, "roughness": 0.3}, 30),
             ({"base_color": (0.9, 0.9, 0.9), "metallic": 1.0, "roughness": 0.15}, 60),
             ({"base_color": (0.2, 0.3, 0.4), "specular": 0.04, "roughness": 0.4}, 70),
             ({"base_color": (0.5, 0.5, 0.5), "metallic": 0.5, "specular": 0.04, "roughness": 0.6}, 10)]


@pytest.mark.parametrize("mat,view", MATERIALS)
def test_the_lobe_sampler_carries_the_lobe_albedo(mat, view):
    """The mean throughput of visible-normal samples is ∫ lobe cos dω, estimated by another
    sampler. 200K samples each: both estimates are within ~0.3% (their spread over seeds), so
    1% separates a wrong weight (a missing G1 or cosine is off by far more) from noise."""
    n = 200_000
    pm, wo, N = _points(mat, view, n)
    rng = np.random.default_rng(1)
    wi, thr = glossy.sample_lobe(pm, wo, rng.random((n, 2)), N)
    assert np.all(np.isfinite(thr)) and np.all(thr >= 0)
    assert np.allclose(np.linalg.norm(wi, axis=1), 1, atol=1e-6)
    ours = thr.mean(0)
    ref = _ggx_albedo(pm, wo.astype(np.float64), float(pm.alpha[0]), n, rng)
    assert np.allclose(ours, ref, rtol=0.01), (ours, ref)


def test_a_mirror_reflects_about_its_normal_with_its_fresnel():
    n = 8
    pm, wo, N = _points({"base_color": (0.9, 0.5, 0.2), "metallic": 1.0, "roughness": 0.0}, 0.0, n)
    assert pm.mirror.all() and not pm.glossy.any()
    wi, thr = glossy.sample_lobe(pm, wo, np.random.default_rng(0).random((n, 2)), N)
    assert np.allclose(wi, wo, atol=1e-6)  # seen head-on: straight back
    assert np.allclose(thr, [0.9, 0.5, 0.2], rtol=1e-3)  # F82 at normal incidence is the base colour
    pm, wo, N = _points({"base_color": (0.9, 0.5, 0.2), "metallic": 1.0, "roughness": 0.0}, 50.0, n)
    wi, _ = glossy.sample_lobe(pm, wo, np.random.default_rng(0).random((n, 2)), N)
    assert np.allclose(wi, wo * [-1, -1, 1], atol=1e-6)


def _uv_sphere(radius, rings, segments, inward=False):
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segments + 1)
    P = radius * np.stack([np.sin(th)[:, None] * np.cos(ph), np.sin(th)[:, None] * np.sin(ph),
                           np.cos(th)[:, None] * np.ones_like(ph)], -1)
    tris = []
    for i in range(rings):
        for j in range(segments):
            a, b, c, d = P[i, j], P[i + 1, j], P[i + 1, j + 1], P[i, j + 1]
            if i > 0:
                tris.append([a, b, d] if not inward else [a, d, b])
            if i < rings - 1:
                tris.append([b, c, d] if not inward else [b, d, c])
    return np.array(tris)


def test_a_glossy_sphere_in_a_furnace_neither_gains_nor_loses_energy():
    """A white metal sphere (F0 = 1, roughness 0.3: albedo 1 with multiscatter GGX) inside an
    emitting sphere of radiance Le and diffuse albedo a, direct light only, one glossy bounce.
    Inside a sphere cos·cos/d² is 1/(4R²) for every pair of points, so the wall's reflected light
    is a·Le less the inner sphere's shadow (its projected solid angle, (r/R)² = 1%), and the
    metal reflects Le (through the emitter samples) + a·Le·0.99 (through its eye paths): 1.495
    Le for a = 0.5. Without the paths it would be 1.0, with the walls' emission counted twice
    2.495. Tolerance 2%: the tessellated spheres and the paths' noise over ~300 pixels."""
    outer = _uv_sphere(10.0, 24, 48, inward=True)
    inner = _uv_sphere(1.0, 24, 48)
    V = np.concatenate([outer, inner])
    M = np.r_[np.zeros(len(outer)), np.ones(len(inner))].astype(np.int32)
    Le = 2.0
    mats = ml.Materials.make([{"base_color": (0.5,) * 3, "emission": (Le,) * 3},
                              {"base_color": (1.0,) * 3, "metallic": 1.0, "roughness": 0.3}])
    cam = np.eye(4)
    cam[:3, 3] = (0, 0, 5.0)
    scene = ml.Scene(V, None, M, mats, ml.Camera(matrix=cam, lens=50, clip_start=0.01), 32, 24)
    f = ml.render(scene, ml.Settings(method="brute", lights=4000, glossy_bounces=1, glossy_samples=8,
                                     threads=2))
    y = f.rgb.mean(-1)
    sphere = f.cut_size > f.stats["lights"] + 0.5  # points on the metal: their paths add cuts
    assert sphere.sum() > 100
    assert abs(y[sphere].mean() / (Le * (1 + 0.5 * 0.99)) - 1) < 0.02, y[sphere].mean()
    f0 = ml.render(scene, ml.Settings(method="brute", lights=4000, threads=2))
    assert abs(f0.rgb.mean(-1)[sphere].mean() / Le - 1) < 0.02  # without paths: Le alone


GOLDEN = os.path.join(HERE, "data", "glossy_bounces_0.npz")


def test_glossy_bounces_0_renders_the_image_as_before_bit_for_bit():
    """tests/data/glossy_bounces_0.npz was rendered by the code before glossy eye paths existed
    (commit ebffc52): a near-mirror metal floor and a mirror cube, one diffuse bounce. Its MRCS
    image was rendered again when MRCS's dark clusters changed (per kind, probed: mean −0.18%),
    with glossy bounces 0 as here, its lightcuts image when representatives were drawn per shading
    point (lightcuts.rep_streams: mean −0.002%, rms 0.087% from brute force where it was 0.084%);
    brute force's is still ebffc52's. Bit for bit on
    the CPU that rendered it; on another CPU Embree's and NumPy's vector paths round differently
    (measured on an AMD EPYC with AVX-512: 120 of 1 200 pixels one or two float32 ulps off, at most
    2.1e-6 relative, MRCS 5.8e-6), so within 2e-5 relative: any change in what is rendered moves
    pixels by orders of magnitude more (the dark clusters' −0.18% above)."""
    scene = gloss(40, 30)
    scene.materials.metallic[2], scene.materials.roughness[2] = 1.0, 0.0
    golden = np.load(GOLDEN)
    for method in ("brute", "lightcuts", "mrcs"):
        f = ml.render(scene, ml.Settings(method=method, lights=2000, bounces=1, indirect_fraction=0.5,
                                         clamp=0, compensation=0, rows=60, columns=120, threads=1))
        g = golden[method]
        assert np.array_equal(f.rgb, g) or np.allclose(f.rgb, g, rtol=2e-5, atol=1e-7), method


@pytest.mark.parametrize("method", ["brute", "lightcuts", "mrcs"])
def test_every_method_renders_reflections_of_indirect_light(method):
    """The near-mirror floor of `gloss` reflects the lit wall and cube: with glossy bounces its
    image gains that light (and only there), deterministically, with finite pixels."""
    scene = gloss(40, 30)
    base = ml.Settings(method=method, lights=2000, bounces=1, indirect_fraction=0.5, clamp=0, compensation=0,
                       rows=60, columns=120, threads=2)
    f0 = ml.render(scene, base)
    base.glossy_bounces = 2
    f1 = ml.render(scene, base)
    f2 = ml.render(scene, base)
    assert np.array_equal(f1.rgb, f2.rgb)
    assert np.all(np.isfinite(f1.rgb)) and f1.stats["automatic"]["glossy_samples"] == auto.GLOSSY_SAMPLES
    gain = (f1.rgb - f0.rgb).mean(-1)
    assert gain.mean() > 0.02 * f0.rgb.mean()
    assert np.all(f1.error >= 0) and np.all(np.isfinite(f1.error))


def test_a_mirror_sees_area_lights_and_the_world_as_they_are():
    """A camera looking straight down at a horizontal mirror sees, reflected, an area light
    above it (radiance P/(πA)) where the light is, and the world elsewhere."""
    v = np.array([[(-5, -5, 0), (5, -5, 0), (5, 5, 0)], [(-5, -5, 0), (5, 5, 0), (-5, 5, 0)]], float)
    mats = ml.Materials.make([{"base_color": (1.0, 1.0, 1.0), "metallic": 1.0, "roughness": 0.0}])
    cam = np.eye(4)
    cam[2, 3] = 3.0
    light = ml.AreaLight(np.array([0, 0, 6.0]), np.array([2.0, 0, 0]), np.array([0, 2.0, 0]),
                         np.array([0, 0, -1.0]), np.array([40.0] * 3))
    world = ml.World(color=np.array([0.1, 0.2, 0.3], np.float32))
    camera = ml.Camera(matrix=cam, type="ORTHO", ortho_scale=6, clip_start=0.01)
    scene = ml.Scene(v, None, np.zeros(2), mats, camera, 30, 30, areas=[light], world=world)
    f = ml.render(scene, ml.Settings(method="brute", lights=64, glossy_bounces=1, threads=1))
    L = 40.0 / (np.pi * 4.0)
    xs = (np.arange(30) + 0.5) / 30 * 6 - 3
    inside = (np.abs(xs)[None, :] < 1) & (np.abs(xs)[:, None] < 1)
    assert np.allclose(f.rgb[inside], L, rtol=1e-4)
    assert np.allclose(f.rgb[~inside], world.color, rtol=1e-4)
    scene.areas[0].visible_glossy = False
    scene.world.visible_glossy = False
    f = ml.render(scene, ml.Settings(method="brute", lights=64, glossy_bounces=1, threads=1))
    assert np.all(f.rgb == 0)


def _plane_under(material, width=24, scale=1.0, **lights):
    """A 10 m plane z = 0 of one material, seen straight down by an orthographic camera at 3 m
    covering `scale` m, under the given lights."""
    v = np.array([[(-5, -5, 0), (5, -5, 0), (5, 5, 0)], [(-5, -5, 0), (5, 5, 0), (-5, 5, 0)]], float)
    cam = np.eye(4)
    cam[2, 3] = 3.0
    camera = ml.Camera(matrix=cam, type="ORTHO", ortho_scale=scale, clip_start=0.01)
    return ml.Scene(v, None, np.zeros(2), ml.Materials.make([material]), camera, width, width, **lights)


def test_a_sharp_lobe_reflects_an_area_light_as_its_radiance():
    """A white metal plane of roughness 0.05 (α 0.0025, a sharp lobe: F = 1 and multiscatter GGX,
    albedo 1) under a 4 m square area light 3 m above: every lobe lies inside the light (the
    share of a GGX lobe beyond the light's 16° half-vector cone is α²/(α² + tan² 16°) < 1e-4), so
    each pixel is the light's radiance P/(πA). Through the sight rays that is exact with 16 rays
    (but where one of them samples the tail: ~0.7 of the 9216 rays); through the light's 4096
    samples it is right on average (within 3%) but noisy: the lobe covers a few samples.
    Counted twice it would be 2 P/(πA), lost it would be 0."""
    light = ml.AreaLight(np.array([0, 0, 3.0]), np.array([4.0, 0, 0]), np.array([0, 4.0, 0]),
                         np.array([0, 0, -1.0]), np.array([400.0] * 3))
    scene = _plane_under({"base_color": (1.0,) * 3, "metallic": 1.0, "roughness": 0.05}, areas=[light])
    L = 400.0 / (np.pi * 16.0)
    base = dict(method="brute", lights=4096, glossy_bounces=1, glossy_samples=1, threads=1)
    f = ml.render(scene, ml.Settings(**base))
    assert f.stats["settings"]["sharp_alpha"] > 0.0025
    assert abs(f.rgb.mean() / L - 1) < 0.002
    assert np.mean(np.abs(f.rgb / L - 1) < 0.005) > 0.99  # a ray in the lobe's tail may miss the light
    nee = ml.render(scene, ml.Settings(sharp_alpha=0.0, **base))
    assert abs(nee.rgb.mean() / L - 1) < 0.03
    assert nee.rgb.std() > 10 * f.rgb.std()


def test_sharp_lobes_keep_the_highlights_of_lights_no_ray_can_see():
    """A point light of radius 0 and a sun of angle 0 (and an area light with Glossy visibility
    off) cannot be hit by a ray, so a sharp lobe still takes them from the lights: its image is
    the image with the line at α = 0 (every lobe through the lights), to rounding."""
    area = ml.AreaLight(np.array([0.3, 0, 2.0]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]),
                        np.array([0, 0, -1.0]), np.array([50.0] * 3), visible_glossy=False)
    sun = ml.SunLight(np.array([0.05, 0.02, 1.0]) / np.linalg.norm([0.05, 0.02, 1.0]), np.array([2.0] * 3))
    point = ml.PointLight(np.array([-0.1, 0.05, 2.0]), np.array([300.0] * 3))
    mat = {"base_color": (0.4, 0.5, 0.6), "specular": 0.5, "roughness": 0.05}
    scene = _plane_under(mat, scale=0.6, points=[point], suns=[sun], areas=[area])
    base = dict(method="brute", lights=256, glossy_bounces=1, glossy_samples=2, threads=1)
    f = ml.render(scene, ml.Settings(**base))
    ref = ml.render(scene, ml.Settings(sharp_alpha=0.0, **base))
    assert ref.rgb.max() > 20 * np.median(ref.rgb)  # the highlights are in view
    assert np.allclose(f.rgb, ref.rgb, rtol=1e-4, atol=1e-6)


def test_a_sharp_lobe_under_a_sun_alone_takes_it_from_the_light():
    """Lights no ray can see of one kind only (a sun; no point light, no area light): the other
    kinds are empty and skipped (they divided by zero once), and the image is the one with the
    line at α = 0."""
    sun = ml.SunLight(np.array([0.05, 0.02, 1.0]) / np.linalg.norm([0.05, 0.02, 1.0]), np.array([2.0] * 3))
    mat = {"base_color": (0.9,) * 3, "metallic": 1.0, "roughness": 0.05}
    scene = _plane_under(mat, scale=0.6, suns=[sun])
    base = dict(method="brute", lights=16, glossy_bounces=1, glossy_samples=2, threads=1)
    f = ml.render(scene, ml.Settings(**base))
    ref = ml.render(scene, ml.Settings(sharp_alpha=0.0, **base))
    assert f.rgb.max() > 0 and np.allclose(f.rgb, ref.rgb, rtol=1e-4, atol=1e-6)


def _floor_before_a_mirror(width=32, height=24):
    """A polished floor (roughness 0.3) before a mirror wall, lit by an area light facing the
    mirror; the camera looks along +y, 30° down, and sees both."""
    v = np.array([[(-5, -5, 0), (5, -5, 0), (5, 5, 0)], [(-5, -5, 0), (5, 5, 0), (-5, 5, 0)],
                  [(-5, 2, 0), (5, 2, 0), (5, 2, 4)], [(-5, 2, 0), (5, 2, 4), (-5, 2, 4)]], float)
    mats = ml.Materials.make([{"base_color": (0.1,) * 3, "specular": 0.5, "roughness": 0.3},
                              {"base_color": (1.0,) * 3, "metallic": 1.0, "roughness": 0.0}])
    light = ml.AreaLight(np.array([0, -1.0, 1.2]), np.array([2.0, 0, 0]), np.array([0, 0, 1.6]),
                         np.array([0, 1.0, 0]), np.array([100.0] * 3))
    cam = np.eye(4)
    cam[:3, :3] = [[1, 0, 0], [0, 0.5, -0.866], [0, 0.866, 0.5]]  # looking along +y, 30° down
    cam[:3, 3] = (0, -4.0, 1.8)
    camera = ml.Camera(matrix=cam, lens=35, clip_start=0.01)
    return ml.Scene(v, None, np.array([0, 0, 1, 1]), mats, camera, width, height, areas=[light])


def test_sight_rays_and_eye_paths_agree_on_a_light_seen_in_a_mirror():
    """A polished floor (roughness 0.3, not sharp) before a mirror wall, lit only by an area
    light facing the mirror, so the floor's highlight is the light's image (floor → mirror →
    light: nine tenths of the floor's light here, 0.017 of 0.171 without it). The sight rays
    (1024 per point, one eye path) and the eye paths alone (256, no sight rays) are two
    estimators of it: their means over the floor agree within 3% (measured over two seeds
    each: 0.1711, 0.1728 and 0.1729, 0.1703)."""
    scene = _floor_before_a_mirror()
    base = dict(method="brute", lights=64, glossy_bounces=2, threads=2)
    one = ml.render(scene, ml.Settings(glossy_samples=1, sight_samples=0, **base))
    floor = one.cut_size < 100  # the floor's path meets the mirror (no cut); the mirror's, the floor
    assert floor.sum() > 300
    a = ml.render(scene, ml.Settings(glossy_samples=1, sight_samples=1024, **base)).rgb[floor].mean()
    b = ml.render(scene, ml.Settings(glossy_samples=256, sight_samples=0, **base)).rgb[floor].mean()
    assert abs(a / b - 1) < 0.03, (a, b)
    base["glossy_bounces"] = 1  # no bounce off the mirror: the light's image is gone
    no_image = ml.render(scene, ml.Settings(glossy_samples=1, **base)).rgb[floor].mean()
    assert a - no_image > 0.2 * a


def test_what_a_mirror_shows_is_sampled_as_the_camera_would_sample_it():
    """The floor seen in the mirror takes Glossy Samples paths, as the floor seen directly does
    (a mirror's path is one direction; with one path there, the spheres seen in the reflections
    scene's mirror were its noisiest pixels). Pixel noise between two seeds over the mirror's
    pixels, 16 paths against 1 (brute force, 2048 lights so the lights' own noise is small, no
    sight rays): measured 0.28 (1/√16 = 0.25); one path behind the mirror whatever the count, as
    before, gave 0.67. The mean does not move (0.1521, 0.1468 at 1 and 16 paths, both ways)."""
    scene = _floor_before_a_mirror()
    base = dict(method="brute", lights=2048, glossy_bounces=3, threads=2, sight_samples=0)
    mirror = ml.render(scene, ml.Settings(**dict(base, glossy_bounces=0))).rgb.mean(-1) == 0
    assert mirror.sum() > 300  # the mirror reflects nothing from the lights themselves

    def noise(paths):
        a, b = (ml.render(scene, ml.Settings(glossy_samples=paths, seed=k, **base)).rgb.mean(-1)[mirror]
                for k in (0, 1))
        return np.sqrt(np.mean((a - b) ** 2)) / a.mean()
    assert noise(16) < 0.4 * noise(1)


def test_a_world_hidden_from_glossy_rays_turns_sharp_lobes_off():
    """Thousands of world lights that no ray may see would cost a brute-force sum at every sharp
    point: the render says it keeps every lobe on the lights instead (sharp_alpha 0)."""
    world = ml.World(color=np.array([0.2, 0.3, 0.4], np.float32), visible_glossy=False)
    scene = _plane_under({"base_color": (0.5,) * 3, "specular": 0.5, "roughness": 0.05}, width=8, world=world)
    f = ml.render(scene, ml.Settings(method="brute", lights=4096, glossy_bounces=1, threads=1))
    assert f.stats["settings"]["sharp_alpha"] == 0.0 and f.stats["automatic"]["sharp_alpha"] == 0.0
    assert np.all(np.isfinite(f.rgb)) and f.rgb.mean() > 0


def test_path_vertices_refine_their_cuts_for_their_pixels_light(monkeypatch):
    """A polished dielectric floor (F ≈ 0.04–0.2: its paths carry a few % of what they meet)
    reflecting a lit wall and cube: a vertex's cut is judged by ε of its pixel's light over the
    path's throughput, not of its own light, so its cuts are smaller (measured: 0.51 of the
    path vertices' cut nodes) while the image moves by well under ε (0.05% mean |difference|)."""
    scene = gloss(40, 30)
    scene.materials.metallic[0], scene.materials.specular[0], scene.materials.roughness[0] = 0.0, 0.5, 0.3
    s = dict(method="lightcuts", lights=3000, bounces=1, indirect_fraction=0.5, glossy_bounces=1,
             glossy_samples=4, threads=1)
    judged = ml.render(scene, ml.Settings(**s))
    reflect = glossy.reflect
    monkeypatch.setattr(glossy, "reflect", lambda *a, light=None, **k: reflect(*a, **k))  # each by its own
    own = ml.render(scene, ml.Settings(**s))
    s["glossy_bounces"] = 0
    camera = ml.render(scene, ml.Settings(**s)).cut_size.sum()  # the camera points' own cuts
    y1, y0 = judged.rgb.mean(-1), own.rgb.mean(-1)
    ratio = (judged.cut_size.sum() - camera) / (own.cut_size.sum() - camera)
    assert ratio < 0.8
    assert np.mean(np.abs(y1 - y0)) < 0.01 * y0.mean()


def test_rough_dielectric_lobes_take_vpl_light_instead_of_paths():
    """A rough plastic floor (roughness 0.6: GGX α 0.36, above auto.ROUGH_ALPHA): at the defaults
    the VPLs light its glossy lobe and it takes no eye paths (its points' cut is the lights alone,
    under brute force); with the line moved past every lobe (rough_alpha 2) it takes paths, and
    the two agree on the floor's mean within 2% (measured 0.7%: the glossy lobe of a dielectric
    carries a few % of the light, so the bounce the VPLs stop short of — a glossy bounce does not
    use up a diffuse one in Cycles — is a fraction of a per cent here). Lightcuts with the line
    agrees with brute force with it (measured 0.13%)."""
    scene = gloss(40, 30)
    m = scene.materials
    m.metallic[0], m.roughness[0], m.specular[0] = 0.0, 0.6, 0.04  # Principled's default F0
    base = ml.Settings(method="brute", lights=2000, bounces=1, glossy_bounces=2, threads=2)
    line = ml.render(scene, base)
    paths = ml.render(scene, ml.Settings(**{**base.__dict__, "rough_alpha": 2.0}))
    assert line.stats["settings"]["rough_alpha"] == auto.ROUGH_ALPHA
    lights = line.stats["lights"]
    floor = paths.cut_size > lights + 0.5  # the floor's points: their paths add cuts
    assert floor.sum() > 200
    assert np.all(line.cut_size[floor] <= lights + 0.5)
    y_line, y_paths = line.rgb.mean(-1), paths.rgb.mean(-1)
    assert abs(y_line[floor].mean() / y_paths[floor].mean() - 1) < 0.02
    cuts = ml.render(scene, ml.Settings(**{**base.__dict__, "method": "lightcuts"}))
    assert np.all(np.isfinite(cuts.rgb))
    assert abs(cuts.rgb.mean(-1)[floor].mean() / y_line[floor].mean() - 1) < 0.02


def _floor_before_a_metal_wall():
    """`_floor_before_a_mirror` with the mirror roughened to a copper wall (roughness 0.3): the
    floor's eye paths meet the wall at depth 2, whose lobe sees the area light."""
    scene = _floor_before_a_mirror()
    scene.materials = ml.Materials.make([{"base_color": (0.1,) * 3, "specular": 0.5, "roughness": 0.3},
                                         {"base_color": (0.9, 0.6, 0.3), "metallic": 1.0, "roughness": 0.3}])
    return scene


def test_path_vertices_take_the_light_they_see_along_their_paths():
    """At a path's later vertices every lobe is sharp by default (auto.PATH_SHARP_ALPHA): the
    copper wall the floor's paths meet takes the area light from its sight rays and paths, not
    from the light's samples. The same light either way: the means over the image agree (measured
    0.1788 / 0.1780 over two seeds each, brute force over 256 lights, asserted 2%), and the noise
    between two seeds falls from 0.81 to 0.15 (a lobe of roughness 0.3 covers a few of the
    light's samples; asserted below 0.4×)."""
    scene = _floor_before_a_metal_wall()
    base = dict(method="brute", lights=256, glossy_bounces=2, threads=2)
    nee = [ml.render(scene, ml.Settings(path_sharp_alpha=auto.SHARP_ALPHA, seed=k, **base)).rgb.mean(-1)
           for k in (0, 1)]
    rays = [ml.render(scene, ml.Settings(seed=k, **base)) for k in (0, 1)]
    assert rays[0].stats["settings"]["path_sharp_alpha"] == auto.PATH_SHARP_ALPHA
    rays = [f.rgb.mean(-1) for f in rays]
    assert abs(np.mean(rays) / np.mean(nee) - 1) < 0.02
    noise = lambda a, b: np.sqrt(np.mean((a - b) ** 2)) / a.mean()  # noqa: E731
    assert noise(*rays) < 0.4 * noise(*nee)


def test_a_sharp_line_set_by_hand_holds_at_every_vertex():
    """Sharp Alpha set by hand is the line along the whole path, and more than UNSEEN_PATH_MAX
    lights that no ray can see (points of radius 0) keep the camera's line at path vertices too:
    each sharp vertex would sum them all by brute force."""
    scene = _floor_before_a_metal_wall()
    base = dict(method="brute", lights=64, glossy_bounces=2, glossy_samples=1, threads=1)
    f = ml.render(scene, ml.Settings(sharp_alpha=0.0, **base))
    assert f.stats["settings"]["path_sharp_alpha"] == 0.0
    scene.points = [ml.PointLight(np.array([x, -1.0, 3.0]), np.array([5.0] * 3))
                    for x in np.linspace(-2, 2, glossy.UNSEEN_PATH_MAX + 1)]
    f = ml.render(scene, ml.Settings(**base))
    assert f.stats["settings"]["path_sharp_alpha"] == auto.SHARP_ALPHA
    assert f.stats["automatic"]["path_sharp_alpha"] == auto.SHARP_ALPHA
    scene.points = scene.points[:glossy.UNSEEN_PATH_MAX]
    f = ml.render(scene, ml.Settings(**base))
    assert f.stats["settings"]["path_sharp_alpha"] == auto.PATH_SHARP_ALPHA
