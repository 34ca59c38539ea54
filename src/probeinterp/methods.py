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
from .panorama import read_exr, to_ldr
from .registry import CNN_METHODS, NOISE_FLOOR, PROBE_METHODS, REPROJECT
from .reproject import ProbeGeometry, Reprojection, features
from .speed import optimise_for_inference
from .triangulation import Triangulation


class ProbeBlend:
    """Interpolated reflection probes: IDW over the enclosing simplex (the paper's baseline; a triangle in a
    plane, a tetrahedron in a volume), barycentric (linear) over it, or the nearest probe alone."""

    variant = "numpy fp32"

    def __init__(self, name: str, probe_maps: np.ndarray, triangulation: Triangulation,
                 inputs_label: str = "captured probes"):
        if name not in PROBE_METHODS:
            raise ValueError(f"unknown probe method '{name}' (one of {PROBE_METHODS})")
        self.name, self.probe_maps, self.triangulation = name, probe_maps, triangulation
        self.inputs_label = inputs_label

    @property
    def map_height(self) -> int:
        return self.probe_maps.shape[1]

    @classmethod
    def from_files(cls, name: str, probes_dir: str | Path, triangulation: Triangulation) -> "ProbeBlend":
        maps = np.stack([read_exr(Path(probes_dir) / f"{i}.exr")[0] for i in triangulation.ids])
        return cls(name, maps, triangulation)

    def prepare(self, position) -> tuple[np.ndarray, np.ndarray]:
        """(probe indices, weights) this method uses at `position` (x, y, z)."""
        coords = self.triangulation.coordinates(position)
        if self.name == "nearest":
            return np.array([self.triangulation.nearest(coords)]), np.ones(1)
        if self.name == "idw":
            return self.triangulation.idw(coords)
        return self.triangulation.locate(coords)

    def run(self, prepared: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """The blend of linear HDR radiance: sum_i w_i * probe_i."""
        indices, weights = prepared
        if len(indices) == 1:
            return self.probe_maps[indices[0]]
        return np.tensordot(weights.astype(np.float32), self.probe_maps[indices], axes=1)

    def to_image(self, output: np.ndarray, exposure: float) -> np.ndarray:
        return to_ldr(output, exposure)

    def to_radiance(self, output: np.ndarray) -> np.ndarray:
        """The linear HDR map (h, w, 3) of an output of `run`: the blend is one already."""
        return output

    def predict(self, position) -> np.ndarray:
        return self.run(self.prepare(position))

    def resized(self, height: int, seed: int = 0) -> "ProbeBlend":
        """The same blend over random probe maps of another size: for timing only."""
        rng = np.random.default_rng(seed)
        maps = rng.uniform(0, 2, (len(self.probe_maps), height, 2 * height, 3)).astype(np.float32)
        return ProbeBlend(self.name, maps, self.triangulation, "synthetic probes (timing only)")


class CNNMethod:
    """A trained CNN1, CNN2 or CNN3, loaded from its .pt file with everything needed to predict (CNN3's
    file keeps the probes' geometry, and its inputs are the reprojection's features)."""

    def __init__(self, saved: dict, device: str = "cpu", fast: bool = False, bf16: bool | None = None):
        """`saved`: the contents of a model file. `fast`: the inference-optimised network (batch norm
        folded, channels_last, bf16 where its maps agree with fp32, or as `bf16` forces; see speed.py)."""
        self.saved, self.fast = saved, fast
        settings = saved["settings"]
        self.name = settings["model"]
        self.settings = settings
        self.device = torch.device(device)
        self.model = build_model(self.name, settings["height"], settings["width"], settings["fc_out"],
                                 settings["in_features"], settings.get("padding", "zeros")).to(self.device)
        if saved["state_dict"] is not None:
            self.model.load_state_dict(saved["state_dict"])
        self.model.eval()
        self.dtype = torch.float32
        self.encoding, self.exposure = settings["encoding"], float(saved["exposure"])
        self.normalisation = Normalisation.from_dict(saved["normalisation"])
        self.triangulation = Triangulation.from_dict(saved["triangulation"])
        self.probe_maps = torch.from_numpy(to_unit(saved["probe_maps"].numpy(), self.encoding)).to(self.device)
        self.reprojection = (Reprojection(ProbeGeometry(**saved["geometry"]), self.triangulation)
                             if self.name == "cnn3" else None)
        if fast:
            check = (self.prepare(self.check_positions()), self.to_images)
            self.model, self.dtype = optimise_for_inference(self.model, check, bf16)

    @property
    def map_height(self) -> int:
        return self.settings["height"]

    @property
    def variant(self) -> str:
        return f"optimised ({str(self.dtype).removeprefix('torch.')})" if self.fast else "fp32"

    @property
    def inputs_label(self) -> str:
        return "trained" if self.saved["state_dict"] is not None else "untrained twin (timing only)"

    @classmethod
    def load(cls, model_path: str | Path, device: str = "cpu", fast: bool = False) -> "CNNMethod":
        # read on the CPU (probe maps and geometry are used as numpy arrays); __init__ moves the network
        return cls(torch.load(model_path, map_location="cpu", weights_only=False), device, fast)

    def check_positions(self) -> np.ndarray:
        """Where reduced precision is checked: every probe (one-hot IDW weights) and every simplex's
        centroid (all its probes blended), a spread of real inputs over the whole probe hull."""
        coords = self.triangulation.positions
        return self.triangulation.world(np.concatenate([coords, coords[self.triangulation.simplices].mean(axis=1)]))

    def resized(self, height: int, seed: int = 0) -> "CNNMethod":
        """The same architecture at another map size with untrained weights and random probe maps: for
        timing only (time does not depend on weight or pixel values); never for accuracy."""
        torch.manual_seed(seed)
        maps = torch.randint(0, 256, (len(self.triangulation.ids), 3, height, 2 * height), dtype=torch.uint8)
        geometry = self.reprojection.resized(height, seed).geometry.arrays() if self.reprojection else None
        saved = dict(self.saved, state_dict=None, settings=dict(self.settings, height=height), probe_maps=maps,
                     geometry=geometry)
        return CNNMethod(saved, str(self.device), self.fast, bf16=self.dtype == torch.bfloat16)

    def prepare(self, positions) -> tuple[torch.Tensor, ...]:
        """The network's input tensors for a position (3,) or a batch of positions (n, 3)."""
        positions = np.atleast_2d(np.asarray(positions, dtype=np.float64))
        if self.name == "cnn1":
            return (torch.from_numpy(self.normalisation(positions)).to(self.device, self.dtype),)
        if self.name == "cnn3":  # the warp of the simplex's probes, as the features CNN3 was trained on
            r = self.reprojection
            warps = [features(r.warp(r.prepare(p)), self.exposure, self.encoding) for p in positions]
            return (torch.from_numpy(np.stack(warps)).to(self.device, self.dtype),)
        located = [self.triangulation.idw(c) for c in self.triangulation.coordinates(positions)]
        simplices = torch.as_tensor(np.array([s for s, _ in located]), device=self.device)
        weights = torch.as_tensor(np.array([w for _, w in located], dtype=np.float32), device=self.device)
        return self.probe_maps[simplices].to(self.dtype), weights.to(self.dtype)

    @torch.inference_mode()
    def run(self, inputs: tuple[torch.Tensor, ...]) -> torch.Tensor:
        return self.model(*inputs)

    def to_images(self, output: torch.Tensor) -> np.ndarray:
        """Every map of a network output (n, 3, h, w) as an LDR image (n, h, w, 3). For LDR training the
        output is already sRGB-encoded, so only clamping and rounding remain."""
        if self.encoding == "ldr":
            return (output.float().clamp(0, 1) * 255).round().to(torch.uint8).permute(0, 2, 3, 1).cpu().numpy()
        return np.stack([to_ldr(decode(unit, self.exposure, self.encoding), self.exposure)
                         for unit in output.float().cpu().numpy()])

    def to_image(self, output: torch.Tensor, exposure: float | None = None) -> np.ndarray:
        """The first map of a network output as an LDR image (`exposure` is the model's own)."""
        return self.to_images(output[:1])[0]

    def to_radiance(self, output: torch.Tensor) -> np.ndarray:
        """The first map of a network output as linear HDR radiance (h, w, 3)."""
        return decode(output[0].float().cpu().numpy(), self.exposure, self.encoding)

    def predict(self, position) -> np.ndarray:
        return self.to_radiance(self.run(self.prepare(position)))


def onnx_session(path: str | Path, threads: int | None = None):
    """An ONNX Runtime CPU session with torch's thread count and no spinning threads (idle ORT threads that
    spin would take the cores from torch code running between calls)."""
    import onnxruntime

    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = threads or torch.get_num_threads()
    options.inter_op_num_threads = 1
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


class OnnxRuntimeMethod:
    """A trained CNN's exported ONNX file (fp32 or int8) run by ONNX Runtime; inputs and the conversion of
    its maps are its torch model's (`base`), so both are measured the same way."""

    def __init__(self, base: CNNMethod, onnx_path: str | Path, precision: str,
                 calibration: np.ndarray | None = None):
        """`calibration`: positions a timing twin's int8 model is calibrated at (see resized)."""
        from .export import input_names

        self.base, self.path, self.precision, self.calibration = base, Path(onnx_path), precision, calibration
        self.name, self.settings, self.exposure = base.name, base.settings, base.exposure
        self.names = input_names(base.name)
        self.session = onnx_session(onnx_path)

    @property
    def map_height(self) -> int:
        return self.base.map_height

    @property
    def variant(self) -> str:
        return f"onnxruntime {self.precision}"

    @property
    def inputs_label(self) -> str:
        return self.base.inputs_label

    def prepare(self, positions) -> dict[str, np.ndarray]:
        return {name: x.float().numpy() for name, x in zip(self.names, self.base.prepare(positions))}

    def run(self, feed: dict[str, np.ndarray]) -> torch.Tensor:
        return torch.from_numpy(self.session.run(None, feed)[0])

    def to_images(self, output: torch.Tensor) -> np.ndarray:
        return self.base.to_images(output)

    def to_image(self, output: torch.Tensor, exposure: float | None = None) -> np.ndarray:
        return self.base.to_image(output)

    def to_radiance(self, output: torch.Tensor) -> np.ndarray:
        return self.base.to_radiance(output)

    def predict(self, position) -> np.ndarray:
        return self.to_radiance(self.run(self.prepare(position)))

    def resized(self, height: int, seed: int = 0) -> "OnnxRuntimeMethod":
        """The exported untrained twin at another map size (int8: calibrated at `calibration`): timing only."""
        import tempfile

        from .compress import quantize_int8
        from .export import export_onnx

        twin = self.base.resized(height, seed)
        self._twin_folder = tempfile.TemporaryDirectory()  # lives as long as the twin is timed
        path = Path(self._twin_folder.name) / "twin.onnx"
        export_onnx(twin, path)
        if self.precision == "int8":  # ranges do not change the time: a few positions calibrate the twin
            few = self.calibration[:: max(1, len(self.calibration) // 16)]
            quantize_int8(twin, path, path.with_name("twin_int8.onnx"), few)
            path = path.with_name("twin_int8.onnx")
        return OnnxRuntimeMethod(twin, path, self.precision, self.calibration)


class RepeatRender:
    """The noise floor: an independent second render of every evaluation point (same spp, another seed).
    Scored against the ground truth like a method, it is how far two renders of one point differ; a
    method's difference to another means something only where it is larger than this."""

    name = NOISE_FLOOR

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        renders = [read_exr(path) for path in sorted(self.folder.glob("*.exr"))]
        self.maps = [rgb for rgb, _ in renders]
        self.positions = np.array([position for _, position in renders]).reshape(-1, 3)

    def predict(self, position) -> np.ndarray:
        """The repeat render captured at `position` (EXR headers store positions in float32)."""
        position = np.asarray(position, dtype=np.float64)
        distance = np.linalg.norm(self.positions - position, axis=1) if len(self.positions) else np.array([np.inf])
        if distance.min() > 1e-5 * (1 + np.linalg.norm(position)):
            raise KeyError(f"{self.folder}: no repeat render at {position.tolist()}; rerun its capture")
        return self.maps[int(distance.argmin())]


def load_methods(names: list[str], models_dir: str | Path, probes_dir: str | Path,
                 triangulation: Triangulation, fast: bool = False, device: str = "cpu") -> dict:
    """Methods by name: CNNs from `<models_dir>/<name>.pt` (their networks on `device`), probe baselines
    from the probe EXRs."""
    methods = {}
    probe_maps = None
    for name in names:
        if name in CNN_METHODS:
            methods[name] = CNNMethod.load(Path(models_dir) / f"{name}.pt", device, fast)
        elif name == REPROJECT:
            methods[name] = Reprojection.from_files(probes_dir, triangulation)
        else:
            if probe_maps is None:
                probe_maps = ProbeBlend.from_files("idw", probes_dir, triangulation).probe_maps
            methods[name] = ProbeBlend(name, probe_maps, triangulation)
    return methods
