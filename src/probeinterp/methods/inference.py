"""Inference optimisation of a trained network: eval mode, no autograd, batch norm folded into the
convolutions, channels_last memory, and bf16 only on hardware with bf16 units and only where its maps agree
with fp32 within BF16_TOLERANCE (otherwise refused, fp32 kept)."""
from __future__ import annotations

import copy
import logging
from typing import Callable

import numpy as np
import torch
from torch.fx.experimental.optimization import fuse

from ..core.device import device_name, has_bf16_units

log = logging.getLogger(__name__)
# bf16 is accepted when its LDR maps differ from fp32 by at most this (0-255 levels): mean, max
BF16_TOLERANCE = (1.0, 16.0)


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
