"""int8 inference of a trained CNN (the paper's section 5.3.3): ONNX Runtime's post-training static quantisation
of the exported model (QDQ, per-channel int8 weights, uint8 activations, min-max ranges), calibrated on the
scene's training positions and checked against fp32 at every probe and simplex centroid; a skip path from an
input to the output (cnn2_residual's IDW blend) stays fp32."""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import onnx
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


def skip_path(graph: onnx.GraphProto) -> list[str]:
    """What stays fp32 in a quantised graph: the nodes on a way from an input to an output that passes no
    convolution (cnn2_residual's IDW blend of its input maps, added to the decoder's output), and every other
    consumer of the inputs they read, so that those inputs are not quantised either; none for a network
    without such a way. The blend carries the map's whole detail, and its weights' range calibrated on the
    training positions does not hold a probe's own weight of 1: quantised, a briefly trained cnn2_residual's
    maps moved 13.6 LDR levels on average from fp32 (tests/test_engine.py's planar fixture)."""
    consumers, producers = {}, {}
    for node in graph.node:
        for name in node.input:
            consumers.setdefault(name, []).append(node)
        for name in node.output:
            producers.setdefault(name, []).append(node)

    def reached(starts: list[str], neighbours: dict[str, list], onward) -> set[str]:
        seen, frontier = set(), list(starts)
        while frontier:
            for node in neighbours.get(frontier.pop(), []):
                if node.op_type != "Conv" and node.name not in seen:
                    seen.add(node.name)
                    frontier += onward(node)
        return seen
    inputs = {value.name for value in graph.input} - {weight.name for weight in graph.initializer}  # data alone
    path = (reached(list(inputs), consumers, lambda node: node.output)
            & reached([value.name for value in graph.output], producers, lambda node: node.input))
    read = {name for node in graph.node if node.name in path for name in node.input if name in inputs}
    return sorted(path | {node.name for name in read for node in consumers[name]})


def quantize_int8(method: CNNMethod, onnx_path: str | Path, out_path: str | Path, positions: np.ndarray) -> None:
    """Post-training static int8 quantisation of `method`'s exported fp32 model, calibrated at `positions`;
    the nodes of its skip_path stay fp32."""
    with tempfile.TemporaryDirectory() as folder, atomic_path(out_path) as tmp:
        prepared = Path(folder) / "prepared.onnx"
        # auto_merge: the symbolic shape inference cannot otherwise add cnn2_residual's blend (its batch size
        # taken from the probes' shape) to the decoder's output (batch size unknown)
        quant_pre_process(str(onnx_path), str(prepared), auto_merge=True)
        quantize_static(str(prepared), str(tmp), CalibrationReader(method, positions, method.inputs.names),
                        quant_format=QuantFormat.QDQ, per_channel=True, activation_type=QuantType.QUInt8,
                        weight_type=QuantType.QInt8, calibrate_method=CalibrationMethod.MinMax,
                        nodes_to_exclude=skip_path(onnx.load(str(prepared)).graph))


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
