import copy

import numpy as np
import pytest
from conftest import REPO, base_scene_spec, volume_scene_spec

from probeinterp.scene.config import ConfigError, load_config, load_scene, read_yaml, scene_config, validate_config


def test_shipped_configs_and_scenes_validate():
    for name in ("config", "mini", "paper"):
        config = load_config(REPO / "config" / f"{name}.yaml")
        for scene in config["scenes"]:
            loaded = load_scene(scene, dict(config, scenes_dir=str(REPO / "scenes")))
            assert len(loaded.probes) >= 3 and len(loaded.grid) > 0


def default_with(addon: str) -> dict:
    """The default config with config/<addon>.yaml merged over it and validated, as `--configfile
    config/config.yaml config/<addon>.yaml` merges them."""
    from snakemake.utils import update_config

    config = read_yaml(REPO / "config" / "config.yaml")
    update_config(config, read_yaml(REPO / "config" / f"{addon}.yaml"))
    return validate_config(config)


@pytest.mark.parametrize("addon", ["all_scenes", "study", "compression", "pruning", "sweep", "stack"])
def test_every_add_on_config_validates_over_the_default(addon):
    default_with(addon)


def test_sweep_config_adds_variants_to_the_default():
    assert read_yaml(REPO / "config" / "config.yaml")["speed"]["variants"] == []  # the default run leaves the sweep out
    merged = default_with("sweep")
    assert len(merged["speed"]["variants"]) == 3 and merged["training"] == load_config(REPO / "config" / "config.yaml")["training"]


def test_all_scenes_config_adds_scenes_and_changes_nothing_else():
    """config/all_scenes.yaml runs the paper's five scenes and courtyard; every other setting is the default's,
    so a scene the default runs gets the same tables in both runs."""
    default, merged = load_config(REPO / "config" / "config.yaml"), default_with("all_scenes")
    assert set(default["scenes"]) < set(merged["scenes"])
    assert set(merged["scenes"]) == {"building", "room", "forest", "corridor", "city", "courtyard"}
    assert {k: v for k, v in merged.items() if k != "scenes"} == {k: v for k, v in default.items() if k != "scenes"}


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
    with pytest.raises(ConfigError, match=r"training.cnn1: Unevaluated properties .*'widht'"):
        validate_config(config, "mini.yaml")


def test_wrong_type_is_named():
    config = read_yaml(REPO / "config" / "mini.yaml")
    config["render"]["spp"] = "lots"
    with pytest.raises(ConfigError, match=r"(?s)mini.yaml: .*render.spp: 'lots' is not of type 'integer'"):
        validate_config(config, "mini.yaml")


def test_an_empty_heldout_set_is_refused_by_name():
    config = read_yaml(REPO / "config" / "mini.yaml")
    config["heldout"]["count"] = 0
    with pytest.raises(ConfigError, match=r"(?s)mini.yaml: .*heldout.count: 0 is less than the minimum of 1"):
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


def _broken(spec: dict | None = None, **changes):
    """A scene spec (default: base_scene_spec()) with `parent__key=value` changes."""
    spec = copy.deepcopy(spec or base_scene_spec())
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


def test_a_scene_of_its_own_grid_subsample_thins_that_scene_alone(make_scene, mini_config, tmp_path):
    spec = base_scene_spec()
    spec["points"]["B"] = [4.5, 6.5]
    config = dict(mini_config, grid_subsample=1, grid_subsample_by_scene={"coarse": 2})
    coarse, full = make_scene(spec, "coarse", config), make_scene(spec, "full", config)
    assert len(coarse.grid) == 25 and len(full.grid) == 100
    config["scenes_dir"] = str(tmp_path / "scenes")
    # a job of one scene holds that scene's subsampling; a job of several scenes, every one's
    assert scene_config(config, ["grid"], "coarse") == {"scenes_dir": config["scenes_dir"], "grid_subsample": 2}
    assert scene_config(config, ["grid"], "full") == {"scenes_dir": config["scenes_dir"], "grid_subsample": 1}
    assert scene_config(config, ["grid"])["grid_subsample_by_scene"] == {"coarse": 2}
    config |= {"speed": dict(config["speed"], variants=[]), "study": dict(config["study"], scenes=[], settings={}),
               "stack_of_planes": {"scenes": []}, "probe_study": {"scenes": []}}
    validate_config(dict(config, scenes=["coarse", "full"]))
    with pytest.raises(ConfigError, match=r"grid_subsample_by_scene: 'cooarse' names no scene file in .*scenes/"):
        validate_config(dict(config, scenes=["coarse"], grid_subsample_by_scene={"cooarse": 2}))


def test_geometry_does_not_depend_on_the_config(make_scene, mini_config):
    spec = base_scene_spec()
    spec["points"]["B"] = [4.5, 6.5]
    spec["geometry"]["objects"] = [{"shape": "cube", "placement": "scatter", "count": 20,
                                    "region": [[0, 0], [10, 10]], "size": {"x": [0.2, 0.4], "y": [2, 3], "z": [0.2, 0.4]},
                                    "clearance": 0.05}]
    one = make_scene(spec).objects
    two = make_scene(spec, config=dict(mini_config, grid_subsample=2)).objects
    assert len(one) > 0 and [o.center.tolist() for o in one] == [o.center.tolist() for o in two]


def test_scene_config_holds_what_the_positions_are_drawn_from(mini_config):
    """A job's `scene` param: probes and points A-D need only the scenes' folder, the grid its subsampling,
    the held-out set (kept off the grid) that and heldout.*."""
    assert scene_config(mini_config, ["probes", "points"]) == {"scenes_dir": "scenes"}
    assert scene_config(mini_config, ["grid"]) == {"scenes_dir": "scenes", "grid_subsample": 4}
    assert scene_config(mini_config, ["heldout"]) == {"scenes_dir": "scenes", "grid_subsample": 4,
                                                      "heldout": {"count": 4, "seed": 7}}
    with pytest.raises(ValueError, match=r"unknown capture sets \['grid-00'\]"):
        scene_config(mini_config, ["grid-00"])


def test_a_scene_loaded_under_part_of_the_config_has_only_those_positions(mini_config):
    config = dict(mini_config, scenes_dir=str(REPO / "scenes"))
    full = load_scene("building", config)
    points = load_scene("building", scene_config(config, ["points"]))
    grid = load_scene("building", scene_config(config, ["grid"]))
    heldout = load_scene("building", scene_config(config, ["heldout"]))
    for scene in (points, grid, heldout):
        for capture_set in ("probes", "points"):
            assert scene.positions(capture_set).keys() == full.positions(capture_set).keys()
            assert np.array_equal(np.array(list(scene.positions(capture_set).values())),
                                  np.array(list(full.positions(capture_set).values())))
    assert [o.center.tolist() for o in points.objects] == [o.center.tolist() for o in full.objects]
    assert np.array_equal(np.array(list(grid.grid.values())), np.array(list(full.grid.values())))
    assert np.array_equal(np.array(list(heldout.heldout.values())), np.array(list(full.heldout.values())))
    with pytest.raises(ConfigError, match=r"building.yaml: no training grid: the scene was loaded without "
                                          r"grid_subsample \(scene_config\)"):
        points.positions("grid")
    with pytest.raises(ConfigError, match=r"no held-out set: the scene was loaded without heldout"):
        grid.positions("heldout")


def test_speed_variants_are_checked():
    config = read_yaml(REPO / "config" / "mini.yaml")
    config["speed"]["variants"] = [{"scene": "nowhere", "model": "cnn1", "width": 8, "height": 32}]
    with pytest.raises(ConfigError, match=r"speed.variants.0.scene: 'nowhere'"):
        validate_config(config)
    config["speed"]["variants"] = [{"scene": "building", "model": "cnn1", "width": 8, "height": 64}]
    with pytest.raises(ConfigError, match=r"speed.variants.0.height: 64 does not divide"):
        validate_config(config)


@pytest.mark.parametrize("subsample", [1, 2])
def test_heldout_points_keep_their_distance_from_probes_and_training_grid(make_scene, mini_config, subsample):
    from probeinterp.scene.config import HELDOUT_MIN_SPACINGS
    spec = base_scene_spec()
    spec["points"]["B"] = [4.5, 6.5]  # on the grid at both subsamples
    config = dict(mini_config, grid_subsample=subsample, heldout={"count": 200, "seed": 3})
    scene = make_scene(spec, config=config)
    held = np.array(list(scene.heldout.values()))
    assert len(held) == 200 and scene.in_roi(held).all()
    keep_away = np.array([*scene.probes.values(), *scene.grid.values()])
    nearest = np.linalg.norm(held[:, None] - keep_away[None], axis=-1).min(axis=1)
    assert scene.heldout_min_distance == pytest.approx(HELDOUT_MIN_SPACINGS * subsample * 1.0)
    assert nearest.min() >= scene.heldout_min_distance
    # the same sampling without the distance would have taken points nearer (200 uniform points in 1 m cells)
    assert (nearest < 2 * scene.heldout_min_distance).any()


def test_heldout_that_cannot_keep_its_distance_is_an_error(make_scene):
    """Probes every 1/3 m: every ROI point is within 0.24 m of one, so none is 0.25 grid spacings away."""
    spec = base_scene_spec()
    spec["probes"] = {"grids": [{"min": [0, 0], "max": [10, 10], "counts": [31, 31]}]}
    with pytest.raises(ConfigError, match=r"testscene.yaml: heldout: found only 0 of heldout.count = 4 random ROI "
                                          r"points .* at least 0.25 \(0.25 x training-grid spacing 1 .*961 probes "
                                          r"and 100 training-grid points, in 100 rounds of 16 candidates"):
        make_scene(spec)


def test_config_does_not_import_scenegen():
    """No import cycle: config (and held-out sampling) needs only the placement module, not scenegen."""
    import subprocess
    import sys

    code = ("import sys; from probeinterp.scene.config import load_config, load_scene; "
            f"cfg = dict(load_config({str(REPO / 'config' / 'mini.yaml')!r}), scenes_dir={str(REPO / 'scenes')!r}); "
            "s = load_scene('building', cfg); s.heldout; s.objects; "
            "assert 'probeinterp.scene.scenegen' not in sys.modules, 'config imported scenegen'")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    import probeinterp.scene.config as config_module

    assert "scenegen" not in open(config_module.__file__).read()


def test_heldout_points_lie_in_free_space_and_object_centres_do_not(make_scene):
    from probeinterp.scene.placement import free_space
    spec = base_scene_spec()
    spec["geometry"]["objects"] = [{"shape": "cube", "placement": "scatter", "count": 30, "region": [[0, 0], [10, 10]],
                                    "size": {"x": [0.2, 0.4], "y": [2, 3], "z": [0.2, 0.4]}, "clearance": 0.05}]
    scene = make_scene(spec)
    assert len(scene.objects) > 10
    held = np.array(list(scene.positions("heldout").values()))
    assert free_space(scene.objects, held).all()
    inside = scene.to_world(np.array([o.center for o in scene.objects]))
    assert not free_space(scene.objects, inside).any()


def test_a_volume_scene_varies_in_height(make_scene):
    scene = make_scene(volume_scene_spec())
    assert scene.dimension == 3 and scene.height_range == (0.5, 4.5)
    probes = np.array(list(scene.probes.values()))
    assert probes.shape == (18, 3) and sorted(set(probes[:, 1])) == [0.5, 4.5]
    grid = np.array(list(scene.positions("grid").values()))  # x, z: 0.5 .. 8.5 step 2; y: 0.5 .. 4.5 step 1
    assert grid.shape == (125, 3) and sorted(set(grid[:, 1])) == [0.5, 1.5, 2.5, 3.5, 4.5]
    np.testing.assert_array_equal(grid, np.array(list(scene.grid.values())))  # world = coordinates
    held = np.array(list(scene.positions("heldout").values()))
    assert scene.in_roi(held).all() and np.ptp(held[:, 1]) > 1  # spread over the heights, not on one plane
    lo, hi = scene.roi_bounds
    assert lo.tolist() == [0, 0.5, 0] and hi.tolist() == [10, 4.5, 10]
    assert not scene.in_roi(np.array([[5.0, 4.6, 5.0], [5.0, 0.4, 5.0]])).any()


@pytest.mark.parametrize("changes, message", [
    ({"points__C": [3.1, 7.7]}, r"points.C: \[3.1, 7.7\] has 2 values; the scene is a volume \(roi.height_range\), "
                                r"so it needs 3 \(x, y, z\)"),
    ({"grid__spacing": [2, 2]}, r"grid.spacing: .* needs 3"),
    ({"probes__grids": [{"min": [0, 0], "max": [10, 10], "counts": [3, 3]}]}, r"probes.grids.0.min: .* needs 3"),
    ({"probes__grids": [{"min": [0, 2, 0], "max": [10, 2, 10], "counts": [3, 1, 3]}]},
     r"probes: all probes are coplanar; tetrahedra need a volume: put probes at more than one height"),
    ({"probes__grids": [], "probes__positions": [[0, 1, 0], [10, 1, 0], [0, 3, 10]]}, r"at least 4 probes for tetrahedra"),
    ({"roi__height_range": [2, 2]}, r"roi.height_range: \[2.0, 2.0\] must rise"),
    ({"roi__height": 1.0}, r"roi: .* is valid under each of"),
    ({"points__D": [8.2, 5.0, 1.9]}, r"points.D: .* outside the ROI polygons and height range"),
])
def test_bad_volume_scene_is_named(make_scene, changes, message):
    with pytest.raises(ConfigError, match=message) as err:
        make_scene(_broken(volume_scene_spec(), **changes))
    assert "testscene.yaml" in str(err.value)


def test_a_planar_scene_refuses_heights(make_scene):
    spec = base_scene_spec()
    spec["points"]["A"] = [2.5, 1.0, 2.5]
    with pytest.raises(ConfigError, match=r"points.A: .* has 3 values; the scene is planar \(roi.height\), so it needs "
                                          r"2 \(x, z\)"):
        make_scene(spec)


def test_objects_block_a_volume_only_within_their_height_span(make_scene):
    from probeinterp.scene.placement import free_space
    spec = volume_scene_spec()  # a 1 m box between the grid points; the probes start above it
    spec["probes"]["grids"][0]["min"] = [0, 1.5, 0]
    spec["geometry"]["objects"] = [{"shape": "cube", "placement": "array", "count": 1, "start": [3.5, 3.5], "step": [0, 0],
                                    "size": {"x": [1, 1], "y": [1, 1], "z": [1, 1]}, "clearance": 0}]
    scene = make_scene(spec)
    assert len(scene.objects) == 1
    assert free_space(scene.objects, np.array([[3.5, 1.2, 3.5], [3.5, 0.5, 6.0]])).tolist() == [True, True]
    assert free_space(scene.objects, np.array([[3.5, 0.7, 3.5]])).tolist() == [False]
    held = np.array(list(scene.positions("heldout").values()))
    assert free_space(scene.objects, held).all()
