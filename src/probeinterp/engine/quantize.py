"""int8 inference of a trained CNN (the paper's section 5.3.3): ONNX Runtime's post-training static quantisation
of the exported model (QDQ, per-channel int8 weights, uint8 activations, min-max ranges), calibrated on the
scene's training positions and checked against fp32 at every probe and simplex centroid."""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
from onnxruntime.quantization.shape_inference import quant_pre_process

from ..core.atomic import atomic_path, write_text
from ..learning.dataset import training_positions
from ..methods.cnn import CNNMethod
from ..methods.onnx import OnnxRuntimeMethod

INT8 = "onnxruntime int8"


class CalibrationReader:
    """ONNX Runtime's calibration input: the network's inputs at each calibration position, one at a time."""

    def __init__(self, method, positions: np.ndarray, names: list[str]):
        self.feeds = iter([{name: x.float().numpy() for name, x in zip(names, method.prepare(p))} for p in positions])

    def get_next(self):
        return next(self.feeds, None)


def quantize_int8(method: CNNMethod, onnx_path: str | Path, out_path: str | Path, positions: np.ndarray) -> None:
    """Post-training static int8 quantisation of `method`'s exported fp32 model, calibrated at `positions`."""
    with tempfile.TemporaryDirectory() as folder, atomic_path(out_path) as tmp:
        prepared = Path(folder) / "prepared.onnx"
        quant_pre_process(str(onnx_path), str(prepared))
        quantize_static(str(prepared), str(tmp), CalibrationReader(method, positions, method.inputs.names),
                        quant_format=QuantFormat.QDQ, per_channel=True, activation_type=QuantType.QUInt8,
                        weight_type=QuantType.QInt8, calibrate_method=CalibrationMethod.MinMax)


def quantize_checked(model_path: str | Path, onnx_path: str | Path, dataset_path: str | Path,
                     out_path: str | Path, report_path: str | Path) -> dict:
    """Quantise a trained model's ONNX file on its training positions; report how far its maps move from
    fp32 (LDR levels) at every probe and simplex centroid, and the files' sizes."""
    method = CNNMethod.load(model_path)
    positions = training_positions(dataset_path)
    quantize_int8(method, onnx_path, out_path, positions)
    fp32, int8 = OnnxRuntimeMethod(method, onnx_path, "fp32"), OnnxRuntimeMethod(method, out_path, "int8")
    check = method.check_positions()
    diff = np.abs(fp32.to_images(fp32.run(fp32.prepare(check))).astype(np.int16)
                  - int8.to_images(int8.run(int8.prepare(check))).astype(np.int16))
    report = {"model": method.name, "calibration_positions": len(positions), "check_positions": len(check),
              "max_ldr_difference": int(diff.max()), "mean_ldr_difference": float(diff.mean()),
              "fp32_bytes": Path(onnx_path).stat().st_size, "int8_bytes": Path(out_path).stat().st_size}
    write_text(report_path, json.dumps(report, indent=2) + "\n")
    return report
