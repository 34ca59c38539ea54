"""A volume scene's training set split by height into one planar set per level (for methods.stack)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.atomic import atomic_path
from ..scene.normalisation import Normalisation
from .dataset import SAMPLE_ARRAYS


def plane_heights(positions) -> list[float]:
    """The training grid's levels: the distinct heights (y) of its world positions (x, y, z)."""
    return sorted({float(position[1]) for position in positions})


def split_planes(dataset_path: str | Path, heights: list[float], out_paths: list[str | Path]) -> list[int]:
    """Write one planar training set per height (same arrays as the packed volume set, only its samples at
    that height, CNN1's input x, z); returns each plane's sample count. Every level must hold samples."""
    with np.load(dataset_path) as data:
        arrays = {key: data[key] for key in data.files}
    volume = Normalisation.from_dict(json.loads(str(arrays["normalisation"])))
    if volume.axes != (0, 1, 2):
        raise ValueError(f"{dataset_path}: not a volume scene's dataset (its inputs are axes {volume.axes})")
    planar = Normalisation((0, 2), volume.centre[[0, 2]], volume.half_extent[[0, 2]])
    counts = []
    for height, out_path in zip(heights, out_paths):
        keep = np.isclose(arrays["positions"][:, 1], height)
        if not keep.any():
            raise ValueError(f"{dataset_path}: no training sample at height {height} (levels {heights})")
        plane = dict(arrays, **{key: arrays[key][keep] for key in SAMPLE_ARRAYS})
        plane.update(coords=planar(plane["positions"]), normalisation=np.array(json.dumps(planar.to_dict())))
        with atomic_path(Path(out_path)) as tmp:
            np.savez(tmp, **plane)
        counts.append(int(keep.sum()))
    return counts
