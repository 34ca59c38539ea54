"""The registry of models.

Everything that differs between the trained networks lives here, in one entry per model: its class and its
inputs (`NetworkInputs`: how they are made at a point, from a training batch and at random, their ONNX
names and how an engine computes them). Training, export, timing, pruning and the benchmarks read the entry,
so a new model is one entry here, its class in networks.py and its name in core.names.MODELS (the
workflow's torch-free copy of the registry's keys).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Callable

import numpy as np
import torch
from torch import nn

from ..core.names import MODELS
from ..scene.triangulation import SIMPLEX
from .networks import CNN1, CNN2, CNN3
from .reproject import feature_channels, features

MAP_UNIT = "the training encoding scaled to [0, 1] (LDR: 8-bit sRGB / 255)"


class NetworkInputs:
    """How a network's inputs are made. `names` are its forward() arguments in order (also the ONNX inputs);
    `depth_aware` inputs come from the probes' depth (the model file keeps their geometry, the training job
    reads the packed warps). `method` is the methods.cnn.CNNMethod of a trained model (which imports this
    registry), `batches` a learning.training.Batches."""

    names: tuple[str, ...]
    depth_aware = False

    def in_features(self, dimension: int) -> int:
        """The network's `in_features` in a scene of `dimension` (2: planar, 3: volume)."""
        return dimension

    def at(self, method, positions: np.ndarray) -> tuple[torch.Tensor, ...]:
        """The inputs at world positions (n, 3), on the method's device in its dtype."""
        raise NotImplementedError

    def of_samples(self, batches, index: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """The inputs of training samples `index` of a learning.training.Batches."""
        raise NotImplementedError

    def forward(self, model: nn.Module, batches, index: torch.Tensor) -> torch.Tensor:
        """The network's maps for training samples `index` (same maps as model(*of_samples(...)))."""
        return model(*self.of_samples(batches, index))

    def random(self, batch: int, height: int, in_features: int) -> tuple[torch.Tensor, ...]:
        """Random inputs of the right shape and range, for benchmarks."""
        raise NotImplementedError

    def describe(self, method) -> dict[str, str]:
        """Each input's shape and meaning, for an engine (ONNX metadata)."""
        raise NotImplementedError


class CoordinateInputs(NetworkInputs):
    """CNN1's: the point's coordinates, normalised over the ROI."""

    names = ("coordinates",)

    def at(self, method, positions):
        return (torch.from_numpy(method.normalisation(positions)).to(method.device, method.dtype),)

    def of_samples(self, batches, index):
        return (batches.coords[index],)

    def random(self, batch, height, in_features):
        return (torch.rand(batch, in_features) * 2 - 1,)

    def describe(self, method):
        axes = list(method.normalisation.axes)
        return {"coordinates": f"(batch, {len(axes)}) float32: world axes {axes} of the point, "
                               "(p - centre) / half_extent"}


class ProbeInputs(NetworkInputs):
    """CNN2's: the maps of the enclosing simplex's probes and their inverse-distance weights."""

    names = ("probes", "weights")

    def at(self, method, positions):
        located = [method.triangulation.idw(c) for c in method.triangulation.coordinates(positions)]
        simplices = torch.as_tensor(np.array([s for s, _ in located]), device=method.device)
        weights = torch.as_tensor(np.array([w for _, w in located], dtype=np.float32), device=method.device)
        return method.probe_maps[simplices].to(method.dtype), weights.to(method.dtype)

    def of_samples(self, batches, index):
        return batches.probe_maps[batches.simplices[index]].float() * batches.scale, batches.weights[index]

    def forward(self, model, batches, index):
        """CNN2 encodes each probe of the batch once (a third of the encoder's work on a 25-probe scene at
        batch 16)."""
        return model.forward_indexed(batches.probe_units(), batches.simplices[index], batches.weights[index])

    def random(self, batch, height, in_features):
        probes = in_features + 1
        return torch.rand(batch, probes, 3, height, 2 * height), torch.full((batch, probes), 1 / probes)

    def describe(self, method):
        h, w = method.map_height, 2 * method.map_height
        probes, simplex = method.triangulation.dimension + 1, SIMPLEX[method.triangulation.dimension]
        return {"probes": f"(batch, {probes}, 3, {h}, {w}) float32: the maps of the {probes} probes of the "
                          f"Delaunay {simplex} around the point, each in {MAP_UNIT}",
                "weights": f"(batch, {probes}) float32: their inverse-distance weights 1 / (|p_i - x| + 1e-9), "
                           f"normalised to sum 1 (outside the probes' hull: the closest {simplex})"}


class ReprojectionInputs(NetworkInputs):
    """CNN3's: the features of the simplex's probes warped to the point (methods.reproject.features)."""

    names = ("features",)
    depth_aware = True

    def in_features(self, dimension):
        return feature_channels(dimension + 1)

    def at(self, method, positions):
        r = method.reprojection
        warps = [features(r.warp(r.prepare(p)), method.exposure, method.encoding) for p in positions]
        return (torch.from_numpy(np.stack(warps)).to(method.device, method.dtype),)

    def of_samples(self, batches, index):
        return (batches.features[index].float() * batches.scale,)

    def random(self, batch, height, in_features):
        return (torch.rand(batch, in_features, height, 2 * height),)

    def describe(self, method):
        h, w = method.map_height, 2 * method.map_height
        probes, simplex = method.triangulation.dimension + 1, SIMPLEX[method.triangulation.dimension]
        return {"features": f"(batch, {method.settings['in_features']}, {h}, {w}) float32: the reprojection of "
                            f"the {simplex}'s probes (probeinterp.methods.reproject.features: reprojected map, IDW map, "
                            f"each probe's warped map masked by agreement, {probes} agreement masks, hole mask, "
                            "nearness)"}


@dataclass(frozen=True)
class Model:
    """One trainable model: `build(in_features, height, width, fc_out, padding, **architecture)` makes its
    network; `architecture` names the options of its class beyond those (the config's training.<model> keys
    of the same names)."""

    name: str
    build: Callable[..., nn.Module]
    inputs: NetworkInputs
    architecture: tuple[str, ...] = ()


MODEL_REGISTRY = {model.name: model for model in (
    Model("cnn1", CNN1, CoordinateInputs(), ("stages",)),
    Model("cnn2", CNN2, ProbeInputs(), ("stages",)),
    # a declared deviation from the paper: CNN2 whose output corrects the IDW blend of its probes
    Model("cnn2_residual", partial(CNN2, residual=True), ProbeInputs(), ("stages",)),
    Model("cnn3", CNN3, ReprojectionInputs()),
)}
assert tuple(MODEL_REGISTRY) == MODELS, "core.names.MODELS must list the registry's models, in its order"


def model_entry(name: str) -> Model:
    if name not in MODEL_REGISTRY:
        raise ValueError(f"unknown model '{name}' (one of {MODELS})")
    return MODEL_REGISTRY[name]


def build_model(name: str, height: int, width: int, fc_out: int, in_features: int | None = None,
                padding: str = "zeros", **architecture) -> nn.Module:
    """The factory the training rule, the checkpoints and the benchmarks all use. `in_features`: the
    network's input count (NetworkInputs.in_features; by default a planar scene's); `fc_out` is unused by
    networks without a fully connected stack (CNN3); `architecture`: options of the model's Model.architecture."""
    entry = model_entry(name)
    unknown = sorted(set(architecture) - set(entry.architecture))
    if unknown:
        raise ValueError(f"{name} has no option {', '.join(unknown)} (its options: {', '.join(entry.architecture) or 'none'})")
    in_features = entry.inputs.in_features(2) if in_features is None else in_features
    return entry.build(in_features, height, width, fc_out, padding, **architecture)
