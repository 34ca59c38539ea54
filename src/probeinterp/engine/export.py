"""ONNX export of a trained CNN, for engines (Unity Sentis imports opsets 7-15, ONNX Runtime any).

The exported graph is the network alone, fp32, with a dynamic batch axis. What an engine must do around it
(normalise the point, look up the simplex and its weights, decode the output) is written into the
model's metadata as JSON, and the file is checked against torch by running both on real inputs.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
import torch

from ..core.atomic import atomic_path, write_text
from ..core.encoding import LOG_SCALE
from ..core.panorama import DEPTH_CONVENTION
from ..methods.cnn import CNNMethod
from ..methods.onnx import onnx_session

OPSET = 15  # the newest Unity Sentis imports
# The exported model's maps may differ from torch's by this much (LDR levels, 0-255) anywhere: fp32 in both,
# so only the order of summation differs, and a value on a rounding boundary can move one level
MAX_LDR_DIFFERENCE = 2
MAP_LAYOUT = ("NCHW, RGB, equirectangular (width = 2 x height): row 0 looks along +y, longitude +pi at the "
              "left edge to -pi at the right, longitude 0 along +z and +pi/2 along +x (Mitsuba's world, y up)")


class ExportError(RuntimeError):
    """An exported model that does not reproduce its torch original; the message names the file."""


def _decoding(method: CNNMethod) -> str:
    if method.encoding == "ldr":
        return (f"output in [0, 1] is the sRGB-encoded LDR map of radiance x 2^{method.exposure}; "
                f"linear radiance = srgb_to_linear(clip(output, 0, 1)) / 2^{method.exposure}")
    return (f"output in [0, 1] is log1p(radiance x 2^{method.exposure}) / {LOG_SCALE!r}; "
            f"linear radiance = expm1(clip(output, 0, 1) x {LOG_SCALE!r}) / 2^{method.exposure}")


def metadata(method: CNNMethod) -> dict[str, str]:
    """What an engine needs to feed the network and read its map, as ONNX metadata_props (strings)."""
    h, w = method.map_height, 2 * method.map_height
    inputs = method.inputs.describe(method)
    props = {
        "probeinterp.model": method.name,
        "probeinterp.inputs": json.dumps(inputs),
        "probeinterp.output": json.dumps({"map": f"(batch, 3, {h}, {w}) float32: {_decoding(method)}"}),
        "probeinterp.map_layout": MAP_LAYOUT,
        "probeinterp.encoding": method.encoding,
        "probeinterp.exposure": repr(method.exposure),
        "probeinterp.normalisation": json.dumps(method.normalisation.to_dict()),
        "probeinterp.triangulation": json.dumps(method.triangulation.to_dict()),
        "probeinterp.settings": json.dumps(method.settings),
    }
    if method.inputs.depth_aware:
        props["probeinterp.depth_convention"] = DEPTH_CONVENTION
        props["probeinterp.display_size"] = (
            f"at a map size other than {w}x{h}: run the network at {w}x{h} and add its correction (map - "
            f"features[:, :3]), resampled bilinearly (half-pixel centres), to the reprojected map at that size "
            f"in the same encoding")
    return props


def export_onnx(method: CNNMethod, path: str | Path) -> None:
    """Write `method`'s fp32 network as ONNX (opset OPSET, dynamic batch) with its metadata."""
    path = Path(path)
    inputs = method.prepare(method.check_positions()[:1])
    names = list(method.inputs.names)
    with atomic_path(path) as tmp:
        torch.onnx.export(method.model, inputs, str(tmp), input_names=names, output_names=["map"],
                          opset_version=OPSET, dynamo=False,
                          dynamic_axes={name: {0: "batch"} for name in [*names, "map"]})
        model = onnx.load(str(tmp))
        onnx.helper.set_model_props(model, metadata(method))
        onnx.checker.check_model(model)
        onnx.save(model, str(tmp))


def compare_with_torch(method: CNNMethod, path: str | Path, positions: np.ndarray) -> dict:
    """Run the ONNX file and the torch network at `positions`; the difference of their LDR maps (0-255
    levels, through the method's own conversion) and of their raw outputs."""
    inputs = method.prepare(positions)
    reference = method.run(inputs).float()
    outputs = onnx_session(path).run(None, {name: x.numpy() for name, x in zip(method.inputs.names, inputs)})[0]
    exported = torch.from_numpy(outputs)
    ldr = np.abs(method.to_images(reference).astype(np.int16) - method.to_images(exported).astype(np.int16))
    return {"model": method.name, "opset": OPSET, "positions": len(positions),
            "max_ldr_difference": int(ldr.max()), "mean_ldr_difference": float(ldr.mean()),
            "max_output_difference": float((reference - exported).abs().max())}


def export_checked(model_path: str | Path, onnx_path: str | Path, report_path: str | Path) -> dict:
    """Export a trained model and check it against torch at every probe and simplex centroid (the inputs
    bf16 is checked on); refuse a file whose maps differ by more than MAX_LDR_DIFFERENCE levels."""
    method = CNNMethod.load(model_path)
    export_onnx(method, onnx_path)
    report = compare_with_torch(method, onnx_path, method.check_positions())
    if report["max_ldr_difference"] > MAX_LDR_DIFFERENCE:
        Path(onnx_path).unlink()
        raise ExportError(f"{onnx_path}: ONNX Runtime's maps differ from torch's by up to "
                          f"{report['max_ldr_difference']} LDR levels (tolerance {MAX_LDR_DIFFERENCE}); not kept")
    write_text(report_path, json.dumps(report, indent=2) + "\n")
    return report
