"""Image textures: Cycles' lookup (interpolation, extension, sRGB after interpolation), their
bounds, and textured materials at camera points and at VPL bounces."""
import numpy as np
import pytest

import manylights as ml
from manylights.materials import MaterialTable
from manylights.render import Settings, render
from manylights.textures import Texture, TextureInput, srgb_to_linear

from scenes import pixel_positions, plane_scene


def ramp(w=4, h=2, dtype=np.float32):
    """(h, w, 1): value x + 10 y at texel (x, y), row 0 at v = 0."""
    y, x = np.mgrid[0:h, 0:w]
    return (x + 10 * y).astype(dtype)[..., None]


def test_linear_is_bilinear_between_texel_centres():
    t = Texture(ramp())
    # texel centres at ((i + ½)/W, (j + ½)/H); halfway between (0,0) and (1,1) is (1/4, 2/4)
    xy = np.array([[0.125, 0.25], [0.25, 0.5], [0.375, 0.75]])
    assert np.allclose(t.raw(xy)[:, 0], [0, 5.5, 11])


def test_closest_takes_the_texel_it_falls_in():
    t = Texture(ramp(), interpolation="Closest")
    assert np.allclose(t.raw(np.array([[0.26, 0.1], [0.99, 0.51]]))[:, 0], [1, 13])


@pytest.mark.parametrize("ext, expect", [("REPEAT", 3 * 0.5 + 0 * 0.5), ("EXTEND", 0.0), ("CLIP", 0.0),
                                         ("MIRROR", 0.0)])
def test_extension_at_the_left_edge(ext, expect):
    """Halfway between texel 0 and the one left of it (x = 0, y at row 0's centre): Repeat
    blends with texel 3, Extend and Mirror with texel 0 again, Clip with transparent black."""
    t = Texture(ramp(), extension=ext)
    v = t.raw(np.array([[0.0, 0.25]]))[0, 0]
    assert v == pytest.approx(expect)
    inside = t.raw(np.array([[0.125, 0.25]]))[0, 0]
    assert inside == 0.0


def test_clip_fades_to_black_outside_and_repeat_wraps():
    px = np.full((2, 2, 3), 200, np.uint8)
    clip = Texture(px, extension="CLIP")
    assert np.allclose(clip.sample(np.array([[1.5, 0.5]]))[0], 0)
    rep = Texture(px, extension="REPEAT")
    assert np.allclose(rep.sample(np.array([[7.3, -2.2]]))[0, :3], 200 / 255)


def test_srgb_bytes_are_linearised_after_interpolation():
    px = np.array([[[0], [255]]], np.uint8)  # one row: black, white
    t = Texture(px, srgb=True)
    v = t.sample(np.array([[0.5, 0.5]]))[0]
    assert v[0] == pytest.approx(float(srgb_to_linear(0.5)), rel=1e-5)  # not 0.5 (linear first)
    assert v[3] == 1.0  # a grey image is opaque


def test_value_range_bounds_every_lookup():
    rng = np.random.default_rng(3)
    for ext in ("REPEAT", "CLIP", "EXTEND"):
        px = rng.integers(20, 230, (5, 7, 4), dtype=np.uint8)
        t = Texture(px, srgb=True, extension=ext)
        xy = rng.uniform(-2, 3, (4000, 2))
        for output, channel in (("color", -1), ("color", 1), ("alpha", -1)):
            lo, hi = t.value_range(output, channel)
            from manylights.textures import scalar
            v = scalar(t.sample(xy), output, channel)
            assert lo - 1e-6 <= v.min() and v.max() <= hi + 1e-6


def checker_scene(mapping=None, srgb=False, closest=True):
    """The diffuse plane (10 m, UV 0–1 across it) under a sun straight above, base colour from
    a 2×2 texture: red, green / blue, white."""
    sc = plane_scene(size=10.0, width=32, height=32, ortho_scale=10.0,
                     suns=[ml.SunLight(direction=np.array([0, 0, 1.0]), strength=np.full(3, np.pi))])
    uv = (sc.vertices[..., :2] + 5) / 10  # (T, 3, 2)
    sc.tex_coords = [np.concatenate([uv, np.zeros(uv.shape[:2] + (1,))], axis=2)]
    px = np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]], np.uint8)
    tex = Texture(px, srgb=srgb, interpolation="Closest" if closest else "Linear")
    b = {"target": "base_color", "texture": 0, "coords": 0}
    if mapping is not None:
        b["affine"] = mapping
    sc.materials = ml.Materials.make([{"base_color": (0.5, 0.5, 0.5), "textures": [b]}], textures=[tex])
    sc.__post_init__()
    return sc


def test_checker_plane_under_a_sun_shows_each_texel_where_it_lies():
    """Irradiance π under a sun straight above: each pixel is its texel's colour exactly (brute
    force, direct light only); v = 0 is the bottom of the image (−y), as in Blender."""
    sc = checker_scene()
    f = render(sc, Settings(method="brute", threads=1, processes=False))
    X, Y = pixel_positions(sc)
    want = np.where((X < 0)[..., None], np.where((Y < 0)[..., None], [1, 0, 0], [0, 0, 1]),
                    np.where((Y < 0)[..., None], [0, 1, 0], [1, 1, 1]))
    assert np.allclose(f.rgb, want, atol=1e-5)


def test_mapping_scales_the_coordinates():
    """A Mapping that scales UV by 2 repeats the checker twice across the plane."""
    sc = checker_scene(mapping=np.diag([2.0, 2.0, 1.0, 0.0])[:3])
    f = render(sc, Settings(method="brute", threads=1, processes=False))
    X, Y = pixel_positions(sc)
    red = ((np.mod(X + 5, 5) < 2.5) & (np.mod(Y + 5, 5) < 2.5))
    assert np.allclose(f.rgb[red], [1, 0, 0], atol=1e-5) and red.sum() == 4 * 8 * 8


def test_constant_textures_match_constant_inputs():
    """A metal whose roughness, metallic and base colour come from one-texel textures renders as
    the same metal with those values typed in (to float32 round-off)."""
    from scenes import cornell_scene
    sc = cornell_scene(40, 40)
    sc.materials.metallic[0] = 0.8
    sc.materials.roughness[0] = 0.3
    sc.materials.base_color[0] = (0.6, 0.5, 0.4)
    plain = render(sc, Settings(method="brute", lights=2000, bounces=1, threads=1, processes=False)).rgb
    rows = [dict(base_color=tuple(sc.materials.base_color[i]), metallic=float(sc.materials.metallic[i]),
                 roughness=float(sc.materials.roughness[i]), specular=float(sc.materials.specular[i]),
                 emission=tuple(sc.materials.emission[i])) for i in range(len(sc.materials))]
    rows[0] = dict(rows[0], base_color=(0.1, 0.1, 0.1), metallic=0.0, roughness=0.9, textures=[
        {"target": "base_color", "texture": 0}, {"target": "metallic", "texture": 1},
        {"target": "roughness", "texture": 1, "output": "alpha"}])
    tex = [Texture(np.array([[[0.6, 0.5, 0.4]]], np.float32)),
           Texture(np.array([[[0.8, 0.8, 0.8, 0.3]]], np.float32))]
    sc.materials = ml.Materials.make(rows, textures=tex)
    sc.tex_coords = [np.zeros((len(sc.vertices), 3, 3), np.float32)]
    got = render(sc, Settings(method="brute", lights=2000, bounces=1, threads=1, processes=False)).rgb
    assert np.abs(got - plain).max() < 1e-4 * max(plain.max(), 1)


def test_vpl_bounce_takes_the_texture_colour():
    """A VPL's colour is the texture's where its path bounced: a textured red floor under a
    white one's albedo gives red VPLs."""
    sc = checker_scene()
    sc.tex_coords = [np.zeros((len(sc.vertices), 3, 3), np.float32)]  # every point reads texel (0, 0)
    t = MaterialTable(sc.materials, sc.tex_coords)
    kd = t.diffuse_albedo(np.zeros(3, np.int32), np.zeros(3, np.int32), np.full((3, 2), 0.2, np.float32))
    assert np.allclose(kd, [1, 0, 0])
    assert np.allclose(t.diffuse_albedo(np.zeros(1, np.int32)), 0.5)  # no points given: its own value


def test_texture_input_checks_its_target():
    with pytest.raises(ValueError):
        TextureInput(material=0, target="bump", texture=0)
    with pytest.raises(ValueError):
        Texture(np.zeros((2, 2, 5)))


@pytest.mark.parametrize("space, strength", [("TANGENT", 1.0), ("WORLD", 1.0), ("TANGENT", 0.0)])
def test_normal_map_tilts_the_shading_normal(space, strength):
    """A one-texel normal map tilting the normal 40° towards the tangent (+y here: the UVs are
    turned) on a plane under a sun straight above: irradiance π cos 40°, so each pixel is
    albedo · cos 40° in tangent space; in world space the same colour is the world direction
    (40° towards +x: the same cosine); strength 0 leaves the plane flat."""
    sc = checker_scene()
    t = np.radians(40)
    n = np.array([np.sin(t), 0, np.cos(t)])
    tex = Texture(((n + 1) / 2).reshape(1, 1, 3).astype(np.float32))
    sc.materials = ml.Materials.make([{"base_color": (0.5, 0.5, 0.5), "textures": [
        {"target": "normal", "texture": 0, "space": space, "strength": strength}]}], textures=[tex])
    tan = np.zeros((len(sc.vertices), 3, 4), np.float32)
    tan[..., 1], tan[..., 3] = 1.0, 1.0  # T = +y, sign +1: B = N × T = −x
    sc.tangents = [tan]
    sc.__post_init__()
    f = render(sc, Settings(method="brute", threads=1, processes=False))
    want = 0.5 * (np.cos(t) if strength else 1.0)
    assert np.allclose(f.rgb, want, rtol=1e-4)


def test_alpha_cutout_lets_camera_and_shadow_rays_through():
    """A floor under a sun 45° towards +x, and 1 m above it a 4 m screen whose alpha texture is 0
    on its left half: the camera sees the floor through the left half and the screen on the
    right; the right half's shadow falls 1 m towards −x, so through the hole the floor is dark
    for x in (−1, 0) and lit for x in (−2, −1), and the left half casts no shadow."""
    from scenes import quad
    sun = ml.SunLight(direction=np.array([1.0, 0, 1.0]) / np.sqrt(2), strength=np.full(3, np.pi))
    base = plane_scene(size=10.0, width=40, height=40, ortho_scale=10.0)
    screen = np.array(quad((-2, -2, 1), (2, -2, 1), (2, 2, 1), (-2, 2, 1)), np.float32)
    v = np.concatenate([base.vertices, screen])
    uv = np.zeros((4, 3, 3), np.float32)
    uv[2:, :, :2] = (screen[..., :2] + 2) / 4
    alpha = Texture(np.array([[[0.0], [1.0]]], np.float32), interpolation="Closest")  # left 0, right 1
    mats = ml.Materials.make([{"base_color": (0.5,) * 3},
                              {"base_color": (0.2,) * 3, "textures": [{"target": "alpha", "texture": 0}]}],
                             textures=[alpha])
    sc = ml.Scene(v, None, np.array([0, 0, 1, 1]), mats, base.camera, 40, 40, suns=[sun], tex_coords=[uv])
    X, Y = pixel_positions(sc)
    f = render(sc, Settings(method="brute", threads=1, processes=False)).rgb[..., 0]
    lit, c = 0.5 * np.cos(np.pi / 4), 0.2 * np.cos(np.pi / 4)
    band = np.abs(Y) < 1.9
    assert np.allclose(f[band & (X > 0.1) & (X < 1.9)], c, atol=1e-5)  # the screen
    assert np.allclose(f[band & (X > -0.9) & (X < -0.1)], 0, atol=1e-5)  # its shadow, through the hole
    assert np.allclose(f[band & (X > -1.9) & (X < -1.1)], lit, atol=1e-5)  # lit, through the hole
    assert np.allclose(f[band & (X > -3.9) & (X < -2.1)], lit, atol=1e-5)  # no shadow of the hole


def test_shader_nodes_identities():
    """Each blend at factor 0 is its first input; HSV there and back is the colour; a table
    reads its entries at i/(N − 1); Math's safe operations never give NaN."""
    from manylights import shader_nodes as sn
    rng = np.random.default_rng(2)
    at = sn.At(np.zeros(500, np.int64), np.zeros((500, 2)), [], [], [])
    a, b = rng.uniform(0, 1, (500, 3)), rng.uniform(0, 1, (500, 3))

    class Arr(sn.Node):
        def __init__(self, v):
            self.v = v

        def eval(self, at):
            return self.v
    for blend in sn.BLENDS:
        out = sn.Mix(blend, sn.Const(0.0), Arr(a), Arr(b)).eval(at)
        assert np.allclose(out, a), blend
    assert np.allclose(sn.hsv_to_rgb(sn.rgb_to_hsv(a)), a)
    table = np.c_[np.linspace(0, 2, 5), np.zeros((5, 2)), np.ones(5)]
    x = np.array([0, 0.25, 0.375, 1.0])
    got = sn.Table(table, Arr(x)).eval(sn.At(np.zeros(4, np.int64), np.zeros((4, 2)), [], [], []))
    assert np.allclose(got[:, 0], [0, 0.5, 0.75, 2])
    for op in sn.MATH:
        v = sn.Math(op, Arr(a[:, 0] - 0.5), Arr(b[:, 0] - 0.5), Arr(b[:, 1])).eval(at)
        assert np.all(np.isfinite(v)), op


def test_textured_emission_is_seen_and_sampled_where_it_lies():
    """The checker as an emitter (colour × strength 2, no other light): the camera sees each
    texel's radiance, and the point lights made from it carry the texel's colour they lie on."""
    from manylights import shader_nodes as sn
    from manylights.lights import build_light_set
    sc = checker_scene()
    sc.suns = []
    img = sn.Image(0, 0, output="color")
    sc.materials = ml.Materials.make([{"base_color": (0.0,) * 3, "emission": (0.0,) * 3, "textures": [
        {"target": "emission", "expr": sn.Scale(img, sn.Const(2.0))}]}], textures=sc.materials.textures)
    assert list(sc.emissive_triangles()) == [0, 1]
    f = render(sc, Settings(method="brute", threads=1, processes=False))
    X, Y = pixel_positions(sc)
    want = 2 * np.where((X < 0)[..., None], np.where((Y < 0)[..., None], [1, 0, 0], [0, 0, 1]),
                        np.where((Y < 0)[..., None], [0, 1, 0], [1, 1, 1]))
    assert np.allclose(f.rgb, want, atol=1e-5)
    ls = build_light_set(sc, 400)
    p, I = ls.ori_pos, ls.ori_I
    red = (p[:, 0] < 0) & (p[:, 1] < 0)
    assert red.sum() > 50 and np.all(I[red][:, 1:] == 0) and np.all(I[red][:, 0] > 0)


def test_bump_shadowing_term_bounds():
    """For any bent normal and light: the diffuse factor is in [0, 1], exactly 1 where the
    normal is not bent or the correction is off (and the light on the valid side), and 0 where
    the light is on the other side of the smooth normal than the bent one says."""
    from manylights.normal_map import shadowing
    rng = np.random.default_rng(4)
    def unit(n):
        v = rng.normal(size=(n, 3))
        return v / np.linalg.norm(v, axis=1, keepdims=True)
    Ns, N, wi = unit(3000), unit(3000), unit(3000)[:, None, :].repeat(2, 1)
    f, valid = shadowing(Ns, N, wi, np.ones(3000, np.int8))
    assert np.all((f >= 0) & (f <= 1)) and f.shape == (3000, 2)
    s = np.einsum("kd,kld->kl", Ns, wi) * np.sum(Ns * N, 1)[:, None] * np.einsum("kd,kld->kl", N, wi)
    assert np.array_equal(valid, s >= 0) and np.all(f[~valid] == 0)
    f1, v1 = shadowing(N, N, wi, np.ones(3000, np.int8))
    assert np.all(v1) and np.all(f1 == 1)
    f0, _ = shadowing(Ns, N, wi, np.zeros(3000, np.int8))
    assert np.all(f0[valid] == 1)
    f2, v2 = shadowing(Ns, N, wi, np.full(3000, 2, np.int8), Ng=Ns)  # Blender 4's term
    assert np.all((f2 >= 0) & (f2 <= 1)) and np.all(v2)
    assert np.all(shadowing(N, N, wi, np.full(3000, 2, np.int8), Ng=N)[0] == 1)
