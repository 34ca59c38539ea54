"""A render loop like an engine's: a mirror sphere moves along a path through the ROI; every frame asks a
method for the environment map at the sphere's position and shades the sphere by reflection lookup,
composited over a fixed background. Measures frames per second (paper Table 13) and how smoothly each
method's map changes from frame to frame against ground truth rendered along the same path.

A second loop shades a rough sphere: every frame's map is GGX-prefiltered (a moving probe's map changes
every frame, so its chain must be rebuilt every frame) and each pixel reads the chain at the sphere's
roughness along its reflection direction, as an engine's split-sum specular does (the BRDF's
Fresnel-and-shadowing scale is left out: it does not depend on the map).
"""
from __future__ import annotations

import time

import numpy as np

from ..core.names import NOISE_FLOOR
from ..core.panorama import direction_to_pixel, to_ldr
from ..engine.prefilter import DEFAULT_SAMPLES, prefilter_ggx, sample_chain
from ..methods.realtime import RealtimeProbe


def path_through(points: list[np.ndarray], frames: int) -> np.ndarray:
    """`frames` positions evenly spaced (by arc length) along the polyline through `points` (n, 3)."""
    points = np.asarray(points, dtype=np.float64)
    lengths = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    s = np.linspace(0.0, lengths[-1], frames)
    return np.stack([np.interp(s, lengths, points[:, k]) for k in range(3)], axis=1)


LOOP_ORDER = ("A", "C", "B", "D")  # the sphere's path through the evaluation points


def loop_path(points: dict[str, np.ndarray], frames: int) -> np.ndarray:
    """The render loop's path: `frames` positions through points A, C, B and D (name -> (x, y, z))."""
    return path_through([points[p] for p in LOOP_ORDER], frames)


class MirrorSphereView:
    """A camera looking along +z at a mirror sphere that fills the middle of a `size` x `size` frame.

    The camera follows the sphere, so each pixel's reflection direction never changes: the per-pixel
    lookup into the environment map is computed once, and a frame costs one gather.
    """

    def __init__(self, size: int, map_height: int, background: np.ndarray):
        v, u = np.meshgrid(np.linspace(1, -1, size), np.linspace(-1, 1, size), indexing="ij")
        radius = 0.8
        x, y = u / radius, v / radius
        self.inside = x**2 + y**2 < 1.0
        nz = np.sqrt(np.clip(1.0 - x**2 - y**2, 0.0, 1.0))
        # camera space: right = -x_world, up = +y, forward = +z; the sphere's normal faces the camera (-z)
        normal = np.stack([-x, y, -nz], axis=-1)
        view = np.array([0.0, 0.0, 1.0])
        reflected = view - 2.0 * (normal @ view)[..., None] * normal
        self.directions = reflected[self.inside]
        self.rows, self.cols = direction_to_pixel(self.directions, map_height, 2 * map_height)
        # the background: the view straight ahead (+z) through a 90 degree pinhole, looked up once
        ahead = np.stack([-u, v, np.ones_like(u)], axis=-1)
        b_rows, b_cols = direction_to_pixel(ahead, background.shape[0], background.shape[1])
        self.background = background[b_rows, b_cols]

    def shade(self, ldr_map: np.ndarray) -> np.ndarray:
        frame = self.background.copy()
        frame[self.inside] = ldr_map[self.rows, self.cols]
        return frame


class RoughSphereView(MirrorSphereView):
    """The same camera and sphere, rough: a frame prefilters the map into a GGX chain of `chain_roughness`
    levels and reads it at `roughness` along each pixel's reflection direction."""

    def __init__(self, size: int, map_height: int, background: np.ndarray, roughness: float,
                 chain_roughness: list[float], samples: int = DEFAULT_SAMPLES):
        super().__init__(size, map_height, background)
        self.roughness, self.chain_roughness, self.samples = roughness, list(chain_roughness), samples

    def shade_radiance(self, hdr_map: np.ndarray, exposure: float) -> np.ndarray:
        chain = prefilter_ggx(hdr_map, self.chain_roughness, self.samples)
        frame = self.background.copy()
        frame[self.inside] = to_ldr(sample_chain(chain, self.chain_roughness, self.directions, self.roughness), exposure)
        return frame


def run_rough_loop(method, path: np.ndarray, view: RoughSphereView, exposure: float, warm_up: bool = True):
    """Render the rough-sphere loop with one method -> (frames per second, frames): each frame is the
    method's map as radiance, its GGX chain and the sphere shaded from it."""
    def frame(position):
        return view.shade_radiance(method.to_radiance(method.run(method.prepare(position))), exposure)

    if warm_up:
        frame(path[0])
    start = time.perf_counter()
    frames = [frame(position) for position in path]
    return len(path) / (time.perf_counter() - start), frames


def run_loop(method, path: np.ndarray, view: MirrorSphereView, exposure: float, warm_up: bool = True):
    """Render the loop with one method -> (frames per second, LDR maps per frame, sphere frames)."""
    maps, frames = [], []
    if warm_up:
        method.to_image(method.run(method.prepare(path[0])), exposure)  # warm-up, not timed
    start = time.perf_counter()
    for position in path:
        ldr_map = method.to_image(method.run(method.prepare(position)), exposure)
        frames.append(view.shade(ldr_map))
        maps.append(ldr_map)
    elapsed = time.perf_counter() - start
    return len(path) / elapsed, maps, frames


def frame_changes(maps: list[np.ndarray]) -> np.ndarray:
    """RMS LDR change between consecutive maps (len(maps) - 1 values)."""
    stack = np.stack(maps).astype(np.float32)
    return np.sqrt(np.square(np.diff(stack, axis=0)).mean(axis=(1, 2, 3)))


def render_noise(first: list[np.ndarray], second: list[np.ndarray]) -> float:
    """The RMS LDR difference between two independent renders of the same positions (LDR maps, paired): what
    path-tracing noise alone adds to a frame-to-frame change of the ground truth (in quadrature)."""
    return float(np.sqrt(np.mean([np.square(a.astype(np.float32) - b.astype(np.float32)).mean()
                                  for a, b in zip(first, second)])))


SECOND_RENDER_SEED = 2**20  # the second truth's first seed (render_again)


def render_again(realtime: RealtimeProbe, path: np.ndarray, exposure: float) -> list[np.ndarray]:
    """The real-time probe's LDR maps along `path` once more, with seeds its loop never uses (its frames count
    up from 1, SECOND_RENDER_SEED is far above them): a second ground truth, independent of the first."""
    return [realtime.to_image(realtime.run(p, seed=SECOND_RENDER_SEED + k), exposure) for k, p in enumerate(path)]


def _unscored_nan(scored_values: np.ndarray, scored: np.ndarray) -> np.ndarray:
    """Per-change values (len(scored)) from those of the scored changes, NaN at the others."""
    values = np.full(len(scored), np.nan, dtype=np.float32)
    values[scored] = scored_values
    return values


def denoised(change: np.ndarray, noise: float) -> np.ndarray:
    """A change with independent noise of RMS `noise` taken out: sqrt(max(change^2 - noise^2, 0))."""
    return np.sqrt(np.clip(np.square(change) - noise**2, 0.0, None))


def measure(scene_name: str, methods: dict, realtime: RealtimeProbe, path: np.ndarray, exposure: float,
            frame_size: int, rough: dict | None = None, strip_frames: int = 6,
            saved_frames: int = 24, free: np.ndarray | None = None):
    """Run the loop for the real-time probe and every method, then (with `rough` = {roughness, frames,
    chain_roughness, samples}) the rough-sphere loop over `frames` positions evenly spaced along `path`.

    Returns (fps rows, smoothness rows, per-frame map change by method, strip of frames with one row per
    method and loop, the mirror loop's frames by method as uint8 (frames, size, size, 3): `saved_frames` of
    them evenly spaced, or all where the loop has fewer). The real-time probe's renders are the ground truth
    that smoothness is measured against, with their noise taken out; its first one is the background of every
    frame. The truth is rendered along the path a second time, with other seeds: the two renders of each
    position measure the noise, and the second, scored like a method (its changes' noise taken out as the
    truth's are), is the `noise_floor` row, how far noise alone moves a row's excess. `free` (one bool per path position)
    marks where the sphere is clear of the scene's objects: a straight path between the points may pass
    through one, where the truth is the object's inside, so smoothness scores only the changes between two
    free positions (the rows count the others; they are NaN in the per-frame changes).
    """
    background = to_ldr(realtime.run(path[0]), exposure)
    view = MirrorSphereView(frame_size, background.shape[0], background)
    keep_every = max(1, len(path) // strip_frames)
    # the background render has compiled and warmed the real-time probe's kernel: no second warm-up
    runs = {name: run_loop(method, path, view, exposure, warm_up=method is not realtime)
            for name, method in [(realtime.name, realtime), *methods.items()]}
    free = np.ones(len(path), dtype=bool) if free is None else np.asarray(free, dtype=bool)
    scored = free[:-1] & free[1:]
    truth = runs[realtime.name][1]
    second_truth = render_again(realtime, path, exposure)
    free_frames = np.flatnonzero(free)
    noise = render_noise([truth[k] for k in free_frames], [second_truth[k] for k in free_frames])
    raw_truth = frame_changes(truth)[scored]
    truth_change = denoised(raw_truth, noise)
    fps_rows, smooth_rows, changes = [], [], {f"{realtime.name} (noise removed)": _unscored_nan(truth_change, scored)}
    map_size = f"{background.shape[1]}x{background.shape[0]}"
    for name, (fps, _, _) in runs.items():
        fps_rows.append({"scene": scene_name, "method": name, "material": "mirror", "fps": fps, "frames": len(path),
                         "map_size": map_size, "frame_size": f"{frame_size}x{frame_size}"})
    seen = {name: maps for name, (_, maps, _) in runs.items()} | {NOISE_FLOOR: second_truth}
    for name, maps in seen.items():
        change = frame_changes(maps)[scored]
        if name == realtime.name:  # the truth against itself: no excess, by definition
            excess = np.zeros_like(truth_change)
        elif name == NOISE_FLOOR:  # the second render, denoised as the truth is: what noise alone leaves
            excess = denoised(change, noise) - truth_change
        else:
            excess = change - truth_change
        if name != NOISE_FLOOR:  # the figure's curves: the methods' and the truth's
            changes[name] = _unscored_nan(change, scored)
        smooth_rows.append({"scene": scene_name, "method": name, "mean_change": float(change.mean()),
                            "max_change": float(change.max()), "mean_excess": float(excess.mean()),
                            "max_excess": float(excess.max()), "ground_truth_mean_change": float(truth_change.mean()),
                            "ground_truth_noise": noise, "ground_truth_raw_mean_change": float(raw_truth.mean()),
                            "changes_inside_objects": int((~scored).sum())})
    strips = [np.concatenate(frames[::keep_every][:strip_frames], axis=1) for _, _, frames in runs.values()]
    saved = np.linspace(0, len(path) - 1, min(saved_frames, len(path))).round().astype(int)
    loop_frames = {name: np.stack(frames)[saved] for name, (_, _, frames) in runs.items()}
    if rough is not None:
        rough_view = RoughSphereView(frame_size, background.shape[0], background, rough["roughness"],
                                     rough["chain_roughness"], rough["samples"])
        at = np.linspace(0, len(path) - 1, rough["frames"]).round().astype(int)
        for name, method in [(realtime.name, realtime), *methods.items()]:
            fps, frames = run_rough_loop(method, path[at], rough_view, exposure, warm_up=method is not realtime)
            fps_rows.append({"scene": scene_name, "method": name, "material": f"rough {rough['roughness']:g} (GGX)",
                             "fps": fps, "frames": len(at), "map_size": map_size,
                             "frame_size": f"{frame_size}x{frame_size}"})
            keep = np.linspace(0, len(frames) - 1, min(strip_frames, len(frames))).round().astype(int)
            strips.append(np.concatenate([frames[k] for k in keep] + [np.zeros_like(frames[0])] *
                                         (strip_frames - len(keep)), axis=1))
    return fps_rows, smooth_rows, changes, np.concatenate(strips, axis=0), loop_frames
