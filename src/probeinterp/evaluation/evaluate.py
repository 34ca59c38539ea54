"""Evaluation at points A-D (paper Tables 3-12) and over each scene's random held-out points."""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..capture.render import captured_positions
from ..core.names import IDW, NOISE_FLOOR
from ..core.panorama import box_downsample, read_exr, to_ldr, write_exr
from ..scene.config import POINT_NAMES, TRAINING_POINTS, Scene
from ..scene.triangulation import Triangulation
from .metrics import ACCURACY_METRICS, TABLE_METRICS, Lpips, bootstrap_mean, flip_map, mse, sharpness

log = logging.getLogger(__name__)
BASELINE = IDW  # what every method is compared with


def predict_points(method, scene: Scene, out_dir: str | Path) -> None:
    """Write the method's map at each of points A-D to `<out_dir>/<point>.exr`."""
    for name, position in scene.positions("points").items():
        write_exr(Path(out_dir) / f"{name}.exr", method.predict(position), position)


def score(reference_hdr: np.ndarray, test_hdr: np.ndarray, exposure: float, lpips_metric: Lpips) -> dict:
    """All metrics of one prediction against its ground truth, on the shared LDR conversion. A smaller
    prediction (a variant trained at a lower map size) is enlarged by pixel repetition first, as an
    unfiltered lookup would show it; a larger one (a study model at a larger map size) is box-filtered to
    the truth's size, in radiance, so that every map size is scored on the same images."""
    factor = reference_hdr.shape[0] // test_hdr.shape[0]
    if factor > 1:
        test_hdr = test_hdr.repeat(factor, axis=0).repeat(factor, axis=1)
    elif test_hdr.shape[0] > reference_hdr.shape[0]:
        test_hdr = box_downsample(test_hdr.transpose(2, 0, 1)[None], reference_hdr.shape[0])[0].transpose(1, 2, 0)
    reference, test = to_ldr(reference_hdr, exposure), to_ldr(test_hdr, exposure)
    _, flip_mean = flip_map(reference, test)
    return {"mse": mse(reference, test), "flip": flip_mean,
            "lpips": lpips_metric(reference, test), "sharpness": sharpness(reference, test)}


def evaluate_points(scene: Scene, truth_dir: str | Path, prediction_dirs: dict[str, str | Path],
                    triangulation: Triangulation) -> pd.DataFrame:
    """One row per (point, method) with every metric; `lpips_backbone` names LPIPS's AlexNet weights and
    `inside_hull` whether the point lies inside the probes' convex hull."""
    lpips_metric = Lpips()
    points = scene.points
    inside = dict(zip(points, triangulation.contains(np.array(list(points.values())))))
    rows = []
    for point in POINT_NAMES:
        truth, _ = read_exr(Path(truth_dir) / f"{point}.exr")
        for method, folder in prediction_dirs.items():
            prediction, _ = read_exr(Path(folder) / f"{point}.exr")
            rows.append({"scene": scene.name, "point": point, "in_training_set": point in TRAINING_POINTS,
                         "inside_hull": bool(inside[point]), "method": method,
                         **score(truth, prediction, scene.exposure, lpips_metric),
                         "lpips_backbone": lpips_metric.backbone})
    return pd.DataFrame(rows)


def metric_table(frame: pd.DataFrame, metric: str) -> pd.DataFrame:
    """The tidy table of one metric (LPIPS keeps its backbone column, stated in every row)."""
    columns = ["scene", "point", "in_training_set", "inside_hull", "method", metric]
    return frame[columns + (["lpips_backbone"] if metric == "lpips" else [])]


def heldout_scores(scene: Scene, methods: dict, heldout_dir: str | Path, lpips_metric: Lpips,
                   predictions_dir: str | Path | None = None) -> pd.DataFrame:
    """Every metric of every method at each held-out point (those the capture did not drop as inside
    geometry): one row per (method, point), with the point's world position x, y, z. With `predictions_dir`,
    each method's map is also written to `<predictions_dir>/<method>/<point>.exr` (the noise floor's second
    render is no prediction and is not)."""
    rows = []
    positions = captured_positions(scene, "heldout", [heldout_dir])
    for name in tqdm(sorted(positions), desc=f"{scene.name}/heldout", unit="point"):
        truth, _ = read_exr(Path(heldout_dir) / f"{name}.exr")
        where = dict(zip("xyz", map(float, positions[name])))
        for method_name, method in methods.items():
            prediction = method.predict(positions[name])
            if predictions_dir is not None and method_name != NOISE_FLOOR:
                write_exr(Path(predictions_dir) / method_name / f"{name}.exr", prediction, positions[name])
            rows.append({"method": method_name, "point": name, **where,
                         **score(truth, prediction, scene.exposure, lpips_metric)})
    return pd.DataFrame(rows, columns=["method", "point", "x", "y", "z", *TABLE_METRICS])


def paired_difference(values: pd.DataFrame, method: str, floor: pd.Series | None, bootstrap_samples: int,
                      baseline: str = BASELINE) -> dict:
    """`method` against the baseline (IDW), point by point: the mean of the paired differences with its 95 %
    bootstrap interval, and the points where it is better or worse by more than the noise floor there
    (the same metric between two renders of the point); without a floor, by any amount."""
    diff = (values[method] - values[baseline]).to_numpy()
    mean, low, high = bootstrap_mean(diff, bootstrap_samples)
    beyond = np.abs(diff) > (floor.to_numpy() if floor is not None else 0.0)
    return {f"vs_{baseline}_mean": mean, f"vs_{baseline}_ci95_low": low, f"vs_{baseline}_ci95_high": high,
            "points_better": int(((diff < 0) & beyond).sum()), "points_worse": int(((diff > 0) & beyond).sum())}


def warn_if_noisy(scene: Scene, frame: pd.DataFrame, share: float = 0.1) -> None:
    """Warn where the ground truth's noise floor is not well below the best method's held-out MSE."""
    means = frame.groupby("method")["mse"].mean()
    if NOISE_FLOOR in means and len(means) > 1:
        best = means.drop(NOISE_FLOOR).min()
        if means[NOISE_FLOOR] > share * best:
            log.warning("%s: the noise floor (held-out MSE %.1f between two renders) is above %d %% of the best "
                        "method's MSE (%.1f): raise render.evaluation_spp or the scene's "
                        "render.evaluation_spp_scale", scene.path, means[NOISE_FLOOR], 100 * share, best)


def evaluate_heldout(scene: Scene, methods: dict, heldout_dir: str | Path, bootstrap_samples: int,
                     triangulation: Triangulation, predictions_dir: str | Path | None = None
                     ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per method and metric over the held-out points: the mean with its 95 % bootstrap interval and the
    paired comparison with IDW (of the lower-is-better ACCURACY_METRICS; sharpness has no better side of IDW's:
    its ideal is 1); how many points lie outside the hull. Also every point's scores (heldout_scores, which
    writes the maps it scored to `predictions_dir`), tidy, with the scene's name."""
    lpips_metric = Lpips()
    frame = heldout_scores(scene, methods, heldout_dir, lpips_metric, predictions_dir)
    positions = np.array(list(captured_positions(scene, "heldout", [heldout_dir]).values())).reshape(-1, 3)
    outside = int((~triangulation.contains(triangulation.coordinates(positions))).sum())
    warn_if_noisy(scene, frame)
    rows = []
    for metric in TABLE_METRICS:
        values = frame.pivot(index="point", columns="method", values=metric)
        floor = values[NOISE_FLOOR] if NOISE_FLOOR in values else None
        for method_name in methods:
            mean, low, high = bootstrap_mean(values[method_name].to_numpy(), bootstrap_samples)
            paired = paired_difference(values, method_name, floor, bootstrap_samples) \
                if method_name not in (BASELINE, NOISE_FLOOR) and BASELINE in values and metric in ACCURACY_METRICS \
                else {}
            rows.append({"scene": scene.name, "method": method_name, "metric": metric, "points": len(values),
                         "points_outside_hull": outside, "mean": mean, "ci95_low": low, "ci95_high": high, **paired,
                         "lpips_backbone": lpips_metric.backbone if metric == "lpips" else ""})
    return pd.DataFrame(rows), frame.assign(scene=scene.name)[["scene", *frame.columns]]


def evaluate_variant(scene: Scene, method, heldout_dir: str | Path, path_positions: np.ndarray, repeats: int) -> dict:
    """One model variant (another width or map size): mean MSE, FLIP and LPIPS on the held-out points
    against the captured ground truth, and its time per prediction."""
    from .timing import time_method
    frame = heldout_scores(scene, {method.name: method}, heldout_dir, Lpips())
    settings = method.settings
    map_size = f"{2 * settings['height']}x{settings['height']}"
    return {"scene": scene.name, "method": f"{method.name} (w{settings['width']}, {map_size})", "model": method.name,
            "width": settings["width"], "map_size": map_size, "points": len(frame),
            **{f"heldout_{metric}": float(frame[metric].mean()) if len(frame) else float("nan")
               for metric in ACCURACY_METRICS},
            **time_method(method, path_positions, repeats, scene.exposure)}
