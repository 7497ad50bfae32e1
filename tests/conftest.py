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


@pytest.fixture(scope="session")
def cornell_blend(bpy_module, tmp_path_factory):
    """The bundled Cornell box; on a Blender older than the one that saved it (5.0 files do not
    open in 4.x), the same scene rebuilt by its script."""
    path = os.path.join(ROOT, "blend_scenes", "cornell_box.blend")
    if bpy_module.app.version >= (5, 0, 0):
        return path
    import make_cornell_box
    out = str(tmp_path_factory.mktemp("scenes") / "cornell_box.blend")
    make_cornell_box.build()
    bpy_module.ops.wm.save_as_mainfile(filepath=out)
    return out


_exit_status = {}


def pytest_sessionfinish(session, exitstatus):
    _exit_status["code"] = int(exitstatus)


def pytest_unconfigure(config):
    """bpy 4.2 crashes (SIGSEGV) while the interpreter tears it down, after every test has run
    and reported; leave directly with pytest's own exit status there."""
    bpy = sys.modules.get("bpy")
    if bpy is not None and bpy.app.version < (5, 0, 0) and "code" in _exit_status:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_exit_status["code"])
