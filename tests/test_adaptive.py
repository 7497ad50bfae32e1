"""More glossy paths and sight rays where they are noisy (adaptive.py): the plan's arithmetic, and
a second round that lowers the noise, keeps the mean and depends on neither tiles nor border."""
import os
import sys

import numpy as np
import pytest

import manylights as ml
from manylights import adaptive, auto
from manylights.camera import eye_rays

sys.path.insert(0, os.path.dirname(__file__))
from test_glossy import _floor_before_a_mirror  # noqa: E402

OFF = np.inf  # a level noise that never asks for more: the relative criterion alone


def test_variance_of_the_mean_from_the_sums():
    rng = np.random.default_rng(1)
    x = rng.exponential(size=(50, 8))
    m = np.stack([x.sum(1), (x * x).sum(1)], axis=1)
    assert np.allclose(adaptive.variance_of_mean(m, 8), x.var(axis=1, ddof=1) / 8)
    assert np.all(adaptive.variance_of_mean(m, 1) == 0)  # one sample: no spread to see


@pytest.mark.parametrize("shape,r", [((7, 11), 3), ((1, 5), 1), ((20, 3), 0), ((9, 9), 12)])
def test_box_sums_match_the_sum_over_each_window(shape, r):
    a = np.random.default_rng(2).random(shape)
    H, W = shape
    want = np.array([[a[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1].sum() for x in range(W)]
                     for y in range(H)])
    assert np.allclose(adaptive.box_sum(a, r), want)


def test_the_plan_doubles_until_the_neighbourhood_is_quiet_enough():
    """Relative variance v/lum² = 0.009 (9.5% standard error) everywhere: to reach 5% the pixels
    take 3.6× → 4, to reach 2% 22.5× → 32, capped at `most`; quiet pixels keep 1×, and the factor
    is always a power of two."""
    lum = np.full((10, 10), 2.0)
    var = np.full((10, 10), 0.009 * 4.0)
    assert np.all(adaptive.plan(lum, var, 8, 0.05, OFF) == 4)
    assert np.all(adaptive.plan(lum, var, 64, 0.02, OFF) == 32)
    assert np.all(adaptive.plan(lum, var, 8, 0.02, OFF) == 8)
    assert np.all(adaptive.plan(lum, var * 0, 8, 0.02, 0.1) == 1)
    assert np.all(adaptive.plan(lum * 0, var, 8, 0.02, 0.1) == 1)  # a black neighbourhood: nothing to gain
    f = adaptive.plan(lum, np.random.default_rng(3).random((10, 10)), 64, 0.05, 0.1)
    assert np.all((f & (f - 1)) == 0) and f.min() >= 1 and f.max() <= 64


def test_a_pixel_is_judged_by_its_neighbours_noise_not_its_own():
    """A pixel whose own paths caught a rare bright one makes its neighbours take more, not
    itself: a decision from its own samples would dilute exactly the pixels that caught one and
    pull a highlight's mean down; from the others' it is independent of them (unbiased)."""
    lum = np.ones((15, 15))
    var = np.zeros((15, 15))
    var[7, 7] = 48 * 0.2 ** 2  # the others' mean relative variance: 0.2² (20%)
    f = adaptive.plan(lum, var, 64, 0.05, 0.1)
    box = np.zeros((15, 15), bool)
    box[4:11, 4:11] = True
    assert f[7, 7] == 1 and np.all(f[box & (f != 1)] == 16) and np.count_nonzero(f == 16) == 48
    assert np.all(f[~box] == 1)


BASE = dict(method="brute", lights=64, glossy_bounces=2, glossy_samples=2, glossy_max_samples=16,
            sight_samples=8,
            threads=2)


def _floor(f, floor):
    return f.rgb.mean(-1)[floor]


def _noise(a, b, px):
    """The relative RMS difference of two renders (two seeds) over the pixels px."""
    return np.sqrt(np.mean((_floor(a, px) - _floor(b, px)) ** 2)) / _floor(a, px).mean()


def _mean(renders, ref, px):
    """The renders' mean over the pixels px, over the reference's."""
    return np.mean([_floor(f, px).mean() for f in renders]) / _floor(ref, px).mean()


def test_a_small_highlight_is_judged_against_the_light_around_it_too():
    """A highlight a few pixels wide on a dim surface (an area light seen in the reflections
    scene's gold sphere: 5 pixels at luminance ~90 among pixels at ~1): its edge pixels' noise
    (standard error 1.4) is small beside the highlight's own luminance, so the relative criterion
    leaves them, but 80% of the light level around it (the mean over the wider box), which is what
    the image's error counts. The same noise on a surface as bright as its surroundings takes
    nothing more: it is the highlight's contrast that asks."""
    lum = np.ones((41, 41))
    lum[19:22, 19:22] = 90.0
    var = np.zeros((41, 41))
    var[18:23, 18:23] = 2.0
    var[19:22, 19:22] = 0.0  # the highlight's inside is quiet, its rim noisy
    rim = (slice(18, 23), slice(18, 23))
    assert np.all(adaptive.plan(lum, var, 8, 0.05, OFF)[rim] == 1)
    f = adaptive.plan(lum, var, 8, 0.05, 0.1)
    assert np.all(f[rim] == 8) and f[0, 0] == 1
    # what the level asks may go further than the relative test may (sight rays: cheap, few pixels)
    deep = adaptive.plan(lum, var, 8, 0.05, 0.1, level_most=32)
    assert deep[rim].min() >= 16 and deep[rim].max() == 32 and np.all(deep >= f) and deep.max() == 32
    assert np.array_equal(adaptive.plan(lum, var, 8, 0.05, OFF, level_most=32),
                          adaptive.plan(lum, var, 8, 0.05, OFF))
    bright = np.full((41, 41), 90.0)
    assert np.all(adaptive.plan(bright, np.full((41, 41), 2.0), 8, 0.05, 0.1) == 1)


def test_a_second_round_takes_the_noise_out_of_a_highlight_seen_in_a_mirror():
    """The polished floor's highlight is an area light seen in a mirror (floor → mirror → light,
    nine tenths of its light: test_glossy), found by sight rays along few directions (8 a point
    here). Noise between two seeds over the floor with the second round (up to 8× the samples)
    against without (glossy_max_samples = glossy_samples): measured 0.72 against 1.90 and 0.70
    against 1.93 at seeds 2, 3 (1/√8 would be 0.35×). The mean over 8 seeds against a render at
    1 024 sight rays: 0.994 (without the round 1.015; one seed's floor mean is ±2.3% noise, 8
    seeds' ±0.8%, the reference's ±0.6%), asserted within 2.5%: a decision biased by the pixel's
    own samples would pull it down."""
    scene = _floor_before_a_mirror(40, 30)
    off = [ml.render(scene, ml.Settings(**dict(BASE, glossy_max_samples=2, seed=k))) for k in (0, 1)]
    on = [ml.render(scene, ml.Settings(seed=k, **BASE)) for k in range(8)]
    floor = off[0].cut_size < 100
    assert floor.sum() > 400
    assert "glossy_more_sight_pixels" not in off[0].stats
    automatic = ml.render(scene, ml.Settings(**dict(BASE, glossy_samples=None, glossy_max_samples=None)))
    assert automatic.stats["automatic"]["glossy_max_samples"] == auto.GLOSSY_SAMPLES * adaptive.MAX_FACTOR
    explicit = ml.render(scene, ml.Settings(**dict(BASE, glossy_max_samples=None)))  # Glossy Samples set
    assert "glossy_more_sight_pixels" not in explicit.stats and explicit.stats["settings"]["glossy_max_samples"] == 2
    assert on[0].stats["glossy_more_sight_pixels"] > 400 and on[0].stats["glossy_more_seconds"] > 0
    assert _noise(*on[:2], floor) < 0.5 * _noise(*off, floor)
    ref = ml.render(scene, ml.Settings(**dict(BASE, sight_samples=1024, glossy_max_samples=2, seed=100)))
    assert abs(_mean(on, ref, floor) - 1) < 0.025
    assert all(np.all(np.isfinite(f.rgb)) for f in on)


def test_a_second_round_gives_noisy_eye_paths_more_paths(monkeypatch):
    """Without sight rays the floor's highlight is found by its eye paths alone (2 a point): the
    second round gives 402 of the 962 floor pixels up to 8× the paths. Noise between two seeds
    over the floor 1.54 and 1.59 (seeds 2, 3) against 3.97 without (0.39×); the mean over 8 seeds
    against 1 024 sight rays 1.013 (one seed ±3.2%, 8 seeds ±1.1%, the two estimators agree
    within 3%: test_glossy), asserted within 4%."""
    monkeypatch.setattr(adaptive, "PATH_NOISE", 0.2)  # the mechanism, at the threshold it was measured with
    base = dict(BASE, sight_samples=0)
    scene = _floor_before_a_mirror(40, 30)
    off = [ml.render(scene, ml.Settings(**dict(base, glossy_max_samples=2, seed=k))) for k in (0, 1)]
    on = [ml.render(scene, ml.Settings(seed=k, **base)) for k in range(8)]
    floor = off[0].cut_size < 100
    assert on[0].stats["glossy_more_paths_pixels"] > 200 and on[0].stats["glossy_more_sight_pixels"] == 0
    assert _noise(*on[:2], floor) < 0.55 * _noise(*off, floor)
    ref = ml.render(scene, ml.Settings(**dict(BASE, sight_samples=1024, glossy_max_samples=2, seed=100)))
    assert abs(_mean(on, ref, floor) - 1) < 0.04


def _mirror_over_a_floor():
    """The camera between a mirror wall (y = 2) and a lit diffuse wall (y = −5) behind it, over a
    polished floor (roughness 0.3) that the light (facing the back wall) does not reach: the
    floor's light is what its eye paths find on the back wall, and the mirror shows that floor.
    Returns the scene and the pixels that see the mirror."""
    v = np.array([[(-5, -5, 0), (5, -5, 0), (5, 5, 0)], [(-5, -5, 0), (5, 5, 0), (-5, 5, 0)],
                  [(-5, 2, 0), (5, 2, 0), (5, 2, 4)], [(-5, 2, 0), (5, 2, 4), (-5, 2, 4)],
                  [(-5, -5, 0), (5, -5, 4), (5, -5, 0)], [(-5, -5, 0), (-5, -5, 4), (5, -5, 4)]], float)
    mats = ml.Materials.make([{"base_color": (0.1,) * 3, "specular": 0.5, "roughness": 0.3},
                              {"base_color": (1.0,) * 3, "metallic": 1.0, "roughness": 0.0},
                              {"base_color": (0.8,) * 3}])
    light = ml.AreaLight(np.array([0, -1.0, 2.5]), np.array([2.0, 0, 0]), np.array([0, 0, 1.0]),
                         np.array([0, -1.0, 0]), np.array([300.0] * 3))
    cam = np.eye(4)
    cam[:3, :3] = [[1, 0, 0], [0, 0.5, -0.866], [0, 0.866, 0.5]]  # looking along +y, 30° down
    cam[:3, 3] = (0, -2.0, 1.8)
    scene = ml.Scene(v, None, np.array([0, 0, 1, 1, 2, 2]), mats,
                     ml.Camera(matrix=cam, lens=35, clip_start=0.01),
                     40, 30, areas=[light])
    yy, xx = np.mgrid[0:30, 0:40]
    o, d, _ = eye_rays(scene.camera, 40, 30, xx.ravel(), yy.ravel(), None, None)
    t_mirror = (2 - o[:, 1]) / d[:, 1]
    t_floor = np.where(d[:, 2] < 0, -o[:, 2] / np.minimum(d[:, 2], -1e-9), np.inf)
    return scene, ((t_mirror > 0) & (t_mirror < t_floor)).reshape(30, 40)


def test_what_a_mirror_shows_takes_a_second_round_too(monkeypatch):
    """A mirror's camera point has one path; the floor it shows takes Glossy Samples paths as the
    camera's own points do, so it is judged, and given more, as they are (its noise carried to
    the mirror's pixel by the mirror's throughput). Over the 440 mirror pixels, noise between two
    seeds 0.29 and 0.30 (seeds 2, 3) against 0.52 without the second round — and 0.52 with one
    that left mirrors out; the mean over 8 seeds against 64 paths a point 0.999 (one seed ±1.2%),
    asserted within 2%."""
    monkeypatch.setattr(adaptive, "PATH_NOISE", 0.2)  # the mechanism, at the threshold it was measured with
    scene, mirror = _mirror_over_a_floor()
    base = dict(BASE, glossy_bounces=3)
    assert mirror.sum() > 300
    off = [ml.render(scene, ml.Settings(**dict(base, glossy_max_samples=2, seed=k))) for k in (0, 1)]
    on = [ml.render(scene, ml.Settings(**dict(base, seed=k))) for k in range(8)]
    assert _noise(*on[:2], mirror) < 0.7 * _noise(*off, mirror)
    ref = ml.render(scene,
                    ml.Settings(**dict(base, glossy_samples=64, sight_samples=256, glossy_max_samples=64,
                                               seed=100)))
    assert abs(_mean(on, ref, mirror) - 1) < 0.02


def test_the_second_round_depends_on_neither_tiles_nor_border_nor_processes():
    """The plan is made on the whole frame after the first round, and a border's first round takes
    the neighbourhood around it: the image is the same whatever the tiles, a border gets the
    full frame's pixels, and worker processes render what threads do."""
    scene = _floor_before_a_mirror(40, 30)
    full = ml.render(scene, ml.Settings(tile_size=64, processes=False, **BASE))
    assert full.stats["glossy_more_sight_pixels"] > 0
    tiles = ml.render(scene, ml.Settings(tile_size=8, processes=False, **BASE))
    assert np.array_equal(full.rgb, tiles.rgb) and np.array_equal(full.cut_size, tiles.cut_size)
    procs = ml.render(scene, ml.Settings(tile_size=8, processes=True, **BASE))
    assert procs.stats["processes"] == 2 and np.array_equal(full.rgb, procs.rgb)
    scene.border = (9, 7, 27, 20)
    part = ml.render(scene, ml.Settings(tile_size=8, **BASE))
    assert part.rgb.shape == (13, 18, 3) and np.array_equal(part.rgb, full.rgb[7:20, 9:27])
