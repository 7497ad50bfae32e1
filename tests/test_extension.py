"""The extension zip, installed into bpy the way a user installs it (not via sys.path)."""
import json
import os
import subprocess
import sys

import pytest

from manylights import exr

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def extension_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "build_extension.py"), "-o", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out / "manylights-0.1.0.zip"


def test_zip_holds_the_addon_and_wheels_only(extension_zip):
    import zipfile
    names = zipfile.ZipFile(extension_zip).namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names
    assert not any("test" in n or "__pycache__" in n or n.endswith(".pyc") for n in names)
    wheels = [n for n in names if n.startswith("wheels/")]
    for py in ("cp311", "cp313"):
        for plat in ("manylinux", "win_amd64", "macosx"):
            for pkg in ("embreex", "openexr"):
                assert any(pkg in w and py in w and plat in w for w in wheels), (pkg, py, plat)
    assert any(w.startswith("wheels/manylights-") for w in wheels)


def test_installs_renders_and_uninstalls_cleanly(extension_zip, tmp_path, cornell_blend):
    home = tmp_path / "home"
    home.mkdir()
    out = tmp_path / "cornell.exr"
    env = dict(os.environ, HOME=str(home))
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tests", "ext_probe.py"), str(extension_zip),
                        cornell_blend, ROOT, str(out)],
                       capture_output=True, text=True, timeout=300, env=env, cwd=str(tmp_path))
    line = [x for x in r.stdout.splitlines() if x.startswith("PROBE ")]
    assert r.returncode == 0 and line, r.stdout[-2000:] + r.stderr[-2000:]
    seen = json.loads(line[0][6:])
    assert seen["enabled"] and seen["rendered"] and seen["enabled_twice"] and seen["re_enabled"]
    assert seen["core_file"].startswith(str(home)), seen["core_file"]  # the bundled wheel, not the checkout
    assert seen["after_disable"] == {"engine_class": False, "scene_property": False, "panels": [],
                                     "borrowed": []}
    assert seen["after_uninstall"] == {"engine_class": False, "scene_property": False, "installed": False,
                                       "files_left": False}
    img = exr.read_pass(out, "Combined")
    assert img.shape == (32, 32, 4) and img[..., :3].max() > 0
    assert exr.read_pass(out, "CutSize").max() == 64
