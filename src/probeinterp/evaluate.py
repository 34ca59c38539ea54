"""Evaluation at points A-D (paper Tables 3-12) and over each scene's random held-out points."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from .config import POINT_NAMES, Scene
from .metrics import bootstrap_mean, flip_map, lpips_or_reason, mse
from .panorama import read_exr, to_ldr, write_exr

TRAINING_POINTS = ("A", "B")  # A and B are training-grid points; C and D are not


def predict_points(method, scene: Scene, out_dir: str | Path) -> None:
    """Write the method's map at each of points A-D to `<out_dir>/<point>.exr`."""
    for name, position in scene.positions("points").items():
        write_exr(Path(out_dir) / f"{name}.exr", method.predict(position), position)


def score(reference_hdr: np.ndarray, test_hdr: np.ndarray, exposure: float, lpips_metric) -> dict:
    """All metrics of one prediction against its ground truth, on the shared LDR conversion."""
    reference, test = to_ldr(reference_hdr, exposure), to_ldr(test_hdr, exposure)
    _, flip_mean = flip_map(reference, test)
    return {"mse": mse(reference, test), "flip": flip_mean,
            "lpips": lpips_metric(reference, test) if lpips_metric is not None else float("nan")}


def evaluate_points(scene: Scene, truth_dir: str | Path, prediction_dirs: dict[str, str | Path]) -> pd.DataFrame:
    """One row per (point, method) with every metric; `lpips_status` says whether LPIPS is real."""
    lpips_metric, lpips_status = lpips_or_reason()
    rows = []
    for point in POINT_NAMES:
        truth, _ = read_exr(Path(truth_dir) / f"{point}.exr")
        for method, folder in prediction_dirs.items():
            prediction, _ = read_exr(Path(folder) / f"{point}.exr")
            rows.append({"scene": scene.name, "point": point, "in_training_set": point in TRAINING_POINTS,
                         "method": method, **score(truth, prediction, scene.exposure, lpips_metric),
                         "lpips_status": lpips_status})
    return pd.DataFrame(rows)


def metric_table(frame: pd.DataFrame, metric: str) -> pd.DataFrame:
    """The tidy table of one metric (LPIPS keeps its status column, stated in every row)."""
    columns = ["scene", "point", "in_training_set", "method", metric]
    return frame[columns + (["lpips_status"] if metric == "lpips" else [])]


def evaluate_heldout(scene: Scene, methods: dict, heldout_dir: str | Path, bootstrap_samples: int) -> pd.DataFrame:
    """Mean and 95 % bootstrap interval of each metric over the held-out points, per method."""
    lpips_metric, lpips_status = lpips_or_reason()
    per_point = []
    positions = scene.positions("heldout")
    for name in tqdm(sorted(positions), desc=f"{scene.name}/heldout", unit="point"):
        truth, _ = read_exr(Path(heldout_dir) / f"{name}.exr")
        for method_name, method in methods.items():
            per_point.append({"method": method_name, "point": name,
                              **score(truth, method.predict(positions[name]), scene.exposure, lpips_metric)})
    frame = pd.DataFrame(per_point, columns=["method", "point", "mse", "flip", "lpips"])
    rows = []
    for method_name in methods:
        subset = frame[frame["method"] == method_name]
        for metric in ("mse", "flip", "lpips"):
            mean, low, high = bootstrap_mean(subset[metric].to_numpy(), bootstrap_samples)
            rows.append({"scene": scene.name, "method": method_name, "metric": metric, "points": len(subset),
                         "mean": mean, "ci95_low": low, "ci95_high": high,
                         "status": lpips_status if metric == "lpips" else "ok"})
    return pd.DataFrame(rows)


def evaluate_variant(scene: Scene, method, heldout_dir: str | Path, path_positions: np.ndarray, repeats: int) -> dict:
    """One model variant (another width or map size) on the held-out points: mean MSE and FLIP against
    the captured ground truth (a smaller map is enlarged by pixel repetition first, as an unfiltered
    lookup would show it) and its time per prediction."""
    from .speed import time_method

    scores = []
    for name, position in sorted(scene.positions("heldout").items()):
        truth, _ = read_exr(Path(heldout_dir) / f"{name}.exr")
        prediction = method.predict(position)
        factor = truth.shape[0] // prediction.shape[0]
        prediction = prediction.repeat(factor, axis=0).repeat(factor, axis=1)
        scores.append(score(truth, prediction, scene.exposure, None))
    frame = pd.DataFrame(scores)
    settings = method.settings
    return {"scene": scene.name, "method": f"{method.name} (w{settings['width']}, {2 * settings['height']}x"
            f"{settings['height']})", "model": method.name, "width": settings["width"],
            "map_size": f"{2 * settings['height']}x{settings['height']}", "points": len(frame),
            "heldout_mse": float(frame["mse"].mean()) if len(frame) else float("nan"),
            "heldout_flip": float(frame["flip"].mean()) if len(frame) else float("nan"),
            **time_method(method, path_positions, repeats, scene.exposure)}
