"""The methods the tables show, built by name from a scene's results."""
from __future__ import annotations

from pathlib import Path

from ..core.names import IDW, REPROJECT
from ..scene.triangulation import Triangulation
from .cnn import CNNMethod
from .probes import ProbeBlend
from .registry import MODEL_REGISTRY
from .reproject import Reprojection


def load_methods(names: list[str], models_dir: str | Path, probes_dir: str | Path,
                 triangulation: Triangulation, fast: bool = False, device: str = "cpu") -> dict:
    """Methods by name: CNNs from `<models_dir>/<name>.pt` (their networks on `device`), probe baselines
    from the probe EXRs."""
    methods = {}
    probe_maps = None
    for name in names:
        if name in MODEL_REGISTRY:
            methods[name] = CNNMethod.load(Path(models_dir) / f"{name}.pt", device, fast)
        elif name == REPROJECT:
            methods[name] = Reprojection.from_files(probes_dir, triangulation)
        else:
            if probe_maps is None:
                probe_maps = ProbeBlend.from_files(IDW, probes_dir, triangulation).probe_maps
            methods[name] = ProbeBlend(name, probe_maps, triangulation)
    return methods
