from pathlib import Path

import pytest
import yaml

from probeinterp.config import load_config, load_scene

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def mini_config():
    return load_config(REPO / "config" / "mini.yaml")


def base_scene_spec() -> dict:
    """A small valid scene: a 10 m square ROI, 4 corner probes + centre, 1 m grid."""
    return {
        "geometry": {"seed": 0, "ground": {"min": [-20, -20], "max": [20, 20]}},
        "lighting": {"sky": {"type": "constant", "radiance": [0.5, 0.6, 0.8]}},
        "roi": {"height": 1.0, "polygons": [[[0, 0], [10, 0], [10, 10], [0, 10]]]},
        "probes": {"positions": [[0, 0], [10, 0], [0, 10], [10, 10], [5.2, 5.3]]},
        "grid": {"origin": [0.5, 0.5], "spacing": [1, 1]},
        "points": {"A": [2.5, 2.5], "B": [6.5, 7.5], "C": [3.1, 7.7], "D": [8.2, 1.9]},
    }


@pytest.fixture
def make_scene(tmp_path, mini_config):
    """Write a scene spec as <tmp>/scenes/<name>.yaml and load it under the mini config."""

    def make(spec: dict, name: str = "testscene", config: dict | None = None):
        scenes_dir = tmp_path / "scenes"
        scenes_dir.mkdir(exist_ok=True)
        (scenes_dir / f"{name}.yaml").write_text(yaml.safe_dump(spec))
        cfg = dict(config or dict(mini_config, grid_subsample=1), scenes_dir=str(scenes_dir))
        return load_scene(name, cfg)

    return make
