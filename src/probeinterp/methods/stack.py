"""A volume scene modelled as a stack of planes, the alternative that a 3-D CNN1 input has to beat.

The volume's training set is split by height into one planar set per level of the training grid
(learning.planes); one CNN1 per level is trained with the volume model's settings, so every sample is seen as often and the stack's training costs what the
volume model's does. A query between two levels blends their maps linearly in height, in linear radiance
as probe blending does (`linear`), or takes the nearer level's (`nearest`); outside the levels' range the
closest level stands alone.
"""
from __future__ import annotations

import numpy as np

from ..core.names import STACKED_MODEL
from .protocol import HdrMethod

BLENDS = ("linear", "nearest")


class PlaneStack(HdrMethod):
    """Trained planar CNN1s at `heights` (one per level), blended in height."""

    variant = "torch fp32"
    inputs_label = "trained"

    def __init__(self, planes: list, heights: list[float], blend: str = "linear"):
        if blend not in BLENDS:
            raise ValueError(f"unknown blend '{blend}' (one of {BLENDS})")
        if len(planes) != len(heights) or list(heights) != sorted(heights):
            raise ValueError(f"need one plane per height, heights rising; got {len(planes)} planes at {heights}")
        self.planes, self.heights, self.blend = planes, np.asarray(heights, dtype=np.float64), blend
        self.name = f"{STACKED_MODEL}_stack_{blend}"

    @property
    def map_height(self) -> int:
        return self.planes[0].map_height

    def prepare(self, position) -> tuple[np.ndarray, list[tuple[int, float]]]:
        """(position, the planes' weights there)."""
        return np.asarray(position, dtype=np.float64), self.weights(position)

    def weights(self, position) -> list[tuple[int, float]]:
        """(plane index, weight) pairs for the query's height."""
        y = float(np.asarray(position, dtype=np.float64)[1])
        above = int(np.searchsorted(self.heights, y))
        if above == 0 or above == len(self.heights):
            return [(min(above, len(self.heights) - 1), 1.0)]
        low, high = self.heights[above - 1], self.heights[above]
        t = (y - low) / (high - low)
        if self.blend == "nearest":
            return [(above if t >= 0.5 else above - 1, 1.0)]
        return [(above - 1, 1.0 - t), (above, t)]

    def run(self, prepared: tuple[np.ndarray, list[tuple[int, float]]]) -> np.ndarray:
        """The blend, in linear HDR radiance, of the planes' maps at the query's x, z."""
        position, weights = prepared
        return sum(weight * self.planes[k].predict(position) for k, weight in weights)


