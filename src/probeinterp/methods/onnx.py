"""A trained CNN's exported ONNX file run by ONNX Runtime, as an engine would run it."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .cnn import CNNMethod, WrappedNetwork


def onnx_session(path: str | Path, threads: int | None = None):
    """An ONNX Runtime CPU session with torch's thread count and no spinning threads (idle ORT threads that
    spin would take the cores from torch code running between calls)."""
    import onnxruntime

    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = threads or torch.get_num_threads()
    options.inter_op_num_threads = 1
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


class OnnxRuntimeMethod(WrappedNetwork):
    """A trained CNN's exported ONNX file (fp32 or int8) run by ONNX Runtime; inputs and the conversion of
    its maps are its torch model's (`base`), so both are measured the same way."""

    def __init__(self, base: CNNMethod, onnx_path: str | Path, precision: str,
                 calibration: np.ndarray | None = None):
        """`calibration`: positions a timing twin's int8 model is calibrated at (evaluation.timing.timing_twin)."""
        self.base, self.path, self.precision, self.calibration = base, Path(onnx_path), precision, calibration
        self.name, self.settings, self.exposure = base.name, base.settings, base.exposure
        self.names = base.inputs.names
        self.session = onnx_session(onnx_path)

    @property
    def map_height(self) -> int:
        return self.base.map_height

    @property
    def variant(self) -> str:
        return f"onnxruntime {self.precision}"

    @property
    def inputs_label(self) -> str:
        return self.base.inputs_label

    def prepare(self, positions) -> dict[str, np.ndarray]:
        return {name: x.float().numpy() for name, x in zip(self.names, self.base.prepare(positions))}

    def run(self, feed: dict[str, np.ndarray]) -> torch.Tensor:
        return torch.from_numpy(self.session.run(None, feed)[0])
