"""Channel pruning of CNN1 and CNN2 (the paper's section 5.3.3; int8 is engine.quantize).

Every hidden convolution keeps the same share of its output channels, those with the largest L1
  norm (batch norm folded in), so the pruned network is the same architecture at a smaller `width`. It is cut
  from the model's snapshot `epochs` before the end of training and trained those epochs at its new width: it
  has as many epochs as the model it is compared with. torch-pruning groups CNN2's shared encoder with its
  weight branch across the concatenation (checked with 1.6.1), so the slicing is by hand.
"""
from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from ..methods.cnn import CNNMethod
from ..methods.networks import CNN1, CNN2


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

    if isinstance(model, CNN1):
        prune_chain(_convs(model.conv, "conv"), last_kept=True)
        return state
    if not isinstance(model, CNN2):
        raise ValueError(f"pruning is defined for CNN1 and CNN2, not '{model_name}' ({type(model).__name__})")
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


