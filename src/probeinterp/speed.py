"""Fast inference and prediction timing (paper section 4.2).

Inference optimisation: eval mode, no autograd, batch norm folded into the convolutions, channels_last
memory, and bf16 only where its maps agree with fp32 within BF16_TOLERANCE (otherwise refused, fp32 kept).
"""
from __future__ import annotations

import copy
import logging
import platform
import time
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch.fx.experimental.optimization import fuse

log = logging.getLogger(__name__)
# bf16 is accepted when its LDR maps differ from fp32 by at most this (0-255 levels): mean, max
BF16_TOLERANCE = (1.0, 16.0)


def has_bf16_units(device) -> bool:
    """Whether `device` computes in bf16 natively: a GPU from compute capability 8.0 (Ampere) on, a CPU with
    AVX-512 BF16 or AMX. Elsewhere bf16 is emulated: on an AVX2-only CPU a bf16 training step of CNN1 is
    8x slower than fp32 (`python -m probeinterp.bench`), so bf16 is only ever chosen where this holds."""
    device = torch.device(device)
    if device.type == "cuda":
        return torch.cuda.get_device_capability(device) >= (8, 0)
    return bool(torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported())


def reduced_precision_error(model: torch.nn.Module, inputs: tuple[torch.Tensor, ...],
                            to_images: Callable[[torch.Tensor], np.ndarray], dtype: torch.dtype) -> tuple[float, float]:
    """(mean, max) absolute difference in LDR levels between the images of fp32 and of `dtype` inference
    on `inputs`, both through `to_images` (the method's own conversion to LDR). `model` is not changed:
    the trial runs on a copy."""
    trial = copy.deepcopy(model).to(dtype)
    with torch.inference_mode():
        reference = to_images(model(*inputs)).astype(np.int16)
        reduced = to_images(trial(*(x.to(dtype) for x in inputs))).astype(np.int16)
    diff = np.abs(reference - reduced)
    return float(diff.mean()), float(diff.max())


def optimise_for_inference(model: torch.nn.Module, check: tuple[tuple[torch.Tensor, ...], Callable] | None = None,
                           bf16: bool | None = None) -> tuple[torch.nn.Module, torch.dtype]:
    """The model ready for fast inference and the dtype its inputs must have.

    `bf16`: None checks bf16 against fp32 on `check` = (inputs, to_images) where the hardware has bf16 units
    (fp32 elsewhere) and keeps it only within BF16_TOLERANCE; True / False force the choice (a timing twin inherits the decision made for its trained
    model). The fp32 model kept when bf16 is refused has exactly the weights it had (folded batch norm aside).
    """
    model = model.eval()
    if any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules()):
        model = fuse(model)  # folds each BatchNorm into the convolution before it
    model = model.to(memory_format=torch.channels_last)
    device = next(model.parameters()).device
    if bf16 is None and not has_bf16_units(device):
        log.info("bf16 refused: %s has no bf16 units", device_name(device))
        bf16 = False
    if bf16 is None:
        mean, worst = reduced_precision_error(model, *check, torch.bfloat16)
        bf16 = mean <= BF16_TOLERANCE[0] and worst <= BF16_TOLERANCE[1]
        log.info("bf16 %s: its LDR maps differ from fp32 by %.2f mean / %.1f max levels (tolerance %s)",
                 "accepted" if bf16 else "refused", mean, worst, BF16_TOLERANCE)
    return (model.to(torch.bfloat16), torch.bfloat16) if bf16 else (model, torch.float32)


def device_name(device) -> str:
    """The hardware a timing ran on, for the tables: the GPU's name, or the CPU's model."""
    device = torch.device(device)
    if device.type == "cuda":
        return f"cuda: {torch.cuda.get_device_name(device)}"
    model = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                  if line.startswith("model name")), None) if Path("/proc/cpuinfo").is_file() else None
    return f"cpu: {model or platform.processor() or platform.machine()}"


MIN_TIMED_REPEATS = 10  # a time cap never leaves fewer repeats than this


def _wait_for(method) -> None:
    """Until a CUDA method's queued kernels are done: its run() returns before the GPU has finished, so
    the prediction's time would otherwise end up in the LDR conversion's (which copies to the host)."""
    device = getattr(method, "device", None)
    if device is not None and torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def time_method(method, positions: np.ndarray, repeats: int, exposure: float,
                max_seconds: float | None = None) -> dict:
    """Mean time (ms) over `repeats` consecutive predictions along `positions` (fewer where they pass
    `max_seconds`, but at least MIN_TIMED_REPEATS: a slow method's mean is as precise with fewer): the total
    (input preparation, prediction, conversion to an LDR image), the prediction alone, and the repeats run."""
    positions = np.asarray(positions, dtype=np.float64)
    for position in positions[:3]:  # warm-up: first-call allocations and lazy initialisation
        method.to_image(method.run(method.prepare(position)), exposure)
    total = predict = 0.0
    count = 0
    while count < repeats and not (max_seconds and total > max_seconds and count >= MIN_TIMED_REPEATS):
        t0 = time.perf_counter()
        prepared = method.prepare(positions[count % len(positions)])
        t1 = time.perf_counter()
        output = method.run(prepared)
        _wait_for(method)
        t2 = time.perf_counter()
        method.to_image(output, exposure)
        t3 = time.perf_counter()
        total += t3 - t0
        predict += t2 - t1
        count += 1
    return {"total_ms": 1e3 * total / count, "predict_ms": 1e3 * predict / count, "repeats": count}


def timing_rows(scene_name: str, methods: dict, positions: np.ndarray, exposure: float, repeats: int,
                full_height: int, full_repeats: int, full_size_skip: tuple[str, ...] = (),
                max_seconds: float | None = None) -> list[dict]:
    """Timing rows of every method at the trained map size and, with twins, at `full_height` (except the
    methods named in `full_size_skip`); each timing stops early past `max_seconds` (see time_method)."""
    rows = []
    for name, method in methods.items():
        base = name.split("@")[0]  # "<method>@fast": the optimised variant of the same method
        timings = [(method, repeats)]
        if full_height != method.map_height and base not in full_size_skip:
            timings.append((method.resized(full_height), full_repeats))
        for timed, count in timings:
            height = timed.map_height
            rows.append({"scene": scene_name, "method": base, "variant": timed.variant,
                         "map_size": f"{2 * height}x{height}", **time_method(timed, positions, count, exposure, max_seconds),
                         "batch_size": 1, "device": device_name(getattr(timed, "device", "cpu")),
                         "threads": torch.get_num_threads(),
                         "weights": timed.inputs_label})
    return rows
