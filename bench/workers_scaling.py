"""Lightcuts' speed-up against worker processes, on the Cornell box at its own 256², in one run.

    .venv/bin/python bench/workers_scaling.py [--lights 100000] [--bounces 4] [--workers 1,2,4,8]

One process on one core (threads=1, no workers), then 2, 4, 8 worker processes — more than this
machine's cores, which they share, so past the core count the wall time shows what each extra
worker costs (its interpreter, its own Embree scene and light trees, the tiles' imbalance), not
a speed-up. From t(1) and t(2) on two cores: the serial part s = 2 t(2) − t(1) (lights, trees,
start-up, the last tile), and Amdahl's prediction for n cores, t(1) / (s + (t(1) − s) / n).
Writes bench/results/workers_scaling.md.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from lightcuts_scaling import export  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lights", type=int, default=100_000)
    p.add_argument("--bounces", type=int, default=4)
    p.add_argument("--workers", default="1,2,4,8")
    a = p.parse_args(argv)
    import manylights as ml
    scene = export(os.path.join(os.path.dirname(HERE), "blend_scenes", "cornell_box.blend"), 256)
    rows = []
    for n in map(int, a.workers.split(",")):
        st = ml.Settings(method="lightcuts", lights=a.lights, bounces=a.bounces, clamp=0.0, compensation=0,
                         threads=n, processes=n > 1)
        t0 = time.perf_counter()
        f = ml.render(scene, st)
        t = time.perf_counter() - t0
        rows.append((n, t, f.stats["processes"], f.stats["mean_cut_size"]))
        print(rows[-1], flush=True)
    t1 = rows[0][1]
    t2 = next(t for n, t, _, _ in rows if n == 2)
    serial = max(2 * t2 - t1, 0.0)
    md = [f"Cornell box 256², lightcuts ε 2%, {a.lights:,} lights, {a.bounces} bounces, unclamped; this machine "
          f"has {os.cpu_count()} cores. Command: `.venv/bin/python bench/workers_scaling.py`.", "",
          "| workers | seconds | speed-up over one core | mean cut |", "|---|---|---|---|"]
    md += [f"| {n if p else '1 (one process)'} | {t:.2f} | {t1 / t:.2f}× | {c:.0f} |" for n, t, p, c in rows]
    md += ["", f"Serial part from t(1), t(2): {serial:.2f} s of {t1:.2f} s; Amdahl's prediction: "
           + ", ".join(f"{k} cores {t1 / (serial + (t1 - serial) / k):.1f}×" for k in (4, 8, 16, 32))]
    out = os.path.join(HERE, "results", "workers_scaling.md")
    with open(out, "w") as fh:
        fh.write("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    sys.exit(main())
