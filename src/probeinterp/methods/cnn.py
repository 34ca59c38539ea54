"""The trained CNNs as methods: a model file in, the network's map decoded to linear HDR radiance out."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..core.device import torch_threads
from ..core.encoding import decode, encode, to_unit
from ..core.names import TIMING_ONLY
from ..core.panorama import to_ldr
from ..scene.normalisation import Normalisation
from ..scene.triangulation import Triangulation
from .inference import optimise_for_inference
from .registry import build_model, model_entry
from .reproject import ProbeGeometry, Reprojection


class CNNMethod:
    """A trained CNN1, CNN2 or CNN3, loaded from its .pt file with everything needed to predict (CNN3's
    file keeps the probes' geometry, and its inputs are the reprojection's features)."""

    def __init__(self, saved: dict, device: str = "cpu", fast: bool = False, bf16: bool | None = None,
                 reprojection: Reprojection | None = None):
        """`saved`: the contents of a model file. `fast`: the inference-optimised network (batch norm
        folded, channels_last, bf16 where its maps agree with fp32, or as `bf16` forces; see inference.py).
        `reprojection`: a depth-aware model's warp, built already from the geometry `saved` holds (timing
        twins share one: its probe meshes take seconds to build at 512 x 256)."""
        self.saved, self.fast = saved, fast
        settings = saved["settings"]
        self.name = settings["model"]
        self.inputs = model_entry(self.name).inputs
        self.settings = settings
        self.device = torch.device(device)
        self.model = build_model(self.name, settings["height"], settings["width"], settings["fc_out"],
                                 settings["in_features"], settings.get("padding", "zeros"),
                                 **settings.get("architecture", {})).to(self.device)
        if saved["state_dict"] is not None:
            self.model.load_state_dict(saved["state_dict"])
        self.model.eval()
        self.dtype = torch.float32
        self.encoding, self.exposure = settings["encoding"], float(saved["exposure"])
        self.normalisation = Normalisation.from_dict(saved["normalisation"])
        self.triangulation = Triangulation.from_dict(saved["triangulation"])
        self.probe_maps = torch.from_numpy(to_unit(saved["probe_maps"].numpy(), self.encoding)).to(self.device)
        self.reprojection = (reprojection or Reprojection(ProbeGeometry(**saved["geometry"]), self.triangulation)
                             if self.inputs.depth_aware else None)
        # A depth-aware model's every call alternates Dr.Jit's warp and torch on the same cores, and OpenMP's idle
        # workers spin after each of torch's parallel regions, taking the cores from the next warp (libgomp's spin
        # is the whole process's setting): on the CPU its torch code runs on one thread (corridor, cnn3 at
        # 512 x 256: 45 ms a call with two threads, 37 ms with one; CNN3 at 128 x 64: 10-13 ms, 7 ms)
        self.threads = 1 if self.reprojection is not None and self.device.type == "cpu" else None
        if fast:  # the check's inputs are made only where bf16 is to be checked (a depth-aware one warps ~50 maps)
            check = None if bf16 is not None else (self.prepare(self.check_positions()), self.to_images)
            self.model, self.dtype = optimise_for_inference(self.model, check, bf16)

    @property
    def map_height(self) -> int:
        return self.settings["height"]

    @property
    def variant(self) -> str:
        return f"optimised ({str(self.dtype).removeprefix('torch.')})" if self.fast else "fp32"

    @property
    def inputs_label(self) -> str:
        return "trained" if self.saved["state_dict"] is not None else f"untrained twin ({TIMING_ONLY})"

    @classmethod
    def load(cls, model_path: str | Path, device: str = "cpu", fast: bool = False) -> "CNNMethod":
        # read on the CPU (probe maps and geometry are used as numpy arrays); __init__ moves the network
        return cls(torch.load(model_path, map_location="cpu", weights_only=False), device, fast)

    def check_positions(self) -> np.ndarray:
        """Where reduced precision is checked: every probe (one-hot IDW weights) and every simplex's
        centroid (all its probes blended), a spread of real inputs over the whole probe hull. A depth-aware
        model's warp sees the height too: its probes' own capture positions (a plane's coordinates have none)."""
        if self.reprojection is not None:
            positions = self.reprojection.geometry.positions
            return np.concatenate([positions, positions[self.triangulation.simplices].mean(axis=1)])
        coords = self.triangulation.positions
        return self.triangulation.world(np.concatenate([coords, coords[self.triangulation.simplices].mean(axis=1)]))

    def prepare(self, positions) -> tuple[torch.Tensor, ...]:
        """The network's input tensors for a position (3,) or a batch of positions (n, 3)."""
        with torch_threads(self.threads):
            return self.inputs.at(self, np.atleast_2d(np.asarray(positions, dtype=np.float64)))

    @torch.inference_mode()
    def run(self, inputs: tuple[torch.Tensor, ...]) -> torch.Tensor:
        with torch_threads(self.threads):
            return self.model(*inputs)

    def to_images(self, output: torch.Tensor) -> np.ndarray:
        """Every map of a network output (n, 3, h, w) as an LDR image (n, h, w, 3). For LDR training the
        output is already sRGB-encoded, so only clamping and rounding remain."""
        if self.encoding == "ldr":
            with torch_threads(self.threads):
                return (output.float().clamp(0, 1) * 255).round().to(torch.uint8).permute(0, 2, 3, 1).cpu().numpy()
        return np.stack([to_ldr(decode(unit, self.exposure, self.encoding), self.exposure)
                         for unit in output.float().cpu().numpy()])

    def to_image(self, output: torch.Tensor, exposure: float) -> np.ndarray:
        """The first map of a network output as an LDR image exposed by 2^exposure (at the model's own
        exposure, the one its LDR training encoding has, that is to_images)."""
        if exposure == self.exposure:
            return self.to_images(output[:1])[0]
        return to_ldr(self.to_radiance(output), exposure)

    def to_radiance(self, output: torch.Tensor) -> np.ndarray:
        """The first map of a network output as linear HDR radiance (h, w, 3)."""
        return decode(output[0].float().cpu().numpy(), self.exposure, self.encoding)

    def predict(self, position) -> np.ndarray:
        return self.to_radiance(self.run(self.prepare(position)))


class WrappedNetwork:
    """Shared base of the methods that run a trained CNNMethod (`base`) another way (ONNX Runtime, or over a
    warp at another size): their outputs are the network's, so its conversions to LDR and HDR are theirs."""

    base: CNNMethod

    def to_images(self, output: torch.Tensor) -> np.ndarray:
        return self.base.to_images(output)

    def to_image(self, output: torch.Tensor, exposure: float) -> np.ndarray:
        return self.base.to_image(output, exposure)

    def to_radiance(self, output: torch.Tensor) -> np.ndarray:
        return self.base.to_radiance(output)

    def predict(self, position) -> np.ndarray:
        return self.to_radiance(self.run(self.prepare(position)))


class CorrectionOverWarp(WrappedNetwork):
    """A depth-aware CNN at a display size other than the one it was trained at, as an engine runs it: the
    network's correction (CNN3.correction) computed at its trained size from its own warp's features and
    resampled (bilinear) onto the reprojection at the display size. The display warp keeps that size's detail;
    the network sees its inputs at the resolution it learnt on (run at the display size, a fully convolutional
    network's receptive field would shrink in angle by the size ratio, and its cost would grow with its square)."""

    def __init__(self, base: CNNMethod, display: Reprojection):
        """`base`: the trained network at its own size; `display`: the reprojection at the display size."""
        self.base, self.display = base, display
        self.name, self.device, self.dtype, self.threads = base.name, base.device, base.dtype, base.threads
        self.inputs_label = f"{base.inputs_label}; display warp: {display.inputs_label}"

    @property
    def map_height(self) -> int:
        return self.display.map_height

    @property
    def variant(self) -> str:
        h = self.base.map_height
        return f"{self.base.variant}, correction at {2 * h}x{h} over the warp"

    def prepare(self, position) -> tuple:
        """(the network's inputs, the display warp's) at a position (3,)."""
        return self.base.prepare(position), self.display.prepare(position)

    @torch.inference_mode()
    def run(self, prepared: tuple) -> torch.Tensor:
        """(1, 3, h, w) at the display size, in the network's output unit (as CNNMethod.run's)."""
        inputs, display_inputs = prepared
        network = self.base
        encoded = encode(self.display.run(display_inputs), network.exposure, network.encoding)
        with torch_threads(self.threads):  # as the network's own calls, for the same reason
            warped = torch.from_numpy(to_unit(encoded, network.encoding))[None].to(self.device)
            correction = network.model.correction(*inputs).float()
            return warped + torch.nn.functional.interpolate(correction, size=warped.shape[-2:], mode="bilinear",
                                                            align_corners=False)
