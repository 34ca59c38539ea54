"""The paper's real-time reflection probe: the scene rendered at the query every frame."""
from __future__ import annotations

from ..core.names import REALTIME_PROBE
from .protocol import HdrMethod


class RealtimeProbe(HdrMethod):
    """The paper's real-time reflection probe: a Mitsuba render of the panorama at the sphere every frame.
    Every frame gets its own seed, so its path-tracing noise is independent of the other frames' and the
    noise's share of a frame-to-frame change can be measured and taken out (`noise_change`)."""

    name = REALTIME_PROBE
    variant = "Mitsuba path tracing"
    inputs_label = "the scene"

    def __init__(self, renderer):
        """`renderer`: a capture.PanoramaRenderer of the scene."""
        self.renderer = renderer
        self.frame = 0

    @property
    def map_height(self) -> int:
        return self.renderer.height

    def prepare(self, position):
        return position

    def run(self, position, seed: int | None = None):
        if seed is None:
            self.frame += 1
            seed = self.frame
        return self.renderer.render(position, seed=seed)
