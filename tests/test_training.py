import numpy as np
import pandas as pd
import pytest
import torch

from probeinterp.core.device import torch_threads
from probeinterp.core.encoding import decode, encode
from probeinterp.core.panorama import to_ldr
from probeinterp.core.names import TIMING_ONLY
from probeinterp.evaluation.timing import display_twin, timing_twin
from probeinterp.learning.dataset import TrainingSet
from probeinterp.learning.training import TrainingError, train
from probeinterp.methods.networks import parameter_count
from probeinterp.methods.registry import build_model
from probeinterp.scene.normalisation import Normalisation

H = 32


def test_pack_holds_what_both_networks_need(dataset):
    data = TrainingSet.load(dataset)
    assert data.targets.dtype == np.uint8 and data.targets.shape == (25, 3, H, 2 * H)
    assert data.coords.shape == (25, 2) and np.abs(data.coords).max() <= 1
    np.testing.assert_allclose(data.weights.sum(axis=1), 1, rtol=1e-6)
    assert data.probe_maps.shape == (5, 3, H, 2 * H) and data.simplices.max() < 5


@pytest.mark.parametrize("height", [32, 64, 256])
def test_both_models_give_maps_of_the_configured_size(height):
    cnn1 = build_model("cnn1", height, width=8, fc_out=64 if height < 256 else 384)
    out = cnn1(torch.zeros(2, 2))
    assert out.shape == (2, 3, height, 2 * height)
    cnn2 = build_model("cnn2", height, width=8, fc_out=64 if height < 256 else 384)
    assert cnn2(torch.zeros(2, 3, 3, height, 2 * height), torch.full((2, 3), 1 / 3)).shape == out.shape


def test_paper_sized_cnn1_structure():
    model = build_model("cnn1", 256, width=48, fc_out=384)
    convs = [m for m in model.conv if isinstance(m, torch.nn.Conv2d)]
    ups = [m for m in model.conv if isinstance(m, torch.nn.Upsample)]
    linears = [m for m in model.fc if isinstance(m, torch.nn.Linear)]
    assert (len(linears), len(convs), len(ups)) == (4, 16, 5)
    assert linears[-1].out_features == 384 and model.base == (3, 8, 16)
    assert 2e5 < parameter_count(model) < 6e5


def test_paper_sized_cnn2_structure():
    model = build_model("cnn2", 256, width=48, fc_out=384)
    count = lambda seq, kind: sum(isinstance(m, kind) for m in seq)  # noqa: E731
    assert count(model.encoder, torch.nn.Conv2d) == 5 and count(model.encoder, torch.nn.MaxPool2d) == 5
    assert count(model.weights_fc, torch.nn.Linear) == 4 and count(model.weights_conv, torch.nn.Conv2d) == 5
    assert count(model.decoder, torch.nn.Conv2d) == 7 and count(model.decoder, torch.nn.Upsample) == 5


@pytest.mark.parametrize("model", ["cnn1", "cnn2"])
def test_loss_falls(dataset, tmp_path, model):
    summary = train(model, dataset, tmp_path / f"{model}.pt", width=8, fc_out=64, batch_size=5, epochs=30, lr=2e-3,
                    threads=1, history_path=tmp_path / "h.csv", progress=False)
    history = np.loadtxt(tmp_path / "h.csv", delimiter=",", skiprows=1)
    assert history[-1, 1] < 0.5 * history[0, 1]
    assert summary["last_loss"] == pytest.approx(history[-1, 1], rel=1e-4)
    saved = torch.load(tmp_path / f"{model}.pt", weights_only=False)
    assert saved["settings"]["model"] == model and saved["probe_maps"].shape[0] == 5
    assert len(saved["triangulation"]["probes"]) == 5


@pytest.mark.parametrize("lr_schedule", ["constant", "cosine"])
def test_killed_training_resumes_from_its_checkpoint(dataset, tmp_path, monkeypatch, lr_schedule):
    """A resumed run is the uninterrupted one, epoch by epoch: weights, optimiser and the rate's schedule."""
    import probeinterp.learning.training as training

    kwargs = dict(width=8, fc_out=64, batch_size=5, lr=1e-3, threads=1, checkpoint_every=2, progress=False,
                  lr_schedule=lr_schedule)
    full = train("cnn1", dataset, tmp_path / "full.pt", epochs=6, history_path=tmp_path / "full.csv", **kwargs)

    calls = {"n": 0}
    real_save = training._atomic_save

    def dying_save(obj, path):  # simulate SIGKILL right after the second checkpoint
        real_save(obj, path)
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(training, "_atomic_save", dying_save)
    with pytest.raises(KeyboardInterrupt):
        train("cnn1", dataset, tmp_path / "run.pt", epochs=6, **kwargs)
    assert (tmp_path / "run.checkpoint.pt").exists() and not (tmp_path / "run.pt").exists()
    monkeypatch.setattr(training, "_atomic_save", real_save)
    resumed = train("cnn1", dataset, tmp_path / "run.pt", epochs=6, history_path=tmp_path / "run.csv", **kwargs)
    assert not (tmp_path / "run.checkpoint.pt").exists()
    np.testing.assert_allclose(np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1)[:, 1],
                               np.loadtxt(tmp_path / "full.csv", delimiter=",", skiprows=1)[:, 1], rtol=1e-4)
    assert resumed["last_loss"] == pytest.approx(full["last_loss"], rel=1e-4)


def test_a_cosine_schedule_decays_the_rate_to_zero_over_the_epochs(dataset, tmp_path, monkeypatch):
    rates = []
    real_step = torch.optim.Adam.step

    def recording_step(self, *args, **kwargs):
        rates.append(self.param_groups[0]["lr"])
        return real_step(self, *args, **kwargs)

    monkeypatch.setattr(torch.optim.Adam, "step", recording_step)
    summary = train("cnn1", dataset, tmp_path / "m.pt", width=8, fc_out=64, batch_size=25, epochs=4, lr=1e-3,
                    lr_schedule="cosine", threads=1, progress=False)
    assert summary["lr_schedule"] == "cosine"
    # one step an epoch (25 samples, batch 25): lr * (1 + cos(pi * epoch / 4)) / 2
    np.testing.assert_allclose(rates, [1e-3 * (1 + np.cos(np.pi * k / 4)) / 2 for k in range(4)], rtol=1e-6)
    with pytest.raises(TrainingError, match=r"s/cnn1: unknown lr_schedule 'linear'"):
        train("cnn1", dataset, tmp_path / "x.pt", width=8, batch_size=5, epochs=1, lr=1e-3, lr_schedule="linear",
              scene="s", progress=False)


def test_exploding_loss_stops_with_a_clear_error(dataset, tmp_path):
    with pytest.raises(TrainingError, match=r"cnn1: loss .* above max_loss"):
        train("cnn1", dataset, tmp_path / "m.pt", width=8, fc_out=64, batch_size=5, epochs=2, lr=1e-3,
              max_loss=1e-3, scene="s", progress=False)


def test_nan_loss_stops_with_a_clear_error(dataset, tmp_path, monkeypatch):
    real_load = TrainingSet.load

    def poisoned(path):  # a NaN input poisons the forward pass, as a diverged network would
        data = real_load(path)
        data.coords[3] = np.nan
        return data

    monkeypatch.setattr(TrainingSet, "load", staticmethod(poisoned))
    with pytest.raises(TrainingError, match=r"s/cnn1: loss nan at epoch 1 is not finite"):
        train("cnn1", dataset, tmp_path / "m.pt", width=8, fc_out=64, batch_size=25, epochs=2, lr=1e-3,
              scene="s", progress=False)


@pytest.mark.parametrize("encoding", ["ldr", "log_hdr"])
def test_decode_inverts_encode_through_the_ldr_conversion(encoding):
    hdr = np.random.default_rng(1).uniform(0, 3, (8, 16, 3)).astype(np.float32)
    hdr[0, 0] = [0, 1e5, 65504]
    stored = encode(hdr, 0.5, encoding)
    unit = stored.astype(np.float32) / (255.0 if encoding == "ldr" else 1.0)
    back = decode(unit, 0.5, encoding)
    assert np.isfinite(back).all()
    diff = np.abs(to_ldr(back, 0.5).astype(int) - to_ldr(hdr, 0.5).astype(int))
    assert diff.max() <= (0 if encoding == "ldr" else 2)


@pytest.mark.parametrize("extent, offset", [(800.0, 0.0), (1.0, 0.0), (800.0, 1e6), (1.0, 1e5)])
def test_normalisation_keeps_precision(extent, offset):
    norm = Normalisation((0, 2), np.array([offset, offset]), np.array([extent / 2, extent / 2]))
    step = extent * 1e-4  # a tenth of a millimetre in a 1 m ROI
    a = norm(np.array([[offset, 0, offset], [offset + step, 0, offset]]))
    assert np.isclose(a[1, 0] - a[0, 0], 2e-4, rtol=1e-2)
    assert np.abs(norm(np.array([[offset + extent / 2, 0, offset - extent / 2]]))).max() == pytest.approx(1)


def test_box_downsample_averages_blocks():
    from probeinterp.core.panorama import box_downsample
    maps = np.arange(2 * 3 * 4 * 8, dtype=np.float32).reshape(2, 3, 4, 8)
    small = box_downsample(maps, 2)
    assert small.shape == (2, 3, 2, 4)
    assert small[0, 0, 0, 0] == pytest.approx(maps[0, 0, :2, :2].mean())
    assert box_downsample(maps.astype(np.uint8), 2).dtype == np.uint8
    with pytest.raises(ValueError, match="integer fraction"):
        box_downsample(maps, 3)


def test_a_smaller_map_variant_trains(dataset, tmp_path):
    from probeinterp.methods.cnn import CNNMethod
    train("cnn1", dataset, tmp_path / "v.pt", width=8, fc_out=32, batch_size=5, epochs=2, lr=1e-3, height=32,
          progress=False)
    assert CNNMethod.load(tmp_path / "v.pt").predict([3.0, 1.0, 4.0]).shape == (32, 64, 3)


def test_circular_longitude_padding_makes_the_networks_equivariant_to_a_longitude_roll():
    from probeinterp.methods.networks import LongitudeWrap, _conv3x3
    torch.manual_seed(0)
    x = torch.rand(2, 3, 32, 64)
    wrapped = LongitudeWrap()(x)
    assert wrapped.shape == (2, 3, 32, 66)  # latitude is zero-padded by the convolution itself
    torch.testing.assert_close(wrapped[..., 0], x[..., -1])  # left pad = the right edge
    torch.testing.assert_close(wrapped[..., -1], x[..., 0])
    probes, weights = torch.rand(2, 3, 3, 32, 64), torch.rand(2, 3)
    for padding, equivariant in (("circular", True), ("zeros", False)):
        model = build_model("cnn2", 32, width=8, fc_out=64, padding=padding).eval()
        # the weight branch's features are a grid of their own, not rolled: made constant in longitude here
        torch.nn.init.zeros_(model.weights_fc[-2].weight)
        torch.nn.init.zeros_(model.weights_fc[-2].bias)
        rolled = probes.roll(32, dims=-1)  # by one cell of the 1 x 2 base grid, so every max-pool commutes
        with torch.inference_mode():
            out, out_rolled = model(probes, weights), model(rolled, weights)
        assert out.std() > 0
        assert torch.allclose(out_rolled, out.roll(32, dims=-1), atol=1e-6) == equivariant, padding
    conv = torch.nn.Sequential(*_conv3x3(3, 4, "circular"))
    bottom_row = torch.zeros(1, 3, 32, 64)
    bottom_row[..., -1, :] = 1.0
    with torch.inference_mode():
        change = conv(bottom_row) - conv(torch.zeros(1, 3, 32, 64))
    assert change[..., -2:, :].abs().sum() > 0 and (change[..., :-2, :] == 0).all()  # no wrap over the poles


def test_circular_padding_survives_batch_norm_folding_and_a_round_trip_through_a_model_file(dataset, tmp_path):
    from probeinterp.learning.training import train
    from probeinterp.methods.cnn import CNNMethod
    from probeinterp.methods.inference import optimise_for_inference
    train("cnn1", dataset, tmp_path / "cnn1.pt", width=8, fc_out=64, batch_size=5, epochs=2, lr=1e-3,
          padding="circular", progress=False)
    method = CNNMethod.load(tmp_path / "cnn1.pt")
    assert method.settings["padding"] == "circular"
    inputs = method.prepare([3.0, 1.0, 4.0])
    with torch.inference_mode():
        reference = method.model(*inputs)
        folded, _ = optimise_for_inference(method.model, bf16=False)
        torch.testing.assert_close(folded(*inputs), reference, rtol=1e-4, atol=1e-5)


def _add_probe_geometry(probes_dir):
    """Give the fixture's probe panoramas a geometry: each sees a sphere of radius 5 m around itself."""
    from probeinterp.core.panorama import pixel_directions, read_exr, write_exr
    for path in sorted(probes_dir.glob("*.exr")):
        rgb, position = read_exr(path)
        directions = pixel_directions(*rgb.shape[:2])
        write_exr(path, rgb, position, np.full(rgb.shape[:2], 5.0, np.float32), -directions)


def test_cnn3_trains_on_the_warps_of_its_probes_and_predicts_anywhere(dataset, tmp_path):
    from probeinterp.learning.dataset import pack_reprojected
    from probeinterp.learning.training import TrainingError
    from probeinterp.methods.cnn import CNNMethod, CorrectionOverWarp
    from probeinterp.methods.reproject import feature_channels
    from probeinterp.scene.triangulation import Triangulation
    _add_probe_geometry(tmp_path / "probes")
    with np.load(dataset) as data:
        triangulation = Triangulation(data["probe_ids"].tolist(), data["probe_positions"], data["probe_simplices"])
    summary = pack_reprojected(dataset, tmp_path / "probes", triangulation, tmp_path / "warps.npz")
    assert summary["samples"] == 25 and summary["channels"] == feature_channels(3)
    train("cnn3", dataset, tmp_path / "cnn3.pt", width=4, batch_size=5, epochs=30, lr=2e-3, loss="mse+gradient", loss_weight=0.5,
          reprojected_path=tmp_path / "warps.npz", threads=1, history_path=tmp_path / "h.csv", progress=False)
    history = np.loadtxt(tmp_path / "h.csv", delimiter=",", skiprows=1)
    assert history[-1, 1] < 0.8 * history[0, 1]
    method = CNNMethod.load(tmp_path / "cnn3.pt")
    assert method.predict([3.0, 1.0, 4.0]).shape == (32, 64, 3)
    # its warp (Dr.Jit) and its network (torch) take turns on the cores: torch runs on one thread in its calls
    threads_seen = []
    method.model.register_forward_pre_hook(lambda module, args: threads_seen.append(torch.get_num_threads()))
    with torch_threads(2):
        method.run(method.prepare([3.0, 1.0, 4.0]))
        assert threads_seen == [1] and torch.get_num_threads() == 2
    twin = timing_twin(method, 64)
    assert twin.run(twin.prepare([3.0, 1.0, 4.0])).shape == (1, 3, 64, 128)
    # the twins of the plain and the optimised model, and of the reprojection itself, build one warp between them
    shared = {}
    twins = [timing_twin(m, 64, shared=shared) for m in (method, CNNMethod.load(tmp_path / "cnn3.pt", fast=True))]
    assert len(shared) == 1 and twins[0].reprojection is twins[1].reprojection
    assert timing_twin(method.reprojection, 64, shared=shared) is twins[0].reprojection
    assert twins[1].run(twins[1].prepare([3.0, 1.0, 4.0])).shape == (1, 3, 64, 128)
    # at the display size, the trained network's correction over the warp's twin; over its own warp, the network
    same_size = CorrectionOverWarp(method, method.reprojection)
    torch.testing.assert_close(same_size.run(same_size.prepare([3.0, 1.0, 4.0])),
                               method.run(method.prepare([3.0, 1.0, 4.0])), atol=1e-6, rtol=0)
    fast = CNNMethod.load(tmp_path / "cnn3.pt", fast=True)
    display = display_twin(fast, 64, shared)
    assert display.base is fast and display.display is twins[1].reprojection  # the warp the twins share
    output = display.run(display.prepare([3.0, 1.0, 4.0]))
    assert output.shape == (1, 3, 64, 128) and display.map_height == 64 and TIMING_ONLY in display.inputs_label
    assert display.variant.startswith("optimised") and "correction at 64x32" in display.variant
    with np.load(tmp_path / "warps.npz") as packed:
        np.savez(tmp_path / "short.npz", **{k: packed[k][:-1] if k in ("features", "names") else packed[k]
                                            for k in packed.files})
    with pytest.raises(TrainingError, match="short.npz.*re-run its packing"):
        train("cnn3", dataset, tmp_path / "x.pt", width=4, batch_size=5, epochs=1, lr=2e-3,
              reprojected_path=tmp_path / "short.npz", threads=1, progress=False)


@pytest.mark.parametrize("dimension", [2, 3])
def test_cnn2_encoding_each_probe_of_a_batch_once_gives_the_same_maps_and_gradients(dimension):
    """For a triangle's 3 probes and a tetrahedron's 4."""
    torch.manual_seed(0)
    model = build_model("cnn2", 32, width=8, fc_out=64, in_features=dimension)
    assert model.probes == dimension + 1
    probe_maps = torch.rand(5, 3, 32, 64)
    simplices = torch.tensor([[0, 1, 2, 3], [2, 1, 0, 4], [3, 4, 0, 1], [0, 1, 2, 3]])[:, : dimension + 1]  # repeats
    weights = torch.softmax(torch.rand(4, dimension + 1), dim=1)
    shared = model.forward_indexed(probe_maps, simplices, weights)
    shared.square().mean().backward()
    shared_grads = [p.grad.clone() for p in model.parameters()]
    model.zero_grad()
    plain = model(probe_maps[simplices], weights)
    plain.square().mean().backward()
    torch.testing.assert_close(shared, plain, rtol=1e-5, atol=1e-6)
    for a, p in zip(shared_grads, model.parameters()):
        torch.testing.assert_close(a, p.grad, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("stages", [3, 5])
def test_fewer_stages_give_a_finer_base_grid_and_the_same_map_size(stages):
    cnn1 = build_model("cnn1", 64, width=8, fc_out=128 * 2 ** (2 * (5 - stages)) // 4, stages=stages)
    assert cnn1.base[1:] == (64 // 2**stages, 128 // 2**stages)
    assert cnn1(torch.zeros(2, 2)).shape == (2, 3, 64, 128)
    cnn2 = build_model("cnn2", 64, width=8, fc_out=cnn1.base[1] * cnn1.base[2] * 2, stages=stages)
    assert sum(isinstance(m, torch.nn.MaxPool2d) for m in cnn2.encoder) == stages
    assert cnn2(torch.rand(2, 3, 3, 64, 128), torch.full((2, 3), 1 / 3)).shape == (2, 3, 64, 128)


def test_stages_beyond_the_papers_or_a_map_too_small_are_named():
    with pytest.raises(ValueError, match="stages 6 must be within 1..5"):
        build_model("cnn1", 64, width=8, fc_out=64, stages=6)
    with pytest.raises(ValueError, match="map height 48 must be a multiple of 32"):
        build_model("cnn2", 48, width=8, fc_out=64, stages=5)
    with pytest.raises(ValueError, match="cnn3 has no option stages"):
        build_model("cnn3", 32, width=8, fc_out=64, stages=3)


def test_a_residual_cnn2_starts_as_the_idw_blend_of_its_probes_and_keeps_its_detail():
    model = build_model("cnn2_residual", 32, width=8, fc_out=64)
    probes = torch.rand(4, 3, 3, 32, 64)  # noise: the most detail a map can have
    weights = torch.softmax(torch.rand(4, 3), dim=1)
    blend = (weights[:, :, None, None, None] * probes).sum(dim=1)
    torch.testing.assert_close(model(probes, weights), blend)
    indexed = model.forward_indexed(probes.flatten(0, 1), torch.arange(12).reshape(4, 3), weights)
    torch.testing.assert_close(indexed, blend)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_papers_cnn2_starts_from_an_output_that_depends_on_its_probes(seed):
    # at the default config's size: under torch's default initialisation the output changed by 4e-4 of its
    # mean or less (or was zero) when the probes turned upside down, and training found the mean map (He
    # initialisation, networks.CNN2)
    torch.manual_seed(seed)
    model = build_model("cnn2", 64, width=24, fc_out=384)
    weights = torch.softmax(torch.rand(4, 3), dim=1)
    ramp = torch.linspace(0, 1, 64)[:, None].expand(4, 3, 3, 64, 128)
    with torch.no_grad():
        upright, flipped = model(ramp, weights), model(ramp.flip(-2), weights)
    assert (upright - flipped).abs().mean() > 0.1 * upright.abs().mean()


def test_a_residual_cnn2_trains_and_predicts_through_its_model_file(dataset, tmp_path):
    from probeinterp.methods.cnn import CNNMethod
    summary = train("cnn2_residual", dataset, tmp_path / "cnn2r.pt", width=8, fc_out=64, batch_size=5, epochs=3,
                    lr=1e-3, threads=1, progress=False, stages=4)
    assert summary["architecture"] == {"stages": 4}
    method = CNNMethod.load(tmp_path / "cnn2r.pt")
    assert method.model.residual and method.predict(np.zeros(3)).shape == (H, 2 * H, 3)


@pytest.mark.parametrize("loss", ["mse+gradient", "mse+ssim"])
def test_a_term_against_blur_changes_training_and_the_reported_loss_stays_the_mse(dataset, tmp_path, loss):
    common = dict(width=8, fc_out=64, batch_size=5, epochs=2, lr=2e-3, threads=1, progress=False)
    plain = train("cnn1", dataset, tmp_path / "plain.pt", **common)
    blurless = train("cnn1", dataset, tmp_path / "b.pt", loss=loss, loss_weight=0.5, **common)
    assert blurless["loss"] == loss and np.isfinite(blurless["last_loss"])
    assert blurless["last_loss"] != plain["last_loss"]
    assert blurless["last_loss"] < 255.0**2  # the MSE's 0-255 scale, not an SSIM in [0, 1]


def test_an_unknown_loss_or_patience_without_validation_is_named(dataset, tmp_path):
    common = dict(width=8, fc_out=64, batch_size=5, epochs=2, lr=2e-3, progress=False, scene="s")
    with pytest.raises(TrainingError, match="unknown training loss 'l1'"):
        train("cnn1", dataset, tmp_path / "a.pt", loss="l1", **common)
    with pytest.raises(TrainingError, match="patience 3 needs a validation split"):
        train("cnn1", dataset, tmp_path / "a.pt", patience=3, **common)


def test_early_stopping_keeps_the_best_validation_epoch(dataset, tmp_path):
    summary = train("cnn1", dataset, tmp_path / "cnn1.pt", width=8, fc_out=64, batch_size=5, epochs=200, lr=2e-2,
                    validation=0.2, patience=3, threads=1, progress=False, history_path=tmp_path / "h.csv")
    history = pd.read_csv(tmp_path / "h.csv")
    assert summary["validation_samples"] == 5 and summary["epochs_trained"] == len(history) < 200
    best = history.loc[history["val_loss"].idxmin()]
    assert summary["best_epoch"] == best["epoch"] == len(history) - 3
    assert summary["best_val_loss"] == pytest.approx(best["val_loss"], rel=1e-4)


def test_the_validation_split_is_seeded_disjoint_and_never_empty():
    from probeinterp.learning.training import validation_split
    train_index, val_index = validation_split(25, 0.2, seed=1)
    assert len(val_index) == 5 and not set(train_index) & set(val_index) and len(train_index) == 20
    np.testing.assert_array_equal(validation_split(25, 0.2, seed=1)[1], val_index)
    assert len(validation_split(3, 0.01, seed=0)[1]) == 1 and len(validation_split(2, 0.5, seed=0)[0]) == 1
    np.testing.assert_array_equal(validation_split(7, 0.0, seed=0)[0], np.arange(7))


def test_torch_threads_sets_the_count_inside_and_restores_it_after_an_error():
    with torch_threads(3):
        before = torch.get_num_threads()
        with pytest.raises(RuntimeError, match="inside"):
            with torch_threads(1):
                assert torch.get_num_threads() == 1
                raise RuntimeError("inside")
        assert torch.get_num_threads() == before == 3
        with torch_threads(None):  # unchanged
            assert torch.get_num_threads() == 3
