"""Brute force over N VPLs against the converged Cycles GI reference of the Cornell box.

    .venv/bin/python bench/gi_convergence.py [--configs 1000:0:0,10000:4:16,...]

Each config is LIGHTS:CLAMP:COMPENSATION (80% of the lights are VPLs, the scene's 4 bounces).
Against blend_scenes/references/cornell_box_gi.exr (128², Cycles 8192 spp), the reference's own
noise (from its JSON) subtracted: mean ratio and relative RMSE, one run per config.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
DEFAULT = ",".join(f"{n}:{c}" for n in (1000, 10000, 100000) for c in ("0:0", "4:0", "4:16"))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--configs", default=DEFAULT)
    a = p.parse_args(argv)
    import manylights_addon
    manylights_addon.register()
    import manylights as ml
    from manylights import exr
    from lightcuts_scaling import export
    ref_path = os.path.join(ROOT, "blend_scenes", "references", "cornell_box_gi.exr")
    meta = json.load(open(ref_path[:-4] + ".json"))
    ref = exr.read_pass(ref_path, "Combined")[..., :3].astype(np.float64).mean(-1)
    scene = export(os.path.join(ROOT, "blend_scenes", "cornell_box.blend"), meta["width"])
    print("| lights | clamp | compensation | VPLs | mean ratio | rel. RMSE | seconds |")
    print("|---|---|---|---|---|---|---|")
    for spec in a.configs.split(","):
        n, clamp, comp = spec.split(":")
        t0 = time.perf_counter()
        f = ml.render(scene,
                      ml.Settings(lights=int(n), bounces=meta["diffuse_bounces"], indirect_fraction=0.8,
                                         clamp=float(clamp), compensation=int(comp)))
        x = f.rgb.astype(np.float64).mean(-1)
        rmse = np.sqrt(max(np.mean((x - ref) ** 2) - meta["noise_mse_luminance"], 0)) / ref.mean()
        print(f"| {n} | {clamp} | {comp} | {f.stats['vpls']} | {x.mean() / ref.mean():.4f} | {100 * rmse:.2f}% | "
              f"{time.perf_counter() - t0:.1f} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
