import numpy as np
import pytest
from conftest import REPO, base_scene_spec

from probeinterp.capture.render import PanoramaRenderer, capture, shard
from probeinterp.core.panorama import direction_to_pixel, read_exr
from probeinterp.scene.config import ConfigError


def _marker(position, colour):
    position = [float(v) for v in position]
    return {"shape": "cube", "placement": "array", "count": 1, "start": [position[0], position[2]], "step": [0, 0],
            "elevation": [position[1] - 0.2, position[1] - 0.2], "size": {"x": [0.4, 0.4], "y": [0.4, 0.4], "z": [0.4, 0.4]},
            "emission": colour, "clearance": 0}


def test_markers_land_on_their_pixels(make_scene, tmp_path):
    """Emitters placed along +x (red), +z (green) and +y (blue) of point C show up where the convention says."""
    spec = base_scene_spec()
    spec["lighting"] = {}
    spec["geometry"] = {"objects": []}
    c = np.array([3.1, 1.0, 7.7])
    targets = {0: (1, 0, 0), 1: (0, 0, 1), 2: (0, 1, 0)}
    for channel, direction in targets.items():
        colour = [0, 0, 0]
        colour[channel] = 50
        spec["geometry"]["objects"].append(_marker(c + 5 * np.array(direction), colour))
    scene = make_scene(spec)
    capture(scene, "points", tmp_path / "points", height=32, spp=4, max_depth=2)
    rgb, position = read_exr(tmp_path / "points" / "C.exr")
    np.testing.assert_allclose(position, c)
    for channel, direction in targets.items():
        row, col = np.unravel_index(np.argmax(rgb[..., channel]), rgb.shape[:2])
        want_row, want_col = direction_to_pixel(direction, 32, 64)
        assert abs(row - want_row) <= 1, (direction, row, want_row)
        if channel != 2:  # +y is the whole top row
            assert min(abs(col - want_col), 64 - abs(col - want_col)) <= 1, (direction, col, want_col)


def test_capture_resumes_and_shards_partition(make_scene, tmp_path):
    scene = make_scene(base_scene_spec())
    names = sorted(scene.positions("grid"))
    shards = [shard(names, i, 3) for i in range(3)]
    assert sorted(sum(shards, [])) == names
    first = capture(scene, "probes", tmp_path / "probes", height=32, spp=2, max_depth=2)
    assert first["rendered"] == len(scene.probes)
    (tmp_path / "probes" / "P01.exr").write_bytes(b"truncated")
    again = capture(scene, "probes", tmp_path / "probes", height=32, spp=2, max_depth=2)
    assert again["rendered"] == 1 and again["kept"] == len(scene.probes) - 1


def test_same_seed_gives_the_same_panorama(make_scene):
    renderer = PanoramaRenderer(make_scene(base_scene_spec()), 32, 4, 3)
    a, b = renderer.render([2, 1, 2], seed=3), renderer.render([2, 1, 2], seed=3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, renderer.render([2, 1, 2], seed=4))


def test_xml_scene_renders(make_scene, tmp_path):
    spec = base_scene_spec()
    spec["geometry"] = {"mitsuba_xml": str(REPO / "tests" / "data" / "xml_scene.xml")}
    scene = make_scene(spec)
    rgb = PanoramaRenderer(scene, 32, 8, 3).render([5, 1, 1.5])
    row, col = direction_to_pixel((0, 0, 1), 32, 64)  # the sphere is straight ahead along +z
    red = rgb[row - 1: row + 2, col - 1: col + 2].mean(axis=(0, 1))
    assert red[0] > 2 * red[2]
    sky = rgb[0].mean(axis=0)
    np.testing.assert_allclose(sky, [0.4, 0.5, 0.7], rtol=0.05)


def test_malformed_xml_is_named(make_scene, tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<scene version='3.0.0'><shape type='nonsense'/>")
    spec = base_scene_spec()
    spec["geometry"] = {"mitsuba_xml": str(bad)}
    with pytest.raises(ConfigError, match="bad.xml"):
        PanoramaRenderer(make_scene(spec), 32, 1, 1)


def test_capture_settings_of_every_set():
    from probeinterp.capture.settings import capture_settings
    render = {"spp": 16, "evaluation_spp": 64, "seed": 3}
    assert capture_settings("grid-01", render, 2) == {"capture_set": "grid", "shard_index": 1, "shard_count": 2,
                                                      "spp": 16, "evaluation": False, "seed": 3}
    assert capture_settings("probes", render, 2)["spp"] == 16
    truth, repeat = capture_settings("heldout", render, 2), capture_settings("heldout-repeat", render, 2)
    assert truth["capture_set"] == repeat["capture_set"] == "heldout" and truth["spp"] == repeat["spp"] == 64
    assert truth["evaluation"] and truth["seed"] != repeat["seed"]  # an independent second render
    assert capture_settings("points", {"spp": 16, "seed": 0}, 2)["spp"] == 16  # evaluation_spp defaults to spp
    with pytest.raises(ValueError, match="grid-00-repeat"):
        capture_settings("grid-00-repeat", render, 2)


def test_capture_params_hold_only_what_each_set_depends_on(mini_config):
    """A capture job's params: what its panoramas depend on, so that a config edit re-renders only the sets
    it affects (the smoke DAG pins the same with dry runs)."""
    from probeinterp.capture.settings import capture_params
    def params(capture_set, **changes):
        config = {**mini_config, **{key: dict(mini_config[key], **value) for key, value in changes.items()}}
        return capture_params(capture_set, config)

    sets = ["probes", "points", "points-repeat", "heldout", "heldout-repeat", "grid-00", "grid-01"]
    edits = {"heldout": {"seed": 8}, "capture": {"grid_shards": 3}, "render": {"evaluation_spp": 99}}
    affected = {"heldout": {"heldout", "heldout-repeat"}, "capture": {"grid-00", "grid-01"},
                "render": {"points", "points-repeat", "heldout", "heldout-repeat"}}
    for key, edit in edits.items():
        changed = {s for s in sets if params(s, **{key: edit}) != params(s)}
        assert changed == affected[key], key
    grid_subsample = {s for s in sets if capture_params(s, dict(mini_config, grid_subsample=2)) != params(s)}
    assert grid_subsample == {"heldout", "heldout-repeat", "grid-00", "grid-01"}  # held-out points keep off the grid
    assert params("grid-01")["render"] == {"height": 32, "max_depth": 3, "capture_set": "grid", "shard_index": 1,
                                           "shard_count": 2, "spp": 4, "evaluation": False, "seed": 0}
    # the config the capture loads its scene under: scene_config of the set's kind, no more
    assert params("points-repeat")["scene"] == {"scenes_dir": "scenes"}
    assert params("grid-01")["scene"] == {"scenes_dir": "scenes", "grid_subsample": 4}
    assert params("heldout")["scene"] == {"scenes_dir": "scenes", "grid_subsample": 4, "heldout": {"count": 4, "seed": 7}}


def test_evaluation_points_use_the_scenes_evaluation_spp_scale(make_scene):
    spec = base_scene_spec()
    spec["render"] = {"spp_scale": 2, "evaluation_spp_scale": 8}
    scene = make_scene(spec)
    assert PanoramaRenderer(scene, 32, 4, 1).spp == 8
    assert PanoramaRenderer(scene, 32, 4, 1, evaluation=True).spp == 32
    del spec["render"]["evaluation_spp_scale"]
    assert PanoramaRenderer(make_scene(spec, name="other"), 32, 4, 1, evaluation=True).spp == 8
