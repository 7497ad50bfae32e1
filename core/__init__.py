"""Many Lights: scalable many-light rendering in NumPy and Embree.

    import manylights
    frame = manylights.render(scene, manylights.Settings(method="brute", lights=10000))

Reading order, as data flows: scene → tracer → camera → lights → materials → integrators
(brute) → frame → exr. Nothing here imports Blender.
"""
from .frame import Frame
from .render import Cancelled, RenderError, Settings, render, METHODS
from .scene import AreaLight, Camera, Materials, PointLight, Scene, SunLight, World, default_material

__version__ = "0.1.0"
__all__ = ["Frame", "Cancelled", "RenderError", "Settings", "render", "METHODS", "AreaLight", "Camera",
           "Materials", "PointLight", "Scene", "SunLight", "World", "default_material"]
