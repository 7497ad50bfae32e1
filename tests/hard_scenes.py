"""Scenes where many-light methods are known to fail, built in the core's data model (no Blender):
the cases of tests/test_stability.py and bench/stability.py. Each builder returns a Scene;
`CASES` names the render settings each is meant for."""
import numpy as np

import manylights as ml

from scenes import quad


def _camera(eye, target, lens=30.0, scale=1.0):
    """A camera at `eye` looking at `target`, +Z up; its clipping range × `scale`."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross([0, 0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, back, eye
    return ml.Camera(matrix=m, lens=lens, clip_start=0.01 * scale, clip_end=100.0 * scale)


def box(lo, hi):
    """The six faces of an axis-aligned box, as triangles."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = []
    v += quad((x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0))
    v += quad((x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1))
    v += quad((x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1))
    v += quad((x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0))
    v += quad((x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0))
    v += quad((x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1))
    return v


def _scene(parts, mats, camera, width, height, **lights):
    """parts: [(triangles, material index)]."""
    V = [t for tris, _ in parts for t in tris]
    M = [m for tris, m in parts for _ in tris]
    return ml.Scene(np.array(V, float).reshape(-1, 3, 3), None, np.array(M, np.int32),
                    ml.Materials.make(mats),
                    camera, width, height, **lights)


GREY = {"base_color": (0.6, 0.6, 0.6)}


def room(width=64, height=48, cube=(0.0, 0.2), scale=1.0, light_at=(0.0, 0.0, 2.7), power=300.0):
    """A closed 4×4×3 room with a cube on the floor (contact and corners: VPL singularities),
    lit by one point light near the ceiling. `cube` = its centre (x, y) on the floor; `scale`
    multiplies every length, the light's power by scale² (the image stays the same)."""
    s = scale
    walls = box((-2 * s, -2 * s, 0), (2 * s, 2 * s, 3 * s))
    cx, cy = cube
    c = box(((cx - 0.4) * s, (cy - 0.4) * s, 0), ((cx + 0.4) * s, (cy + 0.4) * s, 0.8 * s))
    cam = _camera((1.6 * s, -1.9 * s, 1.8 * s), (-0.3 * s, 0.5 * s, 0.5 * s), lens=20, scale=s)
    light = ml.PointLight(np.array(light_at) * s, np.array([power] * 3) * s * s)
    return _scene([(walls, 0), (c, 1)], [GREY, {"base_color": (0.7, 0.3, 0.2)}], cam, width, height,
                  points=[light])


def window_room(width=48, height=36):
    """A closed 4×4×3 room lit only through a window in its +x wall (1.2 m × 1 m) by a low sun
    and a uniform sky: most light paths end outside and most sky directions are behind the walls,
    so lightcuts' cut runs to its maximum on light it cannot rule out but cannot see (auto.py's
    pilot sends such a scene to MRCS)."""
    walls = box((-2, -2, 0), (2, 2, 3))
    walls = [t for t in walls if not np.allclose([v[0] for v in t], 2)]  # the +x wall, rebuilt:
    wy, wz = (-0.6, 0.6), (1.0, 2.0)
    around = [((-2, 2), (0, wz[0])), ((-2, 2), (wz[1], 3)), ((-2, wy[0]), wz), ((wy[1], 2), wz)]
    for (y0, y1), (z0, z1) in around:
        walls += quad((2, y0, z0), (2, y1, z0), (2, y1, z1), (2, y0, z1))
    cam = _camera((-1.8, -1.8, 1.7), (1.0, 0.6, 0.8), lens=18)
    d = np.array([0.8, 0.2, 0.55])
    sun = ml.SunLight(d / np.linalg.norm(d), np.array([6.0, 5.6, 5.0]))
    return _scene([(walls, 0)], [GREY], cam, width, height, suns=[sun],
                  world=ml.World(color=np.array([0.3, 0.4, 0.6], np.float32)))


def slats(width=64, height=48):
    """An area light above a grating of thin slats: stripes of shadow and penumbra on the floor."""
    floor = quad((-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0))
    grate = []
    for x in np.linspace(-1.5, 1.5, 13):
        grate += box((x - 0.05, -1.5, 1.0), (x + 0.05, 1.5, 1.1))
    light = ml.AreaLight(np.array([0, 0, 2.5]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]),
                         np.array([0, 0, -1.0]),
                         np.array([200.0] * 3))
    cam = _camera((0, -4.0, 3.5), (0, 0, 0.3))
    return _scene([(floor, 0), (grate, 0)], [GREY], cam, width, height, areas=[light])


def gloss(width=64, height=48):
    """A near-mirror metal floor and a diffuse back wall under two area lights."""
    floor = quad((-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0))
    wall = quad((-3, 2, 0), (3, 2, 0), (3, 2, 3), (-3, 2, 3))
    cube = box((-0.4, -0.4, 0), (0.4, 0.4, 0.8))
    lights = [ml.AreaLight(np.array([x, 0.5, 2.2]), np.array([0.6, 0, 0]), np.array([0, 0.6, 0]),
                           np.array([0, 0, -1.0]), np.array([80.0] * 3)) for x in (-1.2, 1.2)]
    cam = _camera((0, -4.0, 1.6), (0, 0.5, 0.5))
    mats = [{"base_color": (0.9, 0.9, 0.9), "metallic": 1.0, "roughness": 0.05}, GREY,
            {"base_color": (0.2, 0.4, 0.7)}]
    return _scene([(floor, 0), (wall, 1), (cube, 2)], mats, cam, width, height, areas=lights)


def high_rank(width=64, height=48, n=400, seed=3):
    """Many small dim lights low over a floor of posts: each light casts its own shadow pattern,
    so the light-pixel matrix has high rank (MRCS needs many columns)."""
    rng = np.random.default_rng(seed)
    floor = quad((-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0))
    posts = []
    for x in np.linspace(-2.4, 2.4, 7):
        for y in np.linspace(-2.4, 2.4, 7):
            posts += box((x - 0.06, y - 0.06, 0), (x + 0.06, y + 0.06, 0.6))
    pos = np.column_stack([rng.uniform(-2.8, 2.8, n), rng.uniform(-2.8, 2.8, n), rng.uniform(0.15, 0.5, n)])
    lights = [ml.PointLight(p, rng.uniform(0.3, 1.0, 3) * 0.4) for p in pos]
    cam = _camera((0, -4.5, 4.5), (0, 0, 0))
    return _scene([(floor, 0), (posts, 0)], [GREY], cam, width, height, points=lights)


def pillars(width=64, height=48):
    """Thousands of small coloured point lights among pillars (tests/test_lightcuts.py)."""
    from test_lightcuts import many_points_scene
    return many_points_scene(width=width, height=height)


# Degenerate input: each must render (or refuse with a RenderError), never raise anything else.

def coincident_lights(width=48, height=36):
    s = room(width, height)
    s.points = [ml.PointLight(np.array([0.0, 0, 2.7]), np.array([100.0] * 3)) for _ in range(50)]
    return s


def zero_power_light(width=48, height=36):
    s = room(width, height)
    s.points = [ml.PointLight(np.array([0.0, 0, 2.7]), np.zeros(3)),
                ml.PointLight(np.array([1.0, 1, 2.0]), np.array([50.0] * 3))]
    return s


def light_inside_closed_mesh(width=48, height=36):
    """The only light is inside the cube: the room is black (brute force agrees)."""
    return room(width, height, light_at=(0.0, 0.2, 0.4))


def emitter_from_behind(width=48, height=36):
    """A one-sided area light facing away from everything the camera sees, and a second one seen
    from behind by the camera."""
    s = room(width, height)
    s.points = []
    s.areas = [ml.AreaLight(np.array([0, 0, 2.9]), np.array([0.8, 0, 0]), np.array([0, 0.8, 0]),
                            np.array([0, 0, 1.0]), np.array([100.0] * 3)),  # shines into the ceiling
               ml.AreaLight(np.array([0.5, -0.5, 1.2]), np.array([0.5, 0, 0]), np.array([0, 0, 0.5]),
                            np.array([0, 1.0, 0]), np.array([60.0] * 3))]
    return s


def light_at_camera(width=48, height=36):
    s = room(width, height)
    eye = np.asarray(s.camera.matrix)[:3, 3]
    s.points = [ml.PointLight(eye.copy(), np.array([100.0] * 3))]
    return s


def zero_area_faces(width=48, height=36):
    """The room plus degenerate triangles: collapsed to a point, to a line, and NaN-free slivers."""
    s = room(width, height)
    bad = np.array([[[0, 0, 1], [0, 0, 1], [0, 0, 1]], [[0, 0, 1], [1, 1, 2], [2, 2, 3]],
                    [[-1, 0, 1], [1, 0, 1], [0, 0, 1 + 1e-12]]], float)
    s.vertices = np.concatenate([s.vertices, bad.astype(np.float32)])
    s.material = np.concatenate([s.material, np.zeros(3, np.int32)])
    s.normals = None
    s.__post_init__()
    return s


def empty_scene(width=32, height=24):
    """No geometry, one light: camera rays all miss (black image, alpha 0 under a transparent world)."""
    cam = _camera((0, -4, 1), (0, 0, 1))
    return ml.Scene(np.zeros((0, 3, 3)), None, np.zeros(0, np.int32), ml.Materials.make([GREY]), cam,
                    width, height, points=[ml.PointLight(np.array([0.0, 0, 2]), np.array([100.0] * 3))])


def world_only(width=32, height=24):
    """No geometry, no lights, a uniform world: the image is the world's colour."""
    cam = _camera((0, -4, 1), (0, 0, 1))
    return ml.Scene(np.zeros((0, 3, 3)), None, np.zeros(0, np.int32), ml.Materials.make([GREY]), cam,
                    width, height, world=ml.World(color=np.array([0.3, 0.4, 0.5], np.float32)))


def many_triangles(width=32, height=24, n=2_000_000):
    """A floor of n tiny triangles under one light (memory and build time, not accuracy)."""
    k = int(np.ceil(np.sqrt(n / 2)))
    g = np.linspace(-3, 3, k + 1, dtype=np.float32)
    x0, y0 = np.meshgrid(g[:-1], g[:-1])
    x1, y1 = x0 + (g[1] - g[0]), y0 + (g[1] - g[0])
    z = np.zeros_like(x0)
    a, b = np.stack([x0, y0, z], -1), np.stack([x1, y0, z], -1)
    c, d = np.stack([x1, y1, z], -1), np.stack([x0, y1, z], -1)
    V = np.concatenate([np.stack([a, b, c], -2).reshape(-1, 3, 3),
                        np.stack([a, c, d], -2).reshape(-1, 3, 3)])[:n]
    cam = _camera((0, -4, 3), (0, 0, 0))
    return ml.Scene(V, None, np.zeros(len(V), np.int32), ml.Materials.make([GREY]), cam, width, height,
                    points=[ml.PointLight(np.array([0.0, 0, 2]), np.array([100.0] * 3))])


DEGENERATE = {"coincident lights": coincident_lights, "zero-power light": zero_power_light,
              "light inside a closed mesh": light_inside_closed_mesh,
              "emitter seen from behind": emitter_from_behind,
              "light at the camera": light_at_camera, "zero-area faces": zero_area_faces,
              "empty scene": empty_scene, "world only": world_only}


# Animation: frames t = 0 … n-1 of a still scene with one thing moving.

def moving_object(t, width=64, height=48):
    """The room with its cube sliding along the floor, camera and light still."""
    s = room(width, height, cube=(-1.2 + 0.1 * t, 0.9))
    s.frame = t + 1
    return s


def moving_camera(t, width=64, height=48):
    s = room(width, height)
    m = np.array(s.camera.matrix)
    m[0, 3] += 0.02 * t
    s.camera = ml.Camera(matrix=m, lens=s.camera.lens, clip_start=s.camera.clip_start,
                         clip_end=s.camera.clip_end)
    s.frame = t + 1
    return s


def moving_light(t, width=64, height=48):
    s = room(width, height, light_at=(-0.5 + 0.05 * t, 0.0, 2.7))
    s.frame = t + 1
    return s


def moving_light_boxed(t, width=64, height=48):
    """The room, still, with a second light moving inside the closed cube on the floor: no pixel's
    true value changes, so any change is the method's (the cube's VPLs are part of every cut)."""
    s = room(width, height)
    s.points.append(ml.PointLight(np.array([-0.3 + 0.025 * t, 0.2, 0.4]), np.array([300.0] * 3)))
    s.frame = t + 1
    return s


def still(t, width=64, height=48):
    s = room(width, height)
    s.frame = t + 1
    return s


def object_pixels(scene, first_material=1):
    """(H, W) bool: pixels whose camera ray hits a triangle of material ≥ first_material."""
    from manylights.camera import eye_rays
    from manylights.tracer import Tracer
    ys, xs = np.mgrid[0:scene.height, 0:scene.width]
    o, d, far = eye_rays(scene.camera, scene.width, scene.height, xs.ravel(), ys.ravel())
    tr = Tracer(scene.vertices, scene.size, 1)
    try:
        prim = tr.intersect(o.astype(np.float32), d.astype(np.float32), far)[0]
    finally:
        tr.close()
    hit = prim >= 0
    out = np.zeros(len(prim), bool)
    out[hit] = scene.material[prim[hit]] >= first_material
    return out.reshape(scene.height, scene.width)


def untouched_pixels(frames):
    """(H, W) bool: pixels that the moving cube of `moving_object` never covers and whose direct
    light never changes (its shadow: direct light of the one point light is exact at 1 light)."""
    from manylights.lighttree import LUMA
    direct = [ml.render(s, ml.Settings(method="brute", lights=1, bounces=0)).rgb.astype(np.float64) @ LUMA
              for s in frames]
    touched = np.zeros_like(direct[0], bool)
    for t, s in enumerate(frames):
        touched |= object_pixels(s)
        if t:
            touched |= np.abs(direct[t] - direct[t - 1]) > 1e-4 * np.maximum(direct[t], 1e-6)
    return ~touched


def flicker(images, still):
    """Per pair of consecutive frames (luminance images), the mean relative change over `still`."""
    return [float(np.mean(np.abs(b - a)[still] / np.maximum(a[still], 1e-9)))
            for a, b in zip(images, images[1:])]
