"""Run in a fresh interpreter with HOME pointing at a scratch folder (see test_extension.py):
install the extension zip as a user would, render the Cornell box through the installed engine,
then disable and uninstall it. Prints one JSON line of what it saw."""
import json
import os
import sys

# The development checkout's editable install must not stand in for the installed wheels.
sys.meta_path = [f for f in sys.meta_path
                 if "editable" not in repr(f) and "editable" not in type(f).__module__]
_REPO = os.path.abspath(sys.argv[3])
sys.path = [p for p in sys.path
            if os.path.abspath(p) not in {_REPO, os.path.join(_REPO, "core"), os.path.join(_REPO, "addon")}]

import bpy  # noqa: E402

zip_path, cornell, _repo, out_exr = sys.argv[1:5]
seen = {}
bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
seen["enabled"] = "bl_ext.user_default.manylights" in bpy.context.preferences.addons
import manylights  # noqa: E402

seen["core_file"] = manylights.__file__
bpy.ops.wm.open_mainfile(filepath=cornell)
scene = bpy.context.scene
scene.render.engine = "MANYLIGHTS"
scene.render.resolution_x = scene.render.resolution_y = 32
scene.manylights.light_budget, scene.manylights.bounces = 64, 0
if hasattr(scene.render.image_settings, "media_type"):
    scene.render.image_settings.media_type = "MULTI_LAYER_IMAGE"
scene.render.image_settings.file_format = "OPEN_EXR_MULTILAYER"
scene.render.filepath = out_exr
bpy.ops.render.render(write_still=True)
seen["rendered"] = os.path.exists(out_exr)
# enabling twice must not fail
bpy.ops.preferences.addon_enable(module="bl_ext.user_default.manylights")
seen["enabled_twice"] = "bl_ext.user_default.manylights" in bpy.context.preferences.addons
bpy.ops.preferences.addon_disable(module="bl_ext.user_default.manylights")
seen["after_disable"] = {
    "engine_class": hasattr(bpy.types, "ManyLightsRenderEngine"),
    "scene_property": hasattr(bpy.types.Scene, "manylights"),
    "panels": [n for n in dir(bpy.types) if n.startswith("RENDER_PT_manylights")],
    "borrowed": [n for n in dir(bpy.types) if "MANYLIGHTS" in (getattr(getattr(bpy.types, n), "COMPAT_ENGINES", None) or ())],
}
bpy.ops.preferences.addon_enable(module="bl_ext.user_default.manylights")
seen["re_enabled"] = hasattr(bpy.types.Scene, "manylights")
repos = list(bpy.context.preferences.extensions.repos)
index = next(i for i, r in enumerate(repos) if r.module == "user_default")
bpy.ops.extensions.package_uninstall(repo_index=index, pkg_id="manylights")
seen["after_uninstall"] = {
    "engine_class": hasattr(bpy.types, "ManyLightsRenderEngine"),
    "scene_property": hasattr(bpy.types.Scene, "manylights"),
    "installed": "bl_ext.user_default.manylights" in bpy.context.preferences.addons,
    "files_left": os.path.isdir(os.path.join(repos[index].directory, "manylights")),
}
print("PROBE " + json.dumps(seen))
