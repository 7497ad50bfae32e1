"""Scene settings, stored in `scene.manylights`. Method, light budget, indirect share, clamp
and bias compensation are automatic unless the user sets them (`manylights.auto`): each has a
`use_auto_*` switch (`is_auto`), and the values last chosen are shown in the panel."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

import manylights

_LABELS = {
    "auto": ("Automatic", "Multidimensional Lightcuts with depth of field or motion blur, else Lightcuts "
                           "(MRCS where a pilot shows its cut degenerating)"),
    "brute": ("Brute Force", "Every light at every pixel, one shadow ray each: the exact reference"),
    "lightcuts": ("Lightcuts", "Per-pixel cuts through a light tree, with an error bound"),
    "mdlc": ("Multidimensional Lightcuts", "Lightcuts over gather points and lights together"),
    "mrcs": ("Matrix Row-Column Sampling", "Sample rows, cluster columns, render the representatives"),
}


# Blender stores an enum by its number: fixed numbers keep the files saved before a method (or
# Automatic) was added meaning what they meant.
_NUMBERS = {"brute": 0, "lightcuts": 1, "mrcs": 2, "mdlc": 3, "auto": 9}


def is_auto(s, switch: str, value: str) -> bool:
    """Whether a setting is automatic: its switch, where it was ever set (the panel's Auto button,
    the command line, a script); else automatic unless the value itself was set — so a script's
    `scene.manylights.clamp = 4`, or a file saved before the switches existed, keeps its value.
    (Not an update callback on the values: with one, bpy 4.2 crashed on exit after the add-on
    was disabled and uninstalled — tests/test_extension.py.)"""
    return getattr(s, switch) if s.is_property_set(switch) else not s.is_property_set(value)


def method_items():
    """Automatic, then only the methods the core provides."""
    names = ["auto", *manylights.METHODS]
    return [(m, *_LABELS.get(m, (m, m)), _NUMBERS.get(m, 10 + i)) for i, m in enumerate(names)]


class ManyLightsSettings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Method", items=method_items(), default="auto")
    threshold: FloatProperty(name="Error Threshold", default=0.02, min=1e-4, max=1.0, precision=3,
                             description="Lightcuts: refine a cluster while its error bound exceeds this "
                                         "fraction of the pixel's estimate")
    max_cut: IntProperty(name="Max Cut Size", default=1000, min=1, max=100000,
                         description="Lightcuts: the most clusters evaluated per pixel")
    use_auto_lights: BoolProperty(name="Automatic Light Budget", default=True,
                                  description="Choose the light budget from the scene and the method")
    light_budget: IntProperty(name="Light Budget", default=300_000, min=1, max=100_000_000,
                              description="Total number of point lights the scene's lights are turned into")
    bounces: IntProperty(name="Indirect Bounces", default=-1, min=-1, max=64,
                         description="Diffuse bounces of indirect light; -1 uses the scene's Light Paths "
                                     "setting")
    glossy_bounces: IntProperty(name="Glossy Bounces", default=-1, min=-1, max=64,
                                description="Glossy bounces of reflections; -1 uses the scene's Light Paths "
                                            "setting")
    use_auto_glossy_samples: BoolProperty(name="Automatic Glossy Samples", default=True,
                                          description="Choose the reflection paths per glossy point")
    glossy_samples: IntProperty(name="Glossy Samples", default=8, min=1, max=256,
                                description="Reflection paths traced from each glossy shading point (a "
                                            "mirror takes one), each with 16 rays for the light seen "
                                            "through mirrors and sharp reflections")
    use_auto_glossy_max_samples: BoolProperty(name="Automatic Most Glossy Samples", default=True,
                                              description="Up to 8 times the Glossy Samples where "
                                                          "reflections are noisy")
    glossy_max_samples: IntProperty(name="Most Glossy Samples", default=64, min=1, max=4096,
                                    description="Where a glossy pixel's paths or sight rays are noisy "
                                                "after the first Glossy Samples, up to this many "
                                                "(judged by its neighbours; Glossy Samples or fewer: off)")
    use_auto_indirect_fraction: BoolProperty(name="Automatic Indirect Share", default=True,
                                             description="Choose the share of VPLs from the scene")
    indirect_fraction: FloatProperty(name="Indirect Share", default=0.8, min=0.0, max=0.95, subtype="FACTOR",
                                     description="Share of the light budget spent on indirect-light VPLs")
    use_auto_clamp: BoolProperty(name="Automatic Clamp", default=True,
                                 description="Clamp each VPL relative to the light the VPLs carry (off for "
                                             "brute force)")
    clamp: FloatProperty(name="Clamp", default=0.0, min=0.0,
                         description="Largest cos/d² (1/m²) a VPL may contribute, against splotches "
                                     "(0 = off)")
    use_auto_compensation: BoolProperty(name="Automatic Bias Compensation", default=True,
                                        description="Compensate the clamp only where it removes a "
                                                    "visible share")
    compensation: IntProperty(name="Bias Compensation", default=0, min=0, max=64,
                              description="Rays per pixel that restore the energy clamping removes (0 = off)")
    rows: IntProperty(name="Rows", default=300, min=1, description="MRCS: sampled pixels (rows)")
    columns: IntProperty(name="Columns", default=900, min=1,
                         description="MRCS: rendered light clusters (columns)")
    use_auto_samples: BoolProperty(name="Automatic Gather Samples", default=True,
                                   description="1 per pixel; 32 for Multidimensional Lightcuts")
    samples: IntProperty(name="Gather Samples", default=1, min=1, max=4096,
                         description="Eye samples per pixel, spread by the Film panel's pixel filter "
                                     "as Cycles spreads its samples, over the lens and the shutter")
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed for every random choice")


def scene_bounces(scene) -> int:
    """The scene's diffuse bounce count from Blender's Light Paths (Cycles): diffuse bounces,
    capped by the total bounce count."""
    cycles = getattr(scene, "cycles", None)
    if cycles is None:
        return 0
    return int(min(getattr(cycles, "diffuse_bounces", 0), getattr(cycles, "max_bounces", 0)))


def scene_glossy_bounces(scene) -> int:
    """The scene's glossy bounce count from Blender's Light Paths (Cycles), capped by the total."""
    cycles = getattr(scene, "cycles", None)
    if cycles is None:
        return 0
    return int(min(getattr(cycles, "glossy_bounces", 0), getattr(cycles, "max_bounces", 0)))


def core_settings(scene) -> manylights.Settings:
    s = scene.manylights
    r = scene.render
    threads = r.threads if r.threads_mode == "FIXED" else 0
    return manylights.Settings(
        method=s.method, threshold=s.threshold, max_cut=s.max_cut,
        lights=None if is_auto(s, "use_auto_lights", "light_budget") else s.light_budget,
        bounces=s.bounces if s.bounces >= 0 else scene_bounces(scene),
        glossy_bounces=s.glossy_bounces if s.glossy_bounces >= 0 else scene_glossy_bounces(scene),
        glossy_samples=None if is_auto(s, "use_auto_glossy_samples", "glossy_samples") else s.glossy_samples,
        glossy_max_samples=(None if is_auto(s, "use_auto_glossy_max_samples", "glossy_max_samples")
                            else s.glossy_max_samples),
        indirect_fraction=(None if is_auto(s, "use_auto_indirect_fraction", "indirect_fraction")
                           else s.indirect_fraction),
        clamp=None if is_auto(s, "use_auto_clamp", "clamp") else s.clamp,
        compensation=None if is_auto(s, "use_auto_compensation", "compensation") else s.compensation,
        rows=s.rows,
        columns=s.columns, samples=None if is_auto(s, "use_auto_samples", "samples") else s.samples,
        seed=s.seed, threads=threads)


# What the automatic mode chose in the last render of each scene (by name), for the panel.
last_choice: dict[str, dict] = {}


classes = (ManyLightsSettings,)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.manylights = bpy.props.PointerProperty(type=ManyLightsSettings)


def unregister():
    del bpy.types.Scene.manylights
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
