"""Benchmarks that print numbers: training throughput of the CNNs under the options that might help,
inference of a trained model in torch and ONNX Runtime, and the depth-aware warp against the IDW blend and
CNN1 on a scene's captured probes (`probeinterp bench-warp results/<scene> --height 64 256`).

Run: `python -m probeinterp.evaluation.bench --height 64 --width 32 --batch 8 16 32 --threads 1 2` (ratios
within one run are what to compare on a shared machine; absolute times vary).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from torch import nn

from ..core.device import device_name, has_bf16_units
from ..core.names import CNN1, IDW, MODELS, REPROJECT
from ..methods.networks import parameter_count
from ..methods.registry import build_model, model_entry


def train_throughput(model_name: str, height: int, width: int, fc_out: int, batch: int, *, channels_last: bool,
                     bf16: bool, compile_model: bool, steps: int) -> float:
    """Training samples per second (forward, MSE, backward, Adam step), after two warm-up steps."""
    torch.manual_seed(0)
    inputs_of = model_entry(model_name).inputs
    in_features = inputs_of.in_features(2)  # a planar scene's
    model = build_model(model_name, height, width, fc_out, in_features)
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    step_model = torch.compile(model) if compile_model else model
    optimiser = torch.optim.Adam(model.parameters(), lr=5e-4)
    inputs = inputs_of.random(batch, height, in_features)
    target = torch.rand(batch, 3, height, 2 * height)
    loss_fn = nn.MSELoss()

    def step():
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            loss = loss_fn(step_model(*inputs).float(), target)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()

    for _ in range(2):
        step()
    start = time.perf_counter()
    for _ in range(steps):
        step()
    return steps * batch / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--height", type=int, default=64)
    parser.add_argument("--width", type=int, default=32, help="convolution channels")
    parser.add_argument("--fc-out", type=int, default=384)
    parser.add_argument("--batch", type=int, nargs="+", default=[16], help="one or more batch sizes")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--threads", type=int, nargs="+", default=[torch.get_num_threads()],
                        help="one or more thread counts")
    parser.add_argument("--models", nargs="+", default=list(MODELS[:2]), choices=MODELS)
    parser.add_argument("--compile", action="store_true", help="also time torch.compile (slow to start)")
    args = parser.parse_args(argv)
    # bf16 is timed everywhere, so that its cost without bf16 units (emulated) is visible too
    variants = [("eager", {}), ("channels_last", {"channels_last": True}), ("bf16", {"bf16": True}),
                ("channels_last+bf16", {"channels_last": True, "bf16": True})]
    if args.compile:
        variants.append(("compile", {"compile_model": True}))
    print(f"map {2 * args.height}x{args.height}, width {args.width}; {device_name('cpu')}, "
          f"bf16 units: {has_bf16_units('cpu')}")
    for threads in args.threads:
        torch.set_num_threads(threads)
        for batch in args.batch:
            print(f"batch {batch}, {threads} threads")
            for model_name in args.models:
                params = parameter_count(build_model(model_name, args.height, args.width, args.fc_out))
                base = None
                for label, options in variants:
                    options = {"channels_last": False, "bf16": False, "compile_model": False, **options}
                    rate = train_throughput(model_name, args.height, args.width, args.fc_out, batch,
                                            steps=args.steps, **options)
                    base = base or rate
                    print(f"  {model_name} ({params:,} params) {label:>20}: {rate:8.1f} samples/s  x{rate / base:.2f}")


if __name__ == "__main__":
    main()


def inference_times(model_path: str, height: int, repeats: int) -> dict[str, float]:
    """ms per CNN forward pass at `height` for a trained model's architecture: torch fp32 eager, torch
    optimised (batch norm folded, channels_last, bf16 if the trained model passes its check) and ONNX
    Runtime fp32 (the model exported with torch.onnx)."""
    import tempfile

    import numpy as np
    import onnxruntime

    from ..methods.cnn import CNNMethod
    from .timing import timing_twin

    def per_call(run) -> float:
        for _ in range(3):
            run()
        start = time.perf_counter()
        for _ in range(repeats):
            run()
        return (time.perf_counter() - start) / repeats * 1e3

    plain = timing_twin(CNNMethod.load(model_path), height)
    fast = timing_twin(CNNMethod.load(model_path, fast=True), height)
    inputs, fast_inputs = plain.prepare(np.zeros(3)), fast.prepare(np.zeros(3))
    times = {}
    with torch.inference_mode():
        times["torch fp32 eager"] = per_call(lambda: plain.model(*inputs))
        times[f"torch optimised ({str(fast.dtype).removeprefix('torch.')})"] = per_call(lambda: fast.model(*fast_inputs))
    with tempfile.TemporaryDirectory() as folder:
        path = f"{folder}/model.onnx"
        names = [f"input{k}" for k in range(len(inputs))]
        torch.onnx.export(plain.model, inputs, path, input_names=names, dynamo=False)
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = torch.get_num_threads()
        session = onnxruntime.InferenceSession(path, options, providers=["CPUExecutionProvider"])
        feed = {name: x.numpy() for name, x in zip(names, inputs)}
        times["onnxruntime fp32"] = per_call(lambda: session.run(None, feed))
    return times


def inference_main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="CNN inference: torch eager vs optimised vs ONNX Runtime")
    parser.add_argument("models", nargs="+", help="trained model files (results/<scene>/models/<cnn>.pt)")
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    for path in args.models:
        times = inference_times(path, args.height, args.repeats)
        base = times["torch fp32 eager"]
        print(f"{path} at {2 * args.height}x{args.height}, {args.threads} threads: " +
              ", ".join(f"{name} {ms:.1f} ms (x{base / ms:.2f})" for name, ms in times.items()))


class WarpCasts:
    """`reproject`'s ray casts alone (reproject.cast_probes), timed as a method is: a call's floor on this
    machine, what no blend or conversion adds to. Its 'image' is nothing."""

    name = "casts"

    def __init__(self, reprojection):
        from ..methods.reproject import cast_probes
        from ..scene.backend import mitsuba
        self.reprojection, self.map_height = reprojection, reprojection.map_height
        self._cast, self._dr = cast_probes, mitsuba()[1]  # resolved once, off the timed calls

    def prepare(self, position):
        return self.reprojection.prepare(position)

    def run(self, prepared) -> None:
        probes, weights, position = prepared
        geometry = self.reprojection.geometry
        self._cast(geometry, probes, weights, geometry.relative(position))
        self._dr.sync_thread()  # the casts run asynchronously: their end

    def to_image(self, output, exposure: float) -> None:
        return None


def warp_times(scene_dir: str | Path, heights: list[int], repeats: int) -> list[dict]:
    """Total ms a call (input preparation to LDR image, evaluation.timing.time_methods) of `reproject`, its ray
    casts alone (WarpCasts), the IDW blend and, where the scene has a trained models/cnn1.pt, the optimised
    CNN1, at each map height (timing twins away from the captured size), along a path through every simplex's
    centroid, timed in turns (evaluation.timing.time_methods); with the ratios to IDW and CNN1."""
    from ..methods.cnn import CNNMethod
    from ..methods.probes import ProbeBlend
    from ..methods.reproject import Reprojection
    from ..scene.triangulation import Triangulation
    from .timing import time_methods, timing_twin

    scene_dir = Path(scene_dir)
    triangulation = Triangulation.from_json(scene_dir / "triangulation.json")
    methods = {IDW: ProbeBlend.from_files(IDW, scene_dir / "probes", triangulation),
               REPROJECT: Reprojection.from_files(scene_dir / "probes", triangulation)}
    # the probes' own capture positions (the triangulation's plane has no height): each simplex's centroid
    path = methods[REPROJECT].geometry.positions[triangulation.simplices].mean(axis=1)
    cnn = CNN1
    if (scene_dir / "models" / f"{cnn}.pt").is_file():
        methods[cnn] = CNNMethod.load(scene_dir / "models" / f"{cnn}.pt", fast=True)
    exposure = methods[cnn].exposure if cnn in methods else 0.0  # every method's LDR conversion at the CNN's
    rows = []
    for height in heights:
        twins = {name: method if method.map_height == height else timing_twin(method, height)
                 for name, method in methods.items()}
        twins[WarpCasts.name] = WarpCasts(twins[REPROJECT])
        times = dict(zip(twins, (t["total_ms"] for t in time_methods([(twin, repeats) for twin in twins.values()],
                                                                      path, exposure))))
        rows.append({"scene": scene_dir.name, "map_size": f"{2 * height}x{height}", **{f"{k}_ms": v for k, v in times.items()},
                     "reproject_vs_idw": times[REPROJECT] / times[IDW], "casts_vs_idw": times[WarpCasts.name] / times[IDW],
                     **({f"reproject_vs_{cnn}": times[REPROJECT] / times[cnn]} if cnn in times else {})})
    return rows


def warp_main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="reproject against the IDW blend and CNN1, ms a call")
    parser.add_argument("scenes", nargs="+", help="scene results folders (with probes/ and triangulation.json)")
    parser.add_argument("--height", type=int, nargs="+", default=[64, 256], help="map heights")
    parser.add_argument("--repeats", type=int, default=12)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    for scene in args.scenes:
        for row in warp_times(scene, args.height, args.repeats):
            print(", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()), flush=True)
