"""Contracts between pipeline stages: what the packed training set holds (and must not hold), and the
probe-map / weight pairing CNN2 sees in packing, training and prediction."""
import numpy as np
import pytest
import torch
from conftest import base_scene_spec, fake_panorama

from probeinterp.capture.render import shard
from probeinterp.core.encoding import encode
from probeinterp.core.panorama import to_ldr, write_exr
from probeinterp.learning.dataset import TrainingSet, pack
from probeinterp.learning.training import Batches, train
from probeinterp.methods.cnn import CNNMethod
from probeinterp.methods.probes import ProbeBlend
from probeinterp.methods.registry import MODEL_REGISTRY
from probeinterp.scene.triangulation import EPSILON, Triangulation

# one constant radiance per probe, far enough apart to give distinct 8-bit codes: a map names its probe
PROBE_RADIANCE = [0.01, 0.05, 0.15, 0.35, 0.8]
PROBE_CODES = [int(to_ldr(np.array([r]))[0]) for r in PROBE_RADIANCE]

# positions off every symmetry of the probe layout (corners of the 10 m square and (5.2, 5.3))
QUERIES = np.array([[3.3, 1.0, 1.7], [7.1, 1.0, 4.2], [1.2, 1.0, 8.9], [6.05, 1.0, 6.6], [8.8, 1.0, 9.4],
                    [4.4, 1.0, 5.9]])


@pytest.fixture
def packed(make_scene, tmp_path):
    """A scene captured into the pipeline's layout (grid shards, probes, points, heldout), packed as
    workflow/scripts/pack_dataset.py does: (scene, triangulation, path of the .npz)."""
    assert len(set(PROBE_CODES)) == len(PROBE_CODES)
    spec = base_scene_spec()
    spec["grid"]["spacing"] = [2, 2]
    spec["points"].update(A=[2.5, 2.5], B=[6.5, 8.5])
    scene = make_scene(spec)
    results = tmp_path / "results"
    shards = 2
    grid = scene.positions("grid")
    for k in range(shards):
        for name in shard(sorted(grid), k, shards):
            write_exr(results / f"grid-{k:02d}" / f"{name}.exr", fake_panorama(grid[name]), grid[name])
    for capture_set in ("points", "heldout"):
        for name, position in scene.positions(capture_set).items():
            write_exr(results / capture_set / f"{name}.exr", fake_panorama(position), position)
    for k, (name, position) in enumerate(sorted(scene.positions("probes").items())):
        write_exr(results / "probes" / f"{name}.exr", np.full((32, 64, 3), PROBE_RADIANCE[k], np.float32), position)
    Triangulation.build(scene.probes).to_json(results / "triangulation.json")
    triangulation = Triangulation.from_json(results / "triangulation.json")
    pack(scene, triangulation, [results / f"grid-{k:02d}" for k in range(shards)], results / "probes",
         results / "dataset.npz", "ldr")
    return scene, triangulation, results / "dataset.npz"


def test_packed_set_holds_the_grid_with_a_and_b_but_no_heldout_point_nor_c_or_d(packed):
    scene, _, path = packed
    assert len(scene.heldout) == 4
    with np.load(path) as data:
        positions, names, targets = data["positions"], data["names"].tolist(), data["targets"]
    xz = positions[:, [0, 2]]

    def matches(p):
        return int((np.linalg.norm(xz - p, axis=1) <= scene.tolerance).sum())

    for name in ("A", "B"):
        assert matches(scene.points[name]) == 1, f"point {name} is not a training sample"
    for name in ("C", "D"):
        assert matches(scene.points[name]) == 0, f"point {name} is a training sample"
    for name, p in scene.heldout.items():
        assert matches(p) == 0, f"held-out {name} {p.tolist()} is a training sample"
    # every sample is the grid point it is named after, and its target is that point's panorama
    assert sorted(names) == sorted(scene.grid) and np.allclose(positions[:, 1], scene.height_range[0])
    for s, name in enumerate(names):
        np.testing.assert_allclose(xz[s], scene.grid[name], atol=1e-6)
        stored = fake_panorama(positions[s]).astype(np.float16).astype(np.float32)  # EXRs hold half floats
        np.testing.assert_array_equal(targets[s], encode(stored, scene.exposure, "ldr"))


def paper_idw(probe_xz: np.ndarray, xz: np.ndarray) -> np.ndarray:
    """w_i = w'_i / sum w', w'_i = 1 / (||p_i - x|| + eps), written out here."""
    w = 1.0 / (np.linalg.norm(probe_xz - xz, axis=1) + EPSILON)
    return w / w.sum()


def probes_named_by(maps: np.ndarray) -> list[int]:
    """Probe indices (in PROBE_CODES order) of three constant maps given as 0-255 values."""
    out = []
    for m in maps:
        assert np.ptp(m) < 0.5, "a probe map is not constant"
        out.append(PROBE_CODES.index(int(np.round(float(m.flat[0])))))
    return out


def assert_pairing(triangulation: Triangulation, maps: np.ndarray, weights: np.ndarray, xz: np.ndarray, where: str):
    """Weight i is the IDW weight, at xz, of the probe whose map is map i."""
    named = probes_named_by(maps)
    ids = [triangulation.ids[k] for k in named]  # probe k of the sorted scene probes has code PROBE_CODES[k]
    probe_xz = triangulation.positions[[triangulation.ids.index(i) for i in ids]]
    np.testing.assert_allclose(weights, paper_idw(probe_xz, xz), rtol=1e-5, err_msg=where)
    indices, reference = triangulation.idw(xz)
    got = dict(zip(ids, map(float, weights)))
    assert got == pytest.approx(dict(zip([triangulation.ids[i] for i in indices], reference)), abs=1e-6), where


def distinct_weights(weights: np.ndarray) -> bool:
    w = np.sort(weights)
    return bool(np.diff(w).min() > 1e-3)


def test_packed_cnn2_probe_maps_pair_with_their_idw_weights(packed):
    scene, triangulation, path = packed
    data = TrainingSet.load(path)
    for k, probe_map in enumerate(data.probe_maps):  # probe_maps follow probe_ids, the sorted scene probes
        assert data.triangulation.ids[k] == sorted(scene.probes)[k] and (probe_map == PROBE_CODES[k]).all()
    with np.load(path) as raw:
        positions = raw["positions"]
    asymmetric = [s for s in range(len(positions)) if distinct_weights(data.weights[s])]
    assert len(asymmetric) >= 20  # a swapped pair of weights shows
    for s in asymmetric:
        maps = data.probe_maps[data.simplices[s]].astype(np.float64)
        assert_pairing(triangulation, maps, data.weights[s], positions[s, [0, 2]], f"packed sample {s}")
    # what training hands the network is the same pairing
    batches = Batches(data, MODEL_REGISTRY["cnn2"].inputs, torch.device("cpu"))
    maps, weights = batches.inputs(torch.as_tensor(asymmetric))
    for row, s in enumerate(asymmetric):
        assert_pairing(triangulation, maps[row].numpy() * 255, weights[row].numpy(), positions[s, [0, 2]],
                       f"training batch, sample {s}")


def test_cnn2_prepare_pairs_probe_maps_with_their_idw_weights_as_in_training(packed, tmp_path):
    scene, triangulation, path = packed
    train("cnn2", path, tmp_path / "cnn2.pt", width=8, fc_out=64, batch_size=25, epochs=1, lr=1e-3, threads=1,
          progress=False)
    method = CNNMethod.load(tmp_path / "cnn2.pt")
    maps, weights = method.prepare(QUERIES)
    assert maps.shape == (len(QUERIES), 3, 3, 32, 64) and weights.shape == (len(QUERIES), 3)
    for q, position in enumerate(QUERIES):
        assert distinct_weights(weights[q].numpy()), position
        assert_pairing(triangulation, maps[q].numpy() * 255, weights[q].numpy(), position[[0, 2]],
                       f"prepare at {position.tolist()}")
    # at a training position the network gets exactly what it was trained on, in the same order
    data = TrainingSet.load(path)
    with np.load(path) as raw:
        positions = raw["positions"]
    batch_maps, batch_weights = Batches(data, MODEL_REGISTRY["cnn2"].inputs, torch.device("cpu")).inputs(torch.arange(len(positions)))
    maps, weights = method.prepare(positions)
    torch.testing.assert_close(maps, batch_maps, rtol=0, atol=1e-6)
    torch.testing.assert_close(weights, batch_weights, rtol=0, atol=1e-7)


def test_nearest_blend_returns_the_nearest_probe_outside_the_enclosing_triangle():
    # D is nearer to (5, 0.5) than A, B or C, but the Delaunay triangle around it is (A, B, C)
    probes = {"A": np.array([0.0, 0.0]), "B": np.array([10.0, 0.0]), "C": np.array([5.0, 8.0]),
              "D": np.array([5.0, -4.0])}
    tri = Triangulation.build(probes)
    maps = np.stack([np.full((8, 16, 3), v, np.float32) for v in (0.1, 0.2, 0.3, 0.4)])  # A, B, C, D
    blend = ProbeBlend("nearest", maps, tri)
    position = [5.0, 1.0, 0.5]
    enclosing, _ = tri.locate([5.0, 0.5])
    assert tri.ids.index("D") not in enclosing
    np.testing.assert_array_equal(blend.prepare(position)[0], [tri.ids.index("D")])
    np.testing.assert_array_equal(blend.predict(position), maps[tri.ids.index("D")])
