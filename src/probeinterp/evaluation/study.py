"""The CNN study (config/study.yaml, issue 21): each setting's model scored at points A-D and at the held-out
points, beside IDW and the noise floor at the same points (from the scene's own tables), with what its
training cost. One table row per scene, setting, model and point set."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from ..core.names import IDW, NOISE_FLOOR
from ..core.panorama import read_exr
from ..scene.config import STUDY_SELECTORS, Scene
from .evaluate import heldout_scores, score
from .metrics import TABLE_METRICS, Lpips

POINT_SETS = ("points", "heldout")  # A-D (A and B in the training grid), and the random held-out points
COUNTED = ("mse", "lpips")  # "better than IDW at k points" is counted for these
BASELINES = (IDW, NOISE_FLOOR)
TRAINING_COLUMNS = ["loss", "loss_weight", "lr_schedule", "width", "height", "samples", "parameters", "epochs",
                    "epochs_trained", "best_epoch", "wall_s", "last_loss", "best_val_loss"]


def score_study_model(scene: Scene, method, points_dir: str | Path, heldout_dir: str | Path) -> pd.DataFrame:
    """The model's scores (TABLE_METRICS) at every point of both sets: columns set, point, *TABLE_METRICS."""
    lpips_metric = Lpips()
    rows = []
    for name, position in scene.positions("points").items():
        truth, _ = read_exr(Path(points_dir) / f"{name}.exr")
        rows.append({"set": "points", "point": name, **score(truth, method.predict(position), scene.exposure,
                                                             lpips_metric)})
    heldout = heldout_scores(scene, {method.name: method}, heldout_dir, lpips_metric).assign(set="heldout")
    return pd.concat([pd.DataFrame(rows), heldout], ignore_index=True)[["set", "point", *TABLE_METRICS]]


def baseline_scores(point_tables: dict[str, str | Path], heldout_points: str | Path) -> pd.DataFrame:
    """IDW's and the noise floor's scores at the same points, from a scene's tables (results/<scene>/tables:
    one per metric for A-D, heldout_points.csv): columns set, point, method, *TABLE_METRICS."""
    points = None
    for metric in TABLE_METRICS:
        frame = pd.read_csv(point_tables[metric])[["point", "method", metric]]
        points = frame if points is None else points.merge(frame, on=["point", "method"])
    heldout = pd.read_csv(heldout_points)
    missing = sorted(set(TABLE_METRICS) - set(heldout.columns))
    if missing:
        raise ValueError(f"{heldout_points}: no column {', '.join(missing)}; re-run its evaluate_heldout job")
    frames = [points.assign(set="points"), heldout[["point", "method", *TABLE_METRICS]].assign(set="heldout")]
    both = pd.concat(frames, ignore_index=True)
    return both[both["method"].isin(BASELINES)]


def study_rows(scene: str, setting: str, model: str, scores: pd.DataFrame, baselines: pd.DataFrame,
               summary: dict, changes: str) -> list[dict]:
    """One row per point set: the model's mean scores, IDW's and the noise floor's at the same points, and at
    how many points the model beats IDW (COUNTED metrics); the training's cost and outcome beside them."""
    training = {key: summary.get(key) for key in TRAINING_COLUMNS}
    rows = []
    for point_set in POINT_SETS:
        ours = scores[scores["set"] == point_set].set_index("point")
        theirs = baselines[baselines["set"] == point_set]
        row = {"scene": scene, "setting": setting, "model": model, "changes": changes, "set": point_set,
               "points": len(ours), **{metric: ours[metric].mean() for metric in TABLE_METRICS}}
        for baseline in BASELINES:
            values = theirs[theirs["method"] == baseline].set_index("point").reindex(ours.index)
            if values[list(TABLE_METRICS)].isna().any().any():
                raise ValueError(f"{scene}: {baseline} has no scores at every {point_set} point of the study's "
                                 f"{setting}/{model} ({', '.join(ours.index)})")
            row |= {f"{baseline}_{metric}": values[metric].mean() for metric in TABLE_METRICS}
            if baseline == IDW:
                row |= {f"{metric}_better_than_idw": int((ours[metric] < values[metric]).sum()) for metric in COUNTED}
        rows.append(row | training)
    return rows


def describe_changes(setting: dict) -> str:
    """A setting's changes as one cell: `epochs_factor=4`, or `default` for none."""
    return ", ".join(f"{key}={value}" for key, value in setting.items() if key not in STUDY_SELECTORS) or "default"


def study_table(runs: list[dict], settings: dict[str, dict]) -> pd.DataFrame:
    """The study's table from its runs: each {scene, setting, model, scores (csv path), summary (json path),
    point_tables ({metric: csv path}), heldout_points (csv path)}."""
    rows, baselines = [], {}  # a scene's baselines are read once, for all its runs
    for run in runs:
        if run["scene"] not in baselines:
            baselines[run["scene"]] = baseline_scores(run["point_tables"], run["heldout_points"])
        rows += study_rows(run["scene"], run["setting"], run["model"], pd.read_csv(run["scores"]),
                           baselines[run["scene"]], json.loads(Path(run["summary"]).read_text()),
                           describe_changes(settings[run["setting"]]))
    return pd.DataFrame(rows)
