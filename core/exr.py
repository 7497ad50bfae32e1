"""Multilayer EXR files with Blender's channel names (ViewLayer.Combined.R, ViewLayer.CutSize.X …)."""
from __future__ import annotations

import numpy as np
import OpenEXR

CHANNELS = {"Combined": "RGBA", "CutSize": "X", "Error": "X"}


def write(path: str, frame, layer: str = "ViewLayer") -> None:
    """Write a Frame as a single-part multilayer EXR (float32, ZIP compression)."""
    channels = {}
    for pass_name, data in frame.passes().items():
        for i, c in enumerate(CHANNELS[pass_name]):
            channels[f"{layer}.{pass_name}.{c}"] = np.ascontiguousarray(data[..., i], np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))


def read(path: str) -> dict[str, np.ndarray]:
    """Every channel of every part, by full name, as (H, W) float32 (row 0 = top)."""
    out = {}
    with OpenEXR.File(str(path), separate_channels=True) as f:
        for part in f.parts:
            for name, ch in part.channels.items():
                out[name] = np.asarray(ch.pixels, np.float32)
    return out


def read_pass(path: str, pass_name: str, layer: str | None = None) -> np.ndarray:
    """One pass as (H, W, C), found by its name in Blender's `Layer.Pass.Channel` scheme.

    Accepts plain-channel files too (R, G, B, A), as a single-layer EXR stores Combined."""
    chans = read(path)
    order = "RGBA" if pass_name == "Combined" else "XYZRGBA"
    found = []
    for c in order:
        for name, data in chans.items():
            parts = name.split(".")
            if parts[-1] != c:
                continue
            if (len(parts) >= 2 and parts[-2] == pass_name and (layer is None or parts[0] == layer)) or (
                    len(parts) == 1 and pass_name == "Combined"):
                found.append(data)
                break
    if not found:
        raise KeyError(f"no pass {pass_name!r} in {path}; channels: {sorted(chans)}")
    return np.stack(found, axis=2)
