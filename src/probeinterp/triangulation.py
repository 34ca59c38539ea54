"""Delaunay triangulation of the probes and the weights that blend a triangle's three probes.

A query outside every triangle (outside the probes' convex hull) uses the triangle closest to it; its
IDW weights come from the true distances and its barycentric weights are those of the closest point on
that triangle, so both stay finite, non-negative and sum to 1.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import Delaunay

from .atomic import write_text

EPSILON = 1e-9  # the paper's epsilon in w'_i = 1 / (||p_i - x|| + eps)


class TriangulationError(ValueError):
    pass


@dataclass(frozen=True)
class Triangulation:
    ids: list[str]
    positions: np.ndarray  # (n, 2) probe x, z
    triangles: np.ndarray  # (m, 3) indices into ids

    @classmethod
    def build(cls, probes: dict[str, np.ndarray]) -> "Triangulation":
        ids = sorted(probes)
        positions = np.array([probes[i] for i in ids], dtype=np.float64)
        if len(ids) < 3:
            raise TriangulationError(f"need at least 3 probes, got {len(ids)}")
        # Delaunay on coordinates relative to the centroid, so 1e6-sized coordinates keep their precision
        try:
            delaunay = Delaunay(positions - positions.mean(axis=0))
        except Exception as err:  # scipy raises QhullError for collinear or duplicate inputs
            raise TriangulationError(f"probes {ids} cannot be triangulated (collinear or duplicate?): {err}") from err
        return cls(ids, positions, np.asarray(delaunay.simplices, dtype=np.int64))

    def to_dict(self) -> dict:
        return {"probes": [{"id": i, "x": float(p[0]), "z": float(p[1])} for i, p in zip(self.ids, self.positions)],
                "triangles": self.triangles.tolist()}

    def to_json(self, path: str | Path) -> None:
        write_text(path, json.dumps(self.to_dict(), indent=1))

    @classmethod
    def from_json(cls, path: str | Path) -> "Triangulation":
        return cls.from_dict(json.loads(Path(path).read_text()))

    @classmethod
    def from_dict(cls, data: dict) -> "Triangulation":
        ids = [p["id"] for p in data["probes"]]
        positions = np.array([[p["x"], p["z"]] for p in data["probes"]], dtype=np.float64)
        return cls(ids, positions, np.asarray(data["triangles"], dtype=np.int64))

    def locate(self, xz) -> tuple[np.ndarray, np.ndarray]:
        """(probe indices (3,), barycentric weights (3,)) of the triangle containing xz, or the closest one."""
        xz = np.asarray(xz, dtype=np.float64)
        best = None
        for tri in self.triangles:
            bary, dist = _closest_barycentric(self.positions[tri], xz)
            if best is None or dist < best[2] - 1e-12 * (1 + abs(best[2])):
                best = (tri, bary, dist)
            if dist == 0.0:
                break
        return best[0], best[1]

    def idw(self, xz) -> tuple[np.ndarray, np.ndarray]:
        """(probe indices, the paper's inverse-distance weights) for the triangle around xz."""
        tri, _ = self.locate(xz)
        return tri, idw_weights(self.positions[tri], xz)

    def nearest(self, xz) -> int:
        return int(np.argmin(np.linalg.norm(self.positions - np.asarray(xz, dtype=np.float64), axis=1)))


def idw_weights(vertices: np.ndarray, xz) -> np.ndarray:
    """w'_i = 1 / (||p_i - x|| + eps), normalised to sum 1 (paper, section 3.2).

    At a probe (distance 0) w' = 1e9 dominates; computed as a ratio of scaled values so that neither
    coordinates of 1e6 nor a query 1e-12 from a probe overflow or lose the normalisation.
    """
    distance = np.linalg.norm(np.asarray(vertices, np.float64) - np.asarray(xz, np.float64), axis=-1) + EPSILON
    scaled = distance.min() / distance  # = w'_i / max(w'), in (0, 1]
    return scaled / scaled.sum()


def _closest_barycentric(vertices: np.ndarray, xz: np.ndarray) -> tuple[np.ndarray, float]:
    """Barycentric coordinates of the point of triangle `vertices` closest to xz, and the distance to it."""
    a, b, c = vertices
    origin = vertices.mean(axis=0)  # work relative to the triangle, for precision with large coordinates
    a, b, c, p = a - origin, b - origin, c - origin, xz - origin
    m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
    det = np.linalg.det(m)
    scale = max(np.abs(m).max(), 1e-300) ** 2
    if abs(det) > 1e-12 * scale:
        u, v = np.linalg.solve(m, p - a)
        bary = np.array([1 - u - v, u, v])
        if bary.min() >= -1e-12:
            bary = np.clip(bary, 0, None)
            return bary / bary.sum(), 0.0
    # outside (or a degenerate triangle): the closest point lies on one of the edges
    best = None
    for i, j in ((0, 1), (1, 2), (2, 0)):
        p0, p1 = (a, b, c)[i], (a, b, c)[j]
        edge = p1 - p0
        t = float(np.clip(np.dot(p - p0, edge) / max(np.dot(edge, edge), 1e-300), 0.0, 1.0))
        dist = float(np.linalg.norm(p - (p0 + t * edge)))
        if best is None or dist < best[1]:
            bary = np.zeros(3)
            bary[i], bary[j] = 1 - t, t
            best = (bary, dist)
    return best
