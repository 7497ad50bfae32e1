"""`manylights render SCENE.blend …`: open a .blend with the bpy module and render it through the
same engine code path as F12, then write a multilayer EXR (and optionally a PNG preview).

Flags left out take the scene's own settings (scene.manylights, and Light Paths for bounces).
Exit codes: 0 done, 1 the render failed, 2 bad arguments or input.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import time


class UserError(Exception):
    pass


def _resolution(text: str):
    try:
        w, h = text.lower().split("x")
        w, h = int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, e.g. 320x240, got {text!r}") from None
    if w < 1 or h < 1 or w > 65536 or h > 65536:
        raise argparse.ArgumentTypeError(f"resolution {text} is out of range")
    return w, h


def _positive(kind):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}")
        return v
    return parse


def _non_negative(kind):
    what = "a whole number" if kind is int else "a number"

    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what} (or auto where allowed), got {text!r}") \
                from None
        if not v >= 0:
            raise argparse.ArgumentTypeError(f"must be 0 or more, got {text}")
        return v
    return parse


_non_negative_int = _non_negative(int)
_non_negative_float = _non_negative(float)


def _auto_or(parse):
    """'auto', or a value `parse` accepts."""
    def parse_auto(text):
        return "auto" if text.strip().lower() == "auto" else parse(text)
    return parse_auto


def _share(text):
    v = _non_negative_float(text)
    if not v < 1:
        raise argparse.ArgumentTypeError(f"must be in [0, 1), got {text}")
    return v


# flag → (the scene.manylights property, its automatic switch or None)
SCENE_FLAGS = {"threshold": ("threshold", None), "max_cut": ("max_cut", None),
               "lights": ("light_budget", "use_auto_lights"), "bounces": ("bounces", None),
               "glossy_bounces": ("glossy_bounces", None),
               "glossy_samples": ("glossy_samples", "use_auto_glossy_samples"),
               "glossy_max_samples": ("glossy_max_samples", "use_auto_glossy_max_samples"),
               "indirect_share": ("indirect_fraction", "use_auto_indirect_fraction"),
               "clamp": ("clamp", "use_auto_clamp"),
               "compensation": ("compensation", "use_auto_compensation"),
               "rows": ("rows", None), "columns": ("columns", None),
               "samples": ("samples", "use_auto_samples"),
               "seed": ("seed", None)}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        sys.stderr.write(f"manylights: error: {message}\n")
        sys.exit(2)


def parser() -> argparse.ArgumentParser:
    from manylights import METHODS  # the core only (no Blender): which methods exist
    methods = ", ".join(["auto", *METHODS])
    p = _Parser(prog="manylights", description="Render .blend files with Many Lights.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("render", help="render a .blend file to a multilayer EXR")
    r.add_argument("scene", help="the .blend file")
    r.add_argument("-o", "--output", help="output EXR (default: SCENE.exr beside the .blend)")
    r.add_argument("--method", help=f"one of: {methods} (auto: mdlc with depth of field or motion "
                                        "blur, else lightcuts or, where its pilot fails, mrcs)")
    r.add_argument("--threshold", type=_positive(float), help="lightcuts error threshold (default 0.02)")
    r.add_argument("--max-cut", type=_positive(int), help="lightcuts maximum cut size (default 1000)")
    r.add_argument("--lights", type=_auto_or(_positive(int)), help="total point-light budget, or auto")
    r.add_argument("--bounces", type=_non_negative_int, help="indirect diffuse bounces (0 = direct only)")
    r.add_argument("--glossy-bounces", type=_non_negative_int,
                   help="glossy bounces of reflections (0 = reflections of direct light only)")
    r.add_argument("--glossy-samples", type=_auto_or(_positive(int)),
                   help="reflection paths per glossy point, or auto")
    r.add_argument("--glossy-max-samples", type=_auto_or(_positive(int)),
                   help="up to this many where a pixel's reflections are noisy (glossy samples or "
                        "fewer: off), or auto")
    r.add_argument("--indirect-share", type=_auto_or(_share), help="share of the budget for VPLs, or auto")
    r.add_argument("--clamp", type=_auto_or(_non_negative_float),
                   help="largest cos/d² (1/m²) of one VPL (0 = off), or auto")
    r.add_argument("--compensation", type=_auto_or(_non_negative_int),
                   help="bias compensation rays per pixel (0 = off), or auto")
    r.add_argument("--rows", type=_positive(int), help="MRCS rows")
    r.add_argument("--columns", type=_positive(int), help="MRCS columns")
    r.add_argument("--samples", type=_auto_or(_positive(int)),
                   help="gather samples per pixel, or auto (1; multidimensional lightcuts 32)")
    r.add_argument("--resolution", type=_resolution, help="WIDTHxHEIGHT (at 100%%)")
    r.add_argument("--frame", type=int, help="frame number")
    r.add_argument("--seed", type=_non_negative_int, help="random seed")
    r.add_argument("--stats", help="write render statistics as JSON to this file")
    r.add_argument("--preview", help="also write a PNG preview (the scene's colour management)")
    return p


def _progress_bar():
    """tqdm on a terminal, nothing otherwise."""
    if not sys.stderr.isatty():
        return None, lambda: None
    try:
        from tqdm import tqdm
    except ImportError:
        return None, lambda: None
    bar = tqdm(total=100, unit="%", desc="rendering", leave=False, file=sys.stderr,
               bar_format="{desc} {bar} {n:.0f}% [{elapsed}<{remaining}]")

    def update(fraction):
        bar.n = 100 * fraction
        bar.refresh()
    return update, bar.close


def _apply(scene, args, core):
    s = scene.manylights
    if args.method is not None:
        s.method = args.method
    for flag, (prop, auto) in SCENE_FLAGS.items():
        value = getattr(args, flag)
        if auto is not None and value is not None:
            setattr(s, auto, value == "auto")
        if value is not None and value != "auto":
            try:
                setattr(s, prop, value)
            except (TypeError, ValueError, OverflowError) as exc:
                raise UserError(f"--{flag.replace('_', '-')} {value}: {exc}") from None
            if getattr(s, prop) != value and not isinstance(value, float):
                raise UserError(f"--{flag.replace('_', '-')} {value} is out of range")
    if args.resolution is not None:
        scene.render.resolution_x, scene.render.resolution_y = args.resolution
        scene.render.resolution_percentage = 100
    if args.frame is not None:
        scene.frame_set(args.frame)


@contextlib.contextmanager
def _quiet_stdout():
    """Blender logs file loading and render progress to stdout; the command line prints one
    summary line instead. (Errors are still caught and reported in one line.)"""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _check_writable(target):
    """A file can be made in the target's folder (a probe, removed at once): so a finished render
    is never lost to a path that cannot be written."""
    import tempfile
    folder = os.path.dirname(os.path.abspath(target))
    if not os.path.isdir(folder):
        raise UserError(f"the folder of {target} does not exist")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise UserError(f"cannot write {target}: its folder is not writable ({exc.strerror})") from None


def run(args) -> int:
    path = os.path.abspath(args.scene)
    if not os.path.isfile(path):
        raise UserError(f"no such file: {args.scene}")
    with open(path, "rb") as f:
        magic = f.read(7)
    if magic != b"BLENDER" and magic[:2] not in (b"\x1f\x8b", b"\x28\xb5"):  # plain, gzip, zstd
        raise UserError(f"{args.scene} is not a .blend file")
    out = os.path.abspath(args.output or os.path.splitext(path)[0] + ".exr")
    if not os.path.isdir(os.path.dirname(out)):
        raise UserError(f"the output folder {os.path.dirname(out)} does not exist")
    for target in (out, args.stats, args.preview):  # checked now, not after the render
        if target:
            _check_writable(target)
    import manylights
    if args.method is not None and args.method not in ("auto", *manylights.METHODS):
        known = ", ".join(["auto", *manylights.METHODS])
        raise UserError(f"method {args.method!r} is not available (available: {known})")

    with _quiet_stdout():  # newer Blenders log their colour management set-up on import
        import bpy  # noqa: F401  (slow: load Blender only for valid input)
    import manylights.exr
    from . import engine
    from . import register

    if not hasattr(bpy.types.Scene, "manylights"):
        register()
    try:
        with _quiet_stdout():
            bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    except RuntimeError as exc:
        raise UserError(f"cannot open {args.scene}: {str(exc).strip().splitlines()[-1]}") from None
    scene = bpy.context.scene
    _apply(scene, args, manylights)
    scene.render.engine = engine.ENGINE
    if scene.camera is None:
        raise UserError(f"{args.scene}: the scene has no camera; add one and make it the active camera")
    update, close = _progress_bar()
    engine.Hooks.progress = update
    t0 = time.perf_counter()

    def on_interrupt(signum, frame):  # Ctrl-C cancels the render the way Esc does in Blender
        engine.Hooks.cancel = True
    previous = signal.signal(signal.SIGINT, on_interrupt)
    try:
        with _quiet_stdout():
            bpy.ops.render.render()
    except RuntimeError as exc:  # the engine's report of a RenderError: bad input for this scene
        line = str(exc).strip().splitlines()[-1]
        for prefix in ("Error: ", "Many Lights: "):
            line = line[len(prefix):] if line.startswith(prefix) else line
        raise UserError(line) from None
    finally:
        signal.signal(signal.SIGINT, previous)
        engine.Hooks.progress = None
        close()
    if engine.Hooks.last_error == "cancelled":
        sys.stderr.write("manylights: cancelled\n")
        return 130
    if engine.Hooks.last_frame is None:
        reason = engine.Hooks.last_error or "the render produced no image"
        sys.stderr.write(f"manylights: error: {reason}\n")
        return 1
    frame = engine.Hooks.last_frame
    for text in engine.Hooks.last_warnings:
        sys.stderr.write(f"manylights: warning: {text}\n")
    layer = scene.view_layers[0].name if len(scene.view_layers) else "ViewLayer"
    _save(manylights, frame, out, layer)
    if args.preview:
        _write_preview(bpy, scene, os.path.abspath(args.preview))
    st = dict(frame.stats)
    st["wall_seconds"] = round(time.perf_counter() - t0, 4)
    st["scene"] = path
    st["output"] = out
    if args.stats:
        with open(args.stats, "w") as f:
            json.dump(st, f, indent=2)
    chosen = st.get("automatic") or {}
    auto = ("; automatic: " + ", ".join(f"{k} {v}" for k, v in chosen.items())) if chosen else ""
    print(f"manylights: {os.path.basename(path)} {st['width']}x{st['height']} {st['method']}: "
          f"{st['lights']} lights, {st['shadow_rays'] / 1e6:.2f}M shadow rays, "
          f"mean cut {st['mean_cut_size']:.0f}, "
          f"{st['seconds']:.2f} s{auto} -> {out}")
    return 0


def _save(manylights, frame, out, layer):
    """Write the EXR so that a failure loses nothing: OpenEXR does not report a full disk (it
    wrote "successfully" to /dev/full), so the file is written in the temporary folder, read back,
    and then copied to `out` by Python, which does report it. If the copy fails, the render stays
    in the temporary file and the message says where."""
    import shutil
    import tempfile
    fd, tmp = tempfile.mkstemp(prefix="manylights-", suffix=".exr")
    os.close(fd)
    try:
        manylights.exr.write(tmp, frame, layer=layer)
        manylights.exr.read(tmp)  # a truncated file fails here
    except Exception as exc:
        os.unlink(tmp)
        raise UserError(f"could not write the EXR (is the disk full?): {exc}") from None
    try:
        shutil.copyfile(tmp, out)
    except OSError as exc:
        raise UserError(f"could not write {out} ({exc.strerror or exc}): "
                        f"the render was kept in {tmp}") from None
    os.unlink(tmp)


def _write_preview(bpy, scene, png):
    """Save Blender's Render Result as PNG, through the scene's view transform (what F12 shows)."""
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):
        settings.media_type = "IMAGE"
    settings.file_format = "PNG"
    settings.color_mode = "RGBA"
    bpy.data.images["Render Result"].save_render(filepath=png, scene=scene)


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        code = run(args)
    except UserError as exc:
        sys.stderr.write(f"manylights: error: {exc}\n")
        code = 2
    except KeyboardInterrupt:
        sys.stderr.write("manylights: interrupted\n")
        code = 130
    if "bpy" in sys.modules:
        # Blender as a module can crash while the interpreter tears it down (seen with bpy 4.2:
        # SIGSEGV after a finished render); the work is done and written, so leave directly.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
