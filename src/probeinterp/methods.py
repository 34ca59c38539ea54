"""Every way of getting an environment map at a point, behind one interface: position in, HDR map out.

Probe baselines blend linear HDR radiance, as engines do; the CNNs decode their output back to linear
radiance, so every method's map goes through the same LDR conversion before any metric.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .dataset import Normalisation, decode, to_unit
from .models import build_model
from .panorama import read_exr
from .triangulation import Triangulation

PROBE_METHODS = ("idw", "barycentric", "nearest")
CNN_METHODS = ("cnn1", "cnn2")
METHODS = CNN_METHODS + PROBE_METHODS


class ProbeBlend:
    """Interpolated reflection probes: IDW over the enclosing triangle (the paper's baseline),
    barycentric (linear) over it, or the nearest probe alone."""

    def __init__(self, name: str, probe_maps: np.ndarray, triangulation: Triangulation):
        if name not in PROBE_METHODS:
            raise ValueError(f"unknown probe method '{name}' (one of {PROBE_METHODS})")
        self.name, self.probe_maps, self.triangulation = name, probe_maps, triangulation

    @classmethod
    def from_files(cls, name: str, probes_dir: str | Path, triangulation: Triangulation) -> "ProbeBlend":
        maps = np.stack([read_exr(Path(probes_dir) / f"{i}.exr")[0] for i in triangulation.ids])
        return cls(name, maps, triangulation)

    def blend(self, position) -> tuple[np.ndarray, np.ndarray]:
        """(probe indices, weights) this method uses at `position` (x, y, z)."""
        xz = np.asarray(position, dtype=np.float64)[[0, 2]]
        if self.name == "nearest":
            return np.array([self.triangulation.nearest(xz)]), np.ones(1)
        if self.name == "idw":
            return self.triangulation.idw(xz)
        return self.triangulation.locate(xz)

    def predict(self, position) -> np.ndarray:
        indices, weights = self.blend(position)
        return np.tensordot(weights.astype(np.float32), self.probe_maps[indices], axes=1)


class CNNMethod:
    """A trained CNN1 or CNN2, loaded from its .pt file with everything needed to predict."""

    def __init__(self, model_path: str | Path, device: str = "cpu"):
        saved = torch.load(model_path, map_location=device, weights_only=False)
        settings = saved["settings"]
        self.name = settings["model"]
        self.settings = settings
        self.device = torch.device(device)
        self.model = build_model(self.name, settings["height"], settings["width"], settings["fc_out"],
                                 settings["in_features"]).to(self.device)
        self.model.load_state_dict(saved["state_dict"])
        self.model.eval()
        self.encoding, self.exposure = settings["encoding"], float(saved["exposure"])
        self.normalisation = Normalisation.from_dict(saved["normalisation"])
        self.triangulation = Triangulation.from_dict(saved["triangulation"])
        self.probe_maps = torch.from_numpy(to_unit(saved["probe_maps"].numpy(), self.encoding)).to(self.device)
        self.summary = saved["summary"]

    def inputs(self, positions: np.ndarray) -> tuple[torch.Tensor, ...]:
        """The network's input tensors for a batch of positions (n, 3)."""
        positions = np.atleast_2d(positions)
        if self.name == "cnn1":
            return (torch.from_numpy(self.normalisation(positions)).to(self.device),)
        located = [self.triangulation.idw(p[[0, 2]]) for p in positions]
        triangles = torch.as_tensor(np.array([t for t, _ in located]), device=self.device)
        weights = torch.as_tensor(np.array([w for _, w in located], dtype=np.float32), device=self.device)
        return self.probe_maps[triangles], weights

    @torch.inference_mode()
    def forward(self, positions: np.ndarray) -> torch.Tensor:
        return self.model(*self.inputs(positions))

    def predict(self, position) -> np.ndarray:
        unit = self.forward(np.asarray(position, dtype=np.float64))[0].float().cpu().numpy()
        return decode(unit, self.exposure, self.encoding)


def load_methods(names: list[str], models_dir: str | Path, probes_dir: str | Path,
                 triangulation: Triangulation) -> dict:
    """Methods by name: CNNs from `<models_dir>/<name>.pt`, probe baselines from the probe EXRs."""
    methods = {}
    probe_maps = None
    for name in names:
        if name in CNN_METHODS:
            methods[name] = CNNMethod(Path(models_dir) / f"{name}.pt")
        else:
            if probe_maps is None:
                probe_maps = ProbeBlend.from_files("idw", probes_dir, triangulation).probe_maps
            methods[name] = ProbeBlend(name, probe_maps, triangulation)
    return methods
