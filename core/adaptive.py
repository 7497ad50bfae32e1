"""More glossy eye paths and sight rays where they are noisy: a second round at the camera's points.

The first round (render._sample) takes `glossy_samples` paths and `sight_samples` sight rays per
glossy camera point and keeps, per pixel, the variance of each estimate's mean (from Σx, Σx² over
its samples, x a sample's luminance). Where those are noisy the image is: on the reflections
scene 80% of the squared error sat in the 0.9% of pixels where the polished floor sees an area
light through the mirror and the metal spheres, light its sight rays find along few directions
(4× the sight rays took a crop there from 23.9% to 15.0%, 4× the paths to 22.1%). So after the
first round each pixel takes f times the first round's samples, f a power of two up to
`glossy_max_samples` / `glossy_samples`, until the relative standard error of its mean,
√(var / f) / luminance, falls to PATH_NOISE (paths) or SIGHT_NOISE (sight rays: a ray costs ~1%
of a path's vertex cut, so they get more for the same noise). The new samples are numbered after
the first round's (their random numbers their own), and the pixel's estimate is the mean over
both rounds.

A pixel is judged by its neighbours' noise — variance and luminance² summed over the
(2 RADIUS + 1)² box around it, *itself left out* — not its own: with rare bright samples (a
highlight in a mirror) a pixel's own eight would decide on whether they caught one, and taking
more only where they did would dilute exactly those and pull the highlight's mean down. With
itself left out the decision is independent of the pixel's own samples, and its estimate is
unbiased. The neighbourhood's noise is judged twice: against its own luminance (relative
standard error, above) and against the light level around it — its mean standard error over
the mean luminance of the wider (2 LEVEL_RADIUS + 1)² box — and takes more where either asks.
The second is what the image's error counts at a highlight a few pixels wide: on the
reflections scene an area light seen in the gold sphere is 5 pixels at luminance ~90 among
pixels at ~1, its rim's sight rays have a standard error of 4 (4% of the highlight, so the
relative test left it) and one such pixel held 11% of the frame's squared error. What the level
asks of sight rays may go to SIGHT_LEVEL_FACTOR times the paths' most: such pixels are few and
rays cheap. The plan is made on the whole frame after the first round, so it does not depend on
tiles; a render border is widened by LEVEL_RADIUS for the first round, so that its pixels decide
as in the full frame.
What a mirror shows is sampled as the camera's own points are (glossy.py), so it is judged and
given more as they are, at the mirror's pixel. Not yet for mdlc, whose gather points share one
cut per pixel.
"""
from __future__ import annotations

import numpy as np

# what a tile's first round keeps per pixel for the second: the paths' and the sight rays' mean
# light, their variances of the mean, the paths' vertices' mean cut
FIRST = ("gloss", "sight_rgb", "gvar", "svar", "gcut")
RADIUS = 3  # the neighbourhood's half-width in pixels
# the relative standard errors a pixel's paths and sight rays are given more samples above. Sight
# rays at 0.02; paths (bench/glossy_paths.py, a quiet machine, error² × time): reflections without
# a second round 0.447, with it and paths at 0.2 / 0.5 0.224 / 0.211; glossy 0.097 → 0.117 / 0.097
# (at 0.2 its 2 919 pixels of more paths cost 53% more time for 4.41% → 3.91%). So paths only
# where very noisy.
PATH_NOISE = 0.5
SIGHT_NOISE = 0.02
# the light level's box half-width (px), and the standard errors against it that take more.
# Measured with the core on the bundled exports at the defaults (one run; relative RMSE from
# converged Cycles at seeds 0 / 1 / 2): reflections without the level test 4.82 / 5.23 / 5.51%,
# with sight rays' at 0.1 4.65 / 4.79 / 4.62% (90–200 more pixels, time within the machine's
# noise); 0.05 gave 4.78% at seed 1; glossy 3.28 → 3.29%. No path took more at 0.5 or 0.2. The
# box: half-widths 4 / 8 / 16 / 32 gave 5.23 / 4.73 / 4.79 / 4.78% at seed 1, 5.51 / 5.18 / 4.62 /
# 4.62% at seed 2 (a border's first round is widened by it).
LEVEL_RADIUS = 16
PATH_LEVEL_NOISE = 0.5
SIGHT_LEVEL_NOISE = 0.1
# where the light level asks, sight rays may go to this many times the paths' most: those pixels
# are few (a highlight bright beside its surroundings; 709 of 43 200 on reflections at seed 1) and
# rays cheap. Reflections at seeds 0 / 1 / 2: 4.65 / 4.79 / 4.62% → 4.10 / 4.33 / 4.24%, splotch
# pixels 0.141 / 0.146 / 0.139% → 0.074 / 0.088 / 0.100%, +1–2 s of ~20; 8× gave what 4× did;
# glossy 3.29 → 3.27% (517 pixels).
SIGHT_LEVEL_FACTOR = 4
MAX_FACTOR = 8  # automatic glossy_max_samples: this many times the automatic glossy_samples


def moments(K: int) -> dict:
    """The arrays `glossy.reflect` fills for K camera points (see there)."""
    return {"paths": np.zeros((K, 3)), "seen": np.zeros((K, 3)), "path": np.zeros((K, 2)),
            "sight": np.zeros((K, 2)), "cut": np.zeros(K)}


def variance_of_mean(moments: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(K,) variance of the mean of n samples from their Σx, Σx² (K, 2); 0 where n < 2."""
    n = np.asarray(n, np.float64)
    s1, s2 = moments[:, 0], moments[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (s2 - s1 * s1 / n) / (n * (n - 1))
    return np.where(n >= 2, np.maximum(v, 0.0), 0.0)


def box_sum(a: np.ndarray, r: int) -> np.ndarray:
    """Sum of a (H, W) over the (2r + 1)² box around each pixel, cut off at the edges."""
    H, W = a.shape
    c = np.zeros((H + 1, W + 1))
    c[1:, 1:] = np.cumsum(np.cumsum(a, axis=0), axis=1)
    y0 = np.clip(np.arange(H) - r, 0, H)
    y1 = np.clip(np.arange(H) + r + 1, 0, H)
    x0 = np.clip(np.arange(W) - r, 0, W)
    x1 = np.clip(np.arange(W) + r + 1, 0, W)
    return c[y1][:, x1] - c[y0][:, x1] - c[y1][:, x0] + c[y0][:, x0]


def plan(luminance: np.ndarray, variance: np.ndarray, most: int, noise: float, level_noise: float,
         radius: int | None = None, level_radius: int | None = None, level_most: int | None = None
         ) -> np.ndarray:
    """How many times the first round's samples each pixel takes in all, (H, W) int, a power of
    two up to `most`: enough that the neighbourhood's relative standard error, √(Σ var / Σ lum²)
    over the box, falls to `noise`, and its mean standard error, √(Σ var / count), to
    `level_noise` times the light level around it — the mean luminance over the wider
    (2 level_radius + 1)² box (with f times the samples the variance of the mean is var / f);
    1 where the first round does. Every sum leaves the pixel itself out. The radii default to
    RADIUS and LEVEL_RADIUS; what the light level asks for may go up to `level_most` (default
    `most`)."""
    radius = RADIUS if radius is None else radius
    level_radius = LEVEL_RADIUS if level_radius is None else level_radius
    lum = np.maximum(luminance, 0.0)
    lum2, ones = lum * lum, np.ones(lum.shape)
    v, lum2 = box_sum(variance, radius) - variance, box_sum(lum2, radius) - lum2
    count = box_sum(ones, radius) - 1
    level = (box_sum(lum, level_radius) - lum) / np.maximum(box_sum(ones, level_radius) - 1, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        need = np.where(lum2 > 0, v / (noise * noise * lum2), 0.0)
        need_level = np.where((level > 0) & (count > 0), v / (level_noise * level) ** 2 / count, 0.0)
    level_most = most if level_most is None else level_most
    return np.maximum(_doublings(need, most), _doublings(need_level, level_most))


def _doublings(need: np.ndarray, most: int) -> np.ndarray:
    """The least power of two f ≥ need (≥ 1), capped at `most`."""
    f = np.ones(need.shape, np.int64)
    while True:  # a loop over doublings (at most log2(most)), vectorised over pixels
        up = (need > f) & (2 * f <= most)
        if not np.any(up):
            return f
        f[up] *= 2


def widened(border, width: int, height: int):
    """The first round's region for a render border: widened by the level's box, within the frame."""
    radius = max(RADIUS, LEVEL_RADIUS)
    x0, y0, x1, y1 = border
    return max(0, x0 - radius), max(0, y0 - radius), min(width, x1 + radius), min(height, y1 + radius)


def wanted(settings) -> bool:
    """Whether a render takes a second round: glossy bounces on, more paths allowed than the
    first round's, and a method whose tiles take their paths per camera point (mdlc's gather
    points share one cut per pixel: not yet)."""
    return (settings.glossy_bounces > 0 and settings.method != "mdlc"
            and (settings.glossy_max_samples or 0) > (settings.glossy_samples or 1))
