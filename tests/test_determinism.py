"""Two Python processes must render the same panorama bit for bit (same scene, same seed)."""
import os
import subprocess
import sys

import numpy as np
import yaml
from conftest import REPO, base_scene_spec

CHILD = """
import sys, numpy as np
from probeinterp.capture.render import PanoramaRenderer
from probeinterp.scene.config import load_config, load_scene
cfg = dict(load_config(sys.argv[1]), grid_subsample=1, scenes_dir=sys.argv[2])
scene = load_scene("lamps", cfg)
np.save(sys.argv[3], PanoramaRenderer(scene, 16, 2, 3).render(scene.positions("probes")["P00"], seed=5))
"""


def lamps_spec() -> dict:
    """A ground, a sky and eight emissive cubes overhead: several area-emitting meshes, as in the corridor."""
    spec = base_scene_spec()
    spec["geometry"]["objects"] = [{
        "shape": "cube", "placement": "array", "count": 8, "start": [1, 5], "step": [1, 0],
        "elevation": [3, 3], "size": {"x": [0.3, 0.3], "y": [0.3, 0.3], "z": [0.3, 0.3]},
        "colors": [[0.5, 0.5, 0.5]], "emission": [5, 4, 3], "clearance": 0}]
    return spec


def test_two_processes_render_identical_panoramas(tmp_path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "lamps.yaml").write_text(yaml.safe_dump(lamps_spec()))
    maps = []
    for k in range(3):  # a fresh process each: Mitsuba's mesh merging ordered emitters by heap address
        out = tmp_path / f"run{k}.npy"
        subprocess.run([sys.executable, "-c", CHILD, str(REPO / "config" / "mini.yaml"), str(scenes), str(out)],
                       check=True, env=dict(os.environ), timeout=300)
        maps.append(np.load(out))
    for other in maps[1:]:
        assert np.array_equal(maps[0], other), f"max abs diff {np.abs(maps[0] - other).max()}"


def test_training_twice_from_one_dataset_gives_bit_identical_weights(dataset, tmp_path):
    import torch

    from probeinterp.learning.training import train
    for name in ("cnn1", "cnn2"):
        weights = []
        for run in ("first", "second"):  # bf16 autocast on, as in the default config
            train(name, dataset, tmp_path / run / f"{name}.pt", width=8, fc_out=64, batch_size=5, epochs=3, lr=1e-3,
                  threads=2, mixed_precision=True, progress=False)
            weights.append(torch.load(tmp_path / run / f"{name}.pt", weights_only=False)["state_dict"])
        for key, value in weights[0].items():
            assert torch.equal(value, weights[1][key]), f"{name}: {key}"
