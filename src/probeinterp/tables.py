"""Tidy CSV tables (one row per observation) and their paper-layout markdown renderings."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd


def write_table(frame: pd.DataFrame, csv_path: str | Path, *, index: str | list[str] | None = None,
                columns: str | None = None, values: str | None = None) -> None:
    """Write `frame` as CSV and, beside it, a markdown table pivoted to the paper's layout
    (`index` as rows, `columns` as columns); without a pivot the markdown lists the rows as they are."""
    csv_path = Path(csv_path)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = csv_path.with_name(f".{csv_path.name}.tmp")
    frame.to_csv(tmp, index=False)
    os.replace(tmp, csv_path)
    layout = frame if columns is None else frame.pivot_table(index=index, columns=columns, values=values,
                                                             aggfunc="first", sort=False)
    markdown = layout.to_markdown(index=columns is not None, floatfmt=".4g")
    csv_path.with_suffix(".md").write_text(f"<!-- generated from {csv_path.name} -->\n{markdown}\n")


def read_summaries(paths: list[str | Path]) -> pd.DataFrame:
    return pd.DataFrame([json.loads(Path(p).read_text()) for p in paths])


def loss_table(summaries: pd.DataFrame) -> pd.DataFrame:
    """Paper Table 1: the last epoch's loss per scene and model (with the size the scene used)."""
    return summaries[["scene", "model", "width", "parameters", "epochs", "samples", "encoding", "last_loss"]]


def training_time_table(summaries: pd.DataFrame) -> pd.DataFrame:
    """Paper Table 2: training wall time per scene and model, with the throughput and hardware."""
    return summaries[["scene", "model", "width", "parameters", "epochs", "samples", "wall_s", "samples_per_s",
                      "device", "threads"]]
