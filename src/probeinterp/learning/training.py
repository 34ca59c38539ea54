"""Per-scene training of CNN1 / CNN2 (paper section 3.4): MSE loss (plus an optional term against blur),
Adam, checkpoints, resumable, optionally early-stopped on a validation split of the grid.

`train(...)` is pure: the Snakemake script and the tests call it directly. Losses are reported on the
paper's scale (MSE of 0-255 LDR values) when the encoding is LDR, so they compare with its Table 1.
"""
from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from torch import nn
from tqdm import tqdm

from ..core.atomic import atomic_path, write_text
from ..core.device import device_name, has_bf16_units, select_device
from ..core.names import MODELS
from ..methods.networks import parameter_count
from ..methods.registry import NetworkInputs, build_model, model_entry
from .dataset import TrainingSet

log = logging.getLogger(__name__)


class TrainingError(RuntimeError):
    pass


def uses_autocast(dev: torch.device, mixed_precision: bool) -> bool:
    """Whether training runs its forward pass under bf16 autocast on `dev` (training.mixed_precision), and
    on CUDA the precision of what stays fp32. Hardware without bf16 units (core.device.has_bf16_units: a GPU
    before compute capability 8.0, a CPU without AVX-512 BF16 or AMX) emulates it, slower than fp32, so it
    trains in fp32 (the summary's `precision` says which). On CUDA from 8.0 on, convolutions and matmuls
    outside autocast use TF32 (10-bit mantissa, no coarser than the bf16 of the forward pass), and cuDNN
    picks its fastest kernels for the fixed map size (benchmark mode: CUDA training is not bit for bit
    reproducible anyway, its scatter-add backward being atomic; CPU training is)."""
    if dev.type == "cuda":
        torch.backends.cuda.matmul.fp32_precision = "tf32"
        torch.backends.cudnn.conv.fp32_precision = "tf32"
        torch.backends.cudnn.benchmark = True
    if mixed_precision and not has_bf16_units(dev):
        log.warning("%s has no bf16 units: training in fp32", device_name(dev))
        return False
    return mixed_precision


def _on_cpu(state_dict: dict, copy: bool = False) -> dict:
    """Weights as CPU tensors (the same tensors when they are there already, unless `copy`): a model file
    written on a GPU loads anywhere, with or without map_location."""
    return {key: value.detach().to("cpu", copy=copy) for key, value in state_dict.items()}


@dataclass
class Batches:
    """The training set held in memory in its compact stored dtype; batches become float on demand."""

    data: TrainingSet
    network_inputs: NetworkInputs  # how the model's inputs are made (methods.registry)
    device: torch.device
    features: np.ndarray | None = None  # CNN3's warp features, (n, channels, h, w), stored like the targets
    # (uint8 for LDR, float16 otherwise: dataset.pack_reprojected), so `scale` applies to them too

    def __post_init__(self):
        self.scale = 1 / 255.0 if self.data.encoding == "ldr" else 1.0
        self._probe_units = None  # the probe maps as floats, made on first use
        if self.features is not None:
            self.features = torch.from_numpy(self.features).to(self.device)
        self.targets = torch.from_numpy(self.data.targets).to(self.device)
        self.coords = torch.from_numpy(self.data.coords).to(self.device)
        self.probe_maps = torch.from_numpy(self.data.probe_maps).to(self.device)
        self.simplices = torch.from_numpy(self.data.simplices).to(self.device)
        self.weights = torch.from_numpy(self.data.weights).to(self.device)

    def __len__(self) -> int:
        return len(self.targets)

    def probe_units(self) -> torch.Tensor:
        """Every probe map as floats in [0, 1]."""
        if self._probe_units is None:
            self._probe_units = self.probe_maps.float() * self.scale
        return self._probe_units

    def inputs(self, index: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """The network's inputs for the samples `index`."""
        return self.network_inputs.of_samples(self, index)

    def forward(self, model: nn.Module, index: torch.Tensor) -> torch.Tensor:
        """The model's maps for the samples `index` (those of model(*self.inputs(index)))."""
        return self.network_inputs.forward(model, self, index)

    def target(self, index: torch.Tensor) -> torch.Tensor:
        return self.targets[index].float() * self.scale


def gradient_loss(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean absolute difference of horizontal and vertical image gradients: MSE alone rewards blur where the
    target is uncertain; matching gradients rewards edges where they are."""
    def grads(x):
        return x[..., :, 1:] - x[..., :, :-1], x[..., 1:, :] - x[..., :-1, :]
    (px, py), (tx, ty) = grads(prediction), grads(target)
    return (px - tx).abs().mean() + (py - ty).abs().mean()


def ssim_loss(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """1 - SSIM (pytorch_msssim, a 7-pixel Gaussian window: the maps are 64 pixels high, too small for
    MS-SSIM's five scales). A structural term that none of the evaluation metrics (MSE, FLIP, LPIPS) is."""
    from pytorch_msssim import ssim

    return 1 - ssim(prediction.clamp(0, 1), target, data_range=1.0, win_size=7)


# training.<model>.loss: what is added to the MSE, `loss_weight` times (the reported loss stays the MSE)
LOSS_TERMS = {"mse": None, "mse+gradient": gradient_loss, "mse+ssim": ssim_loss}
# training.<model>.lr_schedule: the paper's constant rate, or a cosine decay to zero over `epochs` (what it
# changes against the constant rate in fewer epochs: docs/methods.md)
LR_SCHEDULES = ("constant", "cosine")


def config_options(training: dict) -> dict:
    """train()'s keyword arguments that come from the config's `training` section (shared by every model)."""
    return {"seed": training["seed"], "device": training["device"], "checkpoint_every": training["checkpoint_every"],
            "max_loss": training["max_loss"], "mixed_precision": training["mixed_precision"],
            "padding": training["longitude_padding"]}


def loss_scale(encoding: str) -> float:
    """Factor from the training loss (unit range) to the reported loss (0-255 scale for LDR)."""
    return 255.0**2 if encoding == "ldr" else 1.0


def _atomic_save(obj, path: Path) -> None:
    with atomic_path(path) as tmp:
        torch.save(obj, tmp)


def _load_reprojected(model_name: str, path: str | Path | None, dataset_path: str | Path) -> dict | None:
    """A depth-aware model's packed warp features and probe geometry, checked against the dataset they were
    made from (None for the others)."""
    if not model_entry(model_name).inputs.depth_aware:
        return None
    if path is None:
        raise TrainingError(f"{model_name} needs the warp features of its dataset (reprojected_path)")
    with np.load(path) as packed:
        reprojected = {key: packed[key] for key in ("features", "maps", "depths", "normals", "positions")}
        names = packed["names"]
    with np.load(dataset_path) as data:
        expected, shape = data["names"], data["targets"].shape[2:]
    if names.tolist() != expected.tolist() or reprojected["features"].shape[2:] != shape:
        raise TrainingError(f"{path}: its {len(names)} samples of {reprojected['features'].shape[2:]} are not "
                            f"those of {dataset_path} ({len(expected)} of {shape}); re-run its packing")
    return reprojected


def validation_split(samples: int, share: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(training, validation) sample indices: a seeded `share` of the grid held out (at least one sample, and
    at least one left to train on); all samples train when `share` is 0."""
    if share == 0:
        return np.arange(samples), np.arange(0)
    count = min(max(1, round(share * samples)), samples - 1)
    if count < 1:
        raise TrainingError(f"a validation split needs at least 2 samples (the dataset has {samples})")
    order = np.random.default_rng(seed).permutation(samples)
    return np.sort(order[count:]), np.sort(order[:count])


def train(model_name: str, dataset_path: str | Path, out_path: str | Path, *, width: int, fc_out: int = 384,
          batch_size: int, epochs: int, lr: float, lr_schedule: str = "constant", loss: str = "mse",
          loss_weight: float = 0.0, validation: float = 0.0, patience: int = 0,
          reprojected_path: str | Path | None = None, seed: int = 0, device: str = "auto", threads: int | None = None,
          checkpoint_every: int = 10, max_loss: float = 1e6, mixed_precision: bool = True, scene: str = "",
          height: int | None = None, history_path: str | Path | None = None,
          summary_path: str | Path | None = None, progress: bool = True, padding: str = "zeros",
          snapshot_epoch: int | None = None, snapshot_path: str | Path | None = None,
          initial: tuple[str, dict] | None = None, **architecture) -> dict:
    """Train one model on one scene's packed dataset; write weights + metadata to `out_path`.

    A checkpoint beside `out_path` is written every `checkpoint_every` epochs and picked up by the next
    call with the same settings, so a killed run resumes where it stopped. A non-finite loss, or one above
    `max_loss` (reported scale), stops training with TrainingError. `padding` is how convolutions pad
    across the longitude seam (methods.networks.PADDINGS; the paper's zeros by default); `architecture`, the
    model's own options (methods.registry.Model.architecture: stages). CNN3 also reads the warp
    features packed by dataset.pack_reprojected (`reprojected_path`). `loss` (LOSS_TERMS) adds `loss_weight`
    times a term against blur to the MSE; the reported loss stays the MSE.

    `validation` > 0 holds that share of the samples out of training (validation_split); their MSE is
    logged every epoch (`val_loss`), the model file keeps the weights of the best epoch, and with `patience`
    > 0 training stops after that many epochs without a better one. `mixed_precision` runs the forward
    pass under bf16 autocast (weights, optimiser and loss stay fp32): more samples/s on a CPU
    with bf16 units (python -m probeinterp.evaluation.bench).

    `snapshot_epoch` / `snapshot_path`: also write the model file as it was after that epoch (what a pruned
    variant continues from, so that it trains as many epochs as the model it is compared with). `initial`:
    (label, state_dict) weights to start from instead of random ones (the pruned network); the label is
    kept in the settings, so a checkpoint of other starting weights is not resumed.
    """
    if model_name not in MODELS:
        raise TrainingError(f"unknown model '{model_name}' (one of {MODELS})")
    if loss not in LOSS_TERMS:
        raise TrainingError(f"{scene}/{model_name}: unknown training loss '{loss}' (one of {', '.join(LOSS_TERMS)})")
    if lr_schedule not in LR_SCHEDULES:
        raise TrainingError(f"{scene}/{model_name}: unknown lr_schedule '{lr_schedule}' "
                            f"(one of {', '.join(LR_SCHEDULES)})")
    if patience and not validation:
        raise TrainingError(f"{scene}/{model_name}: patience {patience} needs a validation split (validation > 0)")
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    if threads:
        torch.set_num_threads(threads)
    torch.manual_seed(seed)
    dev = select_device(device)
    data = TrainingSet.load(dataset_path)
    reprojected = _load_reprojected(model_name, reprojected_path, dataset_path)
    if height is not None:  # a smaller map size than captured (speed-accuracy sweeps)
        if reprojected is not None and height != data.targets.shape[2]:
            raise TrainingError(f"{scene}/cnn3: trains at the captured map size only (asked for height {height})")
        data = data.at_height(height)
    height = data.targets.shape[2]
    in_features = reprojected["features"].shape[1] if reprojected is not None else data.coords.shape[1]
    settings = {"model": model_name, "width": width, "fc_out": fc_out, "batch_size": batch_size, "lr": lr,
                "lr_schedule": lr_schedule,
                "seed": seed, "height": height, "encoding": data.encoding, "in_features": in_features,
                "mixed_precision": mixed_precision, "padding": padding, "loss": loss, "loss_weight": loss_weight,
                "validation": validation, "patience": patience, "architecture": architecture}
    if snapshot_epoch is not None and not 0 < snapshot_epoch < epochs:
        raise TrainingError(f"{scene}/{model_name}: snapshot epoch {snapshot_epoch} is not within 1..{epochs - 1}")
    autocast = uses_autocast(dev, mixed_precision)
    try:
        model = build_model(model_name, height, width, fc_out, in_features, padding, **architecture).to(dev)
    except ValueError as error:
        raise TrainingError(f"{scene}/{model_name}: {error}") from None
    if initial is not None:
        settings["initial"] = initial[0]
        model.load_state_dict(initial[1])
    model = model.to(memory_format=torch.channels_last)
    optimiser = torch.optim.Adam(model.parameters(), lr=lr, fused=True)  # one kernel per step: ~2 ms less a step on CPU
    # stepped once an epoch; a schedule's length is `epochs`, an early stop only cuts it short
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, epochs) if lr_schedule == "cosine" else None
    batches = Batches(data, model_entry(model_name).inputs, dev,
                      None if reprojected is None else reprojected["features"])
    generator = torch.Generator().manual_seed(seed)
    train_index, val_index = (torch.from_numpy(i).to(dev) for i in validation_split(len(batches), validation, seed))
    history: list[dict] = []
    best: dict | None = None  # with a validation split: the best epoch's {epoch, val_loss, model}
    start_epoch, elapsed = 0, 0.0
    checkpoint_path = out_path.with_name(f"{out_path.stem}.checkpoint.pt")
    if checkpoint_path.exists():
        # on the CPU: the generator's state must be a CPU tensor; load_state_dict moves the rest to `dev`
        state = torch.load(checkpoint_path, map_location="cpu", weights_only=False)
        if snapshot_epoch is not None and state["epoch"] > snapshot_epoch and not Path(snapshot_path).exists():
            log.warning("ignoring checkpoint %s: it is past epoch %d, whose snapshot %s is missing",
                        checkpoint_path, snapshot_epoch, snapshot_path)
        elif state["settings"] == settings:
            model.load_state_dict(state["model"])
            optimiser.load_state_dict(state["optimiser"])
            if schedule is not None:
                schedule.load_state_dict(state["schedule"])
            generator.set_state(state["generator"])
            history, start_epoch, elapsed = state["history"], state["epoch"], state["elapsed_s"]
            best = state["best"]
            log.info("resuming %s/%s from epoch %d", scene, model_name, start_epoch)
        else:
            log.warning("ignoring checkpoint %s: trained with other settings", checkpoint_path)
    params = parameter_count(model)
    log.info("%s/%s: %d parameters, %d samples (%d for validation) of %s, device %s, %d threads", scene, model_name,
             params, len(batches), len(val_index), tuple(data.targets.shape[1:]), dev, torch.get_num_threads())
    scale = loss_scale(data.encoding)
    loss_fn, blur_term = nn.MSELoss(), LOSS_TERMS[loss]
    model.train()

    def validation_loss() -> float:
        """The MSE (reported scale) of the held-out samples, in eval mode (batch norm's running statistics)."""
        model.eval()
        with torch.no_grad():
            total = sum(loss_fn(batches.forward(model, index).float(), batches.target(index)).double() * len(index)
                        for index in val_index.split(batch_size))
        model.train()
        return float(total) / len(val_index) * scale

    def model_file(state_dict: dict, summary: dict) -> dict:
        """Everything needed to predict: weights, settings, the inputs' normalisation and the probes."""
        return {"settings": settings, "state_dict": _on_cpu(state_dict), "summary": summary,
                "normalisation": data.normalisation.to_dict(), "exposure": data.exposure,
                "triangulation": data.triangulation.to_dict(), "probe_maps": torch.from_numpy(data.probe_maps),
                "geometry": None if reprojected is None else {k: v for k, v in reprojected.items() if k != "features"}}

    bar = tqdm(range(start_epoch, epochs), desc=f"{scene}/{model_name}", unit="epoch", disable=not progress,
               initial=start_epoch, total=epochs)
    for epoch in bar:
        t0 = time.perf_counter()
        # the epoch's order drawn on the CPU (the same on every device), moved to `dev` once
        order = train_index[torch.randperm(len(train_index), generator=generator).to(dev)]
        # losses summed and checked on `dev` (float64) at the end of the epoch: a .item() every step would
        # wait for the GPU each time
        total = torch.zeros((), dtype=torch.float64, device=dev)
        worst = torch.zeros((), dtype=torch.float64, device=dev)
        seen = 0
        for index in order.split(batch_size):
            with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=autocast):
                prediction = batches.forward(model, index)
            target = batches.target(index).contiguous(memory_format=torch.channels_last)
            error = loss_fn(prediction.float(), target)
            objective = error + loss_weight * blur_term(prediction.float(), target) if blur_term else error
            optimiser.zero_grad(set_to_none=True)
            objective.backward()
            optimiser.step()
            value = error.detach().double() * scale
            total += value * len(index)
            worst = torch.maximum(worst, value)  # NaN stays NaN
            seen += len(index)
        worst, total = worst.item(), total.item()
        if schedule is not None:
            schedule.step()
        elapsed += time.perf_counter() - t0
        if not math.isfinite(worst) or worst > max_loss:
            value = worst
            raise TrainingError(f"{scene}/{model_name}: loss {value:.4g} at epoch {epoch + 1} is "
                                f"{'not finite' if not math.isfinite(value) else f'above max_loss {max_loss:g}'}; "
                                f"lower training.{model_name}.lr (now {lr}) or check the dataset {dataset_path}")
        history.append({"epoch": epoch + 1, "loss": total / seen, "elapsed_s": elapsed})
        if len(val_index):
            history[-1]["val_loss"] = val_loss = validation_loss()
            if best is None or val_loss < best["val_loss"]:
                best = {"epoch": epoch + 1, "val_loss": val_loss, "model": _on_cpu(model.state_dict(), copy=True)}
        bar.set_postfix(loss=f"{total / seen:.1f}", **({"val": f"{history[-1]['val_loss']:.1f}"} if best else {}))
        stop = bool(patience) and epoch + 1 - best["epoch"] >= patience
        # an early stop before the snapshot epoch: the snapshot is the last epoch's (a pruned variant's start)
        if epoch + 1 == snapshot_epoch or (stop and snapshot_epoch is not None and epoch + 1 < snapshot_epoch):
            _atomic_save(model_file(model.state_dict(), {"epochs": epoch + 1, "snapshot": True}), Path(snapshot_path))
        if stop:
            log.info("%s/%s: no better validation loss in %d epochs: stopping at epoch %d (best %d, %.1f)", scene,
                     model_name, patience, epoch + 1, best["epoch"], best["val_loss"])
            break
        if (epoch + 1) % checkpoint_every == 0 and epoch + 1 < epochs:
            _atomic_save({"settings": settings, "model": model.state_dict(), "optimiser": optimiser.state_dict(),
                          "generator": generator.get_state(), "history": history, "epoch": epoch + 1,
                          "schedule": None if schedule is None else schedule.state_dict(),
                          "elapsed_s": elapsed, "best": best}, checkpoint_path)
    summary = {"scene": scene, "model": model_name, "width": width, "fc_out": fc_out, "parameters": params,
               "epochs": epochs, "batch_size": batch_size, "lr": lr, "lr_schedule": lr_schedule, "height": height,
               "samples": len(batches),
               "last_loss": history[-1]["loss"] if history else float("nan"), "wall_s": elapsed,
               "samples_per_s": len(batches) * len(history) / elapsed if elapsed else float("nan"),
               "device": str(dev), "threads": torch.get_num_threads(), "encoding": data.encoding,
               "precision": "bf16 autocast" if autocast else "fp32", "loss": loss, "loss_weight": loss_weight,
               "architecture": architecture, "epochs_trained": len(history)}
    if best is not None:
        summary.update(validation_samples=len(val_index), best_epoch=best["epoch"], best_val_loss=best["val_loss"],
                       last_val_loss=history[-1]["val_loss"])
    _atomic_save(model_file(best["model"] if best else model.state_dict(), summary), out_path)
    if history_path is not None:
        with atomic_path(Path(history_path)) as tmp:
            pd.DataFrame(history, columns=list(history[0]) if history else ["epoch", "loss", "elapsed_s"]).to_csv(
                tmp, index=False, float_format="%.6g")
    if summary_path is not None:
        write_text(summary_path, json.dumps(summary, indent=1))
    checkpoint_path.unlink(missing_ok=True)
    log.info("trained %s", summary)
    return summary
