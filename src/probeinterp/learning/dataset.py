"""Pack a scene's captured training grid into compact tensors for both CNNs.

Targets and probe maps are stored in the training encoding: `ldr` (the paper's 8-bit sRGB image, as
uint8) or `log_hdr` (log1p of exposed radiance, float16). CNN1's input is the coordinates that vary over
the ROI (x, z in a plane; x, y, z in a volume), normalised to [-1, 1] over its bounds; CNN2's input is the
enclosing simplex's probe indices (a triangle's 3, a tetrahedron's 4) and their inverse-distance weights.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..capture.render import read_dropped
from ..core.atomic import atomic_path
from ..core.encoding import encode
from ..core.panorama import box_downsample, read_exr
from ..scene.config import Scene
from ..scene.normalisation import Normalisation
from ..scene.triangulation import Triangulation

SAMPLE_ARRAYS = ("targets", "positions", "coords", "simplices", "weights", "names")  # pack's per-sample arrays


def load_panoramas(paths: list[Path], exposure: float, encoding: str, desc: str) -> tuple[np.ndarray, np.ndarray]:
    """(encoded maps (n, 3, h, w), capture positions (n, 3)) of EXR files, in order."""
    maps, positions = [], []
    for path in tqdm(paths, desc=desc, unit="pano"):
        rgb, position = read_exr(path)
        if position is None:
            raise ValueError(f"{path}: no capturePosition attribute; re-capture it")
        maps.append(encode(rgb, exposure, encoding))
        positions.append(position)
    return np.stack(maps), np.stack(positions)


def pack(scene: Scene, triangulation: Triangulation, grid_dirs: list[str | Path], probes_dir: str | Path,
         out_path: str | Path, encoding: str) -> dict:
    """Write the training set of one scene to `out_path` (.npz); returns a summary for the log.

    The set is the config's training grid less the positions capture dropped as inside geometry (listed in
    each grid directory's dropped.json): exactly those panoramas must be present, each once."""
    dirs = [str(d) for d in grid_dirs]
    dropped = read_dropped(scene, "grid", grid_dirs)
    expected = set(scene.grid) - set(dropped)
    grid_paths = sorted((p for d in grid_dirs for p in Path(d).glob("G*.exr")), key=lambda p: (p.stem, str(p)))
    found = [p.stem for p in grid_paths]
    if len(found) != len(expected) or set(found) != expected:
        missing = sorted(expected - set(found))
        extra = sorted(set(found) - expected)
        twice = sorted({n for n in found if found.count(n) > 1})
        raise ValueError(
            f"{scene.path}: expected {len(expected)} grid panoramas ({len(scene.grid)} training-grid points, "
            f"{len(dropped)} dropped as inside geometry) in {dirs}, found {len(grid_paths)}"
            + (f"; missing {_few(missing)}" if missing else "")
            + (f"; not expected {_few(extra)} (dropped as inside geometry, or not a training-grid point of "
               f"this config)" if extra else "")
            + (f"; in more than one directory {_few(twice)}" if twice else ""))
    targets, positions = load_panoramas(grid_paths, scene.exposure, encoding, f"{scene.name}/grid")
    probe_maps, _ = load_panoramas([Path(probes_dir) / f"{i}.exr" for i in triangulation.ids],
                                   scene.exposure, encoding, f"{scene.name}/probes")
    located = [triangulation.idw(triangulation.coordinates(p)) for p in positions]
    normalisation = Normalisation.for_scene(scene)
    out_path = Path(out_path)
    with atomic_path(out_path) as tmp:
        np.savez(tmp, targets=targets, positions=positions, coords=normalisation(positions),
                 simplices=np.array([t for t, _ in located], dtype=np.int64),
                 weights=np.array([w for _, w in located], dtype=np.float32),
                 probe_maps=probe_maps, probe_ids=np.array(triangulation.ids),
                 probe_positions=triangulation.positions, probe_simplices=triangulation.simplices,
                 names=np.array([p.stem for p in grid_paths]), encoding=np.array(encoding),
                 exposure=np.array(scene.exposure), normalisation=np.array(json.dumps(normalisation.to_dict())),
                 dropped=np.array(sorted(dropped), dtype=str))
    return {"samples": len(targets), "probes": len(probe_maps), "shape": targets.shape[1:],
            "grid_points": len(scene.grid), "dropped_inside_geometry": len(dropped), "dropped": sorted(dropped),
            "bytes": out_path.stat().st_size}


def _few(names: list[str], limit: int = 10) -> str:
    return ", ".join(names[:limit]) + (f" and {len(names) - limit} more" if len(names) > limit else "")


@dataclass
class TrainingSet:
    targets: np.ndarray
    coords: np.ndarray
    simplices: np.ndarray  # (n, d + 1) each sample's enclosing simplex, indices into probe_maps
    weights: np.ndarray
    probe_maps: np.ndarray
    triangulation: Triangulation
    encoding: str
    exposure: float
    normalisation: Normalisation

    def at_height(self, height: int) -> "TrainingSet":
        """The same set with targets and probe maps box-filtered to a smaller map size."""
        if height == self.targets.shape[2]:
            return self
        return replace(self, targets=box_downsample(self.targets, height),
                       probe_maps=box_downsample(self.probe_maps, height))

    @classmethod
    def load(cls, path: str | Path) -> "TrainingSet":
        with np.load(path) as data:
            return cls(targets=data["targets"], coords=data["coords"], simplices=data["simplices"],
                       weights=data["weights"], probe_maps=data["probe_maps"],
                       triangulation=Triangulation(data["probe_ids"].tolist(), data["probe_positions"],
                                                   data["probe_simplices"]),
                       encoding=str(data["encoding"]), exposure=float(data["exposure"]),
                       normalisation=Normalisation.from_dict(json.loads(str(data["normalisation"]))))


def pack_reprojected(dataset_path: str | Path, probes_dir: str | Path, triangulation: Triangulation,
                     out_path: str | Path) -> dict:
    """CNN3's inputs for every training sample of a packed dataset: the warp of its simplex's probes to
    its position (reproject.features), stored as uint8 for the LDR encoding and float16 otherwise, with the
    probes' geometry that the model file keeps so that it can predict anywhere."""
    from ..methods.reproject import Reprojection, features  # torch: only this packing needs it

    with np.load(dataset_path) as data:
        positions, encoding, exposure = data["positions"], str(data["encoding"]), float(data["exposure"])
        names = data["names"]
    method = Reprojection.from_files(probes_dir, triangulation)
    stored = []
    for position in tqdm(positions, desc="reproject", unit="pano"):
        unit = features(method.warp(method.prepare(position)), exposure, encoding)
        stored.append(np.round(unit * 255).astype(np.uint8) if encoding == "ldr" else unit.astype(np.float16))
    geometry = method.geometry
    with atomic_path(Path(out_path)) as tmp:
        np.savez(tmp, features=np.stack(stored), names=names, encoding=np.array(encoding),
                 **geometry.arrays())
    return {"samples": len(stored), "channels": stored[0].shape[0] if stored else 0,
            "bytes": Path(out_path).stat().st_size}


def training_positions(dataset_path: str | Path) -> np.ndarray:
    with np.load(dataset_path) as data:
        return data["positions"].astype(np.float64)
