"""Evaluation at points A-D (paper Tables 3-12) and over each scene's random held-out points."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from .config import POINT_NAMES, Scene
from .metrics import Lpips, bootstrap_mean, flip_map, mse
from .panorama import read_exr, to_ldr, write_exr

TRAINING_POINTS = ("A", "B")  # A and B are training-grid points; C and D are not


def predict_points(method, scene: Scene, out_dir: str | Path) -> None:
    """Write the method's map at each of points A-D to `<out_dir>/<point>.exr`."""
    for name, position in scene.positions("points").items():
        write_exr(Path(out_dir) / f"{name}.exr", method.predict(position), position)


def score(reference_hdr: np.ndarray, test_hdr: np.ndarray, exposure: float, lpips_metric: Lpips) -> dict:
    """All metrics of one prediction against its ground truth, on the shared LDR conversion. A smaller
    prediction (a variant trained at a lower map size) is enlarged by pixel repetition first, as an
    unfiltered lookup would show it."""
    factor = reference_hdr.shape[0] // test_hdr.shape[0]
    if factor > 1:
        test_hdr = test_hdr.repeat(factor, axis=0).repeat(factor, axis=1)
    reference, test = to_ldr(reference_hdr, exposure), to_ldr(test_hdr, exposure)
    _, flip_mean = flip_map(reference, test)
    return {"mse": mse(reference, test), "flip": flip_mean,
            "lpips": lpips_metric(reference, test)}


def evaluate_points(scene: Scene, truth_dir: str | Path, prediction_dirs: dict[str, str | Path]) -> pd.DataFrame:
    """One row per (point, method) with every metric; `lpips_backbone` names LPIPS's AlexNet weights."""
    lpips_metric = Lpips()
    rows = []
    for point in POINT_NAMES:
        truth, _ = read_exr(Path(truth_dir) / f"{point}.exr")
        for method, folder in prediction_dirs.items():
            prediction, _ = read_exr(Path(folder) / f"{point}.exr")
            rows.append({"scene": scene.name, "point": point, "in_training_set": point in TRAINING_POINTS,
                         "method": method, **score(truth, prediction, scene.exposure, lpips_metric),
                         "lpips_backbone": lpips_metric.backbone})
    return pd.DataFrame(rows)


def metric_table(frame: pd.DataFrame, metric: str) -> pd.DataFrame:
    """The tidy table of one metric (LPIPS keeps its backbone column, stated in every row)."""
    columns = ["scene", "point", "in_training_set", "method", metric]
    return frame[columns + (["lpips_backbone"] if metric == "lpips" else [])]


def heldout_scores(scene: Scene, methods: dict, heldout_dir: str | Path, lpips_metric: Lpips) -> pd.DataFrame:
    """Every metric of every method at each held-out point: one row per (method, point)."""
    rows = []
    positions = scene.positions("heldout")
    for name in tqdm(sorted(positions), desc=f"{scene.name}/heldout", unit="point"):
        truth, _ = read_exr(Path(heldout_dir) / f"{name}.exr")
        for method_name, method in methods.items():
            rows.append({"method": method_name, "point": name,
                         **score(truth, method.predict(positions[name]), scene.exposure, lpips_metric)})
    return pd.DataFrame(rows, columns=["method", "point", "mse", "flip", "lpips"])


def evaluate_heldout(scene: Scene, methods: dict, heldout_dir: str | Path, bootstrap_samples: int) -> pd.DataFrame:
    """Mean and 95 % bootstrap interval of each metric over the held-out points, per method."""
    lpips_metric = Lpips()
    frame = heldout_scores(scene, methods, heldout_dir, lpips_metric)
    rows = []
    for method_name in methods:
        subset = frame[frame["method"] == method_name]
        for metric in ("mse", "flip", "lpips"):
            mean, low, high = bootstrap_mean(subset[metric].to_numpy(), bootstrap_samples)
            rows.append({"scene": scene.name, "method": method_name, "metric": metric, "points": len(subset),
                         "mean": mean, "ci95_low": low, "ci95_high": high,
                         "lpips_backbone": lpips_metric.backbone if metric == "lpips" else ""})
    return pd.DataFrame(rows)


def evaluate_variant(scene: Scene, method, heldout_dir: str | Path, path_positions: np.ndarray, repeats: int) -> dict:
    """One model variant (another width or map size): mean MSE, FLIP and LPIPS on the held-out points
    against the captured ground truth, and its time per prediction."""
    from .speed import time_method

    frame = heldout_scores(scene, {method.name: method}, heldout_dir, Lpips())
    settings = method.settings
    map_size = f"{2 * settings['height']}x{settings['height']}"
    return {"scene": scene.name, "method": f"{method.name} (w{settings['width']}, {map_size})", "model": method.name,
            "width": settings["width"], "map_size": map_size, "points": len(frame),
            **{f"heldout_{metric}": float(frame[metric].mean()) if len(frame) else float("nan")
               for metric in ("mse", "flip", "lpips")},
            **time_method(method, path_positions, repeats, scene.exposure)}
