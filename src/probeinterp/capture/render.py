"""Render equirectangular HDR panoramas with Mitsuba 3 at a scene's capture positions.

Rays are generated in Python (Mitsuba ships no latlong sensor) and traced with the scene's integrator.
The capture position is an opaque Dr.Jit value, so every position reuses one compiled kernel instead of
recompiling for each new literal.

Before rendering, every position is tested against the loaded Mitsuba scene (procedural or XML alike):
a position inside or touching geometry would give a black or meaningless panorama. Probes and points
A-D there are an error; training-grid and held-out positions there are dropped, with a warning, and
recorded in `<capture dir>/dropped.json`, which packing and evaluation read.
"""
from __future__ import annotations

import json
import logging
import time
import zlib
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..core.atomic import write_text
from ..core.panorama import pixel_directions, read_exr, read_geometry, write_exr
from ..scene.backend import mitsuba
from ..scene.config import ConfigError, Scene
from ..scene.scenegen import load_mitsuba_scene

log = logging.getLogger(__name__)

# The inside-geometry test. From each position INSIDE_RAYS rays leave in directions spread evenly over the
# sphere (a Fibonacci lattice, about 18 degrees apart). The position is inside geometry when more than
# INSIDE_BACKFACE_SHARE of them first hit the back of a surface (dot(ray direction, geometric normal) > 0):
# inside a closed object every ray does, inside Mitsuba's cap-less cylinder nearly all do, while a single
# surface seen from behind (a card, a one-sided rectangle, an open tube's far wall seen through its end)
# covers at most half the sphere. It touches geometry when a surface crosses any of the segments
# [p - c d, p + c d], c = INSIDE_CLEARANCE: a surface within c of p (to within the 18-degree spacing).
# Both constants are in scene units (metres), independent of the config.
INSIDE_RAYS = 128
INSIDE_BACKFACE_SHARE = 0.5
INSIDE_CLEARANCE = 0.01
DROPPED_FILE = "dropped.json"
FATAL_SETS = ("probes", "points")  # sets whose positions cannot be left out
GEOMETRY_SETS = ("probes",)  # sets whose panoramas also store depth and normals (for reprojection)


class PanoramaRenderer:
    """Renders panoramas of one scene at any position, compiling the kernel once."""

    def __init__(self, scene: Scene, height: int, spp: int, max_depth: int, threads: int | None = None,
                 evaluation: bool = False):
        """`spp` is multiplied by the scene's `render.spp_scale`, or for evaluation points (`evaluation`) by
        its `render.evaluation_spp_scale` where it sets one: noisy scenes need more samples a pixel."""
        self.mi, self.dr = mitsuba(threads)
        self.scene = load_mitsuba_scene(self.mi, scene, max_depth)
        self.integrator = self.scene.integrator()
        self.height, self.width = height, 2 * height
        render = scene.spec.get("render", {})
        scale = render.get("evaluation_spp_scale", render.get("spp_scale", 1)) if evaluation else render.get("spp_scale", 1)
        self.spp = max(1, round(spp * scale))

    def contacts(self, positions: dict[str, np.ndarray]) -> dict[str, dict]:
        """The positions inside or touching this scene's geometry, each with what the rays found."""
        return find_contacts(self.mi, self.scene, positions)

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
        # the spp samples of a pixel are consecutive: sum them in Dr.Jit (a numpy mean over a strided axis
        # costs ~1.1 ms per spp per panorama, more than half the trace time at low spp)
        summed = np.asarray(dr.block_sum(radiance, self.spp))  # (3, height * width)
        return (summed.T / np.float32(self.spp)).reshape(self.height, self.width, 3)

    def geometry(self, position) -> tuple[np.ndarray, np.ndarray]:
        """(radial depth (h, w), +inf where the ray escapes; unit geometric normals (h, w, 3), zero there)
        of the first surface along one ray through each pixel centre. One ray, not an average over the
        jittered samples: an average mixes foreground and background into floating depths at silhouettes."""
        mi, dr = self.mi, self.dr
        directions = pixel_directions(self.height, self.width).reshape(-1, 3)
        d = mi.Vector3f(*[mi.Float(np.ascontiguousarray(directions[:, k], dtype=np.float32)) for k in range(3)])
        origin = dr.opaque(mi.Point3f, [float(v) for v in position])
        si = self.scene.ray_intersect(mi.Ray3f(origin, d))
        dr.eval(si.t, si.n)
        hit = np.asarray(si.is_valid())
        depth = np.where(hit, np.asarray(si.t), np.inf).astype(np.float32)
        normals = np.stack([np.asarray(si.n.x), np.asarray(si.n.y), np.asarray(si.n.z)], -1) * hit[:, None]
        return depth.reshape(self.height, self.width), normals.reshape(self.height, self.width, 3)


def scene_geometry(scene: Scene, max_depth: int, threads: int | None = None):
    """positions (n, 3), map height -> (depths (n, h, w), normals (n, h, w, 3)) of `scene`, one ray a pixel
    centre (PanoramaRenderer.geometry): what a capture at that size stores beside its radiance, in a fraction
    of a second a probe, with no path tracing (the depth-aware methods' timing twins at the engine's size)."""
    renderers: dict[int, PanoramaRenderer] = {}

    def at(positions: np.ndarray, height: int) -> tuple[np.ndarray, np.ndarray]:
        if height not in renderers:
            renderers[height] = PanoramaRenderer(scene, height, 1, max_depth, threads)
        depths, normals = zip(*(renderers[height].geometry(p) for p in np.asarray(positions)))
        return np.stack(depths), np.stack(normals)
    return at


def shard(names: list[str], index: int, count: int) -> list[str]:
    """The names of shard `index` of `count` (round-robin, so shards get equal work)."""
    if not 0 <= index < count:
        raise ValueError(f"shard index {index} is outside 0..{count - 1}")
    return names[index::count]


def fibonacci_directions(count: int) -> np.ndarray:
    """`count` unit vectors (count, 3) spread evenly over the sphere, y up; symmetric about y = 0."""
    i = np.arange(count) + 0.5
    y = 1 - 2 * i / count
    radius = np.sqrt(1 - y * y)
    phi = np.pi * (3 - np.sqrt(5)) * i
    return np.stack([radius * np.cos(phi), y, radius * np.sin(phi)], -1)


def contact_measures(mi, mi_scene, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per position (n, 3): the share of INSIDE_RAYS rays whose first hit is a back face, whether a surface
    lies within INSIDE_CLEARANCE along any ray (either way), and the nearest first hit along the rays."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    directions = fibonacci_directions(INSIDE_RAYS)
    origins = np.repeat(positions, INSIDE_RAYS, axis=0)
    dirs = np.tile(directions, (len(positions), 1))

    def vector(kind, values):
        return kind(*[mi.Float(np.ascontiguousarray(values[:, k], dtype=np.float32)) for k in range(3)])

    d = vector(mi.Vector3f, dirs)
    si = mi_scene.ray_intersect(mi.Ray3f(vector(mi.Point3f, origins), d))
    hit = np.asarray(si.is_valid())
    normal = np.stack([np.asarray(si.n.x), np.asarray(si.n.y), np.asarray(si.n.z)], -1)
    back = hit & (np.einsum("ij,ij->i", normal, dirs) > 0)
    distance = np.where(hit, np.asarray(si.t), np.inf)
    segment = mi.Ray3f(vector(mi.Point3f, origins - INSIDE_CLEARANCE * dirs), d)
    segment.maxt = mi.Float(2 * INSIDE_CLEARANCE)
    near = np.asarray(mi_scene.ray_test(segment))
    shape = (len(positions), INSIDE_RAYS)
    return (back.reshape(shape).mean(axis=1), near.reshape(shape).any(axis=1),
            distance.reshape(shape).min(axis=1))


def find_contacts(mi, mi_scene, positions: dict[str, np.ndarray]) -> dict[str, dict]:
    """{name: measures} of the named positions inside (back-face share above INSIDE_BACKFACE_SHARE) or
    touching (a surface within INSIDE_CLEARANCE) the loaded Mitsuba scene's geometry."""
    names = sorted(positions)
    if not names:
        return {}
    xyz = np.array([positions[n] for n in names], dtype=np.float64)
    share, touching, nearest = contact_measures(mi, mi_scene, xyz)
    blocked = (share > INSIDE_BACKFACE_SHARE) | touching
    return {name: {"position": xyz[k].tolist(), "backface_share": float(share[k]), "touching": bool(touching[k]),
                   "nearest_hit": float(nearest[k])} for k, name in enumerate(names) if blocked[k]}


def describe_contact(name: str, info: dict) -> str:
    x, y, z = info["position"]
    why = (f"a surface within {INSIDE_CLEARANCE} m" if info["touching"] else
           f"{info['backface_share']:.0%} of {INSIDE_RAYS} rays from it first hit the back of a surface")
    return f"{name} at ({x:.6g}, {y:.6g}, {z:.6g}) ({why}; nearest hit {info['nearest_hit']:.3g} m)"


def check_contacts(scene: Scene, capture_set: str, contacts: dict[str, dict]) -> None:
    """Raise for probes and points A-D inside or touching geometry; warn about grid / held-out ones."""
    if not contacts:
        return
    listed = "; ".join(describe_contact(name, info) for name, info in sorted(contacts.items()))
    if capture_set in FATAL_SETS:
        raise ConfigError(f"{scene.path}: {capture_set}: {len(contacts)} position(s) inside or touching geometry: "
                          f"{listed}. Move them (scene file key '{capture_set}'), or move the geometry")
    log.warning("%s: %s: dropping %d position(s) inside or touching geometry (not rendered, not used): %s",
                scene.path, capture_set, len(contacts), listed)


def scene_contacts(scene: Scene, capture_sets=("probes", "points", "grid", "heldout"), threads: int | None = None,
                   max_depth: int = 1) -> dict[str, dict[str, dict]]:
    """{set: contacts} for whole capture sets, without rendering (raises for probes and points A-D)."""
    mi, _ = mitsuba(threads)
    mi_scene = load_mitsuba_scene(mi, scene, max_depth)
    found = {}
    for capture_set in capture_sets:
        found[capture_set] = find_contacts(mi, mi_scene, scene.positions(capture_set))
        check_contacts(scene, capture_set, found[capture_set])
    return found


def capture(scene: Scene, capture_set: str, out_dir: str | Path, *, height: int, spp: int, max_depth: int,
            seed: int = 0, shard_index: int = 0, shard_count: int = 1, threads: int | None = None,
            evaluation: bool = False) -> dict:
    """Render one capture set (or one shard of it) into `out_dir/<name>.exr`.

    Positions inside or touching geometry stop the capture of probes and points A-D (ConfigError); in the
    training grid and the held-out set they are skipped and listed in `out_dir/dropped.json` (written for
    these sets even when empty). Panoramas already present and readable are kept, so a killed capture
    resumes where it stopped. Returns timing figures and the dropped names for the log.
    """
    out_dir = Path(out_dir)
    positions = scene.positions(capture_set)
    names = shard(sorted(positions), shard_index, shard_count)
    started = time.perf_counter()
    renderer = PanoramaRenderer(scene, height, spp, max_depth, threads, evaluation)
    contacts = renderer.contacts({n: positions[n] for n in names})
    check_contacts(scene, capture_set, contacts)
    out_dir.mkdir(parents=True, exist_ok=True)
    if capture_set not in FATAL_SETS:
        write_dropped(out_dir, scene, capture_set, contacts)
    for name in contacts:  # a panorama rendered before the test existed (black) must not be packed
        if (out_dir / f"{name}.exr").exists():
            log.warning("removing %s: %s is inside or touching geometry", out_dir / f"{name}.exr", name)
            (out_dir / f"{name}.exr").unlink()
    todo = [n for n in names if n not in contacts
            and not _is_valid(out_dir / f"{n}.exr", with_geometry=capture_set in GEOMETRY_SETS)]
    setup = time.perf_counter() - started
    timings = []
    for name in tqdm(todo, desc=f"{scene.name}/{capture_set}", unit="pano"):
        t0 = time.perf_counter()
        # a per-position seed keeps a panorama identical however the set is sharded
        rgb = renderer.render(positions[name], seed=(seed * 1_000_003 + zlib.crc32(name.encode())) % 2**32)
        geometry = renderer.geometry(positions[name]) if capture_set in GEOMETRY_SETS else (None, None)
        write_exr(out_dir / f"{name}.exr", rgb, positions[name], *geometry)
        timings.append(time.perf_counter() - t0)
    stats = {"scene": scene.name, "set": capture_set, "rendered": len(todo),
             "kept": len(names) - len(todo) - len(contacts), "dropped": sorted(contacts),
             "setup_s": setup, "mean_s": float(np.mean(timings)) if timings else 0.0,
             "median_s": float(np.median(timings)) if timings else 0.0}
    log.info("capture %s", stats)
    return stats


def write_dropped(out_dir: Path, scene: Scene, capture_set: str, contacts: dict[str, dict]) -> None:
    record = {"scene": scene.name, "scene_file": str(scene.path), "set": capture_set,
              "test": {"rays": INSIDE_RAYS, "backface_share_above": INSIDE_BACKFACE_SHARE,
                       "clearance_m": INSIDE_CLEARANCE},
              "dropped": [{"name": name, **contacts[name]} for name in sorted(contacts)]}
    write_text(Path(out_dir) / DROPPED_FILE, json.dumps(record, indent=1))


def read_dropped(scene: Scene, capture_set: str, capture_dirs) -> dict[str, np.ndarray]:
    """{name: position} of the set's positions that capture dropped as inside geometry, from the
    `dropped.json` of each capture directory (a directory without one dropped nothing). A record that does
    not match the scene's current positions (another config, an older scene file) is an error."""
    positions = scene.positions(capture_set)
    dropped = {}
    for folder in capture_dirs:
        path = Path(folder) / DROPPED_FILE
        if not path.is_file():
            continue
        try:
            record = json.loads(path.read_text())
            entries = {e["name"]: np.asarray(e["position"], dtype=np.float64) for e in record["dropped"]}
            recorded_set = record["set"]
        except (ValueError, KeyError, TypeError) as err:
            raise ValueError(f"{path}: not a readable record of dropped positions ({err}); delete {folder} "
                             f"and re-capture it") from err
        if recorded_set != capture_set:
            raise ValueError(f"{path}: records set '{recorded_set}', expected '{capture_set}'")
        for name, xyz in entries.items():
            if name not in positions or np.linalg.norm(positions[name] - xyz) > scene.tolerance:
                raise ValueError(f"{path}: dropped {name} at {xyz.tolist()} is not a {capture_set} position of "
                                 f"{scene.path} under this config; delete {folder} and re-capture it")
        dropped.update(entries)
    return dropped


def captured_positions(scene: Scene, capture_set: str, capture_dirs) -> dict[str, np.ndarray]:
    """The set's positions that have a panorama: all of `scene.positions(capture_set)` except those the
    capture dropped as inside geometry (see read_dropped)."""
    dropped = read_dropped(scene, capture_set, capture_dirs)
    return {name: p for name, p in scene.positions(capture_set).items() if name not in dropped}


def _is_valid(path: Path, with_geometry: bool = False) -> bool:
    if not path.exists():
        return False
    try:
        read_exr(path)
        if with_geometry:
            read_geometry(path)
        return True
    except ValueError:
        log.warning("re-rendering unreadable %s", path)
        return False


