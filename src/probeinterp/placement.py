"""Seeded placement of a scene file's procedural objects, and the free space they leave at a height.

Plain data in, plain data out (a scene file's `geometry` mapping, the x-z positions to keep free and the
ROI height), so that both `config` (held-out sampling) and `scenegen` (building the Mitsuba scene) use
it without importing each other.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def extents(shape: str, size: tuple[float, float, float]) -> tuple[float, float, float]:
    """The extents an object really has: spheres are round, with the mean of the drawn extents."""
    if shape == "sphere":
        d = sum(size) / 3
        return d, d, d
    return size


@dataclass(frozen=True)
class Placed:
    shape: str
    center: np.ndarray  # x, z
    elevation: float
    size: tuple[float, float, float]  # full extents x, y, z
    color: list
    emission: list | None

    def blocks(self, xz: np.ndarray, height: float, clearance: float = 0.0) -> np.ndarray:
        """Which xz positions at `height` lie inside this object's footprint (grown by clearance)."""
        if not self.elevation <= height <= self.elevation + self.size[1]:
            return np.zeros(len(np.asarray(xz).reshape(-1, 2)), dtype=bool)
        half = np.array([self.size[0], self.size[2]]) / 2 + clearance
        return np.all(np.abs(np.asarray(xz).reshape(-1, 2) - self.center) <= half, axis=1)


def place_objects(geometry: dict, keep_free: np.ndarray, height: float) -> list[Placed]:
    """Every procedural object of a (validated) `geometry` mapping, seeded by its `seed`. No object is
    placed where its footprint at `height`, grown by its group's clearance, covers a `keep_free` x-z
    position; an arrayed object is then left out, a scattered one retries up to 20 spots."""
    keep_free = np.asarray(keep_free, dtype=np.float64).reshape(-1, 2)
    rng = np.random.default_rng(geometry["seed"])
    placed = []
    for group in geometry["objects"]:
        for k in range(group["count"]):
            for _attempt in range(1 if group["placement"] == "array" else 20):
                size = tuple(float(rng.uniform(*group["size"][axis])) for axis in "xyz")
                elevation = float(rng.uniform(*group["elevation"]))
                if group["placement"] == "array":
                    center = np.asarray(group["start"], float) + k * np.asarray(group["step"], float)
                else:
                    (x0, z0), (x1, z1) = group["region"]
                    center = rng.uniform([x0, z0], [x1, z1])
                color = group["colors"][rng.integers(len(group["colors"]))]
                parts = [Placed(group["shape"], center, elevation, extents(group["shape"], size), color,
                                group.get("emission"))]
                if "crown" in group:
                    crown = tuple(float(rng.uniform(*group["crown"]["size"][axis])) for axis in "xyz")
                    crown_color = group["crown"]["colors"][rng.integers(len(group["crown"]["colors"]))]
                    crown = extents("sphere", crown)
                    parts.append(Placed("sphere", center, elevation + size[1] - 0.2 * crown[1], crown, crown_color, None))
                if not any(p.blocks(keep_free, height, group["clearance"]).any() for p in parts):
                    placed.extend(parts)
                    break
    return placed


def free_space(objects: list[Placed], xz: np.ndarray, height: float) -> np.ndarray:
    """Which x-z positions at `height` are not inside any of `objects`' footprints."""
    xz = np.asarray(xz, dtype=np.float64).reshape(-1, 2)
    free = np.ones(len(xz), dtype=bool)
    for obj in objects:
        free &= ~obj.blocks(xz, height)
    return free
