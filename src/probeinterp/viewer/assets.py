"""One scene's viewer assets, from what the pipeline wrote: every method's map and the truth at points A-D
and at the held-out points as LDR previews (the scene's one conversion, to_ldr at its exposure, as every
metric is computed on), their error maps, the HDR maps (RGBE) for the exposure control and the spheres, the
render loop's mirror-sphere frames as one sprite sheet per method, and a manifest: ROI, probes, the
triangulation's edges, the points with their metrics.

Layout under a scene's folder (static/viewer.js builds these paths):
  ldr/<source>/<point>.jpg, error/<method>/<point>.jpg, loop/<method>.jpg, hdr.js, scene.json
where <source> is `truth` or a method.
"""
from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

import numpy as np
import pandas as pd
from PIL import Image

from ..capture.render import captured_positions
from ..core.atomic import write_text
from ..core.names import REALTIME_PROBE
from ..core.panorama import read_exr, signed_error, to_ldr
from ..evaluation.metrics import TABLE_METRICS
from ..scene.config import POINT_NAMES, TRAINING_POINTS, Scene
from ..scene.triangulation import Triangulation
from .rgbe import rgbe_png

TRUTH = "truth"
MANIFEST = "scene.json"
HDR_SCRIPT = "hdr.js"


class ViewerError(ValueError):
    """An input the viewer cannot be built from; the message names the file or key."""


@dataclass(frozen=True)
class SceneSources:
    """Where a scene's results are: the truths and predictions at points A-D (<predictions>/<method>/<P>.exr)
    and at the held-out points, the metric tables of both, and the render loop's frames."""
    points_truth: Path
    predictions: Path
    heldout_truth: Path
    heldout_predictions: Path
    metric_tables: dict[str, Path]  # metric -> results/<scene>/tables/<metric>.csv
    heldout_points: Path
    loop_frames: Path


# previews, error maps and the loop's sheets as JPEG: a third of the PNGs' size or less, what keeps the default's
# viewer under 50 MB; the exposure control and the spheres use the exact HDR maps (hdr.js)
JPEG_QUALITY = 90
LOOP_SIZE = 64  # and frames larger than this many pixels box-filtered down to it (the default's 128: a quarter)


def write_image(path: Path, image: np.ndarray) -> None:
    """An uint8 image as JPEG or PNG, by the path's suffix."""
    path.parent.mkdir(parents=True, exist_ok=True)
    options = {"quality": JPEG_QUALITY} if path.suffix == ".jpg" else {"optimize": True}
    Image.fromarray(image).save(path, **options)


def read_map(path: Path) -> np.ndarray:
    if not path.is_file():
        raise ViewerError(f"{path}: missing map (the viewer shows every method at every point)")
    return read_exr(path)[0]


def point_metrics(sources: SceneSources, methods: list[str], heldout_names: list[str]) -> dict[str, dict]:
    """point -> method -> {mse, flip, lpips, sharpness}, from the A-D tables and the held-out points table."""
    scores: dict[str, dict] = {}
    for metric, table in sources.metric_tables.items():
        add_scores(scores, read_table(table, ["point", "method", metric]), metric, methods, POINT_NAMES, table)
    heldout = read_table(sources.heldout_points, ["point", "method", *TABLE_METRICS])
    for metric in TABLE_METRICS:
        add_scores(scores, heldout, metric, methods, heldout_names, sources.heldout_points)
    return scores


def read_table(path: Path, columns: list[str]) -> pd.DataFrame:
    frame = pd.read_csv(path)
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ViewerError(f"{path}: no column(s) {', '.join(missing)}")
    return frame


def add_scores(scores: dict, frame: pd.DataFrame, metric: str, methods: list[str], points: list[str],
               table: Path) -> None:
    values = frame.set_index(["point", "method"])[metric]
    for point in points:
        for method in methods:
            if (point, method) not in values.index:
                raise ViewerError(f"{table}: no {metric} of method '{method}' at point '{point}'")
            scores.setdefault(point, {}).setdefault(method, {})[metric] = float(values[(point, method)])


def triangulation_edges(triangulation: Triangulation) -> list[list[int]]:
    """Every edge of the triangles (or tetrahedra) once, as probe index pairs."""
    edges = {tuple(sorted(pair)) for simplex in triangulation.simplices.tolist() for pair in combinations(simplex, 2)}
    return [list(edge) for edge in sorted(edges)]


def scene_manifest(scene: Scene, triangulation: Triangulation, methods: list[str], points: dict[str, np.ndarray],
                   heldout_names: list[str], scores: dict, map_size: tuple[int, int], loop: dict) -> dict:
    """What the page knows of a scene: ROI polygons and probes on x-z (a volume's with their height), the
    triangulation's edges, the points (A-D and held-out) with their world position and metrics."""
    axes = "xyz" if triangulation.dimension == 3 else "xz"
    return {
        "name": scene.name, "dimension": triangulation.dimension, "exposure": scene.exposure,
        "map_size": list(map_size), "sources": [TRUTH, *methods], "methods": methods,
        "roi": [polygon.tolist() for polygon in scene.roi_polygons],
        "probes": [{"id": i, **dict(zip(axes, map(float, p)))} for i, p in zip(triangulation.ids, triangulation.positions)],
        "edges": triangulation_edges(triangulation),
        "points": [{"name": name, "kind": "heldout" if name in heldout_names else "evaluation",
                    "in_training_set": name in TRAINING_POINTS, **dict(zip("xyz", map(float, position))),
                    "metrics": scores[name]}
                   for name, position in points.items()],
        "loop": loop,
    }


def write_loop_sheets(frames_file: Path, methods: list[str], out_dir: Path) -> dict:
    """Each method's (and the real-time probe's) loop frames side by side in one PNG -> the loop's manifest."""
    with np.load(frames_file) as frames:
        names = [REALTIME_PROBE, *methods]
        missing = [n for n in names if n not in frames.files]
        if missing:
            raise ViewerError(f"{frames_file}: no loop frames of {', '.join(missing)}")
        shapes = {frames[n].shape for n in names}
        if len(shapes) != 1 or len(next(iter(shapes))) != 4:
            raise ViewerError(f"{frames_file}: loop frames must share one (frames, size, size, 3) shape, got {shapes}")
        count, size = next(iter(shapes))[:2]
        shown = min(size, LOOP_SIZE)
        for name in names:
            sheet = Image.fromarray(np.concatenate(list(frames[name]), axis=1))
            write_image(out_dir / "loop" / f"{name}.jpg",
                        np.asarray(sheet.resize((count * shown, shown), Image.Resampling.BOX)))
    return {"frames": int(count), "size": int(shown), "truth": REALTIME_PROBE, "sheets": names}


def build_scene_assets(scene: Scene, triangulation: Triangulation, methods: list[str], sources: SceneSources,
                       out_dir: str | Path) -> dict:
    """Write a scene's viewer assets to `out_dir` -> a summary (files and bytes)."""
    out_dir = Path(out_dir)
    heldout = captured_positions(scene, "heldout", [sources.heldout_truth])
    points = {**scene.positions("points"), **heldout}
    scores = point_metrics(sources, methods, list(heldout))
    hdr_maps: dict[str, dict[str, str]] = {}
    map_size = None
    for point in points:
        truth_dir, predictions_dir = (sources.points_truth, sources.predictions) if point in POINT_NAMES else \
            (sources.heldout_truth, sources.heldout_predictions)
        truth = read_map(truth_dir / f"{point}.exr")
        map_size = (truth.shape[1], truth.shape[0])
        truth_ldr = to_ldr(truth, scene.exposure)
        write_image(out_dir / "ldr" / TRUTH / f"{point}.jpg", truth_ldr)
        hdr_maps.setdefault(TRUTH, {})[point] = data_url(rgbe_png(truth))
        for method in methods:
            path = predictions_dir / method / f"{point}.exr"
            prediction = read_map(path)
            if prediction.shape != truth.shape:
                raise ViewerError(f"{path}: shape {prediction.shape}, the truth's is {truth.shape}")
            ldr = to_ldr(prediction, scene.exposure)
            write_image(out_dir / "ldr" / method / f"{point}.jpg", ldr)
            write_image(out_dir / "error" / method / f"{point}.jpg", signed_error(ldr, truth_ldr))
            hdr_maps.setdefault(method, {})[point] = data_url(rgbe_png(prediction))
    # a script, not JSON: a page opened from file:// may not fetch() files beside it, but it may load scripts
    write_text(out_dir / HDR_SCRIPT, "window.PROBE_VIEWER_HDR = window.PROBE_VIEWER_HDR || {};\n"
                                     f"window.PROBE_VIEWER_HDR[{json.dumps(scene.name)}] = {json.dumps(hdr_maps)};\n")
    loop = write_loop_sheets(sources.loop_frames, methods, out_dir)
    manifest = scene_manifest(scene, triangulation, methods, points, list(heldout), scores, map_size, loop)
    write_text(out_dir / MANIFEST, json.dumps(manifest, indent=1))
    files = [f for f in out_dir.rglob("*") if f.is_file()]
    return {"scene": scene.name, "points": len(points), "files": len(files), "bytes": sum(f.stat().st_size for f in files)}


def data_url(png: bytes) -> str:
    # the maps' pixels are read back in a canvas: a data URL is same-origin even under file://, a file is not
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")
