"""Small scenes built directly in the core's data model, for tests that need no Blender."""
import numpy as np

import manylights as ml


def quad(a, b, c, d):
    return [[a, b, c], [a, c, d]]


def plane_scene(size=10.0, albedo=0.5, width=32, height=32, ortho_scale=2.0, cam_height=3.0, **lights):
    """A square diffuse plane z = 0 of side `size`, seen straight down by an orthographic camera
    covering [-ortho_scale/2, ortho_scale/2]² around the origin."""
    h = size / 2
    v = np.array(quad((-h, -h, 0), (h, -h, 0), (h, h, 0), (-h, h, 0)), float)
    mats = ml.Materials.make([{"base_color": (albedo,) * 3}])
    cam = np.eye(4)
    cam[2, 3] = cam_height  # looks down -Z by default: straight at the plane
    camera = ml.Camera(matrix=cam, type="ORTHO", ortho_scale=ortho_scale, clip_start=0.01, clip_end=100)
    return ml.Scene(v, None, np.zeros(2), mats, camera, width, height, **lights)


def pixel_positions(scene):
    """World (x, y) at the centre of each pixel of an ortho plane_scene, rows top to bottom."""
    w, h = scene.width, scene.height
    s = scene.camera.ortho_scale
    xs = ((np.arange(w) + 0.5) / w * 2 - 1) * s / 2
    ys = (1 - (np.arange(h) + 0.5) / h * 2) * s / 2 * (h / w)
    return np.meshgrid(xs, ys)


def cornell_scene(width=48, height=48, lights_power=40.0):
    """The Cornell box of blend_scenes/make_cornell_box.py without the blocks."""
    V, M = [], []
    V += quad((-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)); M += [0, 0]
    V += quad((-1, -1, 2), (-1, 1, 2), (1, 1, 2), (1, -1, 2)); M += [0, 0]
    V += quad((-1, 1, 0), (1, 1, 0), (1, 1, 2), (-1, 1, 2)); M += [0, 0]
    V += quad((-1, -1, 0), (-1, 1, 0), (-1, 1, 2), (-1, -1, 2)); M += [1, 1]
    V += quad((1, -1, 0), (1, -1, 2), (1, 1, 2), (1, 1, 0)); M += [2, 2]
    V += quad((-0.3, -0.3, 0.5), (0.3, -0.3, 0.5), (0.3, 0.3, 0.5), (-0.3, 0.3, 0.5)); M += [3, 3]
    mats = ml.Materials.make([{"base_color": (0.73,) * 3}, {"base_color": (0.63, 0.065, 0.05)},
                              {"base_color": (0.14, 0.45, 0.091)},
                              {"base_color": (0.5, 0.5, 0.5), "specular": 0.04, "roughness": 0.3}])
    cam = np.eye(4)
    cam[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    cam[:3, 3] = [0, -3.9, 1.03]
    area = ml.AreaLight(np.array([0, 0, 1.98]), np.array([0.5, 0, 0]), np.array([0, 0.5, 0]),
                        np.array([0, 0, -1.0]), np.array([lights_power] * 3))
    return ml.Scene(np.array(V, float), None, np.array(M), mats, ml.Camera(matrix=cam, lens=35), width,
                    height,
                    areas=[area])
