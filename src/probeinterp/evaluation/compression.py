"""Compressed inference evaluated (the paper's section 5.3.3): every way of running one trained CNN (torch
fp32 and optimised, ONNX Runtime fp32 and int8, pruned), scored on the held-out points and timed."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..engine.quantize import INT8
from ..methods.cnn import CNNMethod
from ..methods.onnx import OnnxRuntimeMethod
from .evaluate import heldout_scores
from .metrics import ACCURACY_METRICS, Lpips
from .timing import time_methods, timing_twin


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
    the IDW blend timed in turns with them at that size."""
    scores = heldout_scores(scene, variants, heldout_dir, Lpips()).groupby("method")[list(ACCURACY_METRICS)].mean()
    # every variant, and IDW at the full size, timed in turns (time_methods): their ratios compare the same seconds
    trained_times = time_methods([(method, repeats) for method in variants.values()], positions, scene.exposure,
                                 max_seconds)
    idw_full, *full_times = time_methods([(timing_twin(idw, full_height), full_repeats)] +
                                         [(timing_twin(method, full_height), full_repeats) for method in variants.values()],
                                         positions, scene.exposure, max_seconds)
    rows = []
    for (label, method), trained, full in zip(variants.items(), trained_times, full_times):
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
