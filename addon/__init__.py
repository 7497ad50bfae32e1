"""Many Lights: a Blender render engine for scalable many-light rendering.

A thin adapter over the core (`manylights`): export the evaluated scene, render, write passes.
"""
import sys

if "bpy" in sys.modules:  # importable without Blender for packaging tools
    from . import engine, properties, ui

    _modules = (properties, engine, ui)

    def register():
        for m in _modules:
            m.register()

    def unregister():
        for m in reversed(_modules):
            m.unregister()
