"""The noise floor, scored like a method: a second render of every evaluation point."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.names import NOISE_FLOOR
from ..core.panorama import read_exr
from .protocol import HdrMethod


class RepeatRender(HdrMethod):
    """The noise floor: an independent second render of every evaluation point (same spp, another seed).
    Scored against the ground truth like a method, it is how far two renders of one point differ; a
    method's difference to another means something only where it is larger than this."""

    name = NOISE_FLOOR
    variant = "Mitsuba path tracing, another seed"
    inputs_label = "the scene"

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        renders = [read_exr(path) for path in sorted(self.folder.glob("*.exr"))]
        self.maps = [rgb for rgb, _ in renders]
        self.positions = np.array([position for _, position in renders]).reshape(-1, 3)

    @property
    def map_height(self) -> int:
        return self.maps[0].shape[0]

    def prepare(self, position) -> np.ndarray:
        """The repeat render captured at `position` (EXR headers store positions in float32)."""
        position = np.asarray(position, dtype=np.float64)
        distance = np.linalg.norm(self.positions - position, axis=1) if len(self.positions) else np.array([np.inf])
        if distance.min() > 1e-5 * (1 + np.linalg.norm(position)):
            raise KeyError(f"{self.folder}: no repeat render at {position.tolist()}; rerun its capture")
        return self.maps[int(distance.argmin())]

    def run(self, prepared: np.ndarray) -> np.ndarray:
        return prepared
