"""Table layouts: one place names every table's markdown pivot; the table jobs import it without torch."""
import re
import subprocess
import sys

import pandas as pd
import pytest
from conftest import REPO

from probeinterp.evaluation.tables import LAYOUTS, SCENE_LAYOUTS, write_layout_table, write_table


def test_every_table_combine_table_writes_has_both_layouts():
    rules = (REPO / "workflow" / "rules" / "evaluate.smk").read_text()
    combined = re.search(r'rule combine_table:.*?table="([^"]+)"', rules, re.S).group(1).split("|")
    assert len(combined) > 5 and set(combined) <= set(LAYOUTS) and set(combined) <= set(SCENE_LAYOUTS)


def test_a_layout_pivots_as_named(tmp_path):
    frame = pd.DataFrame({"scene": ["a", "a", "b", "b"], "point": ["H0", "H1", "H0", "H1"], "y": [1.0, 2.0, 1.0, 2.0],
                          "method": ["idw"] * 4, "mse": [0.5, 0.25, 1.0, 2.0]})
    write_layout_table(frame, "heldout_points", tmp_path / "named.csv")
    write_table(frame, tmp_path / "explicit.csv", index=["scene", "point", "y"], columns="method", values="mse")
    for suffix in (".csv", ".md"):
        named, explicit = (tmp_path / f"{stem}{suffix}" for stem in ("named", "explicit"))
        assert named.read_text().replace("named", "explicit") == explicit.read_text()
    write_layout_table(frame[frame["scene"] == "a"], "heldout_points", tmp_path / "scene.csv", per_scene=True)
    assert "| ('H0', 1.0)" in (tmp_path / "scene.md").read_text()  # one scene's rows: point and height
    write_layout_table(frame, "tradeoff", tmp_path / "as_is.csv")
    assert (tmp_path / "as_is.md").read_text().splitlines()[1].split("|")[1].strip() == "scene"  # rows as they are


def test_a_table_without_a_layout_is_named():
    with pytest.raises(KeyError, match="no layout for a table 'nowhere' of one scene"):
        write_layout_table(pd.DataFrame(), "nowhere", "unused.csv", per_scene=True)


def test_tables_import_without_torch():
    code = ("import sys, probeinterp.evaluation.tables; "
            "assert 'torch' not in sys.modules, 'evaluation.tables imported torch'")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_the_tradeoff_table_takes_any_number_of_variant_tables_none_included():
    """The default config has no speed variants and no compressed ones: the methods' own rows, Pareto marked."""
    from probeinterp.evaluation.tables import tradeoff_table
    timing = pd.DataFrame({"scene": "s", "method": ["idw", "cnn1", "cnn1"],
                           "variant": ["fp32", "fp32", "optimised (bfloat16)"], "total_ms": [1.0, 5.0, 3.0],
                           "predict_ms": [0.5, 4.0, 2.0], "weights": "trained"})
    heldout = pd.DataFrame({"scene": "s", "method": ["idw", "cnn1"] * 3,
                            "metric": ["mse", "mse", "flip", "flip", "lpips", "lpips"],
                            "mean": [100.0, 50.0, 0.3, 0.2, 0.4, 0.5]})
    plain = tradeoff_table(timing, heldout)
    assert plain.set_index("method")["optimised_total_ms"].dropna().to_dict() == {"cnn1": 3.0}
    assert plain.set_index("method")["pareto"].to_dict() == {"idw": True, "cnn1": True}
    slower = pd.DataFrame({"scene": ["s"], "method": ["cnn1 int8"], "total_ms": [9.0], "predict_ms": [8.0],
                           "heldout_mse": [60.0], "heldout_flip": [0.2], "heldout_lpips": [0.5], "extra": [1]})
    both = tradeoff_table(timing, heldout, [slower, slower.iloc[:0]])
    assert len(both) == 3 and set(both["method"]) == {"idw", "cnn1", "cnn1 int8"}
    assert both.set_index("method")["pareto"].to_dict() == {"idw": True, "cnn1": True, "cnn1 int8": False}


def test_the_probe_studys_finer_probes_are_trade_off_points_of_their_own():
    from probeinterp.evaluation.tables import probe_study_variants, tradeoff_table
    study = pd.DataFrame({"scene": "s", "method": ["idw", "reproject", "idw", "reproject", "noise_floor"],
                          "probe_scale": [1, 1, 2, 2, 1], "total_ms": [1.0, 2.0, 1.1, 8.0, None],
                          "predict_ms": [0.1, 1.5, 0.1, 7.0, None], "mse": [100.0, 20.0, 98.0, 8.0, 4.0],
                          "flip": [0.3, 0.1, 0.3, 0.05, 0.02], "lpips": [0.2, 0.1, 0.2, 0.05, 0.01]})
    rows = probe_study_variants(study)  # the default probes' rows are the timing table's own; no noise floor
    assert list(rows["method"]) == ["idw (probes 2x)", "reproject (probes 2x)"]
    assert list(rows["heldout_mse"]) == [98.0, 8.0] and list(rows["heldout_lpips"]) == [0.2, 0.05]
    timing = pd.DataFrame({"scene": "s", "method": ["idw"], "variant": ["numpy fp32"], "total_ms": [1.0],
                           "predict_ms": [0.1], "weights": "captured probes"})
    heldout = pd.DataFrame({"scene": "s", "method": "idw", "metric": ["mse", "flip", "lpips"], "mean": [100, 0.3, 0.2]})
    pareto = tradeoff_table(timing, heldout, [rows]).set_index("method")["pareto"].to_dict()
    assert pareto == {"idw": True, "idw (probes 2x)": True, "reproject (probes 2x)": True}


def test_the_loss_table_has_the_validation_columns_empty_where_a_model_had_no_split():
    from probeinterp.evaluation.tables import loss_table
    common = {"scene": "room", "width": 24, "parameters": 10, "epochs": 100, "samples": 70, "encoding": "ldr",
              "loss": "mse", "lr_schedule": "cosine", "last_loss": 500.0}
    summaries = pd.DataFrame([{**common, "model": "cnn2"},
                              {**common, "model": "cnn2_residual", "validation_samples": 10, "best_epoch": 59,
                               "best_val_loss": 620.0, "last_val_loss": 700.0}])
    table = loss_table(summaries).set_index("model")
    assert table.loc["cnn2_residual", ["validation_samples", "best_epoch", "best_val_loss"]].tolist() == [10, 59, 620.0]
    assert table.loc["cnn2", ["validation_samples", "best_epoch", "best_val_loss"]].isna().all()
    assert "last_val_loss" not in table
