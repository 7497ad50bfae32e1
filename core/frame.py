"""A rendered image with its AOVs and statistics. Row 0 is the top of the image."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Frame:
    rgb: np.ndarray  # (H, W, 3) float32, scene-linear
    alpha: np.ndarray  # (H, W) float32
    cut_size: np.ndarray  # (H, W) float32: lights or clusters evaluated per pixel
    error: np.ndarray  # (H, W) float32: the method's own relative error estimate
    stats: dict = field(default_factory=dict)
    offset: tuple[int, int] = (0, 0)  # (x, y) of the top-left pixel in the full frame (border)

    @staticmethod
    def empty(width: int, height: int, offset=(0, 0)) -> "Frame":
        z = np.zeros((height, width), np.float32)
        return Frame(np.zeros((height, width, 3), np.float32), z.copy(), z.copy(), z.copy(), {}, offset)

    @property
    def width(self) -> int:
        return self.rgb.shape[1]

    @property
    def height(self) -> int:
        return self.rgb.shape[0]

    def passes(self) -> dict[str, np.ndarray]:
        """Blender pass name → (H, W, C) array: Combined RGBA, CutSize, Error."""
        rgba = np.concatenate([self.rgb, self.alpha[..., None]], axis=2)
        return {"Combined": rgba, "CutSize": self.cut_size[..., None], "Error": self.error[..., None]}
