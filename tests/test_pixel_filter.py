"""Blender's pixel filter as gather samples draw it (core/pixel_filter.py)."""
import numpy as np
import pytest

import manylights as ml
from manylights import pixel_filter as pf
from manylights.lighttree import LUMA

from scenes import quad


@pytest.mark.parametrize("kind,width", [("BLACKMAN_HARRIS", 1.5), ("GAUSSIAN", 1.5), ("GAUSSIAN", 0.5),
                                        ("BLACKMAN_HARRIS", 3.0), ("BOX", 2.0)])
def test_offsets_follow_the_profile(kind, width):
    """The offsets' histogram is the profile normalised to integrate to one (200K samples,
    bins of 1/20 of the support: within 5 binomial standard errors and 2% of the peak)."""
    u = np.random.default_rng(1).random(200_000)
    v = pf.offsets(kind, width, u)
    r = pf.support(kind, width)
    assert np.all(np.abs(v) <= r + 1e-9)
    edges = np.linspace(-r, r, 41)
    hist = np.histogram(v, edges)[0] / len(v)
    x = np.linspace(-r, r, 4001)
    f = pf.profile(kind, width, x)
    f /= np.trapz(f, x)
    mids = (edges[1:] + edges[:-1]) / 2
    expect = np.interp(mids, x, f) * (edges[1] - edges[0])
    se = np.sqrt(expect * (1 - expect) / len(v))
    assert np.all(np.abs(hist - expect) <= 5 * se + 0.02 * expect.max())


def test_blender_widths():
    """Box is one pixel whatever the width; Gaussian reaches 1.5 w, its σ w/4; Blackman-Harris w."""
    assert pf.support("BOX", 3.0) == 0.5
    assert pf.support("GAUSSIAN", 1.5) == 2.25 and pf.support("BLACKMAN_HARRIS", 1.5) == 1.5
    v = pf.offsets("GAUSSIAN", 2.0, np.random.default_rng(0).random(400_000))
    assert abs(v.std() - 0.5) < 0.005
    with pytest.raises(ValueError):
        pf.support("MITCHELL", 1.0)


def _edge_scene(kind, width):
    """A white emitter filling the left part of the frame over black, its edge at x = 10.3 px."""
    cam = ml.Camera(matrix=np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 5.0], [0, 0, 0, 1]], float),
                    type="ORTHO", ortho_scale=2.0, pixel_filter=kind, filter_width=width)
    x_edge = -1 + 2 * 10.3 / 20
    tris = quad((-3, -3, 0), (x_edge, -3, 0), (x_edge, 3, 0), (-3, 3, 0))
    glow = {"base_color": (0, 0, 0), "emission": (1.0, 1.0, 1.0), "emission_strength": 1.0}
    mats = ml.Materials.make([glow])
    return ml.Scene(np.array(tris, float), None, np.zeros(len(tris), np.int32), mats, cam, 20, 20)


@pytest.mark.parametrize("kind,width", [("BLACKMAN_HARRIS", 1.5), ("GAUSSIAN", 1.5), ("BOX", 1.5)])
def test_an_edge_is_the_step_convolved_with_the_filter(kind, width):
    """Across a vertical edge, pixel x's value is the share of the profile left of the edge,
    relative to the pixel centre: the filter's CDF (256 samples per pixel; 3 binomial standard
    errors of the 256 samples' mean, stratified draws do better)."""
    s = _edge_scene(kind, width)
    f = ml.render(s, ml.Settings(method="brute", lights=1, samples=256, threads=1))
    row = (f.rgb[10].astype(np.float64) @ LUMA)
    x = np.linspace(-4, 4, 8001)
    p = pf.profile(kind, width, x)
    cdf = np.cumsum(p) / p.sum()
    for px in range(6, 15):
        expect = float(np.clip(np.interp(10.3 - (px + 0.5), x, cdf), 0, 1))
        assert abs(row[px] - expect) <= 3 * np.sqrt(expect * (1 - expect) / 256) + 1e-3, (px, row[px], expect)
