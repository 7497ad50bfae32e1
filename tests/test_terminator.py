"""Shadow-ray origins off smooth-shaded triangles (manylights.terminator) and the shading normal's
side of the face (camera.shade_hits), without Blender."""
import numpy as np

import manylights as ml
from manylights import brute, terminator
from manylights.camera import eye_rays, shade_hits
from manylights.tracer import Tracer


def uv_sphere(segments=12, rings=6, radius=1.0):
    """Triangles (T, 3, 3) of a UV sphere and their smooth corner normals (T, 3, 3)."""
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segments + 1)
    P = np.stack([np.sin(th)[:, None] * np.cos(ph), np.sin(th)[:, None] * np.sin(ph),
                  np.cos(th)[:, None] * np.ones_like(ph)], -1)
    tris = []
    for i in range(rings):  # a few dozen quads, once per test
        for j in range(segments):
            a, b, c, d = P[i, j], P[i + 1, j], P[i + 1, j + 1], P[i, j + 1]
            if i > 0:
                tris.append([a, b, d])
            if i < rings - 1:
                tris.append([b, c, d])
    V = np.array(tris) * radius
    return V, V / np.linalg.norm(V, axis=2, keepdims=True)


def test_flat_triangles_are_never_lifted():
    V = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], float)
    n = np.tile([0, 0, 1.0], (1, 3, 1))
    assert np.allclose(terminator.lift(V, n, np.array([0.3]), np.array([0.3]), np.array([[0, 0, 1.0]])), 0)


def test_convex_smooth_triangles_lift_outwards_and_not_at_their_corners():
    V, N = uv_sphere()
    k = len(V)
    rng = np.random.default_rng(1)
    bu, bv = rng.random(k) * 0.5, rng.random(k) * 0.5
    Ng = np.cross(V[:, 1] - V[:, 0], V[:, 2] - V[:, 0])
    Ng /= np.linalg.norm(Ng, axis=1, keepdims=True)
    Ng *= np.sign(np.sum(Ng * V.mean(1), 1))[:, None]  # outwards
    h = np.sum(terminator.lift(V, N, bu, bv, Ng) * Ng, 1)
    assert np.all(h >= 0) and np.mean(h > 1e-4) > 0.9
    # the lifted point lands near the sphere the corner normals describe: off the flat facet,
    # within the parabola's overshoot (at most 4.0% of the radius at 12 × 6, measured)
    P = V[:, 0] * (1 - bu - bv)[:, None] + V[:, 1] * bu[:, None] + V[:, 2] * bv[:, None]
    lifted = np.linalg.norm(P + terminator.lift(V, N, bu, bv, Ng), axis=1)
    assert np.all(lifted >= np.linalg.norm(P, axis=1) - 1e-9) and np.all(lifted <= 1.05)
    assert np.allclose(terminator.lift(V, N, np.zeros(k), np.zeros(k), Ng), 0, atol=1e-7)


def test_lift_fades_out_above_the_cutoff():
    cut = np.full(4, 0.1, np.float32)
    a = terminator.amount(np.array([0.5, 0.5, 0.05, 0.5]), np.array([0.5, 0.05, 0.05, -0.2]), cut)
    assert np.allclose(a, [0, 0.5, 1, 1])
    assert np.all(terminator.amount(np.array([0.01]), np.array([0.01]), np.zeros(1)) == 0)


def sphere_scene(terminator_offset):
    V, N = uv_sphere()
    cam = np.eye(4)
    cam[:3, 3] = [0, 0, 4.0]
    s = ml.Scene(V, N, np.zeros(len(V)), ml.Materials.make([{"base_color": (0.8, 0.8, 0.8)}]),
                 ml.Camera(matrix=cam, type="ORTHO", ortho_scale=2.4), 96, 96,
                 terminator=np.full(len(V), terminator_offset))
    return s


def test_lifted_shadow_rays_remove_the_terminator_staircase():
    """A 12 × 6 smooth sphere lit from the side: where the shading normal faces the light well
    (N·L > 0.2) but its flat facet faces away (Ng·L < 0), the sphere the normals describe is lit,
    yet a ray leaving the facet enters the mesh: without the lift (offset 0) all of them are
    shadowed (the faceted terminator); lifted as Cycles lifts them (offset 0.1), none."""
    L = np.array([1.0, 0, 0.25])
    L /= np.linalg.norm(L)
    shadowed = {}
    for off in (0.0, 0.1):
        s = sphere_scene(off)
        tr = Tracer(s.vertices, s.size, 1)
        ys, xs = np.mgrid[0:96, 0:96]
        o, d, far = eye_rays(s.camera, 96, 96, xs.ravel(), ys.ravel())
        prim, dist, u, v = tr.intersect(o, d, far)
        _, pts = shade_hits(s, prim, u, v, o, d, dist)
        nl, ngl = pts.N @ L, pts.Ng @ L
        sel = np.nonzero((nl > 0.2) & (ngl < 0))[0]

        class Ctx:
            tracer = tr
        w = np.tile(L.astype(np.float32), (len(sel), 1))
        vis = brute.visible_pairs(Ctx, pts, sel, w, np.full(len(sel), 100.0, np.float32))
        shadowed[off] = np.count_nonzero(~vis) / len(sel)
        tr.close()
    assert shadowed[0.1] == 0 and shadowed[0.0] > 0, shadowed


def test_back_faces_flip_both_normals_and_keep_a_custom_normal_on_its_side():
    """A face seen from behind flips Ng and N together (Cycles): a shading normal pointing into
    its face keeps pointing into it."""
    V = np.array([[[-1, -1, 0], [1, -1, 0], [0, 1, 0]]], float)  # Ng = +z
    into = np.tile([0.2, 0, -1.0], (1, 3, 1))  # pointing against the face
    cam = np.eye(4)
    cam[:3, 3] = [0, 0, 3.0]  # above: sees the front
    for z, n_z in ((3.0, -1), (-3.0, 1)):
        m = np.eye(4)
        m[:3, 3] = [0, 0, z]
        if z < 0:
            m[:3, :3] = np.diag([1, -1, -1])  # looking up at the back
        s = ml.Scene(V, into, np.zeros(1), ml.Materials.make([{}]), ml.Camera(matrix=m), 4, 4)
        tr = Tracer(s.vertices, s.size, 1)
        o, d, far = eye_rays(s.camera, 4, 4, np.array([2]), np.array([2]))
        prim, dist, u, v = tr.intersect(o, d, far)
        _, pts = shade_hits(s, prim, u, v, o, d, dist)
        tr.close()
        assert np.sum(pts.Ng[0] * pts.wo[0]) > 0  # Ng faces the viewer
        assert np.sign(pts.N[0, 2]) == n_z and np.sum(pts.N[0] * pts.Ng[0]) < 0
