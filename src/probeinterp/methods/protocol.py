"""The one interface of every method the tables show: a position in, an environment map out.

Prediction is split into the steps an engine's frame has, so that timing and the render loop measure each
the same way for every method: `prepare` (the inputs at the point: simplex lookup, weights, warps), `run`
(the prediction proper), `to_image` (the LDR map a shader samples) or `to_radiance` (the linear HDR map the
metrics convert). `predict` is the three in a row. Timing twins at another map size are built by
evaluation.timing.timing_twin, not by the methods.
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..core.panorama import to_ldr


@runtime_checkable
class Method(Protocol):
    name: str  # the method's name in the tables (core.names)
    variant: str  # how it runs, e.g. "numpy fp32", "optimised (bfloat16)", "onnxruntime int8"
    inputs_label: str  # what it is built from: the tables' `weights` column ("trained", "captured probes", ...)

    @property
    def map_height(self) -> int:
        """Rows of its maps (width = 2 x height)."""

    def prepare(self, position) -> Any:
        """Its inputs at `position` (x, y, z)."""

    def run(self, prepared) -> Any:
        """The prediction from prepare's inputs, in the method's own output type."""

    def to_image(self, output, exposure: float) -> np.ndarray:
        """An output of `run` as the LDR map (h, w, 3) uint8, exposed by 2^exposure."""

    def to_radiance(self, output) -> np.ndarray:
        """An output of `run` as linear HDR radiance (h, w, 3) float32."""

    def predict(self, position) -> np.ndarray:
        """The linear HDR map at `position`: to_radiance(run(prepare(position)))."""


class HdrMethod:
    """Shared base of the methods whose `run` returns linear HDR radiance (h, w, 3) itself: probe blends, the
    reprojection, renders and stacks of planes."""

    def to_image(self, output: np.ndarray, exposure: float) -> np.ndarray:
        return to_ldr(output, exposure)

    def to_radiance(self, output: np.ndarray) -> np.ndarray:
        return output

    def predict(self, position) -> np.ndarray:
        return self.to_radiance(self.run(self.prepare(position)))
