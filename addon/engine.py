"""The RenderEngine: export the depsgraph, run the core tile by tile, write the passes."""
from __future__ import annotations

import time

import bpy
import numpy as np

import manylights

from . import export
from .properties import core_settings, last_choice

ENGINE = "MANYLIGHTS"
AOVS = (("CutSize", 1, "X"), ("Error", 1, "X"))


class Hooks:
    """For the command line, which runs the same render through bpy.ops.render.render():
    a progress callback, and the outcome of the last render."""

    progress = None  # callable(fraction) or None
    cancel = False  # set (e.g. on Ctrl-C) to stop the render as Blender's Esc does
    last_frame: manylights.Frame | None = None
    last_error: str | None = None
    last_warnings: list[str] = []


class ManyLightsRenderEngine(bpy.types.RenderEngine):
    bl_idname = ENGINE
    bl_label = "Many Lights"
    bl_use_preview = False
    bl_use_postprocess = True
    bl_use_shading_nodes_custom = False

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", "COLOR")
        for name, channels, chanid in AOVS:
            self.register_pass(scene, renderlayer, name, channels, chanid, "VALUE")

    def render(self, depsgraph):
        Hooks.last_frame, Hooks.last_error, Hooks.last_warnings = None, None, []
        Hooks.cancel = False
        scene = depsgraph.scene
        try:
            self.update_stats("", "Many Lights | exporting the scene")
            ml_scene = export.export(depsgraph, self)
            settings = core_settings(scene)
            t0 = time.perf_counter()

            def progress(fraction, tile, frame):
                self.write_tile(frame, tile)
                self.update_progress(fraction)
                elapsed = time.perf_counter() - t0
                self.update_stats("", f"Many Lights | {settings.method} | {100 * fraction:.0f}% | "
                                      f"{elapsed:.1f} s")
                if Hooks.progress is not None:
                    Hooks.progress(fraction)

            frame = manylights.render(ml_scene, settings, progress=progress, cancelled=self._cancelled)
        except manylights.Cancelled:
            self.update_stats("", "Many Lights | cancelled")
            Hooks.last_error = "cancelled"
            return
        except manylights.RenderError as exc:
            Hooks.last_error = str(exc)
            self.report({"ERROR"}, f"Many Lights: {exc}")
            self.update_stats("", f"Many Lights | {exc}")
            return
        except Exception as exc:  # a bug, not the user's mistake: said in Blender, traced in the console
            import traceback
            traceback.print_exc()
            Hooks.last_error = f"internal error: {type(exc).__name__}: {exc}"
            self.report({"ERROR"}, f"Many Lights: {Hooks.last_error} "
                                   "(please report it; details in the console)")
            self.update_stats("", "Many Lights | internal error")
            return
        for text in frame.stats["warnings"]:
            self.report({"WARNING"}, f"Many Lights: {text}")
        Hooks.last_warnings = list(frame.stats["warnings"])
        Hooks.last_frame = frame
        st = frame.stats
        last_choice[scene.name] = dict(st.get("automatic", {}))
        self.update_stats("", f"Many Lights | {st['method']} | {st['lights']:,} lights | "
                              f"{st['seconds']:.2f} s")

    def _cancelled(self) -> bool:
        return Hooks.cancel or self.test_break()

    def write_tile(self, frame: manylights.Frame, tile):
        """Copy one finished tile of the frame into the render result, so Blender shows it.

        With a render border Blender hands the engine a result the size of the border (and places
        it in the full frame itself), so coordinates are relative to the frame's corner; Blender's
        rows run bottom to top."""
        ox, oy = frame.offset
        x0, y0, x1, y1 = (tile[0] - ox, tile[1] - oy, tile[2] - ox, tile[3] - oy)
        w, h = x1 - x0, y1 - y0
        result = self.begin_result(x0, frame.height - y1, w, h)
        if result is None:
            raise manylights.RenderError(f"Blender refused a {w}×{h} render result")
        layer = result.layers[0]
        for name, data in frame.passes().items():
            p = layer.passes.get(name)
            if p is not None:
                tile_data = data[y0:y1, x0:x1][::-1]
                p.rect = np.ascontiguousarray(tile_data.reshape(w * h, data.shape[2]), np.float32)
        self.end_result(result)


classes = (ManyLightsRenderEngine,)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
