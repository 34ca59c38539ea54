"""Engine outputs: ONNX export checked against torch."""
import copy
import json

import numpy as np
import onnx
import pytest
import torch

from probeinterp.engine import export
from probeinterp.evaluation.timing import timing_twin
from probeinterp.learning.training import train
from probeinterp.methods.cnn import CNNMethod
from probeinterp.methods.onnx import onnx_session
from probeinterp.methods.registry import MODEL_REGISTRY


@pytest.fixture(params=["dataset", "volume_dataset"])
def trained(request, tmp_path):
    """CNN1, CNN2 and cnn2_residual trained briefly on a planar and on a volume fixture dataset (CNN1 on x, z or
    x, y, z; CNN2 on a triangle's 3 or a tetrahedron's 4 probes): real weights, not random ones."""
    dataset = request.getfixturevalue(request.param)
    folder = tmp_path / "models"
    for model in ("cnn1", "cnn2", "cnn2_residual"):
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
    assert set(json.loads(props["probeinterp.inputs"])) == set(MODEL_REGISTRY[model].inputs.names)
    assert "equirectangular" in props["probeinterp.map_layout"]
    method = CNNMethod.load(trained / f"{model}.pt")
    volume = method.triangulation.dimension == 3
    assert json.loads(props["probeinterp.normalisation"])["axes"] == ([0, 1, 2] if volume else [0, 2])
    if model == "cnn2":
        probes = "(batch, 4, 3," if volume else "(batch, 3, 3,"
        assert json.loads(props["probeinterp.inputs"])["probes"].startswith(probes)
        assert ("tetrahedron" if volume else "triangle") in props["probeinterp.inputs"]
    # onnxruntime runs a batch of other size than the export's, at positions the check did not use
    positions = np.array([[1.0, 1.0, 2.0], [7.5, 1.0, 3.3], [9.0, 1.0, 9.5]])
    inputs = method.prepare(positions)
    feed = {name: x.numpy() for name, x in zip(MODEL_REGISTRY[model].inputs.names, inputs)}
    outputs = onnx_session(path).run(None, feed)[0]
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


def _zero_weakest_channels(model: torch.nn.Module, keep: int) -> None:
    """Zero every hidden convolution's filters beyond the first `keep` (and their batch norms' scale), so
    that dropping exactly those channels cannot change the network's output."""
    from probeinterp.learning.pruning import _convs
    stacks = [(model.conv, "conv", True)] if hasattr(model, "conv") else [
        (model.encoder, "encoder", False), (model.weights_conv, "weights_conv", False), (model.decoder, "decoder", True)]
    modules = dict(model.named_modules())
    with torch.no_grad():
        for sequence, prefix, last_kept in stacks:
            convs = _convs(sequence, prefix)
            for conv, norm in convs[:-1] if last_kept else convs:
                modules[conv].weight[keep:] = 0
                modules[conv].bias[keep:] = 0
                if norm is not None:
                    modules[norm].weight[keep:] = 0
                    modules[norm].bias[keep:] = 0


@pytest.mark.parametrize("model_name", ["cnn1", "cnn2"])
def test_pruning_drops_exactly_the_weakest_channels(trained, model_name):
    """With the channels beyond `keep` made worthless, the pruned network gives the same maps: every slice,
    including CNN2's decoder input (a copy of the shared encoder's channels per probe, then the weight branch's),
    takes the right channels."""
    from probeinterp.learning.pruning import pruned_state
    from probeinterp.methods.registry import build_model
    method = CNNMethod.load(trained / f"{model_name}.pt")
    _zero_weakest_channels(method.model, keep=5)
    settings = method.settings
    pruned = build_model(model_name, settings["height"], 5, settings["fc_out"], settings["in_features"])
    pruned.load_state_dict(pruned_state(model_name, method.model, 5))  # strict: the same architecture at width 5
    pruned.eval()
    inputs = method.prepare(method.check_positions())
    with torch.no_grad():
        np.testing.assert_allclose(pruned(*inputs).numpy(), method.run(inputs).numpy(), atol=1e-5)


def test_pruned_variant_continues_from_the_snapshot_for_the_remaining_epochs(dataset, tmp_path):
    from probeinterp.learning.pruning import pruned_initial
    summary = train("cnn1", dataset, tmp_path / "cnn1.pt", width=8, fc_out=64, batch_size=5, epochs=6, lr=2e-3,
                    threads=1, progress=False, snapshot_epoch=4, snapshot_path=tmp_path / "snap.pt")
    snapshot = torch.load(tmp_path / "snap.pt", weights_only=False)
    assert snapshot["summary"] == {"epochs": 4, "snapshot": True} and summary["epochs"] == 6
    width, initial = pruned_initial(tmp_path / "snap.pt", 0.25)
    assert width == 6
    train("cnn1", dataset, tmp_path / "pruned.pt", width=width, fc_out=64, batch_size=5, epochs=2, lr=2e-3,
          threads=1, progress=False, initial=initial)
    pruned = CNNMethod.load(tmp_path / "pruned.pt")
    assert pruned.settings["width"] == 6 and "snap.pt pruned to width 6" in pruned.settings["initial"]
    with pytest.raises(Exception, match="snapshot epoch 6"):
        train("cnn1", dataset, tmp_path / "x.pt", width=8, fc_out=64, batch_size=5, epochs=6, lr=2e-3, threads=1,
              progress=False, snapshot_epoch=6, snapshot_path=tmp_path / "x_snap.pt")


@pytest.mark.parametrize("model_name", ["cnn1", "cnn2", "cnn2_residual"])
def test_int8_model_is_quantised_close_to_fp32_and_runs_in_onnxruntime(trained, tmp_path, model_name):
    from probeinterp.engine.quantize import quantize_checked
    from probeinterp.methods.onnx import OnnxRuntimeMethod
    model, dataset = trained / f"{model_name}.pt", trained.parent / "ds.npz"  # the dataset `trained` used
    export.export_checked(model, tmp_path / "fp32.onnx", tmp_path / "fp32.json")
    report = quantize_checked(model, tmp_path / "fp32.onnx", dataset, tmp_path / "int8.onnx", tmp_path / "int8.json")
    graph = onnx.load(str(tmp_path / "int8.onnx"))
    assert max(o.version for o in graph.opset_import if o.domain in ("", "ai.onnx")) <= 15
    assert {"QuantizeLinear", "DequantizeLinear"} <= {node.op_type for node in graph.graph.node}
    # a broken quantisation is off by tens of levels; this tiny, briefly trained CNN2 at 2.1 (room's trained CNN2
    # at the default size: 3.7, and 4.7 before its He initialisation); cnn2_residual at 13.6 with its IDW blend
    # quantised too (engine.quantize.skip_path), 0.001 without
    assert report["calibration_positions"] == len(np.load(dataset)["positions"]) and report["mean_ldr_difference"] < 3.0
    method = OnnxRuntimeMethod(CNNMethod.load(model), tmp_path / "int8.onnx", "int8",
                               calibration=np.array([[2.0, 1.0, 3.0], [6.0, 1.0, 7.0]]))
    assert method.predict([3.0, 1.0, 4.0]).shape == (32, 64, 3)
    twin = timing_twin(method, 64)
    assert twin.variant == "onnxruntime int8"
    assert twin.to_image(twin.run(twin.prepare([3.0, 1.0, 4.0])), twin.exposure).shape == (64, 128, 3)
