"""The paper's Tables 1-12 as data, and our CNN/IDW ratios beside the paper's."""
import ast
import re

import pandas as pd
import pytest
from conftest import REPO

from probeinterp.evaluation.paper import (
    PAPER_TABLES,
    paper_comparison,
    paper_comparison_summary,
    paper_tables,
    write_paper_comparison,
)

POINTS = ("A", "B", "C", "D")


def test_tables_3_to_12_hold_every_point_and_method_with_the_tables_metric():
    accuracy = paper_tables().query("3 <= table <= 12")
    assert len(accuracy) == 10 * 4 * 3
    assert not accuracy.duplicated(["table", "point", "method"]).any()
    assert set(accuracy["point"]) == set(POINTS) and set(accuracy["method"]) == {"cnn1", "cnn2", "idw"}
    metrics = accuracy.groupby("table")["metric"].unique().map(tuple)
    assert metrics.to_dict() == {table: ("mse",) if table % 2 else ("lpips",) for table in range(3, 13)}
    scenes = accuracy.groupby("table")["scene"].first()
    assert list(scenes) == [scene for scene in ("building", "room", "forest", "corridor", "city") for _ in ("mse", "lpips")]


@pytest.mark.parametrize("table, point, method, value", [
    (5, "A", "idw", 952.968), (4, "A", "cnn2", 0.0418), (11, "A", "idw", 2470.10), (9, "C", "cnn2", 1519.17),
    (12, "D", "cnn1", 0.1936), (6, "C", "idw", 0.2074)])
def test_values_as_the_paper_prints_them(table, point, method, value):
    rows = paper_tables().query("table == @table and point == @point and method == @method")
    assert rows["value"].tolist() == [value]


def test_tables_1_and_2_lack_only_the_corrupt_fifth_scene_cnn2_loss():
    tables = paper_tables().set_index(["table", "paper_scene", "method"])["value"]
    assert len(tables.loc[1]) == 9 and (5, "cnn2") not in tables.loc[1].index
    assert tables[(1, 5, "cnn1")] == 194.705
    assert tables[(2, 1, "cnn1")] == 20 * 3600 + 50 * 60  # printed "20 h 50 min"


def test_the_tables_ship_as_package_data():
    # pyproject's [tool.setuptools.package-data] line for the package (tomllib needs Python 3.11; we allow 3.10)
    line = re.search(r'^"probeinterp\.evaluation" = (\[.*\])$', (REPO / "pyproject.toml").read_text(), re.M)
    shipped = REPO / "src" / "probeinterp" / "evaluation"
    assert line and any(PAPER_TABLES.name in {path.name for path in shipped.glob(pattern)}
                        for pattern in ast.literal_eval(line.group(1)))


def accuracy_table(metric, values):
    """Our table's rows for `values`: {scene: {method: value}}, the same at every point A-D."""
    return pd.DataFrame([{"scene": scene, "point": point, "in_training_set": point in "AB", "inside_hull": True,
                          "method": method, metric: value}
                         for scene, methods in values.items() for point in POINTS for method, value in methods.items()])


OURS = {"building": {"cnn1": 100.0, "cnn2": 400.0, "idw": 200.0, "noise_floor": 2.0},
        "courtyard": {"cnn1": 1.0, "cnn2": 1.0, "idw": 1.0, "noise_floor": 1.0}}


def test_ratios_are_each_cnn_over_idw_for_the_scenes_the_paper_has():
    comparison = paper_comparison({"mse": accuracy_table("mse", OURS), "lpips": accuracy_table("lpips", OURS)})
    assert set(comparison["scene"]) == {"building"}  # courtyard has no counterpart in the paper
    assert len(comparison) == 4 * 2 * 2 and set(comparison["paper_table"]) == {3, 4}
    row = comparison.set_index(["metric", "point", "model"]).loc[("mse", "A", "cnn1")]
    assert row["paper_ratio"] == pytest.approx(100.38 / 418.28)
    assert (row["our_ratio"], row["noise_floor_ratio"]) == (0.5, 0.01)
    assert row["paper_beats_idw"] and row["ours_beats_idw"] and row["agree"] and row["in_training_set"]
    cnn2 = comparison[comparison["model"] == "cnn2"]
    assert (cnn2["our_ratio"] == 2.0).all() and not cnn2["ours_beats_idw"].any()
    assert (cnn2["agree"] == ~cnn2["paper_beats_idw"]).all()


def write_tables(tmp_path, mse):
    paths = {"mse": tmp_path / "mse.csv", "lpips": tmp_path / "lpips.csv"}
    mse.to_csv(paths["mse"], index=False)
    accuracy_table("lpips", OURS).to_csv(paths["lpips"], index=False)
    return paths


def test_the_summary_counts_the_points_where_each_cnn_beats_idw(tmp_path):
    comparison = write_paper_comparison(write_tables(tmp_path, accuracy_table("mse", OURS)),
                                        tmp_path / "paper_comparison.csv")
    assert len(pd.read_csv(tmp_path / "paper_comparison.csv")) == 16
    summary = paper_comparison_summary(comparison).set_index(["metric", "model"])
    # building, Tables 3 and 4: the paper's CNNs beat IDW at every point; ours, CNN1 at 0.5, CNN2 at 2
    assert summary.loc[("mse", "cnn1")].to_dict() == {"points": 4, "paper_beats_idw": 4, "ours_beats_idw": 4,
                                                      "agree": 4}
    assert summary.loc[("lpips", "cnn2")].to_dict() == {"points": 4, "paper_beats_idw": 4, "ours_beats_idw": 0,
                                                        "agree": 0}
    markdown = (tmp_path / "paper_comparison.md").read_text().split("Points where each CNN beats IDW:")
    assert len(markdown) == 2 and markdown[1].count("| cnn") == 4


def test_a_table_without_a_method_or_column_is_named(tmp_path):
    mse = accuracy_table("mse", OURS)
    with pytest.raises(ValueError, match=r"mse\.csv: scene building has no rows for method cnn2"):
        write_paper_comparison(write_tables(tmp_path, mse[mse["method"] != "cnn2"]), tmp_path / "out.csv")
    with pytest.raises(ValueError, match=r"mse\.csv: no column mse"):
        write_paper_comparison(write_tables(tmp_path, mse.rename(columns={"mse": "value"})), tmp_path / "out.csv")
