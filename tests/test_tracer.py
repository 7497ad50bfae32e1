"""Embree queries: hits, distances, barycentrics, occlusion segments, thread independence."""
import numpy as np

from manylights.tracer import Tracer

TRI = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], np.float32)


def test_intersect_distance_and_barycentrics():
    t = Tracer(TRI, 1.0, threads=1)
    o = np.array([[0.25, 0.5, 2.0], [2, 2, 2]], np.float32)
    d = np.array([[0, 0, -1], [0, 0, -1]], np.float32)
    prim, dist, u, v = t.intersect(o, d)
    assert prim.tolist() == [0, -1]
    assert np.isclose(dist[0], 2.0) and np.isinf(dist[1])
    assert np.isclose(u[0], 0.25) and np.isclose(v[0], 0.5)


def test_occlusion_respects_segment_length():
    t = Tracer(TRI, 1.0, threads=1)
    o = np.array([[0.2, 0.2, 1.0]] * 2, np.float32)
    d = np.array([[0, 0, -1]] * 2, np.float32)
    assert t.occluded(o, d, np.array([0.5, 1.5], np.float32)).tolist() == [False, True]


def test_empty_scene_occludes_nothing():
    t = Tracer(np.zeros((0, 3, 3), np.float32), 1.0)
    assert not t.occluded(np.zeros((3, 3), np.float32), np.ones((3, 3), np.float32),
                          np.ones(3, np.float32)).any()


def test_epsilon_scales_with_scene_size():
    assert Tracer(TRI, 1000.0).epsilon == 1000 * Tracer(TRI, 1.0).epsilon


def test_thread_count_does_not_change_answers():
    rng = np.random.default_rng(1)
    tris = rng.random((500, 3, 3)).astype(np.float32)
    o = rng.random((300_000, 3)).astype(np.float32)
    d = rng.normal(size=(300_000, 3)).astype(np.float32)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tmax = np.full(len(o), 0.3, np.float32)
    a = Tracer(tris, 2.0, threads=1)
    b = Tracer(tris, 2.0, threads=2)
    assert np.array_equal(a.occluded(o, d, tmax), b.occluded(o, d, tmax))
    pa, da, _, _ = a.intersect(o, d)
    pb, db, _, _ = b.intersect(o, d)
    assert np.array_equal(pa, pb) and np.array_equal(da, db)
