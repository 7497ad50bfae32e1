"""Scene settings, stored in `scene.manylights`."""
import bpy
from bpy.props import EnumProperty, FloatProperty, IntProperty

import manylights

_LABELS = {
    "brute": ("Brute Force", "Every light at every pixel, one shadow ray each: the exact reference"),
    "lightcuts": ("Lightcuts", "Per-pixel cuts through a light tree, with an error bound"),
    "mdlc": ("Multidimensional Lightcuts", "Lightcuts over gather points and lights together"),
    "mrcs": ("Matrix Row-Column Sampling", "Sample rows, cluster columns, render the representatives"),
}


def method_items():
    """Only the methods the core provides."""
    return [(m, *_LABELS.get(m, (m, m)), i) for i, m in enumerate(manylights.METHODS)]


class ManyLightsSettings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Method", items=method_items(), default=0)
    threshold: FloatProperty(name="Error Threshold", default=0.02, min=1e-4, max=1.0, precision=3,
                             description="Lightcuts: refine a cluster while its error bound exceeds this "
                                         "fraction of the pixel's estimate")
    max_cut: IntProperty(name="Max Cut Size", default=1000, min=1, max=100000,
                         description="Lightcuts: the most clusters evaluated per pixel")
    light_budget: IntProperty(name="Light Budget", default=10000, min=1, max=10_000_000,
                              description="Total number of point lights the scene's lights are turned into")
    bounces: IntProperty(name="Indirect Bounces", default=-1, min=-1, max=64,
                         description="Diffuse bounces of indirect light; -1 uses the scene's Light Paths setting")
    indirect_fraction: FloatProperty(name="Indirect Share", default=0.8, min=0.0, max=0.95, subtype="FACTOR",
                                     description="Share of the light budget spent on indirect-light VPLs")
    clamp: FloatProperty(name="Clamp", default=0.0, min=0.0,
                         description="Largest cos/d² (1/m²) a VPL may contribute, against splotches (0 = off)")
    compensation: IntProperty(name="Bias Compensation", default=0, min=0, max=64,
                              description="Rays per pixel that restore the energy clamping removes (0 = off)")
    rows: IntProperty(name="Rows", default=300, min=1, description="MRCS: sampled pixels (rows)")
    columns: IntProperty(name="Columns", default=900, min=1, description="MRCS: rendered light clusters (columns)")
    samples: IntProperty(name="Gather Samples", default=1, min=1, max=4096, description="Eye samples per pixel")
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed for every random choice")


def scene_bounces(scene) -> int:
    """The scene's diffuse bounce count from Blender's Light Paths (Cycles): diffuse bounces,
    capped by the total bounce count."""
    cycles = getattr(scene, "cycles", None)
    if cycles is None:
        return 0
    return int(min(getattr(cycles, "diffuse_bounces", 0), getattr(cycles, "max_bounces", 0)))


def core_settings(scene) -> manylights.Settings:
    s = scene.manylights
    r = scene.render
    threads = r.threads if r.threads_mode == "FIXED" else 0
    return manylights.Settings(
        method=s.method, threshold=s.threshold, max_cut=s.max_cut, lights=s.light_budget,
        bounces=s.bounces if s.bounces >= 0 else scene_bounces(scene), indirect_fraction=s.indirect_fraction,
        clamp=s.clamp, compensation=s.compensation, rows=s.rows,
        columns=s.columns, samples=s.samples, seed=s.seed, threads=threads)


classes = (ManyLightsSettings,)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.manylights = bpy.props.PointerProperty(type=ManyLightsSettings)


def unregister():
    del bpy.types.Scene.manylights
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
