"""Many Lights: a Blender render engine for scalable many-light rendering.

A thin adapter over the core (`manylights`): export the evaluated scene, render, write passes.
Submodules that need bpy load at register(), so this package imports without Blender.
"""


def _modules():
    from . import engine, properties, ui
    return (properties, engine, ui)


def register():
    for m in _modules():
        m.register()


def unregister():
    for m in reversed(_modules()):
        m.unregister()
