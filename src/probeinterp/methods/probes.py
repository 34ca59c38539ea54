"""The probe baselines: blends of the captured probes' linear HDR radiance, as engines do."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.names import PROBE_METHODS
from ..core.panorama import read_exr
from ..scene.triangulation import Triangulation
from .protocol import HdrMethod


class ProbeBlend(HdrMethod):
    """Interpolated reflection probes: IDW over the enclosing simplex (the paper's baseline; a triangle in a
    plane, a tetrahedron in a volume), barycentric (linear) over it, or the nearest probe alone."""

    variant = "numpy fp32"
    # (probe indices, weights) of each blend at a point's coordinates
    WEIGHTS = dict(zip(PROBE_METHODS, (
        Triangulation.idw,
        Triangulation.locate,
        lambda triangulation, coords: (np.array([triangulation.nearest(coords)]), np.ones(1)),
    )))

    def __init__(self, name: str, probe_maps: np.ndarray, triangulation: Triangulation,
                 inputs_label: str = "captured probes"):
        if name not in PROBE_METHODS:
            raise ValueError(f"unknown probe method '{name}' (one of {PROBE_METHODS})")
        self.name, self.probe_maps, self.triangulation = name, probe_maps, triangulation
        self.inputs_label = inputs_label

    @property
    def map_height(self) -> int:
        return self.probe_maps.shape[1]

    @classmethod
    def from_files(cls, name: str, probes_dir: str | Path, triangulation: Triangulation) -> "ProbeBlend":
        maps = np.stack([read_exr(Path(probes_dir) / f"{i}.exr")[0] for i in triangulation.ids])
        return cls(name, maps, triangulation)

    def prepare(self, position) -> tuple[np.ndarray, np.ndarray]:
        """(probe indices, weights) this method uses at `position` (x, y, z)."""
        return self.WEIGHTS[self.name](self.triangulation, self.triangulation.coordinates(position))

    def run(self, prepared: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """The blend of linear HDR radiance: sum_i w_i * probe_i, in float32, added up map by map. Not as a BLAS
        product (np.tensordot): OpenBLAS's threads spin on both cores for a while after each call, and the
        timing and the render loop run another method next (at 512 x 256, in turns with this blend, the warp
        took 1.5 x and CNN1 1.6 x its time alone; the blend itself 1.00 ms against 0.65)."""
        indices, weights = prepared
        if len(indices) == 1:
            return self.probe_maps[indices[0]]
        blend = self.probe_maps[indices[0]] * np.float32(weights[0])
        for index, weight in zip(indices[1:], weights[1:]):
            blend += self.probe_maps[index] * np.float32(weight)
        return blend
