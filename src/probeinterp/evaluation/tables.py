"""Tidy CSV tables (one row per observation) and their paper-layout markdown renderings."""
from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import pandas as pd

from ..core.atomic import atomic_path, write_text
from ..core.names import IDW, NOISE_FLOOR, STACKED_MODEL, TIMING_ONLY
from .metrics import ACCURACY_METRICS, TABLE_METRICS


class Layout(NamedTuple):
    """A table's markdown: its rows pivoted to the paper's layout (`index` as rows, `columns` as columns,
    `values` in the cells); without `columns`, the rows as they are."""
    index: str | list[str] | None = None
    columns: str | None = None
    values: str | None = None


AS_IS = Layout()
# Every table's layout, by name: of the tables of all scenes (results/tables/<name>.csv) ...
LAYOUTS: dict[str, Layout] = {
    **{metric: Layout(["scene", "point"], "method", metric) for metric in TABLE_METRICS},
    "heldout": Layout(["metric", "method"], "scene", "mean"),
    "heldout_points": Layout(["scene", "point", "y"], "method", "mse"),
    "stack": Layout(["metric", "method"], "scene", "mean"),
    "probe_study": Layout(["method", "probe_size"], "scene", "mse_ratio_to_idw"),
    "coverage": Layout("scene", "set", "share_outside"),
    "timing": Layout(["method", "variant", "map_size"], "scene", "total_ms"),
    "fps": Layout(["material", "method"], "scene", "fps"),
    "smoothness": Layout("method", "scene", "max_excess"),
    "compression": Layout(["model", "variant"], "scene", "full_total_vs_idw"),
    "loss": Layout("scene", "model", "last_loss"),
    "training_time": Layout("scene", "model", "wall_s"),
    "tradeoff": AS_IS,
    "cnn_study": AS_IS,  # one row per scene, setting, model and point set: too many values for one pivot
    "paper_comparison": AS_IS,  # paper and our ratios side by side: one row per scene, point, metric and CNN
}
# ... and of one scene's (results/<scene>/tables/<name>.csv), the rows that combine_table concatenates
SCENE_LAYOUTS: dict[str, Layout] = {
    **{metric: Layout("point", "method", metric) for metric in TABLE_METRICS},
    "heldout": LAYOUTS["heldout"],
    "heldout_points": Layout(["point", "y"], "method", "mse"),
    "stack": LAYOUTS["stack"],
    "probe_study": AS_IS,
    "coverage": AS_IS,
    "timing": Layout(["method", "variant"], "map_size", "total_ms"),
    "fps": AS_IS,
    "smoothness": AS_IS,
    "compression": LAYOUTS["compression"],
    "variant": AS_IS,  # a trade-off variant's row: variants/<model>_w<width>_h<height>.csv
}


def write_table(frame: pd.DataFrame, csv_path: str | Path, *, index: str | list[str] | None = None,
                columns: str | None = None, values: str | None = None) -> None:
    """Write `frame` as CSV and, beside it, a markdown table pivoted to the paper's layout
    (`index` as rows, `columns` as columns); without a pivot the markdown lists the rows as they are."""
    csv_path = Path(csv_path)
    with atomic_path(csv_path) as tmp:
        frame.to_csv(tmp, index=False)
    layout = frame if columns is None else frame.pivot_table(index=index, columns=columns, values=values,
                                                             aggfunc="first", sort=False)
    markdown = layout.to_markdown(index=columns is not None, floatfmt=".4g")
    write_text(csv_path.with_suffix(".md"), f"<!-- generated from {csv_path.name} -->\n{markdown}\n")


def write_layout_table(frame: pd.DataFrame, name: str, csv_path: str | Path, *, per_scene: bool = False) -> None:
    """write_table in the layout of table `name`: LAYOUTS' (all scenes), or with `per_scene` SCENE_LAYOUTS'."""
    layouts = SCENE_LAYOUTS if per_scene else LAYOUTS
    if name not in layouts:
        raise KeyError(f"no layout for a table '{name}' of {'one scene' if per_scene else 'all scenes'} "
                       f"(tables: {', '.join(layouts)})")
    write_table(frame, csv_path, **layouts[name]._asdict())


def read_summaries(paths: list[str | Path]) -> pd.DataFrame:
    return pd.DataFrame([json.loads(Path(p).read_text()) for p in paths])


def loss_table(summaries: pd.DataFrame) -> pd.DataFrame:
    """Paper Table 1: the last epoch's loss per scene and model (with the size the scene used, and what it was
    trained under: the loss and the learning rate's schedule). A model early-stopped on a validation split
    (training.<model>.validation) also has its split's size, the epoch whose weights it kept and that epoch's
    validation MSE; the others have them empty."""
    trained = summaries[["scene", "model", "width", "parameters", "epochs", "samples", "encoding", "loss",
                         "lr_schedule", "last_loss"]]
    validation = summaries.reindex(columns=["validation_samples", "best_epoch", "best_val_loss"]).astype(
        {"validation_samples": "Int64", "best_epoch": "Int64"})  # counts, empty where a model had no split
    return trained.join(validation)


def training_time_table(summaries: pd.DataFrame) -> pd.DataFrame:
    """Paper Table 2: training wall time per scene and model, with the throughput and hardware."""
    return summaries[["scene", "model", "width", "parameters", "epochs", "samples", "wall_s", "samples_per_s",
                      "device", "threads"]]


def pareto_front(frame: pd.DataFrame, cost: str, error: str) -> pd.Series:
    """True where no other row of `frame` is at least as fast and as accurate, and strictly better in one."""
    values = frame[[cost, error]].to_numpy()
    dominated = [((values <= v).all(axis=1) & (values < v).any(axis=1)).any() for v in values]
    return pd.Series([not d for d in dominated], index=frame.index)


def compressed_variants(compression: pd.DataFrame) -> pd.DataFrame:
    """The compressed variants of compression.csv as trade-off rows named "<model> <variant>" (its torch fp32
    and optimised rows are the models' own, already in the timing table)."""
    rows = compression[~compression["variant"].isin(["fp32", "optimised"])]
    return rows.assign(method=rows["model"] + " " + rows["variant"])


def probe_study_variants(probe_study: pd.DataFrame) -> pd.DataFrame:
    """The probe study's methods on its finer probes as trade-off rows named "<method> (probes <scale>x)" (those
    on the default capture's probes are the methods' own, already in the timing table)."""
    rows = probe_study[(probe_study["method"] != NOISE_FLOOR) & (probe_study["probe_scale"] > 1)]
    named = rows["method"] + " (probes " + rows["probe_scale"].astype(int).astype(str) + "x)"
    return rows.assign(method=named, **{f"heldout_{metric}": rows[metric] for metric in ACCURACY_METRICS})


def tradeoff_table(timing: pd.DataFrame, heldout: pd.DataFrame, variants: list[pd.DataFrame] = ()) -> pd.DataFrame:
    """Per scene and method: time per prediction, in total (input preparation, prediction and conversion to
    LDR) and for the prediction alone (fp32 and optimised, at the trained map size), against
    held-out accuracy, plus the rows of any `variants` tables (CNNs of other widths and map sizes, compressed
    ones; a config may have none), with the Pareto front on (fp32 time, MSE) marked per scene."""
    trained = timing[~timing["weights"].str.contains(TIMING_ONLY)]
    optimised = trained["variant"].str.startswith("optimised")
    times = {f"{prefix}{column}": trained[chosen].groupby(["scene", "method"])[column].min()
             for prefix, chosen in (("", ~optimised), ("optimised_", optimised))
             for column in ("total_ms", "predict_ms")}
    accuracy = heldout.pivot_table(index=["scene", "method"], columns="metric", values="mean")
    frame = pd.DataFrame(times).join(accuracy[list(ACCURACY_METRICS)])
    frame = frame.reset_index().rename(columns={metric: f"heldout_{metric}" for metric in ACCURACY_METRICS})
    columns = ["scene", "method", "total_ms", "predict_ms", *(f"heldout_{m}" for m in ACCURACY_METRICS)]
    frame = pd.concat([frame, *(table[columns] for table in variants if len(table))], ignore_index=True)
    frame["pareto"] = False
    for _, group in frame.groupby("scene"):
        frame.loc[group.index, "pareto"] = pareto_front(group, "total_ms", "heldout_mse")
    return frame


def stack_table(summary: pd.DataFrame, points: pd.DataFrame, bootstrap_samples: int) -> pd.DataFrame:
    """evaluate.evaluate_heldout's two tables -> its summary with each method's mean as a ratio to IDW's and
    to the volume CNN1's, and the paired difference with the volume CNN1 (mean, 95 % bootstrap interval,
    points better / worse) on the same points."""
    from .evaluate import paired_difference
    means = summary.set_index(["metric", "method"])["mean"]
    rows = []
    for _, row in summary.iterrows():
        values = points.pivot(index="point", columns="method", values=row["metric"])
        paired = paired_difference(values, row["method"], None, bootstrap_samples, baseline=STACKED_MODEL)
        rows.append({"ratio_to_idw": row["mean"] / means[(row["metric"], IDW)],
                     "ratio_to_cnn1": row["mean"] / means[(row["metric"], STACKED_MODEL)],
                     **{key.replace("points_", "points_vs_cnn1_"): value for key, value in paired.items()}})
    return pd.concat([summary.reset_index(drop=True), pd.DataFrame(rows)], axis=1)
