"""World positions to a model's coordinate inputs: the axes that vary over the ROI (x, z in a plane; x, y, z in a
volume), scaled to [-1, 1] over its bounds."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Scene
from .triangulation import AXES


@dataclass(frozen=True)
class Normalisation:
    """Maps world (x, y, z) to the model's inputs: the varying axes, scaled to [-1, 1] over the ROI."""

    axes: tuple[int, ...]
    centre: np.ndarray
    half_extent: np.ndarray

    @classmethod
    def for_scene(cls, scene: Scene) -> "Normalisation":
        lo, hi = scene.roi_bounds  # in a plane the height is constant, so it is not an input
        return cls(AXES[scene.dimension], (lo + hi) / 2, (hi - lo) / 2)

    def __call__(self, positions: np.ndarray) -> np.ndarray:
        positions = np.atleast_2d(np.asarray(positions, dtype=np.float64))
        # subtract first, in float64: keeps precision for an 800 m ROI far from the origin and for a 1 m one
        return ((positions[:, list(self.axes)] - self.centre) / self.half_extent).astype(np.float32)

    def to_dict(self) -> dict:
        return {"axes": list(self.axes), "centre": self.centre.tolist(), "half_extent": self.half_extent.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> "Normalisation":
        return cls(tuple(data["axes"]), np.asarray(data["centre"]), np.asarray(data["half_extent"]))
