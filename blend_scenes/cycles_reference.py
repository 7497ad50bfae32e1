"""Converged Cycles references for the bundled scenes (and the tests' small scenes).

    .venv/bin/python blend_scenes/cycles_reference.py blend_scenes/cornell_box.blend \
        --samples 4096 --bounces 4 --resolution 128x128 -o blend_scenes/references/cornell_box_gi.exr

Every bundled scene has one at its own resolution and bounces, for the chart (bench/chart.py):

    for s in cornell_box kitchen tableau hall glossy dof_motion; do
        .venv/bin/python blend_scenes/cycles_reference.py blend_scenes/$s.blend --samples 2048 \
            -o blend_scenes/references/$s.exr; done

Settings that make Cycles comparable with Many Lights, pixel for pixel:
- a Gaussian pixel filter of width 0.01 px: Cycles then samples each pixel at its centre, as
  Many Lights does with one sample per pixel (the default 1.5 px Blackman-Harris filter blurs
  edges; the Box filter ignores the width and always averages over the whole pixel — measured);
- no adaptive sampling, no denoising, no light or sample clamping, caustics off;
- `bounces` sets diffuse bounces (0 = direct light only), glossy bounces are the scene's (capped
  by its total), max bounces their sum; Filter Glossy 0 (not modelled); transmission and volume
  bounces are 0, as the core models neither; transparent bounces Cycles' default 8 (alpha
  cut-outs let rays through; with 0 the references of the area-lit scenes came out darker:
  Cornell box 0.83%, reflections 0.45%, kitchen 0.29%).
The reference is rendered as two halves with different seeds; the EXR holds their mean, and the
JSON beside it records every setting, the render time, and the reference's own noise: the mean
squared error of the mean image, estimated as mean((A − B)²)/4 per channel-averaged pixel, so a
comparison can subtract it (E[(x − ref)²] = (x − truth)² + var(ref)).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def configure(scene, samples: int, seed: int, bounces: int, threads: int = 0, glossy: int = 0) -> dict:
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = samples
    c.seed = seed
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.pixel_filter_type = "GAUSSIAN"
    c.filter_width = 0.01
    c.max_bounces = bounces + glossy
    c.diffuse_bounces = bounces
    c.glossy_bounces = glossy
    c.transmission_bounces = 0
    c.volume_bounces = 0
    c.transparent_max_bounces = 8  # Cycles' default: alpha cut-outs let rays through
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.caustics_reflective = False
    c.caustics_refractive = False
    if threads:
        scene.render.threads_mode = "FIXED"
        scene.render.threads = threads
    return {"engine": "CYCLES", "device": "CPU", "samples": samples, "seed": seed, "adaptive_sampling": False,
            "denoising": False, "pixel_filter": "GAUSSIAN", "filter_width": 0.01,
            "max_bounces": bounces + glossy, "transparent_max_bounces": 8,
            "diffuse_bounces": bounces, "glossy_bounces": glossy, "clamp_direct": 0, "clamp_indirect": 0,
            "blender": bpy.app.version_string}


def render_channels(scene) -> dict:
    """Render the scene with its current engine through bpy.ops.render.render(write_still=True)
    to a multilayer EXR; every channel by its full name, (H, W) each, row 0 = top."""
    from manylights import exr
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # Blender 5: choose the kind of file first
        settings.media_type = "MULTI_LAYER_IMAGE"
    settings.file_format = "OPEN_EXR_MULTILAYER"
    settings.color_depth = "32"
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "render.exr")
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        return {"Combined": exr.read_pass(path, "Combined"), "channels": exr.read(path)}


def render_to_array(scene) -> np.ndarray:
    """Combined RGBA (H, W, 4) of a render with the scene's current engine, row 0 = top."""
    return render_channels(scene)["Combined"]


def render_cycles(scene, samples: int, seed: int = 0, bounces: int = 0,
                  glossy: int = 0) -> tuple[np.ndarray, dict]:
    meta = configure(scene, samples, seed, bounces, glossy=glossy)
    t0 = time.perf_counter()
    img = render_to_array(scene)
    meta["seconds"] = round(time.perf_counter() - t0, 3)
    meta["width"], meta["height"] = img.shape[1], img.shape[0]
    return img, meta


def scene_bounces(scene) -> int:
    """The scene's diffuse bounces as Many Lights reads them: diffuse, capped by the total."""
    return int(min(scene.cycles.diffuse_bounces, scene.cycles.max_bounces))


def scene_glossy_bounces(scene) -> int:
    """The scene's glossy bounces as Many Lights reads them: glossy, capped by the total."""
    return int(min(scene.cycles.glossy_bounces, scene.cycles.max_bounces))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--samples", type=int, default=4096)
    p.add_argument("--bounces", type=int, default=None,
                   help="diffuse bounces (default: the scene's own Light Paths, diffuse capped by total)")
    p.add_argument("--glossy-bounces", type=int, default=None,
                   help="glossy bounces (default: the scene's own, glossy capped by total)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resolution", default=None, help="WxH")
    a = p.parse_args(argv)
    sys.path.insert(0, os.path.dirname(HERE))
    from manylights import exr
    from manylights.frame import Frame
    try:  # files saved with Many Lights as their engine open quietly when it is registered
        import manylights_addon
        manylights_addon.register()
    except Exception:  # noqa: BLE001 - Cycles renders the file either way
        pass
    bpy.ops.wm.open_mainfile(filepath=os.path.abspath(a.scene), load_ui=False)
    scene = bpy.context.scene
    if a.resolution:
        scene.render.resolution_x, scene.render.resolution_y = (int(v) for v in a.resolution.split("x"))
        scene.render.resolution_percentage = 100
    bounces = a.bounces if a.bounces is not None else scene_bounces(scene)
    glossy = a.glossy_bounces if a.glossy_bounces is not None else scene_glossy_bounces(scene)
    half_a, meta = render_cycles(scene, a.samples // 2, a.seed, bounces, glossy)
    half_b, meta_b = render_cycles(scene, a.samples // 2, a.seed + 1, bounces, glossy)
    img = (half_a + half_b) / 2
    meta["samples"] = 2 * (a.samples // 2)
    meta["seeds"] = [a.seed, a.seed + 1]
    meta["seconds"] = round(meta["seconds"] + meta_b["seconds"], 3)
    diff = half_a[..., :3].mean(-1) - half_b[..., :3].mean(-1)
    meta["noise_mse_luminance"] = float(np.mean(diff ** 2) / 4)
    meta["mean_luminance"] = float(img[..., :3].mean())
    h, w = img.shape[:2]
    f = Frame(img[..., :3].copy(), img[..., 3].copy(), np.zeros((h, w), np.float32),
              np.zeros((h, w), np.float32))
    exr.write(a.output, f)
    meta["scene"] = os.path.basename(a.scene)
    with open(os.path.splitext(a.output)[0] + ".json", "w") as fh:
        json.dump(meta, fh, indent=2)
    print(f"wrote {a.output} ({w}x{h}, {a.samples} spp, {meta['seconds']} s)")


if __name__ == "__main__":
    main()
