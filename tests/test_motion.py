"""Motion blur (core/motion.py): instants over the shutter, Cycles' transform interpolation,
the tracer at an instant, and renders of moving objects and a moving camera."""
import numpy as np
import pytest

import manylights as ml
from manylights.render import _eye_samples
from manylights import motion
from manylights.tracer import Tracer

from scenes import cornell_scene, quad


def _rot_z(deg):
    a = np.radians(deg)
    m = np.eye(4)
    m[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    return m


def _move(x, y=0.0, z=0.0):
    m = np.eye(4)
    m[:3, 3] = x, y, z
    return m


def test_instants_cover_the_shutter():
    """Centres of equal parts: mean at the shutter's centre, inside it, START/END shifted."""
    t = motion.instant_times(0.5, "CENTER", 16)
    assert len(t) == 16 and abs(t.mean()) < 1e-12 and t.min() > -0.25 and t.max() < 0.25
    assert np.allclose(np.diff(t), 0.5 / 16)
    assert np.allclose(motion.instant_times(0.5, "START", 4), [0.0625, 0.1875, 0.3125, 0.4375])
    assert np.allclose(motion.instant_times(0.5, "END", 4), -motion.instant_times(0.5, "START", 4)[::-1])
    assert np.allclose(motion.step_times(1.0, "CENTER", 1), [-0.5, 0, 0.5])
    assert len(motion.step_times(1.0, "START", 2)) == 5


def test_interpolation_as_cycles():
    """Exact at the steps; translation piecewise linear between them; rotation by slerp (half
    way between 0° and 90° is 45°, not the chord's shrunken matrix); held beyond the ends."""
    steps = [-0.5, 0.0, 0.5]
    mats = [_move(0), _move(0), _move(2)]
    out = motion.interpolate_transforms(steps, mats, [-0.5, -0.25, 0.0, 0.25, 0.5, 0.75])
    assert np.allclose(out[:, 0, 3], [0, 0, 0, 1, 2, 2])
    rot = motion.interpolate_transforms([0, 1], [_rot_z(0), _rot_z(90)], [0.5])[0]
    assert np.allclose(rot, _rot_z(45), atol=1e-12)
    scaled = [np.diag([1.0, 1, 1, 1]), np.diag([3.0, 1, 1, 1]) @ _rot_z(0)]
    half = motion.interpolate_transforms([0, 1], scaled, [0.5])[0]
    assert np.allclose(np.diag(half)[:3], [2, 1, 1])
    for m in (_move(1, 2, 3) @ _rot_z(30), _rot_z(-170) @ np.diag([2.0, 0.5, 1, 1])):
        assert np.allclose(motion.interpolate_transforms([0, 1], [m, m], [0.3])[0], m, atol=1e-12)
    assert motion.moves([_move(0), _move(1e-3)]) and not motion.moves([_move(1), _move(1)])


HALF = 0.245


def _occluder_scene(width=32, height=8):
    """An emitting floor z = 0 seen straight down (ortho, 2 m wide) and a black square of side
    2 HALF at z = 1 over the origin (its edges never on a pixel centre at an instant)."""
    v = quad((-5, -5, 0), (5, -5, 0), (5, 5, 0), (-5, 5, 0))
    h = HALF
    v += quad((-h, -0.3, 1), (h, -0.3, 1), (h, 0.3, 1), (-h, 0.3, 1))
    mats = ml.Materials.make([{"base_color": (0, 0, 0), "emission": (1, 1, 1)}, {"base_color": (0, 0, 0)}])
    cam = np.eye(4)
    cam[2, 3] = 3.0
    camera = ml.Camera(matrix=cam, type="ORTHO", ortho_scale=2.0, clip_start=0.01, clip_end=100,
                       pixel_filter="BOX", filter_width=1.0)
    return ml.Scene(np.array(v, float), None, np.array([0, 0, 1, 1]), mats, camera, width, height)


def _sweep(scene, count=16):
    """The square moving from x = −0.5 to 0.5 over the shutter, in `count` instants."""
    times = motion.instant_times(1.0, "CENTER", count)
    return motion.rigid(scene, [(np.array([2, 3]), [_move(t) for t in times])], times)


def _pixel_x(scene):
    return ((np.arange(scene.width) + 0.5) / scene.width * 2 - 1)


def _render(scene, **kw):
    settings = ml.Settings(method="brute", lights=1, threads=1, processes=False, **kw)
    return ml.render(scene, settings).rgb[..., 0]


def test_tracer_at_an_instant():
    """Rays hit a moving triangle where it is at the instant asked for (at None, where the scene
    has it) with its own triangle index; the static triangles answer as ever."""
    scene = _occluder_scene()
    scene.motion = _sweep(scene)
    tr = Tracer(scene.vertices, scene.size, 1, None, scene.motion)
    o = np.array([[x, 0, 3] for x in (-0.45, 0.0, 0.45)], np.float32)
    d = np.tile(np.array([[0, 0, -1]], np.float32), (3, 1))
    base = tr.intersect(o, d)[0]
    assert list(base[1:2] // 2) == [1] and list(base[[0, 2]] // 2) == [0, 0]
    first, last = tr.at(0).intersect(o, d)[0], tr.at(15).intersect(o, d)[0]
    assert first[0] // 2 == 1 and first[2] // 2 == 0 and last[2] // 2 == 1 and last[0] // 2 == 0
    occl = tr.at(15).occluded(o, d, np.full(3, 2.5, np.float32))
    assert list(occl) == [False, False, True]
    tr.close()


def test_occlusion_at_each_rays_own_instant():
    """`occluded_at` (the still triangles once, the moving ones per instant) answers as each
    ray's own instant's world does, for rays of every instant mixed, the square in their way at
    some instants and not at others."""
    scene = _occluder_scene()
    scene.motion = _sweep(scene)
    tr = Tracer(scene.vertices, scene.size, 1, None, scene.motion)
    rng = np.random.default_rng(3)
    n = 500
    o = np.column_stack([rng.uniform(-0.7, 0.7, n), rng.uniform(-0.3, 0.3, n), np.full(n, 3.0)]).astype(np.float32)
    d = np.tile(np.array([[0, 0, -1]], np.float32), (n, 1))
    t = rng.uniform(1.5, 2.5, n).astype(np.float32)  # some segments end above the square
    inst = rng.integers(0, 16, n)
    want = np.array([tr.at(int(j)).occluded(o[i:i + 1], d[i:i + 1], t[i:i + 1])[0] for i, j in enumerate(inst)])
    got = tr.occluded_at(inst, o, d, t)
    assert 0.1 < want.mean() < 0.9 and np.array_equal(got, want)
    tr.close()


def test_one_sample_sees_its_instant():
    """One eye sample per pixel: each pixel shows the world at the instant it drew, exactly: dark
    where the square covered the pixel's centre then, the floor's emission elsewhere."""
    scene = _occluder_scene()
    scene.motion = _sweep(scene)
    img = _render(scene)
    ids = np.arange(scene.width * scene.height)
    instant = next(_eye_samples(scene, ml.Settings(samples=1), ids))[2].reshape(scene.height, scene.width)
    x_c = -0.5 + (instant + 0.5) / 16
    covered = np.abs(_pixel_x(scene)[None, :] - x_c) < HALF
    assert np.array_equal(img < 0.5, covered)
    assert np.all((img < 1e-6) | (np.abs(img - 1) < 1e-6))


@pytest.mark.parametrize("moving", ["object", "camera"])
def test_blur_is_the_average_over_the_shutter(moving):
    """16 samples a pixel, one at each instant: every pixel is the share of the shutter in
    which its centre is uncovered, to within two instants (2/16: a sample's jitter across the
    pixel is at most half an instant's travel, one pixel here, so each of the square's two edges
    flips at most one instant). A camera
    moving the other way blurs the same; without motion the edge is sharp (0 or 1)."""
    scene = _occluder_scene()
    times = motion.instant_times(1.0, "CENTER", 16)
    if moving == "object":
        scene.motion = _sweep(scene)
    else:
        cams = np.array([_move(-t, 0, 3) for t in times])
        scene.motion = motion.rigid(scene, [], times, cameras=cams)
    img = _render(scene, samples=16)
    x_c = -0.5 + (np.arange(16) + 0.5) / 16
    uncovered = (np.abs(_pixel_x(scene)[:, None] - x_c[None, :]) >= HALF).mean(axis=1)
    assert np.all(np.abs(img[2:6] - uncovered[None, :]) <= 2 / 16 + 1e-6)
    assert np.sum((img > 0.05) & (img < 0.95)) > 20 * 4  # a blurred band, not an edge
    still = _render(_occluder_scene(), samples=16)
    assert np.sum((still[2:6] > 0.3) & (still[2:6] < 0.7)) <= 8  # only the edge pixels


@pytest.mark.parametrize("method,samples", [("brute", 1), ("lightcuts", 1), ("lightcuts", 4)])
def test_a_still_object_under_motion_blur(method, samples):
    """Motion that moves nothing (every instant where the frame has it) renders what no motion
    renders, to the bit: time draws from its own random stream and grouping pixels by instant
    changes no pixel's numbers."""
    scene = cornell_scene(24, 24)
    times = motion.instant_times(0.5, "CENTER", 16)
    still = ml.Settings(method=method, lights=300, bounces=1, samples=samples, threads=1, processes=False,
                        seed=3, clamp=0, compensation=0)
    ref = ml.render(scene, still)
    scene.motion = motion.rigid(scene, [(np.arange(10, 12), [np.eye(4)] * 16)], times)
    got = ml.render(scene, still)
    assert np.array_equal(ref.rgb, got.rgb) and np.array_equal(ref.cut_size, got.cut_size)


def test_instants_do_not_depend_on_tiles():
    """A pixel's instants come from (seed, pixel) only: the same pixel in another tile or
    another batch draws the same."""
    scene = _occluder_scene()
    scene.motion = _sweep(scene)
    s = ml.Settings(samples=8, seed=5)
    ids = np.arange(64)
    whole = [x[2] for x in _eye_samples(scene, s, ids)]
    part = [x[2] for x in _eye_samples(scene, s, ids[40:])]
    assert all(np.array_equal(a[40:], b) for a, b in zip(whole, part))
    per_pixel = np.stack(whole, 1)  # 8 samples: 8 different strata of 16 instants, 2 each
    assert np.all(np.sort(per_pixel // 2, axis=1) == np.arange(8))


def _ortho_down(width=32, size=2.0):
    """An orthographic camera looking straight down at z = 0, `size` metres over `width` pixels."""
    cam = np.eye(4)
    cam[2, 3] = 3.0
    return ml.Camera(matrix=cam, type="ORTHO", ortho_scale=size), width, width


def test_instants_follow_the_travel_on_the_frame():
    """A point sliding 1 m under a camera of 16 px a metre travels 16 px, along every step (a
    there-and-back path counts both ways): one instant per pixel of travel, within the least
    and most counts and the memory budget of moving triangles × instants. A camera moving over a
    still point is the same travel."""
    cam, w, h = _ortho_down()
    line = np.array([[[x, 0.0, 0.0]] for x in (-0.5, 0.0, 0.5)])  # (steps, points, 3)
    assert motion.travel(cam, w, h, line) == pytest.approx(16.0)
    back = np.array([[[x, 0.0, 0.0]] for x in (-0.5, 0.5, -0.5)])
    assert motion.travel(cam, w, h, back) == pytest.approx(32.0)
    still = np.zeros((3, 1, 3))
    assert motion.travel(cam, w, h, still) == 0.0
    cams = np.array([_move(x, 0, 3) for x in (0.5, 0.0, -0.5)])
    assert motion.travel(cam, w, h, still, cams) == pytest.approx(16.0)
    assert motion.instant_count(16.0, 100) == (16, 16)
    assert motion.instant_count(16.2, 100) == (17, 17)
    assert motion.instant_count(0.3, 100) == (motion.MIN_INSTANTS, motion.MIN_INSTANTS)
    assert motion.instant_count(1e6, 100) == (motion.MAX_INSTANTS, motion.MAX_INSTANTS)
    many = motion.TRIANGLE_INSTANTS // 8  # room for 8 instants only
    assert motion.instant_count(40.0, many) == (8, 40)
    assert motion.instant_count(40.0, 10 ** 12)[0] == motion.MIN_INSTANTS
