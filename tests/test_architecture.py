"""The package's shape: layers that import only downwards and no cycles (import-linter's contracts in
pyproject.toml), public APIs that resolve, one method protocol, and a workflow that parses without torch."""
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO

from probeinterp.core.names import MODELS
from probeinterp.methods import protocol
from probeinterp.methods.cnn import CNNMethod
from probeinterp.methods.onnx import OnnxRuntimeMethod
from probeinterp.methods.probes import ProbeBlend
from probeinterp.methods.realtime import RealtimeProbe
from probeinterp.methods.registry import MODEL_REGISTRY, build_model
from probeinterp.methods.repeat import RepeatRender
from probeinterp.methods.reproject import Reprojection
from probeinterp.methods.stack import PlaneStack
from probeinterp.scene.triangulation import Triangulation

LAYERS = ("core", "scene", "capture", "methods", "learning", "engine", "evaluation", "viewer")


def test_layers_import_only_downwards_and_nothing_imports_in_a_cycle():
    lint = Path(sys.executable).with_name("lint-imports")
    result = subprocess.run([str(lint)], cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "2 kept, 0 broken" in result.stdout


@pytest.mark.parametrize("layer", LAYERS)
def test_every_name_a_layer_exports_resolves(layer):
    package = importlib.import_module(f"probeinterp.{layer}")
    assert package.__all__, f"probeinterp.{layer} names no public API"
    for name in package.__all__:
        assert getattr(package, name) is not None, f"probeinterp.{layer}.{name}"


def test_the_workflow_parses_without_torch_or_mitsuba():
    """What common.smk imports (every job parses the Snakefile) stays free of the heavy imports."""
    code = ("import sys; import probeinterp.scene.config, probeinterp.capture.settings, probeinterp.core.names, "
            "probeinterp.evaluation.metrics, probeinterp.learning.planes; "
            "heavy = {'torch', 'mitsuba', 'drjit', 'onnxruntime'} & set(sys.modules); assert not heavy, heavy")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


class _Renderer:
    height = 8

    def render(self, position, seed=0):
        return np.full((8, 16, 3), 0.5, np.float32)


def _planar_triangulation() -> Triangulation:
    return Triangulation(["a", "b", "c"], np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]]), np.array([[0, 1, 2]]))


def test_the_hdr_methods_implement_the_protocol(tmp_path):
    from probeinterp.core.panorama import write_exr

    triangulation = _planar_triangulation()
    blend = ProbeBlend("idw", np.random.default_rng(0).uniform(0, 1, (3, 8, 16, 3)).astype(np.float32), triangulation)
    write_exr(tmp_path / "a.exr", np.full((8, 16, 3), 0.25, np.float32), [1.0, 1.0, 1.0])
    methods = [blend, PlaneStack([blend, blend], [0.0, 2.0]), RealtimeProbe(_Renderer()), RepeatRender(tmp_path)]
    for method in methods:
        assert isinstance(method, protocol.Method), type(method).__name__
        assert isinstance(method, protocol.HdrMethod), type(method).__name__
        output = method.run(method.prepare([1.0, 1.0, 1.0]))
        assert method.to_image(output, 0.0).shape == (method.map_height, 2 * method.map_height, 3)
        np.testing.assert_array_equal(method.predict([1.0, 1.0, 1.0]), method.to_radiance(output))


@pytest.mark.parametrize("cls", [CNNMethod, OnnxRuntimeMethod, Reprojection])
def test_the_other_methods_have_every_member_of_the_protocol(cls):
    """Instances need trained files (their own tests build them); the class has every step."""
    for member in ("map_height", "prepare", "run", "to_image", "to_radiance", "predict", "variant"):
        assert hasattr(cls, member), f"{cls.__name__}.{member}"


@pytest.mark.parametrize("name", MODELS)
def test_every_registered_model_builds_and_runs_on_its_random_inputs(name):
    entry = MODEL_REGISTRY[name]
    in_features = entry.inputs.in_features(2)
    model = build_model(name, 32, 4, 64, in_features).eval()
    inputs = entry.inputs.random(2, 32, in_features)
    assert len(inputs) == len(entry.inputs.names)
    assert model(*inputs).shape == (2, 3, 32, 64)
