import time

import numpy as np
import pandas as pd
import pytest
import torch
from torch.fx.experimental.optimization import fuse

from probeinterp.core.panorama import direction_to_pixel, to_ldr
from probeinterp.evaluation.metrics import bootstrap_mean, flip_map, mse
from probeinterp.evaluation.render_loop import MirrorSphereView, frame_changes, path_through, run_loop
from probeinterp.evaluation.tables import pareto_front
from probeinterp.evaluation.timing import time_method, timing_twin
from probeinterp.learning.training import train
from probeinterp.methods.cnn import CNNMethod
from probeinterp.methods.inference import optimise_for_inference, reduced_precision_error
from probeinterp.methods.probes import ProbeBlend
from probeinterp.scene.triangulation import Triangulation

PROBES = {"P0": np.array([0.0, 0.0]), "P1": np.array([10.0, 0.0]), "P2": np.array([0.0, 10.0]),
          "P3": np.array([10.0, 10.0])}


def constant_maps(values) -> np.ndarray:
    return np.stack([np.full((8, 16, 3), v, np.float32) for v in values])


@pytest.fixture
def blends():
    tri = Triangulation.build(PROBES)
    maps = constant_maps([0.1, 0.4, 0.7, 1.0])
    return {name: ProbeBlend(name, maps, tri) for name in ("idw", "barycentric", "nearest")}


@pytest.mark.parametrize("name", ["idw", "barycentric", "nearest"])
def test_every_probe_method_reproduces_a_probe_at_its_position(blends, name):
    np.testing.assert_allclose(blends[name].predict([10.0, 1.0, 0.0]), 0.4, rtol=1e-6)


def test_blends_are_convex_combinations(blends):
    for method in blends.values():
        value = method.predict([3.0, 1.0, 4.0])
        assert 0.1 <= value.min() and value.max() <= 1.0


def test_a_blend_is_the_weighted_sum_of_its_probes_in_float32_and_leaves_them_untouched():
    maps = np.random.default_rng(0).uniform(0, 50, (4, 8, 16, 3)).astype(np.float32)
    blend = ProbeBlend("idw", maps.copy(), Triangulation.build(PROBES))
    indices, weights = np.array([3, 0, 2]), np.array([0.5, 0.3, 0.2])
    result = blend.run((indices, weights))
    assert result.dtype == np.float32 and (blend.probe_maps == maps).all()
    np.testing.assert_allclose(result, np.einsum("k,k...->...", weights, maps[indices].astype(np.float64)), rtol=1e-6)


def test_trained_cnn_loads_with_everything_it_needs(dataset, tmp_path):
    for name in ("cnn1", "cnn2"):
        train(name, dataset, tmp_path / f"{name}.pt", width=8, fc_out=64, batch_size=5, epochs=2, lr=1e-3,
              progress=False)
        method = CNNMethod.load(tmp_path / f"{name}.pt")
        hdr = method.predict([3.0, 1.0, 4.0])
        assert hdr.shape == (32, 64, 3) and np.isfinite(hdr).all()
        output = method.run(method.prepare([3.0, 1.0, 4.0]))
        # the same map both ways, but for a value within float32 error of a half level (rounded in float32
        # here and after a float64 decode and re-encode there): at most 1 level, at a few pixels in 10^3
        both_ways = to_ldr(hdr).astype(int) - method.to_image(output, method.exposure).astype(int)
        assert np.abs(both_ways).max() <= 1 and np.count_nonzero(both_ways) <= both_ways.size // 1000
        fast = CNNMethod.load(tmp_path / f"{name}.pt", fast=True)
        fast_ldr = fast.to_image(fast.run(fast.prepare([3.0, 1.0, 4.0])), fast.exposure)
        diff = np.abs(fast_ldr.astype(int) - to_ldr(hdr).astype(int))
        assert diff.mean() <= 1.0 and diff.max() <= 16  # inference.BF16_TOLERANCE, or fp32 kept
        twin = timing_twin(method, 64)
        assert twin.run(twin.prepare([3.0, 1.0, 4.0])).shape == (1, 3, 64, 128)
        assert timing_twin(fast, 64).dtype == fast.dtype  # a timing twin inherits the bf16 decision


def _ldr(output: torch.Tensor) -> np.ndarray:
    return (output.float().clamp(0, 1) * 255).round().to(torch.uint8).numpy()


def test_a_refused_bf16_check_leaves_the_fp32_weights_bit_identical(monkeypatch):
    import probeinterp.methods.inference as inference
    from probeinterp.methods.registry import build_model
    torch.manual_seed(0)
    model = build_model("cnn1", 32, 8, 64).eval()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    example = (torch.rand(4, 2),)
    monkeypatch.setattr(inference, "BF16_TOLERANCE", (0.0, 0.0))
    kept, dtype = optimise_for_inference(model, (example, _ldr))
    assert dtype == torch.float32
    for key, value in model.state_dict().items():
        assert torch.equal(value, before[key]), key
    folded = fuse(model).to(memory_format=torch.channels_last).state_dict()
    for key, value in kept.state_dict().items():
        assert torch.equal(value, folded[key]), key  # not rounded to bf16 by the trial
    # the kept (folded) model computes what the original does, to fp32 rounding, not bf16's
    with torch.inference_mode():
        torch.testing.assert_close(kept(*example), model(*example), rtol=1e-5, atol=1e-6)


def test_bf16_error_is_measured_on_ldr_images():
    from probeinterp.methods.registry import build_model
    torch.manual_seed(1)
    model = build_model("cnn1", 32, 8, 64).eval()
    example = (torch.rand(3, 2),)
    mean, worst = reduced_precision_error(model, example, _ldr, torch.bfloat16)
    assert 0 < mean <= worst <= 255  # bf16 moves some pixels of an untrained network by whole levels
    assert worst == int(worst)  # differences of LDR images, not of raw outputs


def test_folding_batch_norm_keeps_the_output():
    from probeinterp.methods.registry import build_model
    torch.manual_seed(0)
    model = build_model("cnn1", 32, 8, 64)
    model.train()
    model(torch.rand(8, 2))  # give the batch-norm layers non-trivial running statistics
    model.eval()
    x = torch.rand(3, 2)
    with torch.inference_mode():
        reference = model(x)
        fused, _ = optimise_for_inference(model, bf16=False)
        torch.testing.assert_close(fused(x), reference, rtol=1e-4, atol=1e-5)


def test_mse_and_flip_known_values():
    a = np.zeros((8, 16, 3), np.uint8)
    b = np.full((8, 16, 3), 10, np.uint8)
    assert mse(a, b) == 100.0 and mse(a, a) == 0.0
    error, mean = flip_map(a, a)
    assert mean == 0.0 and error.shape == (8, 16)
    assert flip_map(a, b)[1] > 0


@pytest.mark.parametrize("radiance", [0.0, 1e5])
def test_hdr_extremes_stay_finite_through_every_metric(radiance):
    hdr = np.full((16, 32, 3), radiance, np.float32)
    other = np.full((16, 32, 3), 0.5, np.float32)
    ldr, ref = to_ldr(hdr), to_ldr(other)
    assert np.isfinite(mse(ref, ldr)) and np.isfinite(flip_map(ref, ldr)[1])


def test_bootstrap_interval_brackets_the_mean():
    values = np.random.default_rng(1).normal(10, 2, 50)
    mean, low, high = bootstrap_mean(values, 500)
    assert low < mean < high and mean == pytest.approx(values.mean())
    assert bootstrap_mean(np.array([3.0]), 500) == (3.0, 3.0, 3.0)


def test_pareto_front():
    frame = pd.DataFrame({"t": [1, 2, 3, 2.5], "e": [10, 5, 1, 6]})
    assert pareto_front(frame, "t", "e").tolist() == [True, True, True, False]


def test_path_is_evenly_spaced_through_its_points():
    path = path_through([np.array([0.0, 1, 0]), np.array([10.0, 1, 0]), np.array([10.0, 1, 10])], 21)
    np.testing.assert_allclose(path[0], [0, 1, 0])
    np.testing.assert_allclose(path[-1], [10, 1, 10])
    np.testing.assert_allclose(np.linalg.norm(np.diff(path, axis=0), axis=1), 1.0)


def test_mirror_sphere_centre_reflects_back_towards_the_camera():
    env = np.zeros((16, 32, 3), np.uint8)
    row, col = direction_to_pixel((0, 0, -1), 16, 32)
    env[row, col] = 255
    view = MirrorSphereView(33, 16, np.zeros((16, 32, 3), np.uint8))
    assert view.shade(env)[16, 16].tolist() == [255, 255, 255]


def test_nearest_probe_popping_shows_as_a_spike(blends):
    path = path_through([np.array([1.0, 1, 1]), np.array([9.0, 1, 1])], 40)
    view = MirrorSphereView(16, 8, np.zeros((8, 16, 3), np.uint8))
    _, nearest_maps, _ = run_loop(blends["nearest"], path, view, 0.0)
    _, idw_maps, _ = run_loop(blends["idw"], path, view, 0.0)
    nearest, idw = frame_changes(nearest_maps), frame_changes(idw_maps)
    assert nearest.max() > 5 * idw.max()
    assert (nearest > 0).sum() == 1  # one switch from P0 to P1, nothing in between


def test_time_method_reports_both_times(blends):
    times = time_method(blends["idw"], np.array([[3.0, 1, 4], [4.0, 1, 3]]), 5, 0.0)
    assert 0 < times["predict_ms"] <= times["total_ms"]


def test_timing_rows_label_full_size_twins(blends):
    from probeinterp.evaluation.timing import timing_rows
    rows = timing_rows("s", [blends["idw"]], np.array([[3.0, 1, 4]]), 0.0, repeats=3, full_height=32,
                       full_repeats=2)
    assert [(r["map_size"], r["weights"], r["repeats"]) for r in rows] == [
        ("16x8", "captured probes", 3), ("64x32", "synthetic probes (timing only)", 2)]
    # IDW timed again beside every row at its size: here IDW against itself, the ratio's noise
    assert all(r["idw_total_ms"] > 0 and r["total_vs_idw"] == r["total_ms"] / r["idw_total_ms"] for r in rows)


def test_inference_benchmark_times_all_three_backends(dataset, tmp_path):
    from probeinterp.evaluation.bench import inference_times
    train("cnn1", dataset, tmp_path / "m.pt", width=8, fc_out=64, batch_size=5, epochs=1, lr=1e-3, progress=False)
    times = inference_times(str(tmp_path / "m.pt"), 32, repeats=2)
    assert "torch fp32 eager" in times and "onnxruntime fp32" in times and len(times) == 3
    assert all(ms > 0 for ms in times.values())


class _NoisyRenderer:
    """A fake renderer: a uniform image whose level grows 2 per metre along x, plus Gaussian noise
    (sigma 5 levels) drawn from the seed, in linear units that to_ldr maps back to those levels."""

    def render(self, position, seed=0):
        level = 60 + 2 * position[0] + np.random.default_rng(seed).normal(0, 5, (16, 32, 3))
        return ((np.clip(level, 0, 255) / 255 + 0.055) / 1.055) ** 2.4  # inverse sRGB


def test_render_noise_is_taken_out_of_the_ground_truth_frame_change():
    from probeinterp.evaluation.render_loop import denoised, render_again, render_noise
    from probeinterp.methods.realtime import RealtimeProbe
    probe = RealtimeProbe(_NoisyRenderer())
    path = np.stack([np.arange(12.0), np.zeros(12), np.zeros(12)], axis=1)
    maps = [probe.to_image(probe.run(p), 0.0) for p in path]
    raw = frame_changes(maps)
    noise = render_noise(maps[::3], render_again(probe, path, 0.0)[::3])
    assert noise == pytest.approx(5 * np.sqrt(2), rel=0.05)  # two independent renders of one position
    assert raw.mean() == pytest.approx(np.sqrt(2**2 + 50), rel=0.05)  # signal and noise in quadrature
    assert denoised(raw, noise).mean() == pytest.approx(2.0, rel=0.25)  # the 2 levels a frame that are real
    assert (denoised(np.array([1.0]), 3.0) == 0).all()


def test_smoothness_scores_only_the_changes_between_frames_clear_of_objects():
    """A path through an object: a method that jumps there alone (where the truth shows the object's
    inside) is not charged for it, and its jump outside is; the figure's changes are NaN inside."""
    from probeinterp.evaluation.render_loop import measure
    from probeinterp.methods.protocol import HdrMethod
    from probeinterp.methods.realtime import RealtimeProbe

    class JumpsAt(HdrMethod):
        def __init__(self, frames):
            self.name, self.frames = "jumps", frames

        def prepare(self, position):
            return position

        def run(self, position):
            level = 60 + 2 * position[0] + (100 if round(position[0]) in self.frames else 0)
            return np.full((16, 32, 3), ((level / 255 + 0.055) / 1.055) ** 2.4, np.float32)

    path = np.stack([np.arange(12.0), np.zeros(12), np.zeros(12)], axis=1)
    free = np.ones(12, dtype=bool)
    free[5:7] = False  # frames 5 and 6 inside an object: changes 4->5, 5->6 and 6->7 are not scored
    for frames, charged in (({5, 6}, False), ({9}, True)):
        _, rows, changes, _, _ = measure("s", {"jumps": JumpsAt(frames)}, RealtimeProbe(_NoisyRenderer()), path, 0.0,
                                         17, free=free)
        row = next(r for r in rows if r["method"] == "jumps")
        assert row["changes_inside_objects"] == 3 and np.isnan(changes["jumps"][4:7]).all()
        assert (row["max_excess"] > 50) == charged, row


def test_smoothness_has_a_noise_floor_row_from_a_second_render_of_the_truth():
    """The truth rendered again along the path, scored like a method: its changes denoised as the truth's are,
    noise alone moves its excess by about a level here (a real change of 2 levels a frame under noise of 7), far
    below a real jump and below the 5.4 its raw changes would show; the truth's own excess is 0, and the floor
    is a table row, not a curve of the figure."""
    from probeinterp.core.names import NOISE_FLOOR
    from probeinterp.evaluation.render_loop import measure
    from probeinterp.methods.realtime import RealtimeProbe
    path = np.stack([np.arange(12.0), np.zeros(12), np.zeros(12)], axis=1)
    _, rows, changes, _, _ = measure("s", {}, RealtimeProbe(_NoisyRenderer()), path, 0.0, 17)
    by_method = {row["method"]: row for row in rows}
    assert set(by_method) == {"realtime_probe", NOISE_FLOOR} and NOISE_FLOOR not in changes
    assert by_method["realtime_probe"]["max_excess"] == 0
    floor = by_method[NOISE_FLOOR]
    assert floor["ground_truth_noise"] == pytest.approx(5 * np.sqrt(2), rel=0.05)
    assert 0 < floor["max_excess"] < 4 and abs(floor["mean_excess"]) < 1, floor


def test_repeat_render_is_found_by_position_and_a_missing_one_is_named(tmp_path):
    from probeinterp.core.panorama import write_exr
    from probeinterp.methods.repeat import RepeatRender
    write_exr(tmp_path / "H000.exr", np.full((8, 16, 3), 0.25, np.float32), [123.456789, 1.0, -0.1])
    write_exr(tmp_path / "H001.exr", np.full((8, 16, 3), 0.75, np.float32), [3.0, 1.0, 4.0])
    repeat = RepeatRender(tmp_path)
    assert repeat.predict(np.array([123.456789, 1.0, -0.1]))[0, 0, 0] == 0.25  # float32 header, float64 query
    assert repeat.predict([3.0, 1.0, 4.0])[0, 0, 0] == 0.75
    with pytest.raises(KeyError, match=str(tmp_path)):
        repeat.predict([3.0, 1.0, 4.1])


def test_paired_difference_counts_only_points_beyond_the_noise_floor():
    from probeinterp.evaluation.evaluate import paired_difference
    values = pd.DataFrame({"idw": [10.0, 10.0, 10.0, 10.0], "cnn1": [5.0, 9.5, 12.0, 14.0]})
    floor = pd.Series([1.0, 1.0, 1.0, 1.0])
    result = paired_difference(values, "cnn1", floor, 500)
    assert result["vs_idw_mean"] == pytest.approx(0.125)
    assert result["points_better"] == 1 and result["points_worse"] == 2  # -0.5 is within the floor
    assert result["vs_idw_ci95_low"] < 0.125 < result["vs_idw_ci95_high"]
    assert paired_difference(values, "cnn1", None, 500)["points_better"] == 2


def test_rough_sphere_of_a_constant_world_is_that_constant_and_a_bright_spot_spreads(blends):
    from probeinterp.evaluation.render_loop import RoughSphereView, run_rough_loop
    background = np.zeros((8, 16, 3), np.uint8)
    constant = np.full((16, 32, 3), 0.3, np.float32)
    view = RoughSphereView(33, 16, background, 0.5, [0.0, 0.5, 1.0])
    frame = view.shade_radiance(constant, 0.0)
    assert (frame[view.inside] == to_ldr(constant[:1, :1], 0.0)[0, 0]).all()
    # a bright texel behind the camera: the mirror shows it at the centre pixel only, the rough sphere around it
    spot = np.zeros((16, 32, 3), np.float32)
    spot[direction_to_pixel((0, 0, -1), 16, 32)] = 50.0
    mirror = MirrorSphereView(33, 16, background).shade(to_ldr(spot, 0.0))
    rough = view.shade_radiance(spot, 0.0)
    assert (rough[view.inside].max(axis=1) > 0).sum() > 4 * (mirror[view.inside].max(axis=1) > 0).sum()
    fps, frames = run_rough_loop(blends["idw"], np.array([[3.0, 1, 4], [4.0, 1, 3]]), view, 0.0)
    assert fps > 0 and len(frames) == 2 and frames[0].shape == (33, 33, 3)


class SleepingMethod:
    """A method whose prediction sleeps `seconds` and is logged by name into `calls`: what timing sees of one."""

    def __init__(self, name="slow", seconds=0.0, calls=None):
        self.name, self.seconds, self.calls = name, seconds, calls if calls is not None else []

    def prepare(self, position):
        return position

    def run(self, prepared):
        self.calls.append(self.name)
        time.sleep(self.seconds)
        return np.zeros((2, 4, 3), np.float32)

    def to_image(self, output, exposure):
        return output


def test_a_timing_cap_stops_a_slow_method_early_but_never_below_the_minimum(blends):
    from probeinterp.evaluation.timing import MIN_TIMED_REPEATS
    slow = SleepingMethod(seconds=0.002)
    positions = np.array([[3.0, 1, 4]])
    assert time_method(slow, positions, 200, 0.0, max_seconds=0.001)["repeats"] == MIN_TIMED_REPEATS
    capped = time_method(slow, positions, 200, 0.0, max_seconds=0.05)
    assert MIN_TIMED_REPEATS < capped["repeats"] < 200 and capped["total_ms"] >= 2.0
    assert time_method(blends["idw"], positions, 7, 0.0, max_seconds=10.0)["repeats"] == 7


def test_methods_timed_together_take_turns_in_blocks_each_to_its_own_repeats(monkeypatch):
    from probeinterp.evaluation import timing
    calls = []
    fast, slow = SleepingMethod("fast", calls=calls), SleepingMethod("slow", 0.002, calls)
    positions = np.array([[3.0, 1, 4], [3.5, 1, 4], [4.0, 1, 3]])
    monkeypatch.setattr(timing, "SPIN_SETTLE_S", 0.0)  # no untimed calls between turns: the turns alone
    times = timing.time_methods([(slow, 12), (fast, 30)], positions, 0.0)
    assert [t["repeats"] for t in times] == [12, 30]
    block = timing.TIMING_BLOCK
    turns = calls[6:]  # after three warm-up calls each
    assert turns == ["slow"] * block + ["fast"] * block + ["slow"] * (12 - block) + ["fast"] * (30 - block)
    assert times[0]["total_ms"] >= 2.0 > times[1]["total_ms"]
    capped = timing.time_methods([(slow, 200), (fast, 200)], positions, 0.0, max_seconds=0.001)
    assert capped[0]["repeats"] == timing.MIN_TIMED_REPEATS and capped[1]["repeats"] >= timing.MIN_TIMED_REPEATS

    # each turn begins with untimed calls for SPIN_SETTLE_S, which count in no repeat
    monkeypatch.setattr(timing, "SPIN_SETTLE_S", 0.01)
    calls.clear()
    settled = timing.time_methods([(slow, 12), (fast, 30)], positions, 0.0)
    assert [t["repeats"] for t in settled] == [12, 30]
    assert calls.count("slow") >= 3 + 12 + 2 * 4  # two turns of at least 10 ms of 2 ms calls
    calls.clear()
    timing.time_methods([(slow, 12)], positions, 0.0)  # alone: nothing to settle from
    assert len(calls) == 3 + 12


def test_sharpness_is_one_for_the_truth_below_one_for_a_blur_and_zero_for_a_uniform_map():
    from scipy.ndimage import uniform_filter

    from probeinterp.evaluation.metrics import sharpness
    rng = np.random.default_rng(0)
    truth = rng.integers(0, 256, (32, 64, 3)).astype(np.uint8)
    blurred = uniform_filter(truth.astype(np.float64), size=(5, 5, 1)).round().astype(np.uint8)
    assert sharpness(truth, truth) == 1.0
    assert 0 < sharpness(truth, blurred) < 0.5
    assert sharpness(truth, np.full_like(truth, 128)) == 0.0
    assert np.isnan(sharpness(np.full_like(truth, 255), truth))  # no detail to compare with
    assert sharpness(blurred, truth) > 1  # noisier than its reference


def test_a_larger_prediction_is_scored_box_filtered_to_the_truths_size_in_radiance():
    from probeinterp.evaluation.evaluate import score

    truth = np.random.default_rng(0).uniform(0.1, 2.0, (8, 16, 3)).astype(np.float32)
    detail = np.tile(np.array([[1.0, -1.0], [-1.0, 1.0]], np.float32)[..., None], (8, 16, 1)) * 0.05
    larger = truth.repeat(2, axis=0).repeat(2, axis=1) + detail  # each 2 x 2 block averages to the truth
    scores = score(truth, larger, 1.0, lambda reference, test: 0.0)
    assert scores["mse"] == 0.0 and scores["flip"] == 0.0
    smaller = truth.reshape(4, 2, 8, 2, 3).mean(axis=(1, 3))
    assert score(truth, smaller, 1.0, lambda reference, test: 0.0)["mse"] > 0  # repeated up, as before


def test_timing_rows_time_the_optimised_cnn1_beside_every_row(blends, dataset, tmp_path):
    from probeinterp.evaluation.timing import timing_rows
    from probeinterp.methods.cnn import CNNMethod
    train("cnn1", dataset, tmp_path / "m.pt", width=8, fc_out=64, batch_size=5, epochs=1, lr=1e-3, progress=False)
    plain, fast = CNNMethod.load(tmp_path / "m.pt"), CNNMethod.load(tmp_path / "m.pt", fast=True)
    rows = timing_rows("s", [blends["idw"], plain, fast], np.array([[3.0, 1, 4]]), 0.0, repeats=3,
                       full_height=32, full_repeats=2)
    assert [(r["method"], r["variant"], r["map_size"]) for r in rows] == [
        ("idw", "numpy fp32", "16x8"), ("idw", "numpy fp32", "64x32"), ("cnn1", plain.variant, "64x32"),
        ("cnn1", fast.variant, "64x32")]
    # the fp32 network is not the baseline: the optimised one is, timed at each row's size; at 16 x 8 (the
    # blends' own) its five x2 stages cannot run, so that row has no ratio to it
    assert np.isnan(rows[0]["cnn1_total_ms"]) and np.isnan(rows[0]["total_vs_cnn1"])
    assert all(r["cnn1_total_ms"] > 0 and r["total_vs_cnn1"] == r["total_ms"] / r["cnn1_total_ms"] for r in rows[1:])
    assert all(r["total_vs_idw"] == r["total_ms"] / r["idw_total_ms"] for r in rows)
