"""Brute-force shadow rays per second beside raw embreex occlusion throughput for the same rays.

    .venv/bin/python bench/brute_throughput.py [--resolution 128] [--lights 10000] [--repeats 3]

The Cornell box (blend_scenes/cornell_box.blend, direct light, its area light as N oriented
lights) is rendered by brute force; then the very same shadow rays (recorded from one more render,
same origins, directions and lengths) are cast by embreex alone, in batches of 4M split over the
same number of threads. The ratio is the cost of everything that is not Embree. Each
figure is the median of --repeats runs, measured side by side in one process. Writes a CSV line
to bench/results/brute_throughput.csv.
"""
from __future__ import annotations

import argparse
import csv
import os
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def load_scene(resolution: int):
    import bpy
    import manylights_addon
    from manylights_addon import export
    manylights_addon.register()
    bpy.ops.wm.open_mainfile(filepath=os.path.join(ROOT, "blend_scenes", "cornell_box.blend"))
    scene = bpy.context.scene
    scene.render.resolution_x = scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    return export.export(bpy.context.evaluated_depsgraph_get())


def same_rays(scene, lights: int):
    """The shadow rays brute force casts: one more render whose Tracer records every occlusion
    query (origins, directions, lengths) while answering it. Returns (tracer, o, d, t)."""
    import manylights as ml
    from manylights import tracer as tracer_mod
    render_mod = sys.modules["manylights.render"]
    batches = []

    class Recording(tracer_mod.Tracer):
        def occluded(self, origins, directions, tmax, parallel=True):
            batches.append((np.array(origins, np.float32), np.array(directions, np.float32),
                            np.array(tmax, np.float32)))
            return super().occluded(origins, directions, tmax, parallel)

        def close(self):  # keep the pool: the bench reuses this tracer
            pass

    made = []
    render_mod.Tracer = lambda *a, **k: made.append(Recording(*a, **k)) or made[-1]
    try:
        ml.render(scene, ml.Settings(method="brute", lights=lights, bounces=0, threads=1))
    finally:
        render_mod.Tracer = tracer_mod.Tracer
    tracer = tracer_mod.Tracer(scene.vertices, scene.size)
    o, d, t = (np.concatenate([b[i] for b in batches]) for i in range(3))
    return tracer, o, d, t


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=128)
    p.add_argument("--lights", type=int, default=10000)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args(argv)
    import manylights as ml
    from manylights import tracer as tracer_mod
    scene = load_scene(a.resolution)
    brute_rates, rays = [], 0
    for _ in range(a.repeats):
        f = ml.render(scene, ml.Settings(method="brute", lights=a.lights, bounces=0))
        rays = f.stats["shadow_rays"]
        brute_rates.append(rays / f.stats["seconds"])
    tracer, o, d, t = same_rays(scene, a.lights)
    assert len(o) == rays, (len(o), rays)
    raw_rates = []
    batch = 1 << 22
    old_chunk = tracer_mod.CHUNK
    tracer_mod.CHUNK = batch // tracer.threads  # one chunk per core per batch
    try:
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            for i in range(0, len(o), batch):
                tracer.occluded(o[i:i + batch], d[i:i + batch], t[i:i + batch])
            raw_rates.append(len(o) / (time.perf_counter() - t0))
    finally:
        tracer_mod.CHUNK = old_chunk
    brute, raw = statistics.median(brute_rates), statistics.median(raw_rates)
    row = {"date": time.strftime("%Y-%m-%d %H:%M"), "resolution": a.resolution, "lights": a.lights,
           "shadow_rays": rays, "brute_rays_per_s": round(brute), "embree_rays_per_s": round(raw),
           "ratio": round(raw / brute, 2), "threads": tracer.threads, "repeats": a.repeats}
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    path = os.path.join(HERE, "results", "brute_throughput.csv")
    new = not os.path.exists(path)
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(row))
        if new:
            w.writeheader()
        w.writerow(row)
    print(f"Cornell box {a.resolution}x{a.resolution}, {a.lights} lights, {rays / 1e6:.1f}M shadow rays, "
          f"{tracer.threads} threads, median of {a.repeats}:")
    print(f"  brute force  {brute / 1e6:7.2f} M shadow rays/s (whole render)")
    print(f"  embreex only {raw / 1e6:7.2f} M rays/s (same rays, 4M per batch)")
    print(f"  ratio {raw / brute:.2f}: the cost of everything that is not Embree")


if __name__ == "__main__":
    sys.exit(main())
