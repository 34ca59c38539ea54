"""The CNN study: its settings resolved from the config, its table rows against IDW and the noise floor."""
import numpy as np
import pandas as pd
import pytest

from probeinterp.evaluation.figures import plot_cnn_study
from probeinterp.evaluation.metrics import TABLE_METRICS
from probeinterp.evaluation.study import describe_changes, study_rows
from probeinterp.scene.config import (
    ConfigError,
    probe_study_capture,
    study_capture,
    study_capture_config,
    study_captures,
    study_runs,
    study_settings,
    validate_config,
)

SETTINGS = {"default": {}, "epochs_x4": {"epochs_factor": 4}, "narrow": {"width_factor": 0.3},
            "ssim": {"stages": 3, "loss": "mse+ssim", "models": ["cnn2"]},
            "map_x4": {"map_height": 256, "models": ["cnn1"], "scenes": ["building"]}}


def study_config(**study):
    return validate_config({"scenes": ["room", "building"],
                            "study": {"scenes": ["room", "building"], "settings": SETTINGS} | study})


def test_each_setting_changes_only_what_it_names_and_trains_with_the_studys_validation():
    config = study_config(validation=0.2, patience=7)
    base = config["training"]["cnn2"]
    assert study_settings(config, "default", base) == base | {"validation": 0.2, "patience": 7}
    assert study_settings(config, "epochs_x4", base)["epochs"] == 4 * base["epochs"]
    assert study_settings(config, "narrow", dict(base, width=5))["width"] == 2  # rounded, at least 1
    ssim = study_settings(config, "ssim", base)
    assert ssim["stages"] == 3 and ssim["loss"] == "mse+ssim" and "models" not in ssim
    assert study_runs(config) == [(scene, s, m) for scene in ("room", "building") for s in SETTINGS
                                  for m in ("cnn1", "cnn2") if m in SETTINGS[s].get("models", ["cnn1", "cnn2"])
                                  and scene in SETTINGS[s].get("scenes", ["room", "building"])]
    assert ("building", "map_x4", "cnn1") in study_runs(config) and ("room", "map_x4", "cnn1") not in study_runs(config)


def test_a_capture_factor_trains_on_a_capture_of_its_own_and_changes_nothing_else():
    settings = {"default": {}, "map_x2": {"map_height": 128}, "grid_full": {"grid_subsample": 1},
                "same": {"map_height": 64, "grid_subsample": 2}, "map_x2_again": {"map_height": 128, "stages": 4}}
    config = validate_config({"scenes": ["room"], "grid_subsample": 2,
                              "study": {"scenes": ["room"], "settings": settings}})
    assert [study_capture(config, s) for s in settings] == [None, "h128_g2", "h64_g1", None, "h128_g2"]
    assert study_captures(config) == ["h128_g2", "h64_g1"]
    changed = study_capture_config(config, "h128_g1")
    assert changed["render"] == config["render"] | {"height": 128, "width": 256} and changed["grid_subsample"] == 1
    assert config["render"]["height"] == 64 and config["grid_subsample"] == 2  # the config itself is untouched
    base = config["training"]["cnn1"]
    assert study_settings(config, "map_x2_again", base) == base | {"validation": 0.15, "patience": 0, "stages": 4}


def test_the_probe_study_reads_its_finer_probes_from_study_captures_shared_with_the_cnn_study():
    config = validate_config({"scenes": ["room"], "grid_subsample": 2,
                              "study": {"scenes": ["room"], "settings": {"map_x2": {"map_height": 128}}},
                              "probe_study": {"scenes": ["room"], "scales": [2]}})
    assert probe_study_capture(config, 2) == "h128_g2"
    assert study_captures(config) == ["h128_g2"]  # the CNN study's map_x2 capture, once
    off = validate_config({"scenes": ["room"], "probe_study": {"scales": [2]}})  # no scenes: nothing captured
    assert study_captures(off) == []
    with pytest.raises(ConfigError, match="probe_study.scenes: 'forest' is not in scenes"):
        validate_config({"scenes": ["room"], "probe_study": {"scenes": ["forest"]}})
    for scale, message in ((1, "1 is less than the minimum of 2"), (4, "4 is greater than the maximum of 2")):
        with pytest.raises(ConfigError, match=message):
            validate_config({"scenes": ["room"], "probe_study": {"scenes": ["room"], "scales": [scale]}})


@pytest.mark.parametrize("study, message", [
    ({"scenes": ["forest"]}, "study.scenes: 'forest' is not in scenes"),
    ({"scenes": ["room"]}, "study.settings.map_x4.scenes: 'building' is not in study.scenes"),
    ({"models": ["cnn1", "cnn3"], "settings": {"s": {"stages": 3}}}, "study.settings.s: cnn3 has no option stages"),
    ({"settings": {"s": {"models": ["cnn3"]}}}, "study.settings.s.models: 'cnn3' is not in study.models"),
    ({"settings": {"s": {"epochs": 3}}}, "Additional properties are not allowed .'epochs'"),
    ({"settings": {"s": {"map_height": 96}}}, "study.settings.s.map_height: 96 is not a multiple of render.height 64"),
    ({"settings": {"s": {"grid_subsample": 0}}}, "0 is less than the minimum of 1"),
])
def test_a_wrong_study_is_named_before_any_work(study, message):
    with pytest.raises(ConfigError, match=message):
        study_config(**study)


def _scores(values: dict[str, list[float]], point_set: str, points: list[str]) -> pd.DataFrame:
    return pd.DataFrame({"set": point_set, "point": points, **values})


def test_a_row_counts_the_points_where_the_model_beats_idw_and_keeps_the_baselines_means():
    points, heldout = ["A", "B"], ["H000", "H001", "H002"]
    ours = pd.concat([_scores({m: [1.0, 3.0] for m in TABLE_METRICS}, "points", points),
                      _scores({m: [1.0, 5.0, 2.0] for m in TABLE_METRICS}, "heldout", heldout)])
    baselines = pd.concat([
        _scores({m: [2.0, 2.0] for m in TABLE_METRICS}, "points", points).assign(method="idw"),
        _scores({m: [0.1, 0.1] for m in TABLE_METRICS}, "points", points).assign(method="noise_floor"),
        _scores({m: [2.0, 2.0, 2.0] for m in TABLE_METRICS}, "heldout", heldout).assign(method="idw"),
        _scores({m: [0.5, 0.5, 0.5] for m in TABLE_METRICS}, "heldout", heldout).assign(method="noise_floor"),
    ])
    summary = {"loss": "mse", "wall_s": 12.0, "best_epoch": 3, "epochs_trained": 5}
    rows = {row["set"]: row for row in study_rows("room", "default", "cnn2", ours, baselines, summary, "default")}
    assert rows["points"]["mse"] == 2.0 and rows["points"]["idw_mse"] == 2.0 and rows["points"]["mse_better_than_idw"] == 1
    assert rows["heldout"]["lpips_better_than_idw"] == 1 and rows["heldout"]["noise_floor_lpips"] == 0.5
    assert rows["heldout"]["points"] == 3 and rows["heldout"]["best_epoch"] == 3
    with pytest.raises(ValueError, match="idw has no scores at every heldout point"):
        study_rows("room", "default", "cnn2", ours, baselines[baselines["point"] != "H001"], summary, "default")


def test_changes_read_as_one_cell():
    assert describe_changes({}) == "default"
    assert describe_changes(SETTINGS["ssim"]) == "stages=3, loss=mse+ssim"
    assert describe_changes(SETTINGS["map_x4"]) == "map_height=256"


def test_the_study_figure_draws_every_scene_and_setting(tmp_path):
    rows = []
    for scene in ("room", "building"):
        for setting in ("default", "ssim"):
            for point_set in ("points", "heldout"):
                values = {m: float(np.random.default_rng(0).uniform(0.5, 2)) for m in TABLE_METRICS}
                rows.append({"scene": scene, "setting": setting, "model": "cnn2", "set": point_set, **values,
                             **{f"{b}_{m}": 1.0 for b in ("idw", "noise_floor") for m in TABLE_METRICS}})
    plot_cnn_study(pd.DataFrame(rows), tmp_path / "study.png")
    assert (tmp_path / "study.png").stat().st_size > 10_000
