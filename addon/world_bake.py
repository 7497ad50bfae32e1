"""Let Blender evaluate a world node tree the core does not read directly (Sky Texture,
gradients, mixes, node groups …) into an equirectangular radiance map.

A render engine cannot start another render from inside its own, so the world is written to a
scratch .blend and a second Blender process renders it with Cycles through a panoramic
equirectangular camera at the origin, rotated so that the image follows Blender's (and the
core's) equirectangular convention: u = 0.5 − atan2(y, x)/2π, v = 0.5 + asin(z)/π, row 0 at +Z
(checked against a world that shows its own Generated coordinate). The Box pixel filter averages
each texel over its whole solid angle, so a sun disc smaller than a texel keeps its energy.
The map is cached per process by a fingerprint of the node tree: an animation bakes once.

What the camera sees of the world is rendered by the same child too, when asked (`view`): the
scene's camera, world only, one sample at each pixel's centre (Gaussian filter of 0.01 px, as the
references are rendered). Looked up in the map instead, a sky's horizon seen through a window
was blurred across two rows of pixels (a texel is 0.35°, a pixel of the bundled kitchen 0.2°):
72 and 49 pixels off by more than half the image's mean, most of its splotches. Cached by the
tree and the view: a moving camera renders one per frame.

This file is also the child's script:
`python world_bake.py BLEND WORLD OUT.exr WIDTH SAMPLES [VIEW_JSON VIEW_OUT.exr]` (WIDTH 0: the
view only), or `blender --background --python world_bake.py -- …` inside Blender proper.
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

WIDTH = 1024  # texels around; 0.35° each, finer than Blender's sun disc (0.545°)
SAMPLES = 16
REFINE_SAMPLES = 4096
TIMEOUT = 300  # seconds; a world that takes longer is reported, not waited for forever
_cache: dict[str, np.ndarray] = {}


class BakeError(RuntimeError):
    pass


def _value(v):
    if hasattr(v, "__len__") and not isinstance(v, str):
        return tuple(_value(x) for x in v)
    if isinstance(v, float):
        return round(v, 7)
    return v


def fingerprint(tree, _seen=None) -> str:
    """A digest of everything in a node tree that changes what it shows."""
    seen = set() if _seen is None else _seen
    parts = []
    for node in sorted(tree.nodes, key=lambda n: n.name):
        parts.append((node.bl_idname, node.name))
        for prop in node.bl_rna.properties:
            if prop.is_readonly and prop.type != "POINTER":
                continue
            val = getattr(node, prop.identifier, None)
            if prop.type in {"BOOLEAN", "INT", "FLOAT", "STRING", "ENUM"}:
                parts.append((prop.identifier, _value(val)))
            elif prop.type == "POINTER" and val is not None:
                if prop.identifier == "image":
                    parts.append(("image", val.name, val.filepath, val.packed_file is not None,
                                  tuple(val.size)))
                elif prop.identifier == "node_tree" and val.name not in seen:
                    seen.add(val.name)
                    parts.append(("group", val.name, fingerprint(val, seen)))
                elif prop.identifier == "color_ramp":
                    parts.append(("ramp", val.interpolation,
                                  tuple((_value(e.position), _value(e.color)) for e in val.elements)))
        for sock in node.inputs:
            if hasattr(sock, "default_value"):
                parts.append((sock.identifier, _value(sock.default_value), sock.is_linked))
    for link in tree.links:
        parts.append((link.from_node.name, link.from_socket.identifier, link.to_node.name,
                      link.to_socket.identifier, link.is_muted))
    return hashlib.sha1(repr(parts).encode()).hexdigest()


def _command(script: str, args: list[str]) -> list[str]:
    import bpy
    binary = bpy.app.binary_path
    if binary and os.path.basename(binary).lower().startswith("blender"):
        return [binary, "--background", "--factory-startup", "--python-exit-code", "1",
                "--python", script, "--", *args]
    return [sys.executable, script, *args]  # the bpy module: any Python that imports bpy


def view_of(camera, width: int, height: int) -> dict:
    """The view spec the child renders the world through: a core Camera and the frame's size."""
    return {"matrix": np.asarray(camera.matrix, float).tolist(), "type": camera.type, "lens": camera.lens,
            "sensor_width": camera.sensor_width, "sensor_height": camera.sensor_height,
            "sensor_fit": camera.sensor_fit, "ortho_scale": camera.ortho_scale, "shift_x": camera.shift_x,
            "shift_y": camera.shift_y, "width": int(width), "height": int(height)}


def bake(world, width: int = WIDTH, samples: int = SAMPLES, view: dict | None = None):
    """(width/2, width, 3) float32 radiance of `world` (row 0 at +Z); with `view` (`view_of`)
    also (map, (height, width, 3) what the camera sees of it, row 0 at the top). Raises
    BakeError."""
    key = f"{fingerprint(world.node_tree)}:{width}:{samples}"
    vkey = None if view is None else key + ":" + json.dumps(view, sort_keys=True)
    todo_map, todo_view = key not in _cache, vkey is not None and vkey not in _cache
    if todo_map or todo_view:
        env, plate = _run(world, width if todo_map else 0, samples, view if todo_view else None)
        if todo_map:
            _cache[key] = env
        if todo_view:
            _cache[vkey] = plate
    return _cache[key] if view is None else (_cache[key], _cache[vkey])


def _run(world, width, samples, view):
    import bpy
    with tempfile.TemporaryDirectory(prefix="manylights-world-") as tmp:
        blend, out = os.path.join(tmp, "world.blend"), os.path.join(tmp, "world.exr")
        vout = os.path.join(tmp, "view.exr")
        bpy.data.libraries.write(blend, {world}, path_remap="ABSOLUTE", fake_user=True)
        args = [blend, world.name, out, str(width), str(samples)]
        if view is not None:
            args += [json.dumps(view), vout]
        cmd = _command(os.path.abspath(__file__), args)
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT,
                                  env={**os.environ, "PYTHONNOUSERSITE": "1"})
        except subprocess.TimeoutExpired as e:
            raise BakeError(f"evaluating the world took longer than {TIMEOUT} s") from e
        except OSError as e:
            raise BakeError(f"could not start Blender to evaluate the world: {e}") from e
        missing = (width and not os.path.exists(out)) or (view is not None and not os.path.exists(vout))
        if proc.returncode != 0 or missing:
            lines = [ln for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
            raise BakeError("evaluating the world failed: "
                            + (lines[-1] if lines else f"exit {proc.returncode}"))
        from manylights import exr

        def read(path):
            img = exr.read_pass(path, "Combined")[..., :3]
            return np.nan_to_num(np.maximum(img, 0.0), nan=0.0, posinf=0.0).astype(np.float32)
        return (read(out) if width else None), (read(vout) if view is not None else None)


def _child(argv: list[str]) -> None:
    import bpy
    blend, name, out, width, samples = argv[0], argv[1], argv[2], int(argv[3]), int(argv[4])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with bpy.data.libraries.load(blend) as (_src, dst):
        dst.worlds = [name]
    scene = bpy.context.scene
    scene.world = dst.worlds[0]
    if width:
        _render_map(bpy, scene, out, width, samples)
    if len(argv) > 6:
        _render_view(bpy, scene, json.loads(argv[5]), argv[6])


def _common(bpy, scene, out, samples, pixel_filter):
    r = scene.render
    r.engine = "CYCLES"
    r.film_transparent = False
    r.use_border = False
    c = scene.cycles
    c.device = "CPU"
    c.samples = samples
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.pixel_filter_type = pixel_filter
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    settings = r.image_settings
    if hasattr(settings, "media_type"):
        settings.media_type = "IMAGE"
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.color_mode = "RGB"
    r.filepath = out


def _render_view(bpy, scene, view, out):
    """The world through the scene's camera, at the pixels' centres."""
    import mathutils
    cam = bpy.data.cameras.new("View")
    cam.type = view["type"]
    cam.lens, cam.sensor_width, cam.sensor_height = view["lens"], view["sensor_width"], view["sensor_height"]
    cam.sensor_fit, cam.ortho_scale = view["sensor_fit"], view["ortho_scale"]
    cam.shift_x, cam.shift_y = view["shift_x"], view["shift_y"]
    ob = bpy.data.objects.new("View", cam)
    ob.matrix_world = mathutils.Matrix(view["matrix"])  # rows
    scene.collection.objects.link(ob)
    scene.camera = ob
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = view["width"], view["height"], 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    _common(bpy, scene, out, 1, "GAUSSIAN")
    scene.cycles.filter_width = 0.01  # Cycles' own width (render.filter_size is not read by Cycles)
    bpy.ops.render.render(write_still=True)


def _render_map(bpy, scene, out, width, samples):
    import math
    cam = bpy.data.cameras.new("Pano")
    cam.type = "PANO"
    if hasattr(cam, "panorama_type"):
        cam.panorama_type = "EQUIRECTANGULAR"
    else:  # Blender < 4 kept it in Cycles' settings
        cam.cycles.panorama_type = "EQUIRECTANGULAR"
    ob = bpy.data.objects.new("Pano", cam)
    ob.rotation_euler = (math.pi / 2, 0.0, -math.pi / 2)  # Blender's equirect convention
    scene.collection.objects.link(ob)
    scene.camera = ob
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, width // 2, 100
    _common(bpy, scene, out, samples, "BOX")
    bpy.ops.render.render(write_still=True)
    _refine_small_bright_region(bpy, scene, out)


def _refine_small_bright_region(bpy, scene, out):
    """A sun disc covers a few texels: a few samples per texel leave its energy off by several
    per cent (measured: the Sky Texture's sun 5% low at 16 spp). Render the bounding box of the
    texels above 1/1000 of the brightest once more, at REFINE_SAMPLES, when it is small."""
    import numpy as np
    r = scene.render
    w, h = r.resolution_x, r.resolution_y
    img = bpy.data.images.load(out)
    px = np.empty(w * h * img.channels, np.float32)
    img.pixels.foreach_get(px)
    px = px.reshape(h, w, img.channels)[..., :3]  # row 0 = bottom here
    lum = px.mean(axis=2)
    peak = float(lum.max())
    if not np.isfinite(peak) or peak <= 0:
        return
    rows, cols = np.nonzero(lum > 1e-3 * peak)
    pad = 4
    y0, y1 = max(rows.min() - pad, 0), min(rows.max() + pad + 1, h)
    x0, x1 = max(cols.min() - pad, 0), min(cols.max() + pad + 1, w)
    if (y1 - y0) * (x1 - x0) > 0.01 * w * h:
        return  # not a small bright source: the first pass is enough
    r.use_border, r.use_crop_to_border = True, True
    r.border_min_x, r.border_max_x = x0 / w, x1 / w
    r.border_min_y, r.border_max_y = y0 / h, y1 / h
    scene.cycles.samples = REFINE_SAMPLES
    part_path = out[:-4] + "_part.exr"
    r.filepath = part_path
    bpy.ops.render.render(write_still=True)
    part = bpy.data.images.load(part_path)
    pw, ph = part.size
    buf = np.empty(pw * ph * part.channels, np.float32)
    part.pixels.foreach_get(buf)
    buf = buf.reshape(ph, pw, part.channels)[..., :3]
    # Blender truncates border × resolution to whole pixels, as the engine's border code does.
    bx, by = int(r.border_min_x * w), int(r.border_min_y * h)
    full = np.empty((h, w, 4), np.float32)
    full[..., :3], full[..., 3] = px, 1.0
    full[by:by + ph, bx:bx + pw, :3] = buf
    img.pixels.foreach_set(full.ravel())
    img.filepath_raw = out
    img.file_format = "OPEN_EXR"
    img.save()


if __name__ == "__main__":
    _child(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])
    sys.stdout.flush()
    os._exit(0)  # bpy 4.2 can crash at interpreter exit after a render
