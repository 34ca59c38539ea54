"""Our accuracy at points A-D beside the paper's (Tables 3-12), as each CNN's ratio to IDW: the absolute values
are not comparable (other scenes, renderer and training budget), whether a CNN beats the interpolated probes is."""
from __future__ import annotations

import logging
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

import pandas as pd

from ..core.atomic import write_text
from ..core.names import IDW, NOISE_FLOOR
from .tables import write_layout_table

log = logging.getLogger(__name__)

PAPER_TABLES = resources.files(__package__) / "data" / "paper_tables.csv"  # shipped inside the package
PAPER_MODELS = ("cnn1", "cnn2")  # the paper's two CNNs; IDW is what each is divided by
COMPARED_METRICS = ("mse", "lpips")  # the metrics the paper's Tables 3-12 report
COMPARISON_COLUMNS = ["scene", "paper_table", "point", "in_training_set", "metric", "model", "paper_ratio",
                      "our_ratio", "noise_floor_ratio", "paper_beats_idw", "ours_beats_idw", "agree"]


def paper_tables() -> pd.DataFrame:
    """The paper's Tables 1-12, tidy: table, paper_scene, scene (our analog), point, method, metric, value."""
    with PAPER_TABLES.open(encoding="utf-8") as stream:
        return pd.read_csv(stream, comment="#", dtype={"point": "string"})


def read_accuracy_table(path: str | Path, metric: str) -> pd.DataFrame:
    """results/tables/<metric>.csv, checked for the columns and methods the comparison needs."""
    frame = pd.read_csv(path)
    missing = {"scene", "point", "in_training_set", "method", metric} - set(frame.columns)
    if missing:
        raise ValueError(f"{path}: no column {', '.join(sorted(missing))} (columns: {', '.join(frame.columns)})")
    for scene, methods in frame.groupby("scene")["method"]:
        absent = [method for method in (*PAPER_MODELS, IDW, NOISE_FLOOR) if method not in set(methods)]
        if absent:
            raise ValueError(f"{path}: scene {scene} has no rows for method {', '.join(absent)}")
    duplicated = frame.duplicated(["scene", "point", "method"])
    if duplicated.any():
        first = frame[duplicated].iloc[0]
        raise ValueError(f"{path}: more than one row for scene {first['scene']}, point {first['point']}, "
                         f"method {first['method']}")
    return frame


def ratios_to_idw(frame: pd.DataFrame, value: str, methods: tuple[str, ...]) -> pd.DataFrame:
    """Per scene and point, each of `methods`' `value` divided by IDW's, one column per method."""
    wide = frame.pivot(index=["scene", "point"], columns="method", values=value)
    return wide[list(methods)].div(wide[IDW], axis=0)


def paper_comparison(accuracy: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """Per scene with a paper counterpart, point A-D, metric and CNN: the paper's CNN/IDW ratio beside ours,
    our noise floor's ratio to IDW (a CNN ratio near it is as good as the truth's noise can tell), and whether
    each CNN beats IDW (ratio below 1) in the paper and here. `accuracy`: our tables by metric (mse, lpips)."""
    paper = paper_tables()
    parts = []
    for metric in COMPARED_METRICS:
        ours, theirs = accuracy[metric], paper[paper["metric"] == metric]
        our_ratios = ratios_to_idw(ours, metric, (*PAPER_MODELS, NOISE_FLOOR))
        paper_ratios = ratios_to_idw(theirs, "value", PAPER_MODELS)
        in_training_set = ours.groupby(["scene", "point"])["in_training_set"].first()
        for model in PAPER_MODELS:
            # join="inner": only the scenes and points that both the paper and our run have
            part = pd.concat({"in_training_set": in_training_set, "paper_ratio": paper_ratios[model],
                              "our_ratio": our_ratios[model], "noise_floor_ratio": our_ratios[NOISE_FLOOR]},
                             axis=1, join="inner")
            parts.append(part.reset_index().assign(metric=metric, model=model))
    frame = pd.concat(parts, ignore_index=True)
    frame = frame.join(paper.groupby(["scene", "metric"])["table"].first().rename("paper_table"), on=["scene", "metric"])
    frame["paper_beats_idw"] = frame["paper_ratio"] < 1
    frame["ours_beats_idw"] = frame["our_ratio"] < 1
    frame["agree"] = frame["paper_beats_idw"] == frame["ours_beats_idw"]
    # the paper's order: its tables number the scenes in turn, MSE before LPIPS
    return frame[COMPARISON_COLUMNS].sort_values(["paper_table", "point", "model"], ignore_index=True)


def paper_comparison_summary(comparison: pd.DataFrame) -> pd.DataFrame:
    """Per metric and model: the points compared, at how many the paper's CNN beats IDW and ours does, and at
    how many the two agree."""
    counted = comparison.groupby(["metric", "model"], sort=False)
    return counted.agg(points=("point", "size"), paper_beats_idw=("paper_beats_idw", "sum"),
                       ours_beats_idw=("ours_beats_idw", "sum"), agree=("agree", "sum")).reset_index()


def write_paper_comparison(accuracy_paths: Mapping[str, str | Path], csv_path: str | Path) -> pd.DataFrame:
    """paper_comparison of our tables at `accuracy_paths` (by metric) written to `csv_path`, its markdown
    beside it with the summary below the rows."""
    accuracy = {metric: read_accuracy_table(accuracy_paths[metric], metric) for metric in COMPARED_METRICS}
    comparison = paper_comparison(accuracy)
    unmatched = sorted(set(accuracy["mse"]["scene"]) - set(comparison["scene"]))
    if unmatched:
        log.info("no counterpart in the paper, left out: %s", ", ".join(unmatched))
    write_layout_table(comparison, "paper_comparison", csv_path)
    summary = paper_comparison_summary(comparison)
    log.info("CNNs against IDW, paper and ours:\n%s", summary.to_string(index=False))
    markdown = Path(csv_path).with_suffix(".md")
    write_text(markdown, f"{markdown.read_text()}\nPoints where each CNN beats IDW:\n\n"
                         f"{summary.to_markdown(index=False)}\n")
    return comparison
