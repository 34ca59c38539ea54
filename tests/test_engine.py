"""Engine outputs: ONNX export checked against torch."""
import copy
import json

import numpy as np
import onnx
import pytest
import torch

from probeinterp import export
from probeinterp.methods import CNNMethod
from probeinterp.train import train


@pytest.fixture
def trained(dataset, tmp_path):
    """CNN1 and CNN2 trained briefly on the shared fixture dataset: real weights, not random ones."""
    folder = tmp_path / "models"
    for model in ("cnn1", "cnn2"):
        train(model, dataset, folder / f"{model}.pt", width=8, fc_out=64, batch_size=5, epochs=4, lr=2e-3,
              threads=1, progress=False)
    return folder


@pytest.mark.parametrize("model", ["cnn1", "cnn2"])
def test_exported_model_matches_torch_and_says_how_to_use_it(trained, tmp_path, model):
    path = tmp_path / f"{model}.onnx"
    report = export.export_checked(trained / f"{model}.pt", path, tmp_path / "check.json")
    assert report["max_ldr_difference"] <= export.MAX_LDR_DIFFERENCE
    assert json.loads((tmp_path / "check.json").read_text()) == report
    loaded = onnx.load(str(path))
    assert max(o.version for o in loaded.opset_import if o.domain in ("", "ai.onnx")) <= 15
    props = {p.key: p.value for p in loaded.metadata_props}
    assert props["probeinterp.model"] == model
    assert set(json.loads(props["probeinterp.inputs"])) == set(export.input_names(model))
    assert "equirectangular" in props["probeinterp.map_layout"]
    assert json.loads(props["probeinterp.normalisation"])["axes"] == [0, 2]
    # onnxruntime runs a batch of other size than the export's, at positions the check did not use
    method = CNNMethod.load(trained / f"{model}.pt")
    positions = np.array([[1.0, 1.0, 2.0], [7.5, 1.0, 3.3], [9.0, 1.0, 9.5]])
    inputs = method.prepare(positions)
    feed = {name: x.numpy() for name, x in zip(export.input_names(model), inputs)}
    outputs = export.session(path).run(None, feed)[0]
    np.testing.assert_allclose(outputs, method.run(inputs).numpy(), atol=1e-4)


def test_an_export_that_does_not_match_torch_is_refused_and_removed(trained, tmp_path, monkeypatch):
    def export_other_weights(method, path):
        other = copy.deepcopy(method)
        torch.manual_seed(1)
        for p in other.model.parameters():
            p.data.normal_()
        real_export(other, path)

    real_export = export.export_onnx
    monkeypatch.setattr(export, "export_onnx", export_other_weights)
    with pytest.raises(export.ExportError, match="cnn1.onnx"):
        export.export_checked(trained / "cnn1.pt", tmp_path / "cnn1.onnx", tmp_path / "check.json")
    assert not (tmp_path / "cnn1.onnx").exists() and not (tmp_path / "check.json").exists()
