"""Compressed inference of CNN1 and CNN2 (the paper's section 5.3.3): int8 quantisation and channel pruning.

- int8: ONNX Runtime's post-training static quantisation of the exported model (QDQ, per-channel int8
  weights, uint8 activations, min-max ranges), calibrated on the scene's training positions.
- Pruning: every hidden convolution keeps the same share of its output channels, those with the largest L1
  norm (batch norm folded in), so the pruned network is the same architecture at a smaller `width`. It is cut
  from the model's snapshot `epochs` before the end of training and trained those epochs at its new width: it
  has as many epochs as the model it is compared with. torch-pruning groups CNN2's shared encoder with its
  weight branch across the concatenation (checked with 1.6.1), so the slicing is by hand.
"""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import torch
from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
from onnxruntime.quantization.shape_inference import quant_pre_process
from torch import nn

from .atomic import atomic_path, write_text
from .evaluate import heldout_scores
from .export import input_names
from .methods import CNNMethod, OnnxRuntimeMethod
from .metrics import ACCURACY_METRICS, Lpips
from .speed import time_method

INT8 = "onnxruntime int8"


def _convs(sequence: nn.Sequential, prefix: str) -> list[tuple[str, str | None]]:
    """(convolution, batch norm after it or None) parameter prefixes of a sequential stack, in order."""
    children = list(sequence.named_children())
    found = []
    for k, (name, module) in enumerate(children):
        if isinstance(module, nn.Conv2d):
            after = children[k + 1] if k + 1 < len(children) else None
            found.append((f"{prefix}.{name}",
                          f"{prefix}.{after[0]}" if after and isinstance(after[1], nn.BatchNorm2d) else None))
    return found


def pruned_state(model_name: str, model: nn.Module, width: int) -> dict[str, torch.Tensor]:
    """The state_dict of `model` with `width` output channels in every hidden convolution: the channels whose
    filters have the largest L1 norm times their batch norm's scale. The RGB convolution keeps its 3."""
    state = {k: v.clone() for k, v in model.state_dict().items()}

    def importance(conv: str, norm: str | None) -> torch.Tensor:
        l1 = state[f"{conv}.weight"].abs().flatten(1).sum(1)
        if norm is None:
            return l1
        return l1 * state[f"{norm}.weight"].abs() / torch.sqrt(state[f"{norm}.running_var"] + 1e-5)

    def keep_outputs(conv: str, norm: str | None) -> torch.Tensor:
        kept = torch.sort(torch.topk(importance(conv, norm), width).indices).values
        for key in (f"{conv}.weight", f"{conv}.bias"):
            state[key] = state[key][kept]
        if norm is not None:
            for key in ("weight", "bias", "running_mean", "running_var"):
                state[f"{norm}.{key}"] = state[f"{norm}.{key}"][kept]
        return kept

    def keep_inputs(conv: str, kept: torch.Tensor) -> None:
        state[f"{conv}.weight"] = state[f"{conv}.weight"][:, kept]

    def prune_chain(convs: list[tuple[str, str | None]], last_kept: bool) -> torch.Tensor:
        """Prune each convolution's outputs and the next one's inputs; the last keeps its outputs if `last_kept`."""
        kept = None
        for k, (conv, norm) in enumerate(convs):
            if k == len(convs) - 1 and last_kept:
                break
            kept = keep_outputs(conv, norm)
            if k + 1 < len(convs):
                keep_inputs(convs[k + 1][0], kept)
        return kept

    if model_name == "cnn1":
        prune_chain(_convs(model.conv, "conv"), last_kept=True)
        return state
    if model_name != "cnn2":
        raise ValueError(f"pruning is defined for cnn1 and cnn2, not '{model_name}'")
    decoder = _convs(model.decoder, "decoder")
    old_width = state[f"{decoder[0][0]}.weight"].shape[1] // (model.probes + 1)
    encoder = prune_chain(_convs(model.encoder, "encoder"), last_kept=False)
    weights = prune_chain(_convs(model.weights_conv, "weights_conv"), last_kept=False)
    # the decoder's input: the shared encoder's channels once per probe, then the weight branch's
    keep_inputs(decoder[0][0], torch.cat([encoder + p * old_width for p in range(model.probes)]
                                         + [weights + model.probes * old_width]))
    prune_chain(decoder, last_kept=True)
    return state


def pruning_width(width: int, ratio: float) -> int:
    """The channels a pruning `ratio` (share removed) leaves of `width`: at least one."""
    return max(1, round(width * (1 - ratio)))


def pruned_initial(snapshot_path: str | Path, ratio: float) -> tuple[int, tuple[str, dict]]:
    """(new width, train()'s `initial`) of a snapshot pruned by `ratio`."""
    method = CNNMethod.load(snapshot_path)
    width = pruning_width(method.settings["width"], ratio)
    label = f"{Path(snapshot_path).name} pruned to width {width} (L1 x batch-norm scale)"
    return width, (label, pruned_state(method.name, method.model, width))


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
        quantize_static(str(prepared), str(tmp), CalibrationReader(method, positions, input_names(method.name)),
                        quant_format=QuantFormat.QDQ, per_channel=True, activation_type=QuantType.QUInt8,
                        weight_type=QuantType.QInt8, calibrate_method=CalibrationMethod.MinMax)


def training_positions(dataset_path: str | Path) -> np.ndarray:
    with np.load(dataset_path) as data:
        return data["positions"].astype(np.float64)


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


def compression_variants(model_path: str | Path, onnx_path: str | Path, int8_path: str | Path | None,
                         pruned_path: str | Path | None, calibration: np.ndarray) -> dict:
    """Every way of running one trained CNN, by label: torch fp32 and optimised, ONNX Runtime fp32 and (with
    its file) int8, and (with its file) the pruned network in torch fp32 and optimised."""
    base = CNNMethod.load(model_path)
    variants = {"fp32": base, "optimised": CNNMethod.load(model_path, fast=True),
                "onnxruntime fp32": OnnxRuntimeMethod(base, onnx_path, "fp32")}
    if int8_path is not None:
        variants[INT8] = OnnxRuntimeMethod(base, int8_path, "int8", calibration)
    if pruned_path is not None:
        pruned = CNNMethod.load(pruned_path)
        width = pruned.settings["width"]
        variants |= {f"pruned w{width}": pruned, f"pruned w{width} optimised": CNNMethod.load(pruned_path, fast=True)}
    return variants


def evaluate_compression(scene, variants: dict, idw, heldout_dir: str | Path, positions: np.ndarray, repeats: int,
                         full_height: int, full_repeats: int, max_seconds: float | None = None) -> list[dict]:
    """One row per variant of one model: held-out MSE, FLIP and LPIPS and their change against torch fp32, time
    per prediction at the trained size and (timing twins) at `full_height`, the latter also as a ratio to
    the IDW blend timed in the same job at that size."""
    scores = heldout_scores(scene, variants, heldout_dir, Lpips()).groupby("method")[list(ACCURACY_METRICS)].mean()
    idw_full = time_method(idw.resized(full_height), positions, full_repeats, scene.exposure, max_seconds)
    rows = []
    for label, method in variants.items():
        trained = time_method(method, positions, repeats, scene.exposure, max_seconds)
        full = time_method(method.resized(full_height), positions, full_repeats, scene.exposure, max_seconds)
        rows.append({
            "scene": scene.name, "model": method.name, "variant": label, "runtime": method.variant,
            "width": method.settings["width"],
            **{f"heldout_{m}": float(scores.loc[label, m]) for m in ACCURACY_METRICS},
            **{f"{m}_change_pct": 100 * float(scores.loc[label, m] / scores.loc["fp32", m] - 1) for m in ACCURACY_METRICS},
            "total_ms": trained["total_ms"], "predict_ms": trained["predict_ms"],
            "full_size": f"{2 * full_height}x{full_height}", "full_total_ms": full["total_ms"],
            "full_predict_ms": full["predict_ms"], "idw_full_total_ms": idw_full["total_ms"],
            "idw_full_predict_ms": idw_full["predict_ms"],
            "full_total_vs_idw": full["total_ms"] / idw_full["total_ms"],
            "full_predict_vs_idw": full["predict_ms"] / idw_full["predict_ms"]})
    fp32 = next(r for r in rows if r["variant"] == "fp32")
    for row in rows:
        row["full_speedup_vs_fp32"] = fp32["full_total_ms"] / row["full_total_ms"]
    return rows
