"""Multidimensional lightcuts (core/mdlc.py): the gather trees, the pair bound, and the product
cut against brute force over the same gather points and lights."""
import numpy as np
import pytest

import manylights as ml
from manylights import bounds, mdlc, motion
from manylights.lighttree import LUMA

from scenes import cornell_scene, quad


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.mark.parametrize("kind", ["omni", "oriented", "directional"])
def test_the_pair_bound_holds_for_every_gather_point_and_light(kind):
    """Property test over 300 random (gather cluster, light cluster) pairs: receivers anywhere in
    a box with normals anywhere in a cone, lights anywhere in another box (oriented: normals in
    a cone; directional: directions in a cone). The bound of `bound_rows` at the gather box's
    centre, with the light box grown by the gather box's half-extents and the receiver cone
    given, is never below the largest diffuse contribution of any light at any receiver."""
    rng = np.random.default_rng({"omni": 1, "oriented": 2, "directional": 3}[kind])
    for _ in range(300):
        gc, gh = rng.normal(size=3), rng.uniform(0, 0.3, 3)
        axis, cone = _unit(rng.normal(size=3)), rng.uniform(0, 1.2)
        lc, lh = gc + rng.normal(size=3) * 2, rng.uniform(0, 0.5, 3)
        laxis, lcone = _unit(rng.normal(size=3)), rng.uniform(0, 0.8)
        kd = rng.uniform(0, 1, 3) / np.pi
        g = gc + rng.uniform(-1, 1, (40, 3)) * gh
        t = _unit(np.cross(axis, rng.normal(size=(40, 3))))
        ang = rng.uniform(0, cone, 40)
        gn = axis * np.cos(ang)[:, None] + t * np.sin(ang)[:, None]
        l_t = _unit(np.cross(laxis, rng.normal(size=(30, 3))))
        l_ang = rng.uniform(0, lcone, 30)
        ln = laxis * np.cos(l_ang)[:, None] + l_t * np.sin(l_ang)[:, None]
        intensity = rng.uniform(0.1, 2, (30, 3))
        if kind == "directional":
            wi = np.broadcast_to(ln[None], (40, 30, 3))
            G = np.ones((40, 30))
        else:
            lp = lc + rng.uniform(-1, 1, (30, 3)) * lh
            d = lp[None] - g[:, None]
            dist = np.linalg.norm(d, axis=-1)
            wi = d / dist[..., None]
            G = 1 / dist ** 2
            if kind == "oriented":
                G = G * np.maximum(0, -np.sum(ln[None] * wi, axis=-1))
        cos_r = np.maximum(0, np.sum(gn[:, None] * wi, axis=-1))
        each = cos_r * G * (intensity * kd * LUMA).sum(-1)[None]  # per (receiver, light)
        worst = each.sum(axis=1).max()  # the cluster's light at its brightest receiver
        X = bounds.point_rows(np.array([gc]), np.array([axis]), np.array([axis]), np.array([kd]), np.ones(1),
                              np.zeros(1))
        lo, hi = np.array([lc - lh]), np.array([lc + lh])  # (1, 3), not broadcast views
        if kind == "directional":
            lo, hi = np.array([laxis]), np.array([laxis])
        Cn = bounds.node_rows(lo, hi, np.array([laxis]), np.array([np.cos(lcone)]),
                              np.array([intensity.sum(0)]), np.zeros(1), np.array([np.inf]), np.zeros(1))
        if kind != "directional":
            Cn[bounds.H] += gh[:, None].astype(np.float32)
            Cn[bounds.RAD] = np.sqrt((Cn[bounds.H] ** 2).sum(0))
        b = bounds.bound_rows(kind, X, Cn, False, cone=np.array([cone], np.float32))[0]
        assert b >= worst * (1 - 1e-4) - 1e-9, (b, worst)


def _gather_tree(sizes, seed=0):
    """Gather trees over random diffuse points, sizes[i] of them in pixel i, each weighing 1/n."""
    from manylights.camera import ShadingPoints
    from manylights.materials import PointMaterial
    rng = np.random.default_rng(seed)
    pix = np.repeat(np.arange(len(sizes)), sizes)
    K = len(pix)
    f = np.float32
    P = rng.normal(size=(K, 3)).astype(f)
    N = _unit(rng.normal(size=(K, 3))).astype(f)
    pts = ShadingPoints(P=P, Ng=N, N=N, wo=N, material=np.zeros(K, np.int32), pixel=np.arange(K),
                        weight=np.ones(K, f))
    z3 = np.zeros((K, 3), f)
    pm = PointMaterial(rng.uniform(0, 1, (K, 3)).astype(f), np.zeros(K, f), np.zeros(K, bool), N, np.ones(K, f),
                       z3, z3, z3, z3, z3, np.ones(K, f), np.zeros(K, f))
    w = 1.0 / np.asarray(sizes)[pix]
    return mdlc.build_gather(pts, pm, w, pix, np.arange(K) * 7 + 3, np.ones(K, bool)), pix


def _leaves(gt, node):
    out, todo = [], [node]
    while todo:
        n = todo.pop()
        if gt.left[n] < 0:
            out.append(n)
        else:
            todo += [gt.left[n], gt.right[n]]
    return sorted(out)


def test_a_gather_nodes_representatives_are_its_points_drawn_evenly():
    """Every gather node's points are its run of the tree's order; its representative for a
    light is one of them, drawn evenly over many lights (64 points, 64 000 draws: each point
    1 000 ± 4σ); and when the gather side is refined, the representative lies in the child the
    cut says keeps it (`pos` against the left child's run)."""
    gt, pix = _gather_tree([1, 5, 64, 33])
    for node in range(len(gt.left)):
        assert _leaves(gt, node) == sorted(gt.order[gt.start[node]:gt.end[node]])
        assert gt.pixel[node] == pix[gt.order[gt.start[node]]]
    root = int(np.argmax(gt.end - gt.start))  # the 64-point pixel's root
    assert gt.end[root] - gt.start[root] == 64 and gt.weight[root] == pytest.approx(1)
    lights = np.arange(64000)
    rep = mdlc.representatives(gt, np.full(len(lights), root), lights)
    counts = np.bincount(rep, minlength=len(pix))
    assert set(np.nonzero(counts)[0]) == set(_leaves(gt, root))
    assert np.all(np.abs(counts[_leaves(gt, root)] - 1000) < 4 * np.sqrt(1000)), counts
    inner = np.nonzero(gt.left >= 0)[0]
    nodes = np.repeat(inner, 50)
    r = mdlc.representatives(gt, nodes, np.tile(np.arange(50), len(inner)))
    in_left = np.array([x in set(_leaves(gt, gt.left[n])) for n, x in zip(nodes, r)])
    assert np.array_equal(in_left, gt.pos[r] < gt.end[gt.left[nodes]])


def test_a_pixels_pairs_share_one_draw_of_light_representatives():
    """mdlc picks one of the light trees' draws of representatives per pixel (a pair's light
    representative chooses its gather point, so a pixel's points must agree): every point of a
    pixel gets its pixel's draw, the pixels spread over the draws, and one draw means none."""
    from types import SimpleNamespace
    from manylights.lighttree import REP_STREAMS
    rng = np.random.default_rng(5)
    npix, per = 400, 6
    pixel = np.repeat(np.arange(npix), per)
    gt = SimpleNamespace(pixel=np.r_[pixel, rng.integers(0, npix, 50)],  # leaves, then inner nodes
                         ident=rng.integers(0, 2**32, len(pixel) + 50, dtype=np.uint64).astype(np.uint32))
    by_pixel, by_point = mdlc._rep_streams(gt, len(pixel), npix, REP_STREAMS)
    assert np.array_equal(by_point, by_pixel[pixel])
    counts = np.bincount(by_pixel, minlength=REP_STREAMS)
    assert len(counts) == REP_STREAMS and counts.min() > 0.5 * npix / REP_STREAMS
    again = mdlc._rep_streams(SimpleNamespace(pixel=gt.pixel, ident=gt.ident.copy()), len(pixel), npix,
                              REP_STREAMS)
    assert np.array_equal(again[0], by_pixel)  # a hash of the pixel's points, nothing else
    assert mdlc._rep_streams(gt, len(pixel), npix, 1) == (None, None)


def test_unequal_weights_are_drawn_in_proportion():
    """Where a pixel's gather points weigh differently (glossy path vertices, weighted by their
    throughput), a node's representative is drawn ∝ weight: 64 points of weights ∝ 1 … 64,
    130 000 draws over the root land within 4σ of 130 000 · w on each point; a pixel whose
    points weigh the same keeps the even draw (no summed weights are kept)."""
    from manylights.camera import ShadingPoints
    from manylights.materials import PointMaterial
    rng = np.random.default_rng(5)
    K, f = 64, np.float32
    P = rng.normal(size=(K, 3)).astype(f)
    N = _unit(rng.normal(size=(K, 3))).astype(f)
    pts = ShadingPoints(P=P, Ng=N, N=N, wo=N, material=np.zeros(K, np.int32), pixel=np.arange(K),
                        weight=np.ones(K, f))
    z3 = np.zeros((K, 3), f)
    pm = PointMaterial(rng.uniform(0, 1, (K, 3)).astype(f), np.zeros(K, f), np.zeros(K, bool), N,
                       np.ones(K, f), z3, z3, z3, z3, z3, np.ones(K, f), np.zeros(K, f))
    w = rng.permutation(np.arange(1, K + 1)) / (K * (K + 1) / 2)
    gt = mdlc.build_gather(pts, pm, w, np.zeros(K, np.int64), np.arange(K) * 7 + 3, np.ones(K, bool))
    root = int(np.argmax(gt.end - gt.start))
    assert gt.cw is not None and gt.weight[root] == pytest.approx(1)
    draws = 130_000
    counts = np.bincount(mdlc.representatives(gt, np.full(draws, root), np.arange(draws)), minlength=K)
    expect = draws * w
    assert np.all(np.abs(counts - expect) < 4 * np.sqrt(expect) + 1), np.c_[counts, expect]
    inner = np.nonzero(gt.left >= 0)[0]
    nodes = np.repeat(inner, 50)
    r = mdlc.representatives(gt, nodes, np.tile(np.arange(50), len(inner)))
    assert np.all((gt.pos[r] >= gt.start[nodes]) & (gt.pos[r] < gt.end[nodes]))  # within the node's run
    even, _ = _gather_tree([1, 5, 64, 33])  # 1/n each within a pixel, n differing between pixels
    assert even.cw is None


def test_glossy_path_vertices_are_gather_points_against_the_exact_sum():
    """The glossy paths' first vertices join their pixel's cut, weighted by the paths' throughput
    (a metal floor of roughness 0.3 seeing a wall and a cube; 8 samples, 1 500 lights, no
    clamp): against the exact sum over the same gather points, vertices and lights (the same
    render with ε = 1e-7 and no cut limit, where every pair is refined to single lights) the
    targets of lightcuts hold per pixel — ≥ 95% within ε (measured 99.9%), ≥ 99% within 2ε
    (100%), the certificate ≥ 99.9% (100%) — and the vertices went to the pixels' cut."""
    import hard_scenes
    seen = []
    real = mdlc._vertex_cut

    def spy(ctx, pts, verts, *a):
        seen.append(sum(len(v) for v, *_ in verts))
        return real(ctx, pts, verts, *a)
    sc = hard_scenes.gloss(32, 24)
    sc.materials.roughness[0] = 0.3
    kw = dict(lights=1500, bounces=1, glossy_bounces=1, samples=8, threads=1, processes=False, clamp=0,
              compensation=0, seed=2)
    mp = pytest.MonkeyPatch()
    mp.setattr(mdlc, "_vertex_cut", spy)
    try:
        exact = ml.render(sc, ml.Settings(method="mdlc", threshold=1e-7, max_cut=200_000, **kw))
        seen.clear()
        m = ml.render(sc, ml.Settings(method="mdlc", **kw))
    finally:
        mp.undo()
    floor = np.sum(m.rgb @ LUMA > 0)
    assert sum(seen) > floor, seen  # the floor's pixels' paths: every sample of them, at least one each
    f = _figures(exact, m)
    print("glossy vertices against the exact sum", f)
    assert f["eps"] >= 0.95 and f["2eps"] >= 0.99 and f["cert"] >= 0.999, f
    assert abs(f["mean"] - 1) < 0.005


def _scene(dof=0.0, size=40):
    s = cornell_scene(size, size)
    s.camera.aperture_radius, s.camera.focus_distance = dof, 3.0
    return s


def _pair(scene, n, bounces=1, **kw):
    """(brute force, mdlc) over the same gather points and 3 000 lights, no clamp."""
    args = dict(lights=3000, bounces=bounces, samples=n, threads=1, processes=False, clamp=0, compensation=0,
                seed=1, **kw)
    return (ml.render(scene, ml.Settings(method="brute", **args)),
            ml.render(scene, ml.Settings(method="mdlc", **args)))


def _figures(b, m):
    yb, ym = b.rgb @ LUMA, m.rgb @ LUMA
    lit = yb > 1e-6
    rel = np.abs(ym - yb)[lit] / yb[lit]
    cert = (np.abs(ym - yb) <= m.error * ym * (1 + 1e-4) + 1e-7)[lit]
    return {"eps": float(np.mean(rel <= 0.02)), "2eps": float(np.mean(rel <= 0.04)),
            "cert": float(cert.mean()), "mean": float(ym.mean() / yb.mean()),
            "cut": float(m.cut_size[lit].mean())}


def test_the_product_cut_is_lightcuts_per_pixel():
    """Cornell box, 8 gather samples a pixel (pixel filter), one bounce, 3 000 lights, ε 2%:
    against brute force over the same gather points × lights, per pixel (lit pixels), as the
    issue asks of lightcuts: measured 100% within ε, 100% within 2ε, certificate 100%,
    mean 1.001 (mean cut 872 pairs; 96.8% / 99.9% with 392 pairs before the pairs shared ε as
    √pairs); asserted at the issue's 95% / 99% / 99.9%, mean within 0.5%."""
    f = _figures(*_pair(_scene(), 8))
    print("mdlc", f)
    assert f["eps"] >= 0.95 and f["2eps"] >= 0.99 and f["cert"] >= 0.999, f
    assert abs(f["mean"] - 1) <= 0.005, f


def test_depth_of_field_and_motion_against_brute_force():
    """The same with a wide lens (8 cm aperture: most pixels' gather points spread over a few
    centimetres and two surfaces) and a block sliding over the shutter, 32 samples: measured
    99.6% within ε, 100% within 2ε, certificate 100%, mean 1.001 (cut 1166 pairs; before the
    pairs shared ε as √pairs and the cut could grow past Max Cut, 94.5% / 98.3% with 492);
    asserted at the issue's 95% / 99% / 99.9%."""
    _meets_the_issue(_figures(*_pair(_lens_and_block(40), 32)))


def _lens_and_block(size):
    """The Cornell box (size²) behind an 8 cm aperture, its block sliding 0.4 m over the shutter."""
    s = _scene(dof=0.08, size=size)
    times = motion.instant_times(0.5, "CENTER", 16)
    s.motion = motion.rigid(s, [(np.arange(10, 12), [_move(0.4 * t) for t in times])], times)
    return s


def test_compensation_rays_under_motion_are_keyed_by_their_own_samples():
    """Bias compensation takes one ray from each of a pixel's first Compensation gather samples;
    under motion those go instant by instant, and each must draw its random numbers from its own
    key (pixel + sample × pixels), not from another gather point's."""
    import importlib
    rmod = importlib.import_module("manylights.render")  # the module (ml.render is the function)
    sc = _lens_and_block(16)
    npx = sc.width * sc.height
    keys, real = [], rmod.compensate

    def spy(points, pixel_ids, ctx, purpose=None):
        keys.append(np.asarray(pixel_ids)[points.pixel])
        return real(points, pixel_ids, ctx, purpose)
    mp = pytest.MonkeyPatch()
    mp.setattr(rmod, "compensate", spy)
    try:
        ml.render(sc, ml.Settings(method="mdlc", lights=500, bounces=1, samples=8, compensation=2, clamp=2.0,
                                  threads=1, processes=False))
    finally:
        mp.undo()
    k = np.concatenate(keys)
    assert len(k) and np.all(k // npx < 2), np.bincount(k // npx)
    assert len(np.unique(k)) == len(k)


def _meets_the_issue(f):
    print("mdlc against brute force", f)
    assert f["eps"] >= 0.95 and f["2eps"] >= 0.99 and f["cert"] >= 0.999, f
    assert abs(f["mean"] - 1) <= 0.005, f


def test_256_gather_samples_against_brute_force():
    """256 gather samples a pixel (the issue's largest count): the same lens and sliding block on a
    20 × 20 Cornell box. Measured 99.5% within ε (one of 196 lit pixels missed), 100% within 2ε,
    certificate 100%, mean 1.0017, cut 2 538 pairs (48 s); asserted at the issue's 95% / 99% /
    99.9%, mean within 0.5%."""
    _meets_the_issue(_figures(*_pair(_lens_and_block(20), 256)))


def _move(x):
    m = np.eye(4)
    m[0, 3] = x
    return m


def test_the_cut_grows_slowly_with_gather_points():
    """One pixel's cut over 32 gather points is far below 32 lightcuts (the point of the method):
    measured with a wide lens, lightcuts at 1 sample against 32 gather points: 7.9× the nodes,
    where 32 lightcuts cost 32×; asserted below 10×. (3.3× before a pixel's pairs shared ε as
    √pairs, mdlc.PAIRS_SPREAD: that cut missed ε at 13% of dof_motion's pixels, this one at 1.5%.)"""
    s = _scene(dof=0.08)
    kw = dict(lights=3000, bounces=1, threads=1, processes=False, clamp=0, compensation=0, seed=1)
    one = ml.render(s, ml.Settings(method="lightcuts", samples=1, **kw))
    many = ml.render(s, ml.Settings(method="mdlc", samples=32, **kw))
    lit = one.cut_size > 0
    ratio = many.cut_size[lit].mean() / one.cut_size[lit].mean()
    print("cut ratio", ratio)
    assert ratio < 10


def test_the_image_does_not_depend_on_tiles():
    """A pixel's gather tree, representatives and cut depend on its own gather points alone."""
    s = _scene(dof=0.05)
    kw = dict(method="mdlc", lights=500, bounces=1, samples=8, threads=1, processes=False, seed=2)
    a = ml.render(s, ml.Settings(tile_size=64, **kw))
    b = ml.render(s, ml.Settings(tile_size=13, **kw))
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.cut_size, b.cut_size)


def test_automatic_gather_samples_and_method():
    """Automatic Gather Samples: 32 for mdlc (said in the stats), 1 for the others; set, as set.
    The automatic method is mdlc where the camera has an aperture, lightcuts where not."""
    s = cornell_scene(16, 16)
    f = ml.render(s, ml.Settings(method="mdlc", lights=200, threads=1, processes=False))
    assert f.stats["automatic"]["samples"] == mdlc.SAMPLES == f.stats["settings"]["samples"]
    g = ml.render(s, ml.Settings(method="mdlc", lights=200, samples=1, threads=1, processes=False))
    assert "samples" not in g.stats["automatic"] and g.stats["settings"]["samples"] == 1
    h = ml.render(s, ml.Settings(lights=200, threads=1, processes=False))
    assert h.stats["method"] == "lightcuts" and h.stats["settings"]["samples"] == 1
    s.camera.aperture_radius = 0.02
    k = ml.render(s, ml.Settings(lights=200, threads=1, processes=False))
    assert k.stats["method"] == "mdlc" and "lens" in k.stats["automatic"]["method_reason"]


@pytest.mark.parametrize("samples,paths", [(4, None), (16, 2)])
def test_emitters_the_world_and_glossy_paths_are_added(samples, paths):
    """What is not a (gather, light) pair: an emitting quad and the world seen directly, and a
    mirror's reflection — the mdlc image agrees with brute force's over the same samples; also
    where the gather samples outnumber Glossy Samples (16 against 2: every gather point still
    takes one path)."""
    v = quad((-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)) + quad((-0.5, -0.5, 0.5), (0.5, -0.5, 0.5),
                                                                      (0.5, 0.5, 0.5), (-0.5, 0.5, 0.5))
    v += quad((1, -0.5, 0.2), (2, -0.5, 0.2), (2, 0.5, 0.2), (1, 0.5, 0.2))
    mats = ml.Materials.make([{"base_color": (0.7, 0.7, 0.7)},
                              {"base_color": (0, 0, 0), "emission": (3, 2, 1)},
                              {"base_color": (1, 1, 1), "metallic": 1.0, "roughness": 0.0}])
    cam = np.eye(4)
    cam[:3, 3] = (0.3, 0, 4.0)
    scene = ml.Scene(np.array(v, float), None, np.array([0, 0, 1, 1, 2, 2]), mats,
                     ml.Camera(matrix=cam, lens=20), 24, 24, world=ml.World(color=np.array([0.2, 0.3, 0.4])))
    kw = dict(lights=2000, bounces=0, glossy_bounces=1, samples=samples, glossy_samples=paths, threads=1,
              processes=False, seed=4)
    b = ml.render(scene, ml.Settings(method="brute", **kw))
    m = ml.render(scene, ml.Settings(method="mdlc", **kw))
    yb, ym = b.rgb @ LUMA, m.rgb @ LUMA
    assert abs(ym.mean() / yb.mean() - 1) < 0.01
    assert np.sqrt(np.mean((ym - yb) ** 2)) / yb.mean() < 0.03


def test_a_glossy_gather_point_gets_a_lightcuts_budget():
    """A pixel's cap on pairs is Max Cut × (√ clustered points + unclustered ones), at least Max
    Cut × √samples: a gather point with a glossy lobe is a root of its own, a lightcut, and gets
    Max Cut as lightcuts would give it."""
    settings = ml.Settings(method="mdlc", max_cut=10, samples=4)
    gpix = np.array([0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 2])
    clusterable = np.array([1, 1, 1, 1, 0, 0, 0, 1, 1, 0, 0], bool)
    cap = mdlc.gather_cap(settings, gpix, clusterable, 4)
    assert cap.tolist() == [20, 30, round(10 * (np.sqrt(2) + 2)), 20]  # pixel 3 has none: √4 × 10


def test_a_full_cut_is_said():
    """Where most pixels' cut of pairs hits the maximum, the render says to raise Max Cut."""
    s = cornell_scene(16, 16)
    f = ml.render(s, ml.Settings(method="mdlc", lights=500, bounces=1, samples=8, max_cut=20, threads=1,
                                 processes=False))
    assert f.stats["cut_full_share"] > 0.25
    said = "multidimensional cut reached its maximum (57 pairs: Max Cut × √8"  # 20 × √8 samples
    assert any(said in w for w in f.stats["warnings"])
    assert not any("render with MRCS" in w for w in f.stats["warnings"])
