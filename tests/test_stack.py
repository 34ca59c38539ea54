"""A volume scene: its packed training set, and the stack of planes it is compared with."""
import json

import numpy as np
import pytest

from probeinterp.evaluation.tables import stack_table
from probeinterp.learning.dataset import TrainingSet
from probeinterp.learning.planes import plane_heights, split_planes
from probeinterp.learning.training import train
from probeinterp.methods.stack import PlaneStack
from probeinterp.scene.normalisation import Normalisation


def test_a_volume_dataset_has_three_inputs_and_four_probes_a_sample(volume_dataset):
    data = TrainingSet.load(volume_dataset)
    assert data.coords.shape == (50, 3) and np.abs(data.coords).max() <= 1
    assert data.simplices.shape == (50, 4) and data.weights.shape == (50, 4)
    np.testing.assert_allclose(data.weights.sum(axis=1), 1, rtol=1e-6)
    with np.load(volume_dataset) as packed:
        positions = packed["positions"]
    # each sample's tetrahedron encloses it: its barycentric coordinates are all >= 0
    tri = data.triangulation
    for position, simplex in zip(positions, data.simplices):
        vertices = tri.positions[simplex]
        bary = np.linalg.solve(np.vstack([vertices.T, np.ones(4)]), np.append(position, 1))
        assert bary.min() >= -1e-9
    assert data.normalisation.axes == (0, 1, 2)
    np.testing.assert_allclose(data.coords[:, 1], (positions[:, 1] - 2.5) / 2, rtol=1e-6)  # height 0.5-4.5


def test_planes_split_the_samples_by_height_and_train_on_x_z(volume_dataset, tmp_path):
    with np.load(volume_dataset) as packed:
        positions, names = packed["positions"], packed["names"]
    heights = plane_heights(positions)
    assert heights == [0.5, 3.5]
    paths = [tmp_path / f"plane{k}.npz" for k in range(2)]
    assert split_planes(volume_dataset, heights, paths) == [25, 25]
    volume = TrainingSet.load(volume_dataset)
    for height, path in zip(heights, paths):
        plane = TrainingSet.load(path)
        with np.load(path) as packed:
            assert (packed["positions"][:, 1] == height).all()
            assert set(packed["names"]) == set(names[positions[:, 1] == height])
            expected = Normalisation((0, 2), volume.normalisation.centre[[0, 2]],
                                     volume.normalisation.half_extent[[0, 2]])(packed["positions"])
        assert plane.coords.shape == (25, 2) and plane.normalisation.axes == (0, 2)
        np.testing.assert_array_equal(plane.coords, expected)
        np.testing.assert_array_equal(plane.probe_maps, volume.probe_maps)
    summary = train("cnn1", paths[0], tmp_path / "plane0.pt", width=4, fc_out=64, batch_size=8, epochs=1, lr=1e-3,
                    threads=1, progress=False)
    assert summary["samples"] == 25
    with pytest.raises(ValueError, match="no training sample at height 2"):
        split_planes(volume_dataset, [2.0], [tmp_path / "none.npz"])


def test_a_planar_dataset_cannot_be_split(dataset, tmp_path):
    with pytest.raises(ValueError, match="not a volume scene's dataset"):
        split_planes(dataset, [1.0], [tmp_path / "x.npz"])


class Constant:
    """A stand-in plane whose map is one value everywhere."""

    def __init__(self, value: float):
        self.value = value

    def predict(self, position):
        return np.full((2, 4, 3), self.value, dtype=np.float32)


@pytest.mark.parametrize("y, linear, nearest", [
    (0.0, 1.0, 1.0),      # below the lowest level: it alone
    (1.0, 1.0, 1.0),      # at a level
    (2.0, 2.0, 1.0),      # a third of the way from 1 (value 1) to 4 (value 4): nearest is the lower
    (2.5, 2.5, 4.0),      # halfway: the upper level
    (4.0, 4.0, 4.0),
    (7.0, 7.0, 8.0),      # 3/4 of the way from 4 (value 4) to 8 (value 8)
    (9.0, 8.0, 8.0),      # above the top level
])
def test_the_stack_blends_the_two_levels_around_the_height(y, linear, nearest):
    planes = [Constant(1.0), Constant(4.0), Constant(8.0)]
    heights = [1.0, 4.0, 8.0]
    position = np.array([3.0, y, -2.0])
    for blend, expected in (("linear", linear), ("nearest", nearest)):
        stack = PlaneStack(planes, heights, blend)
        assert stack.name == f"cnn1_stack_{blend}"
        assert sum(w for _, w in stack.weights(position)) == pytest.approx(1)
        np.testing.assert_allclose(stack.predict(position), expected, rtol=1e-6)


def test_a_stack_needs_one_plane_per_rising_height():
    with pytest.raises(ValueError, match="one plane per height"):
        PlaneStack([Constant(1.0)], [1.0, 2.0])
    with pytest.raises(ValueError, match="one plane per height"):
        PlaneStack([Constant(1.0), Constant(2.0)], [2.0, 1.0])
    with pytest.raises(ValueError, match="unknown blend 'cubic'"):
        PlaneStack([Constant(1.0)], [1.0], "cubic")


def test_the_stack_table_compares_with_idw_and_the_volume_cnn1_point_by_point():
    import pandas as pd

    summary = pd.DataFrame({"metric": ["mse"] * 3, "method": ["cnn1", "cnn1_stack_linear", "idw"],
                            "mean": [50.0, 75.0, 100.0]})
    # three points: the stack is worse than the volume CNN1 by 10, 20 and 45
    points = pd.DataFrame({"point": ["H0", "H1", "H2"] * 3, "method": ["cnn1"] * 3 + ["cnn1_stack_linear"] * 3 + ["idw"] * 3,
                           "mse": [40.0, 50.0, 60.0, 50.0, 70.0, 105.0, 90.0, 100.0, 110.0]})
    out = stack_table(summary, points, 500)
    assert out["ratio_to_idw"].tolist() == [0.5, 0.75, 1.0] and out["ratio_to_cnn1"].tolist() == [1.0, 1.5, 2.0]
    stack = out.set_index("method").loc["cnn1_stack_linear"]
    assert stack["vs_cnn1_mean"] == pytest.approx(25.0) and stack["vs_cnn1_ci95_low"] >= 10 - 1e-9
    assert (stack["points_vs_cnn1_better"], stack["points_vs_cnn1_worse"]) == (0, 3)
    assert out.set_index("method").loc["cnn1", "vs_cnn1_mean"] == 0
    assert json.dumps(out.to_dict())  # plain numbers
