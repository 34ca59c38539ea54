import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from probeinterp.core.panorama import write_exr
from probeinterp.learning.dataset import pack
from probeinterp.scene.config import load_config, load_scene
from probeinterp.scene.triangulation import Triangulation

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]
WORKFLOW_FILES = ("Snakefile", "workflow", "config", "scenes", "environment.yml")
MINI = ("--configfile", "config/mini.yaml")
# as scripts/test_slurm.sh runs its local reference: the timing tables record threads, which must agree
CORES = f"-c{min(os.cpu_count() or 1, 8)}"
# written into the smoke copy after a complete run: scripts/test_slurm.sh reuses only such a run
STAMP = ".smoke-complete"


def pytest_collection_modifyitems(items):
    """The smoke DAG's tests first: under xdist (make test) its module then starts at once in one worker,
    and the unit tests run in the other beside it instead of after it."""
    items.sort(key=lambda item: item.get_closest_marker("smoke") is None)


def copy_workflow(work: Path) -> Path:
    for item in WORKFLOW_FILES:
        copy = shutil.copytree if (REPO / item).is_dir() else shutil.copy
        copy(REPO / item, work / item)
    return work


def run(workdir: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*SNAKEMAKE, *args], cwd=workdir, capture_output=True, text=True, timeout=1500)


@pytest.fixture(scope="session")
def workdir(tmp_path_factory):
    """The scratch copy of the workflow the smoke DAG runs in: PROBEINTERP_SMOKE_DIR, emptied first, if set."""
    kept = os.environ.get("PROBEINTERP_SMOKE_DIR")
    if not kept:
        return copy_workflow(tmp_path_factory.mktemp("pipeline"))
    work = Path(kept).resolve()
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    return copy_workflow(work)


@pytest.fixture(scope="session")
def mini_results(workdir) -> Path:
    """The mini DAG, run once for every test that reads what it built."""
    result = run(workdir, CORES, "all", *MINI)
    if result.returncode != 0:
        pytest.fail(f"the mini DAG failed:\n{result.stderr[-4000:]}")
    # the package the run used, beside it: make test-slurm reuses the run only while src/ is unchanged
    shutil.copytree(REPO / "src", workdir / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    (workdir / STAMP).write_text(json.dumps({"cores": CORES, "config": MINI[1]}))
    return workdir / "results"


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


def volume_scene_spec() -> dict:
    """The same 10 m square ROI as a volume 0.5-4.5 m high: an 18-probe lattice at two heights, a 3-D grid."""
    spec = base_scene_spec()
    spec["roi"] = {"height_range": [0.5, 4.5], "polygons": spec["roi"]["polygons"]}
    spec["probes"] = {"grids": [{"min": [0, 0.5, 0], "max": [10, 4.5, 10], "counts": [3, 2, 3]}]}
    spec["grid"] = {"origin": [0.5, 0.5, 0.5], "spacing": [2, 1, 2]}
    spec["points"] = {"A": [2.5, 1.5, 2.5], "B": [6.5, 3.5, 8.5], "C": [3.1, 2.2, 7.7], "D": [8.2, 4.1, 1.9]}
    return spec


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


H = 32


def fake_panorama(position) -> np.ndarray:
    """A smooth, position-dependent HDR map: enough structure for a network to fit."""
    rows, cols = np.meshgrid(np.linspace(0, 1, H), np.linspace(0, 1, 2 * H), indexing="ij")
    x, _, z = position
    return np.stack([0.2 + 0.1 * x * rows, 0.3 + 0.05 * z * cols, 0.5 * rows * cols], -1).astype(np.float32)


def _packed(scene, folder) -> Path:
    """Fake panoramas at every grid point and probe of `scene` under `folder`, packed to folder/ds.npz."""
    for capture_set, sub in (("grid", "grid-00"), ("probes", "probes")):
        for name, position in scene.positions(capture_set).items():
            write_exr(folder / sub / f"{name}.exr", fake_panorama(position), position)
    triangulation = Triangulation.build(scene.probes)
    summary = pack(scene, triangulation, [folder / "grid-00"], folder / "probes", folder / "ds.npz", "ldr")
    assert summary["samples"] == len(scene.grid)
    return folder / "ds.npz"


@pytest.fixture
def dataset(make_scene, tmp_path):
    spec = base_scene_spec()
    spec["grid"]["spacing"] = [2, 2]
    spec["points"].update(A=[2.5, 2.5], B=[6.5, 8.5])
    scene = make_scene(spec)
    assert len(scene.grid) == 25
    return _packed(scene, tmp_path)


@pytest.fixture
def volume_dataset(make_scene, tmp_path):
    """The volume test scene (18 probes at two heights), its grid thinned to 5 x 2 x 5 = 50 samples at 2 heights."""
    spec = volume_scene_spec()
    spec["grid"] = {"origin": [0.5, 0.5, 0.5], "spacing": [2, 3, 2]}
    spec["points"].update(A=[2.5, 3.5, 2.5], B=[6.5, 0.5, 8.5])
    scene = make_scene(spec, name="volume")
    assert len(scene.grid) == 50 and scene.dimension == 3
    return _packed(scene, tmp_path)
