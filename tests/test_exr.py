"""Multilayer EXR files with Blender's channel names."""
import numpy as np

import manylights as ml
from manylights import exr


def test_round_trip_with_blender_channel_names(tmp_path):
    rng = np.random.default_rng(0)
    f = ml.Frame(rng.random((5, 7, 3), dtype=np.float32), np.ones((5, 7), np.float32),
                 rng.integers(0, 100, (5, 7)).astype(np.float32), rng.random((5, 7), dtype=np.float32))
    path = tmp_path / "x.exr"
    exr.write(path, f, layer="ViewLayer")
    chans = exr.read(path)
    assert set(chans) == {"ViewLayer.Combined.R", "ViewLayer.Combined.G", "ViewLayer.Combined.B",
                          "ViewLayer.Combined.A", "ViewLayer.CutSize.X", "ViewLayer.Error.X"}
    assert np.array_equal(exr.read_pass(path, "Combined")[..., :3], f.rgb)  # row 0 stays the top row
    assert np.array_equal(exr.read_pass(path, "CutSize")[..., 0], f.cut_size)
    assert np.array_equal(exr.read_pass(path, "Error")[..., 0], f.error)
