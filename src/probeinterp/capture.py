"""Render equirectangular HDR panoramas with Mitsuba 3 at a scene's capture positions.

Rays are generated in Python (Mitsuba ships no latlong sensor) and traced with the scene's integrator.
The capture position is an opaque Dr.Jit value, so every position reuses one compiled kernel instead of
recompiling for each new literal.
"""
from __future__ import annotations

import logging
import time
import zlib
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .backend import mitsuba
from .config import Scene
from .panorama import read_exr, write_exr
from .scenegen import load_mitsuba_scene

log = logging.getLogger(__name__)


class PanoramaRenderer:
    """Renders panoramas of one scene at any position, compiling the kernel once."""

    def __init__(self, scene: Scene, height: int, spp: int, max_depth: int, threads: int | None = None):
        self.mi, self.dr = mitsuba(threads)
        self.scene = load_mitsuba_scene(self.mi, scene, max_depth)
        self.integrator = self.scene.integrator()
        self.height, self.width = height, 2 * height
        self.spp = max(1, round(spp * scene.spec.get("render", {}).get("spp_scale", 1)))

    def render(self, position, seed: int = 0) -> np.ndarray:
        """HDR radiance (height, width, 3) seen from `position`, averaged over spp jittered rays a pixel."""
        mi, dr = self.mi, self.dr
        n = self.height * self.width * self.spp
        pixel = dr.arange(mi.UInt32, n) // self.spp
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(dr.opaque(mi.UInt32, seed), n)
        col = mi.Float(pixel % self.width) + sampler.next_1d()
        row = mi.Float(pixel // self.width) + sampler.next_1d()
        lat = dr.pi / 2 - row / self.height * dr.pi
        lon = dr.pi - col / self.width * (2 * dr.pi)
        cos_lat = dr.cos(lat)
        direction = mi.Vector3f(cos_lat * dr.sin(lon), dr.sin(lat), cos_lat * dr.cos(lon))
        origin = dr.opaque(mi.Point3f, [float(v) for v in position])
        radiance, _, _ = self.integrator.sample(self.scene, sampler, mi.Ray3f(origin, direction))
        dr.eval(radiance)  # one kernel for all three channels (reading .x first would trace it three times)
        samples = np.stack([np.asarray(radiance.x), np.asarray(radiance.y), np.asarray(radiance.z)], -1)
        return samples.reshape(self.height, self.width, self.spp, 3).mean(axis=2)


def shard(names: list[str], index: int, count: int) -> list[str]:
    """The names of shard `index` of `count` (round-robin, so shards get equal work)."""
    if not 0 <= index < count:
        raise ValueError(f"shard index {index} is outside 0..{count - 1}")
    return names[index::count]


def capture(scene: Scene, capture_set: str, out_dir: str | Path, *, height: int, spp: int, max_depth: int,
            seed: int = 0, shard_index: int = 0, shard_count: int = 1, threads: int | None = None) -> dict:
    """Render one capture set (or one shard of it) into `out_dir/<name>.exr`.

    Panoramas already present and readable are kept, so a killed capture resumes where it stopped.
    Returns timing figures for the log.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    positions = scene.positions(capture_set)
    names = shard(sorted(positions), shard_index, shard_count)
    todo = [n for n in names if not _is_valid(out_dir / f"{n}.exr")]
    started = time.perf_counter()
    renderer = PanoramaRenderer(scene, height, spp, max_depth, threads)
    setup = time.perf_counter() - started
    timings = []
    for name in tqdm(todo, desc=f"{scene.name}/{capture_set}", unit="pano"):
        t0 = time.perf_counter()
        # a per-position seed keeps a panorama identical however the set is sharded
        rgb = renderer.render(positions[name], seed=(seed * 1_000_003 + zlib.crc32(name.encode())) % 2**32)
        write_exr(out_dir / f"{name}.exr", rgb, positions[name])
        timings.append(time.perf_counter() - t0)
    stats = {"scene": scene.name, "set": capture_set, "rendered": len(todo), "kept": len(names) - len(todo),
             "setup_s": setup, "mean_s": float(np.mean(timings)) if timings else 0.0,
             "median_s": float(np.median(timings)) if timings else 0.0}
    log.info("capture %s", stats)
    return stats


def _is_valid(path: Path) -> bool:
    if not path.exists():
        return False
    try:
        read_exr(path)
        return True
    except ValueError:
        log.warning("re-rendering unreadable %s", path)
        return False
