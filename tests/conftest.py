import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))


@pytest.fixture(scope="session")
def bpy_module():
    """Blender as a Python module, with the add-on registered once for the session."""
    import bpy
    import manylights_addon
    if not hasattr(bpy.types.Scene, "manylights"):
        manylights_addon.register()
    return bpy


@pytest.fixture
def bpy(bpy_module):
    """A clean, empty Blender scene for each test."""
    bpy_module.ops.wm.read_factory_settings(use_empty=True)
    yield bpy_module
