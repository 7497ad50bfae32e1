"""Two revisions of the core on the same exported scenes, render after render, at the defaults.

    .venv/bin/python bench/side_by_side.py --old REV [--new REV] [--scenes textured,glossy]
                                           [--repeat 2] [--seed 0] [--method mdlc] [--out side_by_side]

Each scene is exported once through the add-on (bpy, every Many Lights setting reset to what a
new user gets, the Film filter as its reference was rendered), pickled, and rendered by the core
of each revision — `git archive` of `core/` into a temporary directory, so a working tree being
edited cannot leak into it (worker processes import the files when each render starts) —
alternating old and new, each render in its own process. --new defaults to the working tree's
core. Per render: seconds, mean cut, relative RMSE against the committed converged Cycles
reference (its noise subtracted), HDR-FLIP, the share of pixels off by more than half the mean,
and the image's mean over the reference's. Writes bench/results/OUT.csv and .md.
"""
from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from chart import write_csv  # noqa: E402

RENDER = r"""
import json, pickle, sys, time, dataclasses
import numpy as np
import manylights
from chart import GREY, rel_rmse
from settings_chart import flip_error, load_reference, splotches
scene, settings = pickle.load(open(sys.argv[1], "rb"))
settings = dataclasses.replace(settings, seed=int(sys.argv[2]))
if sys.argv[4:]:  # a method chosen by hand, the rest at the defaults
    settings = dataclasses.replace(settings, method=sys.argv[4])
t0 = time.perf_counter()
frame = manylights.render(scene, settings)
seconds = time.perf_counter() - t0
img = frame.rgb.astype(np.float64)
ref, meta = load_reference(sys.argv[3])
print(json.dumps({"seconds": round(seconds, 2), "mean_cut": round(float(frame.stats["mean_cut_size"]), 1),
                  "method": frame.stats["method"],
                  "rel_rmse": rel_rmse(img @ GREY, ref @ GREY, meta["noise_mse_luminance"]),
                  "flip": flip_error(ref, img), "splotches": splotches(img, ref),
                  "mean": float(img.mean() / ref.mean())}))
"""


def export(name: str, path: str) -> None:
    """Pickle (Scene, Settings) of a bundled scene at the defaults, through the add-on."""
    import bpy
    from manylights_addon import export as ex
    from manylights_addon.properties import core_settings
    from settings_chart import RESET, film_as_reference, load_reference
    bpy.ops.wm.open_mainfile(filepath=os.path.join(ROOT, "blend_scenes", f"{name}.blend"))
    scene = bpy.context.scene
    scene.render.resolution_percentage = 100
    scene.render.engine = "MANYLIGHTS"
    film_as_reference(scene, load_reference(name)[1])
    for prop in RESET:
        scene.manylights.property_unset(prop)

    class Engine:  # what export needs of a RenderEngine: reports and motion steps
        def report(self, kind, text):
            print(text)

        def frame_set(self, frame, subframe=0.0):
            bpy.context.scene.frame_set(frame, subframe=subframe)

    out = ex.export(bpy.context.evaluated_depsgraph_get(), Engine())
    with open(path, "wb") as fh:
        pickle.dump((out, core_settings(scene)), fh)


def core_of(rev: str | None, into: str) -> str:
    """A directory holding `manylights` as the core of revision `rev` (None: the working tree's)."""
    os.makedirs(into)
    if rev is None:
        os.symlink(os.path.join(ROOT, "core"), os.path.join(into, "manylights"))
    else:
        archive = subprocess.run(["git", "-C", ROOT, "archive", rev, "core"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", into], input=archive, check=True)
        os.rename(os.path.join(into, "core"), os.path.join(into, "manylights"))
    return into


def write(rows, name):
    out = os.path.join(HERE, "results", name)
    write_csv(rows, out + ".csv")
    md = ["Two cores on the same exports at the defaults, render after render, each in its own process; "
          "this machine (2 cores).", "",
          "| scene | core | seed | method | s | mean cut | rel. RMSE | HDR-FLIP | splotch px | mean / ref |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {r['scene']} | {r['core']} | {r['seed']} | {r['method']} | {r['seconds']:.1f} | "
           f"{r['mean_cut']} | {100 * r['rel_rmse']:.2f}% | {r['flip']:.4f} | {100 * r['splotches']:.3f}% | "
           f"{r['mean']:.4f} |"
           for r in rows]
    with open(out + ".md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    print("\n".join(md))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--old", required=True, help="a git revision")
    p.add_argument("--new", default=None, help="a git revision (default: the working tree's core)")
    p.add_argument("--scenes", default="textured,glossy,reflections")
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--method", default=None, help="one method for every render (default: automatic)")
    p.add_argument("--out", default="side_by_side", help="results file name in bench/results (no suffix)")
    a = p.parse_args(argv)
    import manylights_addon
    manylights_addon.register()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cores = {k: core_of(rev, os.path.join(tmp, k)) for k, rev in (("old", a.old), ("new", a.new))}
        labels = {"old": a.old, "new": a.new or "working tree"}
        for name in a.scenes.split(","):
            path = os.path.join(tmp, f"{name}.pkl")
            export(name, path)
            for _ in range(a.repeat):
                for which in ("old", "new"):
                    env = dict(os.environ, PYTHONPATH=os.pathsep.join([cores[which], HERE]))  # workers too
                    args = [path, str(a.seed), name] + ([a.method] if a.method else [])
                    r = subprocess.run([sys.executable, "-c", RENDER, *args], env=env,
                                       capture_output=True, text=True)
                    if r.returncode:
                        sys.exit(f"{name} ({which}): {r.stderr.strip().splitlines()[-1]}")
                    row = {"scene": name, "core": labels[which], "seed": a.seed,
                           **json.loads(r.stdout.strip().splitlines()[-1])}
                    rows.append(row)
                    print(row, flush=True)
            write(rows, a.out)


if __name__ == "__main__":
    sys.exit(main())
