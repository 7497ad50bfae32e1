"""MRCS against brute force at 100K lights: time and relative RMSE against rows and columns.

    .venv/bin/python bench/mrcs_sweep.py [--resolution 256] [--lights 100000] [--bounces 0]

The Cornell box (blend_scenes/cornell_box.blend) at its own 256² by default, direct light (its
area light as N oriented lights; --bounces 1 adds VPLs, clamped at --clamp), brute force once,
then MRCS for every (rows, columns) pair, all in one process. MRCS is a per-image method: its
speed-up grows with the pixel count (rows cost r × lights, columns c × pixels), so the
resolution is part of every figure it prints. Time is
split into rows (computing the reduced matrix), clustering, and columns (the rest of the render).
Writes bench/results/mrcs_sweep.csv and prints a markdown table.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=256)
    p.add_argument("--lights", type=int, default=100000)
    p.add_argument("--bounces", type=int, default=0)
    p.add_argument("--clamp", type=float, default=4.0)
    p.add_argument("--out", default="mrcs_sweep", help="results file name (bench/results/<out>.csv)")
    p.add_argument("--rows", default="100,300,900")
    p.add_argument("--columns", default="100,300,900,3000")
    a = p.parse_args(argv)
    import manylights_addon
    manylights_addon.register()
    import manylights as ml
    from manylights.lighttree import LUMA
    from lightcuts_scaling import export
    scene = export(os.path.join(os.path.dirname(HERE), "blend_scenes", "cornell_box.blend"), a.resolution)
    t0 = time.perf_counter()
    kw = dict(lights=a.lights, bounces=a.bounces, clamp=a.clamp if a.bounces else 0.0)
    brute = ml.render(scene, ml.Settings(method="brute", **kw))
    t_brute = time.perf_counter() - t0
    ref = brute.rgb.astype(np.float64) @ LUMA
    rows_out = []
    for r in (int(x) for x in a.rows.split(",")):
        for c in (int(x) for x in a.columns.split(",")):
            t0 = time.perf_counter()
            m = ml.render(scene, ml.Settings(method="mrcs", rows=r, columns=c, **kw))
            t = time.perf_counter() - t0
            x = m.rgb.astype(np.float64) @ LUMA
            st = m.stats
            row = {"rows": r, "columns": c, "seconds": round(t, 3), "rows_s": st["mrcs_rows_seconds"],
                   "cluster_s": st["mrcs_cluster_seconds"],
                   "columns_s": round(t - st["mrcs_rows_seconds"] - st["mrcs_cluster_seconds"], 3),
                   "speedup": round(t_brute / t, 1),
                   "rel_rmse": round(float(np.sqrt(np.mean((x - ref) ** 2)) / ref.mean()), 5)}
            rows_out.append(row)
            print(row, flush=True)
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", a.out + ".csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows_out[0]))
        w.writeheader()
        w.writerows(rows_out)
    light = "direct light" if not a.bounces else f"{a.bounces} bounce(s), VPLs clamped at {a.clamp}"
    print(f"\nCornell box {scene.width}x{scene.height}, {brute.stats['lights']} lights ({light}), brute force {t_brute:.1f} s")
    print("| rows | columns | s | rows s | clustering s | columns s | speed-up | rel. RMSE |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows_out:
        print(f"| {r['rows']} | {r['columns']} | {r['seconds']} | {r['rows_s']} | {r['cluster_s']} | {r['columns_s']} | "
              f"{r['speedup']}× | {100 * r['rel_rmse']:.2f}% |")


if __name__ == "__main__":
    sys.exit(main())
