"""A volume scene modelled as a stack of planes, the alternative that a 3-D CNN1 input has to beat.

The volume's training set is split by height into one planar set per level of the training grid (its
samples, with the planar input x, z normalised over the same ROI bounds); one CNN1 per level is trained with
the volume model's settings, so every sample is seen as often and the stack's training costs what the
volume model's does. A query between two levels blends their maps linearly in height, in linear radiance
as probe blending does (`linear`), or takes the nearer level's (`nearest`); outside the levels' range the
closest level stands alone.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import atomic_path
from .dataset import SAMPLE_ARRAYS, Normalisation

BLENDS = ("linear", "nearest")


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


class PlaneStack:
    """Trained planar CNN1s at `heights` (one per level), blended in height."""

    variant = "torch fp32"
    inputs_label = "trained"

    def __init__(self, planes: list, heights: list[float], blend: str = "linear"):
        if blend not in BLENDS:
            raise ValueError(f"unknown blend '{blend}' (one of {BLENDS})")
        if len(planes) != len(heights) or list(heights) != sorted(heights):
            raise ValueError(f"need one plane per height, heights rising; got {len(planes)} planes at {heights}")
        self.planes, self.heights, self.blend = planes, np.asarray(heights, dtype=np.float64), blend
        self.name = f"cnn1_stack_{blend}"

    def prepare(self, position) -> list[tuple[int, float]]:
        """(plane index, weight) pairs for the query's height."""
        y = float(np.asarray(position, dtype=np.float64)[1])
        above = int(np.searchsorted(self.heights, y))
        if above == 0 or above == len(self.heights):
            return [(min(above, len(self.heights) - 1), 1.0)]
        low, high = self.heights[above - 1], self.heights[above]
        t = (y - low) / (high - low)
        if self.blend == "nearest":
            return [(above if t >= 0.5 else above - 1, 1.0)]
        return [(above - 1, 1.0 - t), (above, t)]

    def predict(self, position) -> np.ndarray:
        """The blend, in linear HDR radiance, of the planes' maps at the query's x, z."""
        return sum(weight * self.planes[k].predict(position) for k, weight in self.prepare(position))


def stack_table(summary: pd.DataFrame, points: pd.DataFrame, bootstrap_samples: int) -> pd.DataFrame:
    """evaluate.evaluate_heldout's two tables -> its summary with each method's mean as a ratio to IDW's and
    to the volume CNN1's, and the paired difference with the volume CNN1 (mean, 95 % bootstrap interval,
    points better / worse) on the same points."""
    from .evaluate import paired_difference

    means = summary.set_index(["metric", "method"])["mean"]
    rows = []
    for _, row in summary.iterrows():
        values = points.pivot(index="point", columns="method", values=row["metric"])
        paired = paired_difference(values, row["method"], None, bootstrap_samples, baseline="cnn1")
        rows.append({"ratio_to_idw": row["mean"] / means[(row["metric"], "idw")],
                     "ratio_to_cnn1": row["mean"] / means[(row["metric"], "cnn1")],
                     **{key.replace("points_", "points_vs_cnn1_"): value for key, value in paired.items()}})
    return pd.concat([summary.reset_index(drop=True), pd.DataFrame(rows)], axis=1)
