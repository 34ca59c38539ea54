"""Prediction timing (paper section 4.2): every method measured the same way, input preparation to LDR image,
at its trained map size and, through a timing twin, at the engine's size."""
from __future__ import annotations

import logging
import math
import tempfile
import time
from functools import singledispatch
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from ..core.device import SPIN_SETTLE_S, device_name
from ..core.names import CNN1, IDW, TIMING_ONLY
from ..engine.export import export_onnx
from ..engine.quantize import quantize_int8
from ..methods.cnn import CNNMethod, CorrectionOverWarp
from ..methods.onnx import OnnxRuntimeMethod
from ..methods.probes import ProbeBlend
from ..methods.reproject import ProbeGeometry, Reprojection

log = logging.getLogger(__name__)
MIN_TIMED_REPEATS = 10  # a time cap never leaves fewer repeats than this
TIMING_BLOCK = 10  # predictions of one method in a row when several are timed in turn (time_methods)


def _wait_for(method) -> None:
    """Until a CUDA method's queued kernels are done: its run() returns before the GPU has finished, so
    the prediction's time would otherwise end up in the LDR conversion's (which copies to the host)."""
    device = getattr(method, "device", None)
    if device is not None and torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def time_method(method, positions: np.ndarray, repeats: int, exposure: float,
                max_seconds: float | None = None) -> dict:
    """Mean time (ms) over `repeats` consecutive predictions along `positions` (fewer where they pass
    `max_seconds`, but at least MIN_TIMED_REPEATS: a slow method's mean is as precise with fewer): the total
    (input preparation, prediction, conversion to an LDR image), the prediction alone, and the repeats run."""
    return time_methods([(method, repeats)], positions, exposure, max_seconds)[0]


def time_methods(timed: list[tuple], positions: np.ndarray, exposure: float, max_seconds: float | None = None,
                 block: int = TIMING_BLOCK) -> list[dict]:
    """time_method of several (method, repeats) at once, taking turns: `block` predictions of each in every
    round, until each has its repeats (or its time cap), so that a ratio of two of them compares times taken
    in the same seconds. On a shared machine whose speed drifts, two methods timed one after the other moved
    by up to a third from job to job (reproject against CNN1 at 128 x 64, docs/methods.md). Each turn begins with
    untimed calls for SPIN_SETTLE_S, while the previous method's idle threads leave the cores, so that each
    method is timed as if it ran alone (waiting idle instead slowed the next calls down, IDW's too)."""
    positions = np.asarray(positions, dtype=np.float64)

    def untimed(method, position) -> None:
        method.to_image(method.run(method.prepare(position)), exposure)

    for method, _ in timed:
        for position in positions[:3]:  # warm-up: first-call allocations and lazy initialisation
            untimed(method, position)
    sums = [{"total": 0.0, "predict": 0.0, "count": 0} for _ in timed]

    def done(times: dict, repeats: int) -> bool:
        return times["count"] >= repeats or bool(max_seconds and times["total"] > max_seconds
                                                 and times["count"] >= MIN_TIMED_REPEATS)

    while not all(done(times, repeats) for times, (_, repeats) in zip(sums, timed)):
        for times, (method, repeats) in zip(sums, timed):
            if done(times, repeats):
                continue
            if len(timed) > 1:  # untimed calls until the previous method's idle threads have left the cores
                settle = time.perf_counter() + SPIN_SETTLE_S
                while time.perf_counter() < settle:
                    untimed(method, positions[times["count"] % len(positions)])
            for _ in range(block):
                if done(times, repeats):
                    break
                t0 = time.perf_counter()
                prepared = method.prepare(positions[times["count"] % len(positions)])
                t1 = time.perf_counter()
                output = method.run(prepared)
                _wait_for(method)
                t2 = time.perf_counter()
                method.to_image(output, exposure)
                t3 = time.perf_counter()
                times["total"] += t3 - t0
                times["predict"] += t2 - t1
                times["count"] += 1
    return [{"total_ms": 1e3 * t["total"] / t["count"], "predict_ms": 1e3 * t["predict"] / t["count"],
             "repeats": t["count"]} for t in sums]


# A depth-aware twin's probe geometry at another size: positions (n, 3), map height -> depths (n, h, w) and
# normals (n, h, w, 3), as a capture at that size stores them (capture.render.scene_geometry)
ProbeGeometrySource = Callable[[np.ndarray, int], tuple[np.ndarray, np.ndarray]]


@singledispatch
def timing_twin(method, height: int, seed: int = 0, shared: dict | None = None,
                probe_geometry: ProbeGeometrySource | None = None):
    """The same method at another map size, for timing only: time does not depend on weight or pixel
    values, so twins have random ones (their `inputs_label` says so) and are never scored. `shared` keeps
    the twins' warps by scene geometry, so that reproject's and cnn3's twins build their probe meshes once;
    `probe_geometry` gives their probes the scene's own depth at that size (else the captured depth upsampled)."""
    raise TypeError(f"{type(method).__name__} has no timing twin at another map size")


@timing_twin.register
def _(method: ProbeBlend, height: int, seed: int = 0, shared: dict | None = None,
      probe_geometry: ProbeGeometrySource | None = None) -> ProbeBlend:
    """The same blend over random probe maps."""
    rng = np.random.default_rng(seed)
    maps = rng.uniform(0, 2, (len(method.probe_maps), height, 2 * height, 3)).astype(np.float32)
    return ProbeBlend(method.name, maps, method.triangulation, f"synthetic probes ({TIMING_ONLY})")


@timing_twin.register
def _(method: Reprojection, height: int, seed: int = 0, shared: dict | None = None,
      probe_geometry: ProbeGeometrySource | None = None) -> Reprojection:
    """The same scene's probes at that size with random radiance: the warp's cost follows the geometry
    (triangles kept, splats, pixels they cover), not the radiance. Their depth and normals are the scene's
    own at that size (`probe_geometry`, one ray a pixel: what a capture at that size stores), or without a
    scene the captured ones upsampled to the nearest pixel, whose blocks break surfaces a real capture keeps
    whole (room at 512 x 256: 1.6 x the splats and 8 % more time). Probes finer than the map stay as much finer."""
    g = method.geometry
    # a CNN3 file's geometry is the probes'
    key = (g.depths.tobytes(), g.positions.tobytes(), height, method.supersampling, seed)
    if shared is not None and key in shared:
        return shared[key]
    probe_height = height * method.supersampling
    if probe_geometry is not None:
        depths, normals = probe_geometry(g.positions, probe_height)
        label = f"probes' depth cast in the scene at {2 * probe_height}x{probe_height}, random radiance ({TIMING_ONLY})"
    else:
        factor = probe_height / g.height
        rows = np.minimum((np.arange(probe_height) / factor).astype(int), g.height - 1)
        cols = np.minimum((np.arange(2 * probe_height) / factor).astype(int), g.width - 1)
        depths = g.depths.reshape(-1, g.height, g.width)[:, rows][:, :, cols]
        normals = g.normals.reshape(-1, g.height, g.width, 3)[:, rows][:, :, cols]
        label = f"probes upsampled from {g.height} rows, random radiance ({TIMING_ONLY})"
    maps = np.random.default_rng(seed).uniform(0, 2, (*depths.shape, 3)).astype(np.float32)
    twin = Reprojection(ProbeGeometry(maps, depths, normals, g.positions), method.triangulation, label, height)
    if shared is not None:
        shared[key] = twin
    return twin


@timing_twin.register
def _(method: CNNMethod, height: int, seed: int = 0, shared: dict | None = None,
      probe_geometry: ProbeGeometrySource | None = None) -> CNNMethod:
    """The same architecture with untrained weights and random probe maps (a depth-aware model: its
    reprojection's twin); an optimised model's twin keeps its bf16 decision."""
    torch.manual_seed(seed)
    maps = torch.randint(0, 256, (len(method.triangulation.ids), 3, height, 2 * height), dtype=torch.uint8)
    warp = timing_twin(method.reprojection, height, seed, shared, probe_geometry) if method.reprojection else None
    saved = dict(method.saved, state_dict=None, settings=dict(method.settings, height=height), probe_maps=maps,
                 geometry=warp.geometry.arrays() if warp else None)
    return CNNMethod(saved, str(method.device), method.fast, bf16=method.dtype == torch.bfloat16, reprojection=warp)


@timing_twin.register
def _(method: OnnxRuntimeMethod, height: int, seed: int = 0, shared: dict | None = None,
      probe_geometry: ProbeGeometrySource | None = None) -> OnnxRuntimeMethod:
    """The untrained twin of its torch model, exported (int8: quantised, calibrated at a few of the
    method's `calibration` positions: ranges do not change the time)."""
    twin = timing_twin(method.base, height, seed, shared, probe_geometry)
    folder = tempfile.TemporaryDirectory()
    path = Path(folder.name) / "twin.onnx"
    export_onnx(twin, path)
    if method.precision == "int8":
        few = method.calibration[:: max(1, len(method.calibration) // 16)]
        quantize_int8(twin, path, path.with_name("twin_int8.onnx"), few)
        path = path.with_name("twin_int8.onnx")
    onnx_twin = OnnxRuntimeMethod(twin, path, method.precision, method.calibration)
    onnx_twin.folder = folder  # the files live as long as the twin is timed
    return onnx_twin


def display_twin(method, height: int, shared: dict | None = None, probe_geometry: ProbeGeometrySource | None = None):
    """What the timing tables show at another map size: the method's timing twin, but for a depth-aware CNN its
    trained network at its own size over its warp's twin at that size (CorrectionOverWarp): the warp is the
    part whose detail follows the display size, and the network's correction the part learnt at its own."""
    if isinstance(method, CNNMethod) and method.reprojection is not None:
        return CorrectionOverWarp(method, timing_twin(method.reprojection, height, 0, shared, probe_geometry))
    return timing_twin(method, height, 0, shared, probe_geometry)


def timing_rows(scene_name: str, methods: list, positions: np.ndarray, exposure: float, repeats: int,
                full_height: int, full_repeats: int, full_size_skip: tuple[str, ...] = (),
                max_seconds: float | None = None, probe_geometry: ProbeGeometrySource | None = None) -> list[dict]:
    """Timing rows of every method at its trained map size and, with display twins, at `full_height` (except the
    methods named in `full_size_skip`); each timing stops early past `max_seconds` (see time_method).
    A method may come in several variants (plain and optimised): each has its own rows.

    Each baseline among the methods (the IDW blend; the optimised CNN1, the paper's fastest network) is timed
    again with each row, in turns with it (time_methods), at the same size and positions, and the row keeps that
    time and its ratio to it (`idw_total_ms`, `total_vs_idw`; `cnn1_total_ms`, `total_vs_cnn1`): a ratio of
    times taken in the same seconds, not minutes apart on a machine whose speed drifts. IDW over `repeats`
    predictions at every size (it is cheap, and a short timing is a noisy base); CNN1 over as many as the row's
    own."""
    rows, shared = [], {}
    idw = next((m for m in methods if m.name == IDW), None)
    cnn1 = next((m for m in methods if m.name == CNN1 and getattr(m, "fast", False)), None)
    baselines = {name: method for name, method in ((IDW, idw), (CNN1, cnn1)) if method is not None}
    twins = {(name, method.map_height): method for name, method in baselines.items()}

    def baseline_at(name: str, height: int):
        """One twin a baseline and size, its own rows' and every row's; None at a size a network cannot run at
        (a height its stages do not divide): those rows have no ratio to it."""
        if (name, height) not in twins:
            try:
                twins[name, height] = display_twin(baselines[name], height, shared)
            except ValueError as error:  # the network's architecture at that height
                log.warning("no %s baseline at map height %d: %s", name, height, error)
                twins[name, height] = None
        return twins[name, height]

    for method in methods:
        timings = [(method, repeats)]
        if full_height != method.map_height and method.name not in full_size_skip:
            own = next((name for name, base in baselines.items() if base is method), None)
            twin = (baseline_at(own, full_height) if own else
                    display_twin(method, full_height, shared, probe_geometry))
            timings.append((twin, full_repeats))
        for timed, count in timings:
            height = timed.map_height
            bases = {name: base for name in baselines if (base := baseline_at(name, height)) is not None}
            own, *base_times = time_methods([(timed, count), *((base, repeats if name == IDW else count)
                                                              for name, base in bases.items())],
                                            positions, exposure, max_seconds)
            row = {"scene": scene_name, "method": timed.name, "variant": timed.variant,
                   "map_size": f"{2 * height}x{height}", **own,
                   "batch_size": 1, "device": device_name(getattr(timed, "device", "cpu")),
                   "threads": getattr(timed, "threads", None) or torch.get_num_threads(), "weights": timed.inputs_label}
            base_ms = dict(zip(bases, (times["total_ms"] for times in base_times)))
            for name in baselines:
                ms = base_ms.get(name, math.nan)  # NaN: no baseline at this size
                row |= {f"{name}_total_ms": ms, f"total_vs_{name}": row["total_ms"] / ms}
            rows.append(row)
    return rows
