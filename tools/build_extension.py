"""Build the Blender extension zip: the add-on, the core as a wheel, and its wheels from PyPI.

    .venv/bin/python tools/build_extension.py [-o dist/]

Downloads embreex and OpenEXR (the versions pinned in pyproject.toml) for CPython 3.11
(Blender 4.2–5.0) and 3.13 (Blender 5.1+) on linux-x64, windows-x64 and macos-arm64, builds the
core (`manylights`) as a pure-Python wheel, and writes dist/manylights-VERSION.zip with the
add-on's files at its root, the wheels under wheels/, and the manifest's `wheels` list filled in.
NumPy is not bundled: Blender ships its own. No tests, caches or build files go in.
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PLATFORMS = {  # Blender's platform name → pip's platform tag
    "linux-x64": "manylinux_2_28_x86_64",
    "windows-x64": "win_amd64",
    "macos-arm64": "macosx_14_0_arm64",
}
PYTHONS = ("3.11", "3.13")


def pinned(name: str) -> str:
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        deps = tomllib.load(f)["project"]["dependencies"]
    for d in deps:
        if re.split(r"[=<>!~ ]", d, maxsplit=1)[0].lower() == name.lower():
            return d
    raise SystemExit(f"{name} is not a dependency in pyproject.toml")


def download(dest: str) -> None:
    for plat in PLATFORMS.values():
        for py in PYTHONS:
            subprocess.run([sys.executable, "-m", "pip", "download", "-q", "--only-binary=:all:", "--no-deps",
                            "--platform", plat, "--python-version", py, "--implementation", "cp", "-d", dest,
                            pinned("embreex"), pinned("OpenEXR")], check=True)


def core_wheel(dest: str, version: str) -> None:
    """The core alone, as `manylights`, from core/."""
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copytree(os.path.join(ROOT, "core"), os.path.join(tmp, "manylights"),
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        with open(os.path.join(tmp, "pyproject.toml"), "w") as f:
            f.write(f'[build-system]\nrequires = ["setuptools>=68"]\nbuild-backend = "setuptools.build_meta"\n'
                    f'[project]\nname = "manylights"\nversion = "{version}"\nrequires-python = ">=3.11"\n'
                    f'[tool.setuptools]\npackages = ["manylights"]\n')
        subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", dest, tmp], check=True)


def addon_files():
    """(path on disk, name in the zip) for the add-on's own files."""
    base = os.path.join(ROOT, "addon")
    for dirpath, dirnames, files in os.walk(base):
        dirnames[:] = [d for d in dirnames if d != "__pycache__"]
        for name in sorted(files):
            if name.endswith(".py") or name == "blender_manifest.toml":
                full = os.path.join(dirpath, name)
                yield full, os.path.relpath(full, base)


def build(out_dir: str) -> str:
    with open(os.path.join(ROOT, "addon", "blender_manifest.toml"), "rb") as f:
        manifest = tomllib.load(f)
    version = manifest["version"]
    with tempfile.TemporaryDirectory() as tmp:
        wheels = os.path.join(tmp, "wheels")
        os.makedirs(wheels)
        download(wheels)
        core_wheel(wheels, version)
        names = sorted(os.path.basename(p) for p in glob.glob(os.path.join(wheels, "*.whl")))
        os.makedirs(out_dir, exist_ok=True)
        zpath = os.path.join(out_dir, f"manylights-{version}.zip")
        listing = "wheels = [\n" + "".join(f'  "./wheels/{n}",\n' for n in names) + "]"
        with zipfile.ZipFile(zpath, "w", zipfile.ZIP_DEFLATED) as z:
            for full, arc in addon_files():
                if arc == "blender_manifest.toml":
                    text = open(full).read()
                    z.writestr(arc, re.sub(r"(?m)^wheels = \[\]$", listing, text))
                else:
                    z.write(full, arc)
            z.write(os.path.join(ROOT, "LICENSE"), "LICENSE")
            for n in names:
                z.write(os.path.join(wheels, n), f"wheels/{n}")
    return zpath


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", default=os.path.join(ROOT, "dist"))
    a = p.parse_args(argv)
    path = build(a.output)
    print(f"wrote {path} ({os.path.getsize(path) / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
