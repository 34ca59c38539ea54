"""Seeded placement of a scene file's procedural objects, and the free space they leave.

Plain data in, plain data out (a scene file's `geometry` mapping and the world positions (x, y, z) to keep
free), so that both `config` (held-out sampling) and `scenegen` (building the Mitsuba scene) use it
without importing each other.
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

    def blocks(self, positions: np.ndarray, clearance: float = 0.0) -> np.ndarray:
        """Which world positions (n, 3) lie within this object's height span and inside its footprint grown
        by `clearance` (horizontally only: a plane's positions at the height of an object's top stay)."""
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        within = (positions[:, 1] >= self.elevation) & (positions[:, 1] <= self.elevation + self.size[1])
        half = np.array([self.size[0], self.size[2]]) / 2 + clearance
        return within & np.all(np.abs(positions[:, [0, 2]] - self.center) <= half, axis=1)


def place_objects(geometry: dict, keep_free: np.ndarray) -> list[Placed]:
    """Every procedural object of a (validated) `geometry` mapping, seeded by its `seed`. No object is
    placed where it blocks (grown by its group's clearance) a `keep_free` world position (n, 3); an arrayed
    object is then left out, a scattered one retries up to 20 spots."""
    keep_free = np.asarray(keep_free, dtype=np.float64).reshape(-1, 3)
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
                if not any(p.blocks(keep_free, group["clearance"]).any() for p in parts):
                    placed.extend(parts)
                    break
    return placed


def free_space(objects: list[Placed], positions: np.ndarray) -> np.ndarray:
    """Which world positions (n, 3) no object blocks."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    free = np.ones(len(positions), dtype=bool)
    for obj in objects:
        free &= ~obj.blocks(positions)
    return free
