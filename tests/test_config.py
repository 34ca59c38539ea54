import copy

import numpy as np
import pytest

from conftest import REPO, base_scene_spec
from probeinterp.config import ConfigError, load_config, load_scene, read_yaml, validate_config


def test_shipped_configs_and_scenes_validate():
    for name in ("config", "mini", "paper"):
        config = load_config(REPO / "config" / f"{name}.yaml")
        for scene in config["scenes"]:
            loaded = load_scene(scene, dict(config, scenes_dir=str(REPO / "scenes")))
            assert len(loaded.probes) >= 3 and len(loaded.grid) > 0


def test_paper_config_has_paper_scale():
    config = load_config(REPO / "config" / "paper.yaml")
    assert (config["render"]["width"], config["render"]["height"]) == (512, 256)
    assert config["training"]["cnn1"]["epochs"] == 16384 and config["training"]["cnn2"]["epochs"] == 8192
    assert config["training"]["cnn1"]["batch_size"] == 32 and config["training"]["cnn2"]["batch_size"] == 16
    counts = {s: len(load_scene(s, dict(config, scenes_dir=str(REPO / "scenes"))).probes) for s in config["scenes"]}
    assert counts == {"building": 25, "room": 21, "forest": 33, "corridor": 25, "city": 25}


def test_unknown_config_key_is_named():
    config = read_yaml(REPO / "config" / "mini.yaml")
    config["training"]["cnn1"]["widht"] = 8
    with pytest.raises(ConfigError, match=r"training.cnn1: Additional properties .*'widht'"):
        validate_config(config, "mini.yaml")


def test_wrong_type_is_named():
    config = read_yaml(REPO / "config" / "mini.yaml")
    config["render"]["spp"] = "lots"
    with pytest.raises(ConfigError, match=r"(?s)mini.yaml: .*render.spp: 'lots' is not of type 'integer'"):
        validate_config(config, "mini.yaml")


def test_width_must_be_twice_height():
    config = read_yaml(REPO / "config" / "mini.yaml")
    config["render"]["width"] = 128
    with pytest.raises(ConfigError, match="render.width"):
        validate_config(config)


def test_defaults_are_filled():
    config = validate_config({"scenes": ["building"]})
    assert config["training"]["cnn1"]["lr"] == 0.0005 and config["render"]["height"] == 64


def test_unknown_scene_lists_the_available_ones(mini_config):
    with pytest.raises(ConfigError, match=r"scene 'atlantis'.*building"):
        load_scene("atlantis", dict(mini_config, scenes_dir=str(REPO / "scenes")))


def _broken(**changes):
    spec = copy.deepcopy(base_scene_spec())
    for dotted, value in changes.items():
        node = spec
        *parents, key = dotted.split("__")
        for part in parents:
            node = node[part]
        node[key] = value
    return spec


@pytest.mark.parametrize("changes, message", [
    ({"probes__positions": [[0, 0], [10, 0]]}, "at least 3 probes"),
    ({"probes__positions": [[0, 0], [5, 5], [10, 10]]}, "collinear"),
    ({"probes__positions": [[0, 0], [10, 0], [0, 10], [10, 0]]}, "same position"),
    ({"points__A": [2.7, 2.5]}, r"points.A: .* not on the training grid"),
    ({"points__C": [3.5, 7.5]}, r"points.C: .* is a training-grid point"),
    ({"points__D": [12.0, 1.0]}, r"points.D: .* outside the ROI"),
    ({"points__C": [5.2, 5.3]}, r"points.C: .* coincides with a probe"),
    ({"roi__height": "high"}, r"roi.height: 'high' is not of type 'number'"),
    ({"lighting__sky": {"type": "laser"}}, r"lighting.sky.type: 'laser' is not one of"),
    ({"colour": 1}, r"'colour' was unexpected"),
])
def test_bad_scene_is_named(make_scene, changes, message):
    with pytest.raises(ConfigError, match=message) as err:
        make_scene(_broken(**changes))
    assert "testscene.yaml" in str(err.value)


def test_missing_xml_file_is_named(make_scene):
    spec = base_scene_spec()
    spec["geometry"] = {"mitsuba_xml": "nowhere.xml"}
    with pytest.raises(ConfigError, match=r"geometry.mitsuba_xml: no such file .*nowhere.xml"):
        make_scene(spec)


def test_positions_sit_at_the_roi_height(make_scene):
    scene = make_scene(base_scene_spec())
    grid = np.array(list(scene.positions("grid").values()))
    assert len(grid) == 100 and np.all(grid[:, 1] == 1.0)
    held = np.array(list(scene.positions("heldout").values()))
    assert len(held) == scene.heldout_count and scene.in_roi(held[:, [0, 2]]).all()


def test_grid_subsample_keeps_every_kth_line(make_scene, mini_config):
    spec = base_scene_spec()
    spec["points"]["B"] = [4.5, 6.5]  # on the coarse grid: origin + 2 * k
    full = make_scene(spec)
    coarse = make_scene(spec, config=dict(mini_config, grid_subsample=2))
    assert len(full.grid) == 100 and len(coarse.grid) == 25


def test_geometry_does_not_depend_on_the_config(make_scene, mini_config):
    from probeinterp.scenegen import placed_objects

    spec = base_scene_spec()
    spec["points"]["B"] = [4.5, 6.5]
    spec["geometry"]["objects"] = [{"shape": "cube", "placement": "scatter", "count": 20,
                                    "region": [[0, 0], [10, 10]], "size": {"x": [0.2, 0.4], "y": [2, 3], "z": [0.2, 0.4]},
                                    "clearance": 0.05}]
    one = placed_objects(make_scene(spec))
    two = placed_objects(make_scene(spec, config=dict(mini_config, grid_subsample=2)))
    assert len(one) > 0 and [o.center.tolist() for o in one] == [o.center.tolist() for o in two]


def test_speed_variants_are_checked():
    config = read_yaml(REPO / "config" / "mini.yaml")
    config["speed"]["variants"] = [{"scene": "nowhere", "model": "cnn1", "width": 8, "height": 32}]
    with pytest.raises(ConfigError, match=r"speed.variants.0.scene: 'nowhere'"):
        validate_config(config)
    config["speed"]["variants"] = [{"scene": "building", "model": "cnn1", "width": 8, "height": 64}]
    with pytest.raises(ConfigError, match=r"speed.variants.0.height: 64 does not divide"):
        validate_config(config)
