"""Property tests: a cluster's bound is ≥ the unshadowed contribution of every light inside it,
for every light kind and material, over thousands of random receivers and clusters."""
import zlib

import numpy as np
import pytest

import manylights as ml
from manylights.bounds import cluster_bound
from manylights.lights import LightSet, incident_at, incident_pairs
from manylights.lighttree import LUMA, build
from manylights.materials import MaterialTable, indirect_share, material_term, reflect

PAIRS = 4000
PER_CLUSTER = 16
MATERIALS = {
    "lambert": {"base_color": (0.8, 0.5, 0.2), "specular": 0.0},
    "plastic": {"base_color": (0.3, 0.3, 0.6), "specular": 0.04, "roughness": 0.35},
    "metal_rough": {"base_color": (0.9, 0.7, 0.4), "metallic": 1.0, "roughness": 0.6},
    "metal_shiny": {"base_color": (0.95, 0.95, 0.95), "metallic": 1.0, "roughness": 0.12},
    "metal_tinted": {"base_color": (0.9, 0.5, 0.2), "metallic": 1.0, "roughness": 0.3,
                     "specular_tint": (0.4, 0.8, 1)},
    "half_metal_ggx": {"base_color": (0.6, 0.6, 0.6), "metallic": 0.5, "specular": 0.08, "roughness": 0.8,
                       "multiscatter": False, "specular_tint": (1, 0.5, 0.5)},
    # dielectrics, whose Fresnel the bound takes at the widest half-angle: a narrow lobe, a tinted
    # one, and F0 0.5 (η ≈ 5.8), where the Fresnel curve dips below F0 before it rises
    "varnish": {"base_color": (0.1, 0.05, 0.02), "specular": 0.04, "roughness": 0.1},
    "tinted_dielectric": {"base_color": (0.2, 0.4, 0.2), "specular": 0.08, "roughness": 0.2,
                          "specular_tint": (1, 0.3, 0.3)},
    "high_ior": {"base_color": (0.3, 0.3, 0.3), "specular": 0.5, "roughness": 0.3},
}


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_case(kind, rng, clamp=False):
    """PAIRS receivers, each with a random cluster of PER_CLUSTER lights."""
    n = PAIRS
    x = rng.normal(size=(n, 3)) * 2
    # a geometric normal facing the viewer and a shading normal bent from it (smooth and custom
    # normals), sometimes away from the viewer or past the face: the specular lobes then use
    # the raised normal (materials.valid_specular_normal), the diffuse lobe N itself
    Ng = unit(rng.normal(size=(n, 3)))
    wo = unit(Ng * rng.random((n, 1)) + rng.normal(size=(n, 3)) * 0.7)
    wo = np.where(np.sum(wo * Ng, 1, keepdims=True) < 0, -wo, wo)
    N = unit(Ng + rng.normal(size=(n, 3)) * rng.choice([0.0, 0.3, 1.2], size=(n, 1)))
    centre = x + unit(rng.normal(size=(n, 3))) * rng.uniform(0.05, 3, (n, 1))
    spread = rng.uniform(0.001, 1.0, (n, 1, 1))
    pos = centre[:, None, :] + rng.normal(size=(n, PER_CLUSTER, 3)) * spread
    axis = unit(rng.normal(size=(n, 3)))
    nrm = unit(axis[:, None, :] + rng.normal(size=(n, PER_CLUSTER, 3)) * rng.uniform(0, 0.8, (n, 1, 1)))
    if kind == "directional":
        pos = nrm  # directions
    I = rng.random((n, PER_CLUSTER, 3)) + 0.01
    return x, N, Ng, wo, pos, nrm, I


def node_fields(kind, pos, nrm, soft2, clampv):
    lo, hi = pos.min(1), pos.max(1)
    if kind in ("oriented", "directional"):
        cone_src = nrm if kind == "oriented" else pos
        ax = unit(cone_src.mean(1))
        cosc = np.min(np.einsum("nd,nld->nl", ax, cone_src), axis=1) - 1e-9
    else:
        ax, cosc = np.zeros_like(lo), np.ones(len(lo))
    return lo, hi, ax, cosc, soft2.min(1), clampv.max(1)


def spot_fields(rng, n, L):
    """Spot cones for omni lights: axes spread about a cluster's axis, half-angles 5-85°, some
    lights without a cone; the node's axis cone and widest half-angle (its `reach`)."""
    axes = unit(unit(rng.normal(size=(n, 1, 3))) + rng.normal(size=(n, L, 3)) * rng.uniform(0, 0.5, (n, 1, 1)))
    half = rng.uniform(np.radians(5), np.radians(85), (n, L))
    cos_half = np.where(rng.random((n, L)) < 0.05, -2.0, np.cos(half))
    smooth = 1 / ((1 - np.cos(half)) * rng.uniform(0.05, 1, (n, L)))
    ax = unit(axes.mean(1))
    cosc = np.min(np.einsum("nd,nld->nl", ax, axes), axis=1) - 1e-9
    reach = np.arccos(np.clip(cos_half, -1, 1)).max(1)
    return axes, cos_half, smooth, ax, cosc, reach


@pytest.mark.parametrize("kind", ["omni", "omni_spot", "oriented", "directional"])
@pytest.mark.parametrize("mat", list(MATERIALS))
@pytest.mark.parametrize("indirect", [False, True, "exhausted"])
@pytest.mark.parametrize("seed", range(3))
def test_bound_covers_every_light_in_the_cluster(kind, mat, indirect, seed):
    """… "exhausted": VPLs at points with no glossy bounce left, whose light reaches the specular
    lobe too, by the diffuse draws' share (materials.indirect_share), under the lobe's bound or
    the flat one that share allows (bounds.VPL_Q), whichever is less."""
    if indirect and kind != "oriented":
        pytest.skip("only oriented lights are VPLs")
    exhausted = indirect == "exhausted"
    rng = np.random.default_rng(zlib.crc32(f"{kind}/{mat}/{indirect}/{seed}".encode()))
    spots = kind == "omni_spot"
    kind = "omni" if spots else kind
    x, N, Ng, wo, pos, nrm, I = random_case(kind, rng)
    n, L = pos.shape[:2]
    soft2 = rng.choice([0.0, 0.01], size=(n, L)) if kind == "omni" else np.zeros((n, L))
    clampv = rng.choice([np.inf, 2.0], size=(n, L)) if kind == "oriented" else np.full((n, L), np.inf)
    lo, hi, ax, cosc, s2, cl = node_fields(kind, pos, nrm, soft2, clampv)
    reach = None
    if spots:
        axes, cos_half, smooth, ax, cosc, reach = spot_fields(rng, n, L)
    table = MaterialTable(ml.Materials.make([MATERIALS[mat]]))
    table.exhausted = exhausted
    pm = table.shading(np.zeros(n, np.int32), N.astype(np.float32), wo.astype(np.float32),
                       Ng.astype(np.float32))
    R = reflect(wo, pm.n_spec.astype(np.float64))
    metal, dielectric = pm.lobe_bound_terms()
    # in float32, as lightcuts evaluates them (bounds.MARGIN covers the rounding); the cone's
    # cosine in float64, as the trees keep it (node_rows takes its arccos before rounding: the
    # arccos of a float32 cosine of a narrow cone is off by up to ulp/sin β, ~1e-4 rad)
    f32 = lambda a: np.asarray(a, np.float32)  # noqa: E731
    spec = (f32(pm.alpha), f32(metal), f32(dielectric)) if pm.any_glossy else None
    # The bound is linear in the node's intensity: with unit luminance in channel c alone it
    # gives w_c, the bound of Y(M ⊙ G I) per unit of LUMA_c I_c, so each light's bound is
    # Σ_c w_c LUMA_c I_c — tested against that light's exact luminance (colour included).
    wc = []
    for c in range(3):
        e = np.zeros((n, 3))
        e[:, c] = 1 / LUMA[c]
        wc.append(cluster_bound(kind, f32(x), f32(N), f32(wo), f32(R), f32(pm.kd / np.pi), spec, f32(lo),
                                f32(hi),
                                f32(ax), cosc, e, f32(s2), f32(cl), np.full(n, bool(indirect)),
                                f32(pm.n_spec), reach=reach, rough=pm.vpl_lobe(), vpl_q=pm.vpl_q()))
    wc = np.stack(wc, axis=1)  # (n, 3)
    # exact contribution of each light, unshadowed: Y(M ⊙ G I) against Σ_c w_c LUMA_c I_c
    f = np.float32
    flat = dict(omni_pos=pos.reshape(-1, 3).astype(f), omni_I=I.reshape(-1, 3).astype(f),
                omni_axis=np.zeros((n * L, 3), f), omni_cos=np.full(n * L, -2.0, f),
                omni_smooth=np.zeros(n * L, f),
                omni_soft2=soft2.reshape(-1).astype(f))
    if spots:
        flat.update(omni_axis=axes.reshape(-1, 3).astype(f), omni_cos=cos_half.reshape(-1).astype(f),
                    omni_smooth=smooth.reshape(-1).astype(f))
    if kind == "oriented":
        flat = dict(ori_pos=pos.reshape(-1, 3).astype(f), ori_normal=nrm.reshape(-1, 3).astype(f),
                    ori_I=I.reshape(-1, 3).astype(f), ori_clamp=clampv.reshape(-1).astype(f))
    elif kind == "directional":
        flat = dict(dir_dir=pos.reshape(-1, 3).astype(f), dir_E=I.reshape(-1, 3).astype(f))
    ls = LightSet(**flat)
    rep = np.repeat(np.arange(n), L)
    wi, dist, G = incident_pairs(ls, kind, np.arange(n * L), np.repeat(x, L, 0).astype(f), 100.0)
    pmr = pm.take(rep)
    Nr, wor = N[rep].astype(f), wo[rep].astype(f)
    if indirect and not exhausted:
        pmr.any_glossy = False  # VPL light: the diffuse lobe only
    m = material_term(pmr, Nr, wor, wi)
    if exhausted:  # where VPL light does not reach the lobe (no diffuse layer), the diffuse one only
        pmr.any_glossy = False
        m = np.where((pmr.mis >= 0)[:, None], m * indirect_share(pmr, Nr, wor, wi)[:, None],
                     material_term(pmr, Nr, wor, wi))
    Iflat = I.reshape(-1, 3)
    exact = ((m * G[:, None] * Iflat) @ LUMA).reshape(n, L)
    bound = ((wc[rep] * LUMA) * Iflat).sum(axis=1).reshape(n, L)
    ok = (bound >= exact * (1 - 1e-4) - 1e-7).all(axis=1)
    assert ok.all(), (np.count_nonzero(~ok), exact.max(1)[~ok][:5], bound.max(1)[~ok][:5])
    # Lightcuts evaluates a cluster at its luminance-weighted centroid (mean position or
    # direction, mean normal) with its representative's other properties: that estimate must
    # not exceed the bound either, or the Error AOV would not be a certificate.
    w = I @ LUMA
    w = w / w.sum(1, keepdims=True)
    c = np.einsum("nl,nld->nd", w, pos).astype(f)
    cn = np.einsum("nl,nld->nd", w, nrm).astype(f) if kind == "oriented" else None
    first = np.arange(n) * L  # the representative: the cluster's first light
    wi, dist, G = incident_at(ls, kind, first, c, cn, x.astype(f), 100.0)
    pmc = pm.take(np.arange(n))
    pmc.any_glossy = pmc.any_glossy and (not indirect or exhausted)  # VPL light: the diffuse lobe only
    m = material_term(pmc, N.astype(f), wo.astype(f), wi[:, None, :])[:, 0]
    if exhausted:
        share = indirect_share(pmc, N.astype(f), wo.astype(f), wi)[:, None]
        pmc.any_glossy = False
        m = np.where((pmc.mis >= 0)[:, None], m * share, material_term(pmc, N.astype(f), wo.astype(f),
                                                                        wi[:, None, :])[:, 0])
    IC = I.sum(axis=1)  # the cluster's intensity
    est = (m * G[:, None] * IC) @ LUMA
    bound = ((wc * LUMA) * IC).sum(axis=1)
    ok = bound >= est * (1 - 1e-4) - 1e-7
    assert ok.all(), (np.count_nonzero(~ok), est[~ok][:5], bound[~ok][:5])


def test_tree_nodes_contain_their_lights_and_cones():
    rng = np.random.default_rng(3)
    n = 5000
    p, I = rng.random((n, 3)), rng.random((n, 3))
    nr = unit(rng.normal(size=(n, 3)))
    t = build("oriented", p, I, normals=nr)
    assert t.size == 2 * n - 1 and t.is_leaf.sum() == n and np.allclose(t.intensity[0], I.sum(0))
    assert t.depth == int(np.ceil(np.log2(n))) + 1
    for i in rng.integers(0, t.size, 300):
        lights = t.lights[t.start[i]:t.end[i]]
        assert np.all(p[lights] >= t.lo[i] - 1e-12) and np.all(p[lights] <= t.hi[i] + 1e-12)
        assert np.all(nr[lights] @ t.axis[i] >= t.cos_cone[i] - 1e-9)
        assert t.rep[i] == t.reps[i, 0] and set(t.reps[i].tolist()) <= set(lights.tolist())
        if not t.is_leaf[i]:
            assert np.allclose(t.intensity[i], t.intensity[t.left[i]] + t.intensity[t.right[i]])
            # every draw: one child shares its parent's representative (one new ray per refinement)
            assert np.all((t.reps[i] == t.reps[t.left[i]]) | (t.reps[i] == t.reps[t.right[i]]))


def test_tree_splits_at_the_median_of_the_longest_axis():
    rng = np.random.default_rng(4)
    n = 3001
    p = rng.random((n, 3)) * [4.0, 1.0, 2.0]
    t = build("omni", p, rng.random((n, 3)))
    assert t.size == 2 * n - 1 and sorted(t.lights.tolist()) == list(range(n))
    for i in np.nonzero(~t.is_leaf)[0][rng.integers(0, n - 1, 400)]:
        a, b = t.left[i], t.right[i]
        na, nb = t.end[a] - t.start[a], t.end[b] - t.start[b]
        assert na + nb == t.end[i] - t.start[i] and 0 <= na - nb <= 1
        ax = np.argmax(t.hi[i] - t.lo[i])
        assert p[t.lights[t.start[a]:t.end[a]], ax].max() <= p[t.lights[t.start[b]:t.end[b]], ax].min()


def test_representatives_follow_intensity():
    """The root's representative is light j with probability ∝ its luminance."""
    I = np.array([[1.0, 1, 1], [3.0, 3, 3]])
    p = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    reps = [build("omni", p, I, gen=np.random.default_rng(s)).rep[0] for s in range(2000)]
    assert abs(np.mean(np.array(reps) == 1) - 0.75) < 0.03


def test_representatives_of_many_lights_follow_intensity():
    """Through the levels too: over 8 lights of luminance 1..8, the root's representative is
    light j with probability j / 36 (3 000 trees; 4 binomial standard errors at most)."""
    n, trials = 8, 3000
    I = np.repeat(np.arange(1.0, n + 1)[:, None], 3, axis=1)
    p = np.column_stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)])
    reps = np.array([build("omni", p, I, gen=np.random.default_rng(s)).rep[0] for s in range(trials)])
    q = np.arange(1, n + 1) / 36
    freq = np.bincount(reps, minlength=n) / trials
    assert np.all(np.abs(freq - q) <= 4 * np.sqrt(q * (1 - q) / trials))


def test_every_draw_of_representatives_follows_intensity():
    """Each of a node's REP_STREAMS draws (what lightcuts picks per shading point) is light j
    with probability j / 36 over 8 lights of luminance 1..8 (300 trees × 16 draws; 4 binomial
    standard errors), and the draws are independent: two agree as often as Σ q_j² (0.157)."""
    from manylights.lighttree import REP_STREAMS
    n, trials = 8, 300
    I = np.repeat(np.arange(1.0, n + 1)[:, None], 3, axis=1)
    p = np.column_stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)])
    reps = np.array([build("omni", p, I, gen=np.random.default_rng(s)).reps[0] for s in range(trials)])
    assert reps.shape == (trials, REP_STREAMS) and REP_STREAMS > 1
    q = np.arange(1, n + 1) / 36
    draws = reps.size
    freq = np.bincount(reps.ravel(), minlength=n) / draws
    assert np.all(np.abs(freq - q) <= 4 * np.sqrt(q * (1 - q) / draws))
    agree = np.mean(reps[:, 1:] == reps[:, :1])
    pairs = trials * (REP_STREAMS - 1)
    assert abs(agree - np.sum(q**2)) <= 4 * np.sqrt(0.157 * 0.843 / pairs)


def test_representatives_stay_when_another_light_moves():
    """A cluster whose lights did not change keeps its representatives (every draw) when a light
    elsewhere moves (the per-node draws this replaced changed them all: flicker)."""
    rng = np.random.default_rng(4)
    p = rng.uniform(0, 1, (512, 3))
    I = rng.uniform(0.1, 1, (512, 3))
    a = build("omni", p, I, gen=np.random.default_rng(0))
    p2 = p.copy()
    p2[7] = [5.0, 5.0, 5.0]  # far outside: it ends up in other clusters
    b = build("omni", p2, I, gen=np.random.default_rng(0))
    def reps(t):
        return {tuple(sorted(t.lights[t.start[i]:t.end[i]])): tuple(t.reps[i]) for i in range(t.size)}
    ra, rb = reps(a), reps(b)
    same = [c for c in ra if c in rb and 7 not in c]
    assert len(same) > 500
    assert all(ra[c] == rb[c] for c in same)


@pytest.mark.parametrize("kind", ["omni", "oriented", "oriented_one_normal", "directional"])
def test_forest_bound_rows_are_the_inner_nodes_rows(kind):
    """Lightcuts keeps bound rows for inner nodes only (leaves are exact): a node's row in the
    forest's table is the row node_rows gives it from the whole tree, constant fields included."""
    from manylights.bounds import node_rows
    from manylights.lightcuts import Forest
    rng = np.random.default_rng(7)
    n = 777
    p, I = rng.random((n, 3)).astype(np.float32), rng.random((n, 3)).astype(np.float32)
    if kind == "omni":
        ls = LightSet(omni_pos=p, omni_I=I, omni_axis=np.zeros((n, 3), np.float32),
                      omni_cos=np.full(n, -2, np.float32),
                      omni_smooth=np.zeros(n, np.float32), omni_soft2=rng.random(n).astype(np.float32) * 0.01)
    elif kind == "directional":
        ls = LightSet(dir_dir=unit(rng.normal(size=(n, 3))).astype(np.float32), dir_E=I)
    else:
        nr = np.tile([0, 0, -1.0], (n, 1)) if kind == "oriented_one_normal" else unit(rng.normal(size=(n, 3)))
        ls = LightSet(ori_pos=p, ori_normal=nr.astype(np.float32), ori_I=I)
    f = Forest(ls, 0)
    (k, t), = f.trees.items()
    full = node_rows(t.lo, t.hi, t.axis, t.cos_cone, t.intensity, t.soft2, t.clamp, t.all_indirect)
    inner = np.nonzero(~t.is_leaf)[0]
    assert np.all(f.row[t.is_leaf] == -1) and f.bound_table.shape[1] == len(inner) == n - 1
    assert np.array_equal(f.bound_table[:, f.row[inner]], full[:, inner])
    if kind == "oriented_one_normal":
        assert f.normal is None and np.allclose(f.one_normal, [0, 0, -1])
    elif kind == "oriented":
        assert np.allclose(f.normal, t.mean_normal)


@pytest.mark.parametrize("mat", ["varnish", "tinted_dielectric", "high_ior", "plastic", "half_metal_ggx"])
def test_the_flat_bound_of_vpl_light_holds_along_the_mirror_direction(mat):
    """Where no glossy bounce is left, VPL light through the lobe is f_s · m ≤ cos · F / (π P_s/P_d)
    (bounds.VPL_Q), nearly reached along the mirror direction of a dark, glossy material, where the
    random clusters above seldom fall: one VPL there (and around it, 0.3 rad) facing the point,
    against the bound of a cluster of that one light. Fails with 0.3 × the flat bound."""
    rng = np.random.default_rng(zlib.crc32(mat.encode()))
    n = 2000
    Ng = unit(rng.normal(size=(n, 3)))
    wo = unit(Ng * rng.random((n, 1)) + rng.normal(size=(n, 3)) * 0.5)
    wo = np.where(np.sum(wo * Ng, 1, keepdims=True) < 0, -wo, wo)
    N = Ng
    x = rng.normal(size=(n, 3))
    table = MaterialTable(ml.Materials.make([MATERIALS[mat]]))
    table.exhausted = True
    f = np.float32
    pm = table.shading(np.zeros(n, np.int32), N.astype(f), wo.astype(f), Ng.astype(f))
    R = reflect(wo, pm.n_spec.astype(np.float64))
    d = unit(R + rng.normal(size=(n, 3)) * rng.uniform(0, 0.3, (n, 1)))
    pos = x + d * rng.uniform(0.2, 2.0, (n, 1))
    nrm = -d
    metal, dielectric = pm.lobe_bound_terms()
    spec = (f(pm.alpha), f(metal), tuple(np.asarray(v, f) for v in dielectric))
    wc = []
    for c in range(3):
        e = np.zeros((n, 3))
        e[:, c] = 1 / LUMA[c]
        wc.append(cluster_bound("oriented", f(x), f(N), f(wo), f(R), f(pm.kd / np.pi), spec, f(pos), f(pos),
                                f(nrm), np.ones(n), e, np.zeros(n, f), np.full(n, np.inf, f),
                                np.ones(n, bool), f(pm.n_spec), rough=pm.vpl_lobe(), vpl_q=pm.vpl_q()))
    wc = np.stack(wc, axis=1)
    I = rng.random((n, 3)) + 0.01
    ls = LightSet(ori_pos=f(pos), ori_normal=f(nrm), ori_I=f(I), ori_clamp=np.full(n, np.inf, f))
    wi, dist, G = incident_pairs(ls, "oriented", np.arange(n), f(x), 100.0)
    m = material_term(pm, f(N), f(wo), wi[:, None, :])[:, 0]
    m = np.where((pm.mis >= 0)[:, None], m * indirect_share(pm, f(N), f(wo), wi)[:, None], m)
    exact = (m * G[:, None] * I) @ LUMA
    bound = ((wc * LUMA) * I).sum(axis=1)
    assert np.all(bound >= exact * (1 - 1e-4) - 1e-7), np.count_nonzero(bound < exact * (1 - 1e-4) - 1e-7)
