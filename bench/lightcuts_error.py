"""Lightcuts' relative error against brute force over the same lights, per pixel.

    .venv/bin/python bench/lightcuts_error.py

The cases of tests/test_lightcuts.py: percentiles of |lightcuts − brute| / brute in luminance
over pixels whose cut stayed below the maximum, the share within ε and 2ε, how often the Error
AOV certificate holds, mean cut size and shadow rays — with lightcuts' cluster estimate (M·G at
the cluster's centroid) and with the paper's (M·G at its representative), same cuts otherwise.
"""
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))


def main():
    import manylights.lightcuts as lcm
    from scenes import cornell_scene
    from test_lightcuts import compare, many_points_scene
    cases = [("Cornell 48², 12K lights incl. VPLs", cornell_scene(48, 48), dict(lights=12000, bounces=2)),
             ("3000 point lights + pillars", many_points_scene(), dict(lights=3000)),
             ("3000 point lights, no pillars", many_points_scene(pillars=False), dict(lights=3000)),
             ("Cornell 32², 6K, ε 0.5%", cornell_scene(32, 32),
              dict(lights=6000, bounces=1, threshold=0.005)),
             ("Cornell 32², 6K, ε 5%", cornell_scene(32, 32), dict(lights=6000, bounces=1, threshold=0.05))]
    print("| case | estimate | p50 / p95 / p99 | ≤ ε | ≤ 2ε | certificate | mean cut | rays lc / brute |")
    print("|---|---|---|---|---|---|---|---|")
    for name, scene, kw in cases:
        for centroid in (True, False):
            lcm.CENTROID = centroid
            rel, cert, lc, br = compare(scene, **kw)
            eps = kw.get("threshold", 0.02)
            p = np.percentile(rel, [50, 95, 99]) * 100
            print(f"| {name} | {'centroid' if centroid else 'representative (paper)'} | "
                  f"{p[0]:.2f}% / {p[1]:.2f}% / {p[2]:.2f}% | {100 * np.mean(rel <= eps):.1f}% | "
                  f"{100 * np.mean(rel <= 2 * eps):.1f}% | {100 * cert.mean():.1f}% | "
                  f"{lc.cut_size[lc.cut_size > 0].mean():.0f} | {lc.stats['shadow_rays']} / {br.stats['shadow_rays']} |",
                  flush=True)
    lcm.CENTROID = True


if __name__ == "__main__":
    main()
