"""Capture positions inside or touching geometry: found on the loaded Mitsuba scene before rendering; an
error for probes and points A-D, dropped and recorded for the training grid and held-out points, and
packing accepts (and counts) the drop."""
import json

import numpy as np
import pytest
from conftest import REPO, base_scene_spec

from probeinterp.capture.render import (
    DROPPED_FILE,
    INSIDE_BACKFACE_SHARE,
    INSIDE_CLEARANCE,
    INSIDE_RAYS,
    PanoramaRenderer,
    capture,
    captured_positions,
    contact_measures,
    fibonacci_directions,
    find_contacts,
    read_dropped,
    scene_contacts,
)
from probeinterp.learning.dataset import pack
from probeinterp.scene.backend import mitsuba
from probeinterp.scene.config import ConfigError, load_config, load_scene

# tests/data/xml_scene.xml with the ball moved and grown to the user's 1.2 m
BALL_XML = """<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <emitter type="constant"><rgb name="radiance" value="0.4, 0.5, 0.7"/></emitter>
    <shape type="sphere">
        <point name="center" x="{x}" y="1" z="{z}"/>
        <float name="radius" value="1.2"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.9, 0.1, 0.1"/></bsdf>
    </shape>
</scene>
"""
RADIUS = 1.2


def ball_scene(make_scene, tmp_path, centre_xz):
    """The conftest scene (2 m grid: 25 points, 5 probes) around a 1.2 m ball at height 1 (the ROI's)."""
    xml = tmp_path / "ball.xml"
    xml.write_text(BALL_XML.format(x=centre_xz[0], z=centre_xz[1]))
    spec = base_scene_spec()
    spec["grid"]["spacing"] = [2, 2]
    spec["points"].update(A=[2.5, 2.5], B=[6.5, 8.5])
    spec["geometry"] = {"mitsuba_xml": str(xml)}
    return make_scene(spec)


def in_ball(positions: dict, centre_xz) -> list[str]:
    centre = np.array([centre_xz[0], 1.0, centre_xz[1]])
    return sorted(n for n, p in positions.items() if np.linalg.norm(np.asarray(p) - centre) < RADIUS)


def test_directions_are_well_spread():
    d = fibonacci_directions(INSIDE_RAYS)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1, atol=1e-12)
    assert abs(d.mean(axis=0)).max() < 0.02  # no hemisphere favoured
    cosines = d @ d.T - 2 * np.eye(len(d))
    assert np.degrees(np.arccos(cosines.max(axis=1))).max() < 20  # every ray has a neighbour within 20 deg


def test_criterion_on_closed_open_and_one_sided_shapes():
    """Inside a closed sphere or cube and inside Mitsuba's cap-less cylinder: inside. Above a one-sided
    floor, below a one-sided roof facing up (its back seen from below), beside an open tube: outside.
    A surface within the clearance: touching."""
    mi, _ = mitsuba(1)
    T = mi.ScalarTransform4f
    scene = mi.load_dict({
        "type": "scene",
        "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale([50, 50, 1])},
        "ball": {"type": "sphere", "center": [0, 1, 0], "radius": 1.2},
        "box": {"type": "cube", "to_world": T().translate([10, 1, 0]).scale([1, 1, 1])},
        "tube": {"type": "cylinder", "to_world": T().translate([20, 0, 0]).rotate([1, 0, 0], -90).scale([0.3, 0.3, 5])},
        "roof": {"type": "rectangle", "to_world": T().translate([-20, 3, 0]).rotate([1, 0, 0], -90).scale([6, 6, 1])},
    }, optimize=False)
    cases = {
        "in ball": ([0, 1, 0], True), "in box": ([10.2, 1.3, 0.1], True), "in tube": ([20, 1.5, 0], True),
        "above floor": ([5, 1, 5], False), "under one-sided roof": ([-20, 1, 0], False),
        "beside tube": ([21, 1.5, 0], False), "near top of tube": ([20, 5.5, 0], False),
        "on box face": ([10, 2, 0], True), "5 mm above box": ([10, 2.005, 0], True),
        "3 cm above box": ([10, 2.03, 0], False), "5 mm above floor": ([5, 0.005, 5], True),
    }
    share, touching, _ = contact_measures(mi, scene, np.array([c[0] for c in cases.values()], float))
    got = dict(zip(cases, (share > INSIDE_BACKFACE_SHARE) | touching))
    assert got == {name: expected for name, (_, expected) in cases.items()}
    assert share[list(cases).index("under one-sided roof")] > 0.1  # its back is seen, yet that is not inside
    assert not touching[list(cases).index("in ball")] and share[list(cases).index("in ball")] > 0.8
    named = find_contacts(mi, scene, {n: c[0] for n, c in cases.items()})
    assert sorted(named) == sorted(n for n, (_, inside) in cases.items() if inside)


def test_grid_point_inside_a_ball_is_dropped_recorded_and_packed_without(make_scene, tmp_path, caplog):
    centre = (6.5, 2.5)
    scene = ball_scene(make_scene, tmp_path, centre)
    inside = in_ball(scene.positions("grid"), centre)
    assert len(inside) == 1 and not in_ball(scene.positions("probes"), centre)
    assert PanoramaRenderer(scene, 8, 4, 2).render(scene.positions("grid")[inside[0]]).max() == 0  # black inside
    shards = [tmp_path / "results" / f"grid-{k:02d}" for k in range(2)]
    with caplog.at_level("WARNING", logger="probeinterp.capture.render"):
        stats = [capture(scene, "grid", shards[k], height=8, spp=1, max_depth=2, shard_index=k, shard_count=2)
                 for k in range(2)]
    assert sorted(sum((s["dropped"] for s in stats), [])) == inside
    assert sum(s["rendered"] for s in stats) == len(scene.grid) - 1
    assert not any((d / f"{inside[0]}.exr").exists() for d in shards)
    assert "testscene.yaml" in caplog.text and inside[0] in caplog.text and "inside or touching geometry" in caplog.text
    records = [json.loads((d / DROPPED_FILE).read_text()) for d in shards]  # one per shard, even when empty
    entries = [e for r in records for e in r["dropped"]]
    assert [e["name"] for e in entries] == inside and entries[0]["backface_share"] > 0.9
    assert records[0]["test"] == {"rays": INSIDE_RAYS, "backface_share_above": INSIDE_BACKFACE_SHARE,
                                  "clearance_m": INSIDE_CLEARANCE}
    assert sorted(read_dropped(scene, "grid", shards)) == inside
    assert inside[0] not in captured_positions(scene, "grid", shards)
    # a rerun keeps everything and renders nothing, the dropped point included
    again = capture(scene, "grid", shards[0], height=8, spp=1, max_depth=2, shard_index=0, shard_count=2)
    assert again["rendered"] == 0
    capture(scene, "probes", tmp_path / "results" / "probes", height=8, spp=1, max_depth=2)
    from probeinterp.scene.triangulation import Triangulation
    summary = pack(scene, Triangulation.build(scene.probes), shards, tmp_path / "results" / "probes",
                   tmp_path / "ds.npz", "ldr")
    assert summary["samples"] == len(scene.grid) - 1 and summary["dropped_inside_geometry"] == 1
    assert summary["grid_points"] == len(scene.grid)
    with np.load(tmp_path / "ds.npz") as data:
        assert inside[0] not in data["names"].tolist() and data["dropped"].tolist() == inside
    # and a dropped point's panorama showing up after all is refused, by name
    (shards[1] / "G0000.exr").rename(shards[1] / f"{inside[0]}.exr") if (shards[1] / "G0000.exr").exists() else \
        (shards[0] / "G0000.exr").rename(shards[0] / f"{inside[0]}.exr")
    with pytest.raises(ValueError, match=rf"testscene.yaml: expected 24 grid panoramas .*1 dropped.*missing G0000.*"
                                         rf"not expected {inside[0]}"):
        pack(scene, Triangulation.build(scene.probes), shards, tmp_path / "results" / "probes", tmp_path / "x.npz", "ldr")


def test_heldout_points_inside_geometry_are_dropped(make_scene, tmp_path):
    scene = ball_scene(make_scene, tmp_path, (6.5, 2.5))
    heldout = scene.positions("heldout")
    centre = min(heldout.values(), key=lambda p: p[0])  # put the ball on the westmost held-out point
    scene = ball_scene(make_scene, tmp_path, (centre[0], centre[2]))
    inside = in_ball(scene.positions("heldout"), (centre[0], centre[2]))
    assert inside and not in_ball({**scene.positions("probes"), **scene.positions("points")}, (centre[0], centre[2]))
    stats = capture(scene, "heldout", tmp_path / "heldout", height=8, spp=1, max_depth=2)
    assert stats["dropped"] == inside
    assert sorted(p.stem for p in (tmp_path / "heldout").glob("*.exr")) == sorted(set(heldout) - set(inside))
    assert sorted(captured_positions(scene, "heldout", [tmp_path / "heldout"])) == sorted(set(heldout) - set(inside))


def test_probe_inside_a_ball_is_an_error_naming_file_set_and_position(make_scene, tmp_path):
    scene = ball_scene(make_scene, tmp_path, (5.2, 5.3))  # the centre probe P04
    with pytest.raises(ConfigError, match=r"testscene.yaml: probes: 1 position\(s\) inside or touching geometry: "
                                          r"P04 at \(5.2, 1, 5.3\)"):
        capture(scene, "probes", tmp_path / "probes", height=8, spp=1, max_depth=2)
    assert not list((tmp_path).glob("probes/*.exr"))
    with pytest.raises(ConfigError, match="probes: .*P04"):  # the triangulate rule's test, without rendering
        scene_contacts(scene)


def test_point_inside_a_ball_is_an_error(make_scene, tmp_path):
    scene = ball_scene(make_scene, tmp_path, (3.1, 7.7))  # point C
    with pytest.raises(ConfigError, match=r"testscene.yaml: points: .*C at \(3.1, 1, 7.7\)"):
        capture(scene, "points", tmp_path / "points", height=8, spp=1, max_depth=2)


@pytest.mark.parametrize("height, touching", [(0.005, True), (0.03, False)])
def test_probes_touching_a_procedural_ground_are_an_error(make_scene, tmp_path, height, touching):
    spec = base_scene_spec()
    spec["roi"]["height"] = height
    scene = make_scene(spec)
    if touching:
        with pytest.raises(ConfigError, match=rf"testscene.yaml: probes: 5 position\(s\) .*a surface within "
                                              rf"{INSIDE_CLEARANCE} m"):
            capture(scene, "probes", tmp_path / "probes", height=8, spp=1, max_depth=2)
    else:
        assert capture(scene, "probes", tmp_path / "probes", height=8, spp=1, max_depth=2)["rendered"] == 5


def test_stale_dropped_record_is_refused(make_scene, tmp_path):
    scene = ball_scene(make_scene, tmp_path, (6.5, 2.5))
    folder = tmp_path / "grid-00"
    folder.mkdir()
    (folder / DROPPED_FILE).write_text(json.dumps({"set": "grid", "dropped": [{"name": "G0016", "position": [6.5, 1.0, 3.5]}]}))
    with pytest.raises(ValueError, match=r"grid-00/dropped.json: dropped G0016 .* is not a grid position of .*testscene.yaml"):
        read_dropped(scene, "grid", [folder])
    (folder / DROPPED_FILE).write_text("{not json")
    with pytest.raises(ValueError, match=r"grid-00/dropped.json: not a readable record"):
        read_dropped(scene, "grid", [folder])


@pytest.mark.parametrize("config_name", ["config", "mini"])
def test_no_shipped_capture_position_is_inside_geometry(config_name):
    config = dict(load_config(REPO / "config" / f"{config_name}.yaml"), scenes_dir=str(REPO / "scenes"))
    for name in ("building", "room", "forest", "corridor", "city"):
        scene = load_scene(name, config)
        found = scene_contacts(scene)
        assert not any(found.values()), (name, {k: sorted(v) for k, v in found.items() if v})
