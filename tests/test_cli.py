"""The command line, without Snakemake."""
import numpy as np
import yaml
from PIL import Image

from probeinterp.cli import main
from probeinterp.core.panorama import to_ldr, write_exr
from probeinterp.scene.triangulation import Triangulation


def test_predict_png_uses_the_scene_files_exposure(tmp_path):
    scene_dir, scenes = tmp_path / "results" / "lobby", tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "lobby.yaml").write_text(yaml.safe_dump({"exposure": 1.5}))
    probes = {"P0": [0.0, 0.0], "P1": [4.0, 0.0], "P2": [0.0, 4.0]}
    Triangulation.build({k: np.array(v) for k, v in probes.items()}).to_json(scene_dir / "triangulation.json")
    for k, (name, (x, z)) in enumerate(probes.items()):
        write_exr(scene_dir / "probes" / f"{name}.exr", np.full((8, 16, 3), 0.05 * (k + 1), np.float32), [x, 1, z])
    assert main(["predict", str(scene_dir), "--method", "nearest", "--at", "3.9", "1", "0.2",
                 "--out", str(tmp_path / "map.png"), "--scenes-dir", str(scenes)]) == 0
    png = np.asarray(Image.open(tmp_path / "map.png"))
    np.testing.assert_array_equal(png, to_ldr(np.full((8, 16, 3), 0.1, np.float32), 1.5))
    assert not np.array_equal(png, to_ldr(np.full((8, 16, 3), 0.1, np.float32), 0.0))
    assert main(["predict", str(scene_dir), "--method", "nearest", "--at", "3.9", "1", "0.2",
                 "--out", str(tmp_path / "dark.png"), "--exposure", "0"]) == 0
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "dark.png")),
                                  to_ldr(np.full((8, 16, 3), 0.1, np.float32), 0.0))


def test_predict_reproject_from_probes_with_geometry_and_a_clear_error_without(tmp_path):
    """Probes inside a 10 m sphere of constant radiance: reprojected anywhere inside, the map is that radiance."""
    from probeinterp.core.panorama import pixel_directions, read_exr
    scene_dir = tmp_path / "results" / "dome"
    probes = {"P0": [0.0, 0.0], "P1": [4.0, 0.0], "P2": [0.0, 4.0]}
    Triangulation.build({k: np.array(v) for k, v in probes.items()}).to_json(scene_dir / "triangulation.json")
    directions = pixel_directions(16, 32)
    for name, (x, z) in probes.items():
        origin = np.array([x, 1.0, z])  # depth to the sphere |p| = 10 along each pixel-centre ray
        b = directions @ origin
        depth = (-b + np.sqrt(b * b - origin @ origin + 100.0)).astype(np.float32)
        write_exr(scene_dir / "probes" / f"{name}.exr", np.full((16, 32, 3), 0.3, np.float32), origin, depth,
                  -(origin + depth[..., None] * directions) / 10.0)
    assert main(["predict", str(scene_dir), "--method", "reproject", "--at", "1", "1", "1",
                 "--out", str(tmp_path / "map.exr")]) == 0
    rgb, position = read_exr(tmp_path / "map.exr")
    np.testing.assert_allclose(rgb, 0.3, rtol=1e-3)
    np.testing.assert_allclose(position, [1, 1, 1])
    write_exr(scene_dir / "probes" / "P1.exr", np.full((16, 32, 3), 0.3, np.float32), [4.0, 1.0, 0.0])
    import pytest

    from probeinterp.core.panorama import PanoramaError
    with pytest.raises(PanoramaError, match="P1.exr.*no probe geometry"):
        main(["predict", str(scene_dir), "--method", "reproject", "--at", "1", "1", "1", "--out", str(tmp_path / "x.exr")])


def test_predict_writes_the_ggx_chain_and_cube_faces_an_engine_loads(tmp_path):
    from probeinterp.engine.prefilter import read_prefiltered_exr
    scene_dir = tmp_path / "results" / "lobby"
    probes = {"P0": [0.0, 0.0], "P1": [4.0, 0.0], "P2": [0.0, 4.0]}
    Triangulation.build({k: np.array(v) for k, v in probes.items()}).to_json(scene_dir / "triangulation.json")
    for name, (x, z) in probes.items():
        write_exr(scene_dir / "probes" / f"{name}.exr", np.full((16, 32, 3), 0.25, np.float32), [x, 1, z])
    assert main(["predict", str(scene_dir), "--method", "idw", "--at", "1", "1", "1", "--out",
                 str(tmp_path / "map.exr"), "--roughness", "0", "0.5", "1", "--cubemap"]) == 0
    chain, roughness = read_prefiltered_exr(tmp_path / "map.ggx.exr")
    assert roughness.tolist() == [0.0, 0.5, 1.0] and [c.shape for c in chain] == [(16, 32, 3), (8, 16, 3), (8, 16, 3)]
    cube, _ = read_prefiltered_exr(tmp_path / "map.cube.exr")
    assert [c.shape for c in cube] == [(6, 8, 8, 3), (6, 4, 4, 3), (6, 4, 4, 3)]
    for level in chain + cube:  # a constant world stays constant at every roughness (half-float storage)
        np.testing.assert_allclose(level, 0.25, rtol=1e-3)
