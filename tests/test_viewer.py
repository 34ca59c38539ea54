"""The comparison viewer's asset builder (RGBE, the manifest, clear errors) on a small fake results folder; the
mini run's viewer in headless Chromium is tested with the smoke DAG (tests/test_workflow.py)."""
import io
import json

import numpy as np
import pandas as pd
import pytest
from conftest import base_scene_spec, fake_panorama
from PIL import Image

from probeinterp.core.names import REALTIME_PROBE
from probeinterp.core.panorama import write_exr
from probeinterp.evaluation.metrics import TABLE_METRICS
from probeinterp.scene.config import POINT_NAMES
from probeinterp.scene.triangulation import Triangulation
from probeinterp.viewer.assets import (
    HDR_SCRIPT,
    MANIFEST,
    TRUTH,
    SceneSources,
    ViewerError,
    build_scene_assets,
    triangulation_edges,
)
from probeinterp.viewer.page import build_page
from probeinterp.viewer.rgbe import decode_rgbe, encode_rgbe, rgbe_png

STEP = 1 / 256  # RGBE keeps 8 bits of each channel relative to the pixel's brightest


def relative_error(hdr: np.ndarray) -> np.ndarray:
    return np.abs(decode_rgbe(encode_rgbe(hdr)) - hdr).max(axis=-1) / hdr.max(axis=-1)


def test_rgbe_round_trip_at_the_extremes():
    assert not decode_rgbe(encode_rgbe(np.zeros((2, 4, 3)))).any()  # black stays exactly black
    in_range = np.array([[[1e-30, 2e-30, 0.0], [1.0, 0.5, 0.25], [65504.0, 1.0, 0.0], [1e30, 1e30, 1e30]]])
    assert (relative_error(in_range) <= STEP).all()
    below = encode_rgbe(np.array([[[1e-40, 0.0, 0.0]]]))  # under 2^-127: no exponent byte can hold it
    assert not below.any()
    clamped = decode_rgbe(encode_rgbe(np.array([[[1e39, 0.0, 0.0]]])))
    assert np.isfinite(clamped).all() and 1e38 < float(clamped[0, 0, 0]) < 2.0**128


def test_rgbe_keeps_every_decade_to_a_step_of_the_brightest_channel():
    rng = np.random.default_rng(0)
    hdr = 10.0 ** rng.uniform(-20, 20, size=(32, 64, 3))
    assert (relative_error(hdr) <= STEP).all()


def test_rgbe_refuses_what_is_not_radiance():
    for bad in (np.full((1, 1, 3), -1.0), np.full((1, 1, 3), np.nan), np.zeros((4, 4))):
        with pytest.raises(ValueError, match="RGBE"):
            encode_rgbe(bad)


def test_rgbe_png_is_the_four_planes_stacked():
    hdr = fake_panorama([1.0, 0.0, 2.0]) * 100
    planes = np.asarray(Image.open(io.BytesIO(rgbe_png(hdr))))
    h = hdr.shape[0]
    assert planes.shape == (4 * h, hdr.shape[1])
    assert (np.stack([planes[k * h:(k + 1) * h] for k in range(4)], axis=-1) == encode_rgbe(hdr)).all()


def test_triangulation_edges_are_each_listed_once():
    square = Triangulation.build({"P0": np.array([0.0, 0.0]), "P1": np.array([1.0, 0.0]),
                                  "P2": np.array([0.0, 1.0]), "P3": np.array([1.0, 1.1])})
    edges = triangulation_edges(square)
    assert len(edges) == 5 and len({tuple(e) for e in edges}) == 5


METHODS = ["idw", "nearest"]


@pytest.fixture
def fake_results(make_scene, tmp_path):
    """A scene's results as the pipeline lays them out, with two methods: maps, tables and loop frames."""
    scene = make_scene(base_scene_spec())
    results = tmp_path / "results"
    sources = SceneSources(points_truth=results / "points", predictions=results / "predictions",
                           heldout_truth=results / "heldout", heldout_predictions=results / "heldout_predictions",
                           metric_tables={m: results / "tables" / f"{m}.csv" for m in TABLE_METRICS},
                           heldout_points=results / "tables" / "heldout_points.csv",
                           loop_frames=results / "speed" / "loop_frames.npz")
    rows, heldout_rows = [], []
    for capture_set, truth_dir, predictions_dir in (("points", sources.points_truth, sources.predictions),
                                                    ("heldout", sources.heldout_truth, sources.heldout_predictions)):
        for point, position in scene.positions(capture_set).items():
            write_exr(truth_dir / f"{point}.exr", fake_panorama(position), position)
            for k, method in enumerate(METHODS):
                write_exr(predictions_dir / method / f"{point}.exr", fake_panorama(position) * (1.1 + k), position)
                scores = {"mse": 10.0 + k, "flip": 0.1 * (k + 1), "lpips": 0.2 * (k + 1), "sharpness": 0.5 + k}
                (rows if capture_set == "points" else heldout_rows).append({"point": point, "method": method, **scores})
    sources.metric_tables["mse"].parent.mkdir(parents=True)
    for metric, table in sources.metric_tables.items():
        pd.DataFrame(rows)[["point", "method", metric]].assign(scene=scene.name).to_csv(table, index=False)
    pd.DataFrame(heldout_rows).to_csv(sources.heldout_points, index=False)
    sources.loop_frames.parent.mkdir()
    frames = np.random.default_rng(0).integers(0, 255, size=(5, 16, 16, 3), dtype=np.uint8)
    np.savez_compressed(sources.loop_frames, **{name: frames for name in [REALTIME_PROBE, *METHODS]})
    return scene, Triangulation.build(scene.probes), sources, tmp_path / "viewer"


def test_scene_assets_and_page(fake_results):
    scene, triangulation, sources, viewer = fake_results
    summary = build_scene_assets(scene, triangulation, METHODS, sources, viewer / "assets" / scene.name)
    folder = viewer / "assets" / scene.name
    manifest = json.loads((folder / MANIFEST).read_text())
    heldout = sorted(scene.positions("heldout"))
    assert summary["points"] == len(manifest["points"]) == 4 + len(heldout)
    assert [p["name"] for p in manifest["points"]] == [*POINT_NAMES, *heldout]
    assert {p["kind"] for p in manifest["points"][:4]} == {"evaluation"}
    assert {p["kind"] for p in manifest["points"][4:]} == {"heldout"}
    assert manifest["sources"] == [TRUTH, *METHODS] and manifest["exposure"] == scene.exposure
    assert manifest["points"][4]["metrics"]["nearest"] == {"mse": 11.0, "flip": 0.2, "lpips": 0.4, "sharpness": 1.5}
    assert manifest["edges"] == triangulation_edges(triangulation) and len(manifest["probes"]) == 5
    assert manifest["loop"] == {"frames": 5, "size": 16, "truth": REALTIME_PROBE, "sheets": [REALTIME_PROBE, *METHODS]}
    assert manifest["map_size"] == [64, 32]
    for point in manifest["points"]:
        for source in manifest["sources"]:
            assert (folder / "ldr" / source / f"{point['name']}.jpg").is_file()
        assert (folder / "error" / "idw" / f"{point['name']}.jpg").is_file()
    hdr = json.loads((folder / HDR_SCRIPT).read_text().splitlines()[1].split(" = ", 1)[1].rstrip(";"))
    assert set(hdr) == {TRUTH, *METHODS} and set(hdr["idw"]) == {p["name"] for p in manifest["points"]}
    assert hdr["idw"]["A"].startswith("data:image/png;base64,")
    assert Image.open(folder / "loop" / "idw.jpg").size == (5 * 16, 16)

    build_page([folder], viewer / "index.html")
    page = (viewer / "assets" / "manifest.js").read_text()
    scenes = json.loads(page.split(" = ", 1)[1].rstrip(";\n"))["scenes"]
    assert scenes[0]["base"] == f"assets/{scene.name}" and scenes[0]["name"] == scene.name
    assert "assets/viewer.js" in (viewer / "index.html").read_text()
    assert (viewer / "assets" / "viewer.js").stat().st_size > 1000


def test_a_missing_score_or_map_is_named(fake_results):
    scene, triangulation, sources, viewer = fake_results
    frame = pd.read_csv(sources.heldout_points)
    dropped = frame["point"].iloc[0]
    frame[frame["point"] != dropped].to_csv(sources.heldout_points, index=False)
    with pytest.raises(ViewerError, match=rf"heldout_points.csv: no mse of method 'idw' at point '{dropped}'"):
        build_scene_assets(scene, triangulation, METHODS, sources, viewer / scene.name)
    frame.to_csv(sources.heldout_points, index=False)
    (sources.predictions / "nearest" / "C.exr").unlink()
    with pytest.raises(ViewerError, match="nearest/C.exr: missing map"):
        build_scene_assets(scene, triangulation, METHODS, sources, viewer / scene.name)
    with pytest.raises(ViewerError, match="scene.json: missing"):
        build_page([viewer / "nowhere"], viewer / "index.html")
