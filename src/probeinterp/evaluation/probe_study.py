"""The probe-resolution study (config/probe_study.yaml): the depth-aware warp and the IDW blend on probes captured
at multiples of the map size, scored at a scene's held-out points against the same truth and timed in turns in one
job. A blend of maps gets the finer probes box-filtered to the map size, which is what the finer capture gives it;
the warp casts scale x scale rays a map pixel into the finer probes' meshes and box-filters its result, as a
capture integrates a pixel (methods.reproject.Reprojection's `map_height`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..core.names import IDW, NOISE_FLOOR, REPROJECT
from ..core.panorama import box_downsample
from ..methods.probes import ProbeBlend
from ..methods.repeat import RepeatRender
from ..methods.reproject import Reprojection
from ..scene.config import Scene
from ..scene.triangulation import Triangulation
from .evaluate import heldout_scores
from .metrics import TABLE_METRICS, Lpips
from .timing import ProbeGeometrySource, time_methods, timing_twin


def probe_study_methods(probe_dirs: dict[int, str | Path], triangulation: Triangulation,
                        map_height: int) -> dict[tuple[int, str], object]:
    """(scale, method name) -> IDW and reproject on the probes of each scale (probe_dirs: scale -> a capture's
    probes at scale x map_height rows), both predicting maps of map_height rows."""
    methods = {}
    for scale, folder in sorted(probe_dirs.items()):
        warp = Reprojection.from_files(folder, triangulation, map_height)
        if warp.geometry.height != scale * map_height:
            raise ValueError(f"{folder}: probes of {warp.geometry.height} rows, not {scale} x {map_height}")
        if scale > 1:
            warp.inputs_label = f"probes captured at {scale}x"
        maps = warp.geometry.arrays()["maps"]
        label = "captured probes" if scale == 1 else f"probes captured at {scale}x, box-filtered"
        blend = ProbeBlend(IDW, box_downsample(maps.transpose(0, 3, 1, 2), map_height).transpose(0, 2, 3, 1),
                           triangulation, label)
        methods[scale, IDW], methods[scale, REPROJECT] = blend, warp
    return methods


def probe_study_rows(scene: Scene, methods: dict[tuple[int, str], object], heldout_dir: str | Path,
                     repeat_dir: str | Path, path: np.ndarray, repeats: int, full_height: int, full_repeats: int,
                     probe_geometry: ProbeGeometrySource, max_seconds: float | None = None) -> pd.DataFrame:
    """One row per (scale, method) of probe_study_methods and one for the noise floor (the held-out points'
    second render, `repeat_dir`; scale 1: a map's size): the mean scores at the held-out points, their MSE as a
    ratio to IDW's on the scale-1 probes, and the time per call (input preparation to LDR image, every method
    timed in turns along `path`) as a ratio to reproject's on the scale-1 probes, at the map's size and at
    `full_height` (timing twins: the scene's own depth at that size times the probes' scale, `probe_geometry`)."""
    labels = {f"{name} x{scale}": (scale, name) for scale, name in methods}  # one pass over the points
    scored = {label: methods[key] for label, key in labels.items()} | {NOISE_FLOOR: RepeatRender(repeat_dir)}
    frame = heldout_scores(scene, scored, heldout_dir, Lpips())
    scores = {key: frame[frame["method"] == label] for label, key in labels.items()}
    floor = frame[frame["method"] == NOISE_FLOOR]

    def timed(methods: dict, count: int) -> dict:
        return dict(zip(methods, time_methods([(method, count) for method in methods.values()], path,
                                              scene.exposure, max_seconds)))

    times = timed(methods, repeats)
    twins = {key: timing_twin(method, full_height, probe_geometry=probe_geometry) for key, method in methods.items()}
    full_times = timed(twins, full_repeats)
    base_mse, base_ms = scores[1, IDW]["mse"].mean(), times[1, REPROJECT]["total_ms"]
    full_base_ms = full_times[1, REPROJECT]["total_ms"]

    def means(frame: pd.DataFrame) -> dict:
        return {"points": len(frame), **{metric: float(frame[metric].mean()) for metric in TABLE_METRICS},
                "mse_ratio_to_idw": float(frame["mse"].mean() / base_mse)}

    rows = []
    for (scale, name), method in methods.items():
        probe_height = scale * method.map_height
        rows.append({"scene": scene.name, "method": name, "probe_scale": scale,
                     "probe_size": f"{2 * probe_height}x{probe_height}", "variant": method.variant,
                     "inputs": method.inputs_label, **means(scores[scale, name]), **times[scale, name],
                     "total_vs_reproject": times[scale, name]["total_ms"] / base_ms,
                     "full_size": f"{2 * full_height}x{full_height}",
                     "full_total_ms": full_times[scale, name]["total_ms"],
                     "full_total_vs_reproject": full_times[scale, name]["total_ms"] / full_base_ms})
    map_height = methods[1, IDW].map_height  # the noise floor reads a second render at the map's size
    rows.append({"scene": scene.name, "method": NOISE_FLOOR, "probe_scale": 1,
                 "probe_size": f"{2 * map_height}x{map_height}", "variant": RepeatRender.variant,
                 "inputs": RepeatRender.inputs_label, **means(floor)})
    return pd.DataFrame(rows)
