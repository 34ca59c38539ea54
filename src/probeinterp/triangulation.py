"""Delaunay triangulation of the probes and the weights that blend a triangle's three probes.

A query outside every triangle (outside the probes' convex hull) uses the triangle closest to it; its
IDW weights come from the true distances and its barycentric weights are those of the closest point on
that triangle, so both stay finite, non-negative and sum to 1.
"""
from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, Delaunay

from .atomic import write_text

log = logging.getLogger(__name__)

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
        """(probe indices (3,), barycentric weights (3,)) of the triangle containing xz, or the closest one
        (the first in order among equally close ones). All triangles are tested at once."""
        bary, dist = closest_barycentric(self.positions[self.triangles], np.asarray(xz, dtype=np.float64))
        best = int(np.flatnonzero(dist <= dist.min() * (1 + 1e-12))[0])
        return self.triangles[best], bary[best]

    def idw(self, xz) -> tuple[np.ndarray, np.ndarray]:
        """(probe indices, the paper's inverse-distance weights) for the triangle around xz."""
        tri, _ = self.locate(xz)
        return tri, idw_weights(self.positions[tri], xz)

    def nearest(self, xz) -> int:
        return int(np.argmin(np.linalg.norm(self.positions - np.asarray(xz, dtype=np.float64), axis=1)))

    def contains(self, xz: np.ndarray) -> np.ndarray:
        """Which x-z positions (n, 2) lie inside the probes' convex hull, in or on some triangle: exactly
        those `locate` finds a triangle around (closest_barycentric distance 0); the others fall back to the
        closest triangle. Vectorised: one half-plane test per hull edge; only positions within 1e-9 of the
        hull's size of its boundary are settled by closest_barycentric, one by one."""
        xz = np.asarray(xz, dtype=np.float64).reshape(-1, 2)
        centre = self.positions.mean(axis=0)  # relative coordinates keep precision far from the origin
        hull = ConvexHull(self.positions - centre)
        normals, offsets = hull.equations[:, :2], hull.equations[:, 2]  # outward unit normals: n.x + d <= 0
        band = 1e-9 * float(np.ptp(self.positions, axis=0).max())
        relative = xz - centre
        farthest = np.full(len(xz), -np.inf)  # the largest signed distance outside any hull edge
        for normal, offset in zip(normals, offsets):  # a few hull edges, all positions at once
            farthest = np.maximum(farthest, relative @ normal + offset)
        inside = farthest < -band
        triangles = self.positions[self.triangles]
        for k in np.flatnonzero(np.abs(farthest) <= band):
            inside[k] = closest_barycentric(triangles, xz[k])[1].min() == 0.0
        return inside


def idw_weights(vertices: np.ndarray, xz) -> np.ndarray:
    """w'_i = 1 / (||p_i - x|| + eps), normalised to sum 1 (paper, section 3.2).

    At a probe (distance 0) w' = 1e9 dominates; computed as a ratio of scaled values so that neither
    coordinates of 1e6 nor a query 1e-12 from a probe overflow or lose the normalisation.
    """
    distance = np.linalg.norm(np.asarray(vertices, np.float64) - np.asarray(xz, np.float64), axis=-1) + EPSILON
    scaled = distance.min() / distance  # = w'_i / max(w'), in (0, 1]
    return scaled / scaled.sum()


def closest_barycentric(triangles: np.ndarray, xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each triangle (m, 3, 2): the barycentric coordinates (m, 3) of its point closest to xz, and the
    distance (m,) to it (0 inside, to 1e-12 of the triangle's size)."""
    origin = triangles.mean(axis=1, keepdims=True)  # relative to each triangle: precision with large coordinates
    a, b, c = np.moveaxis(triangles - origin, 1, 0)
    p = xz - origin[:, 0]
    e1, e2, rel = b - a, c - a, p - a
    det = e1[:, 0] * e2[:, 1] - e2[:, 0] * e1[:, 1]
    scale = np.maximum(np.abs(np.concatenate([e1, e2], axis=1)).max(axis=1), 1e-300) ** 2
    solvable = np.abs(det) > 1e-12 * scale
    safe = np.where(solvable, det, 1.0)
    u = (rel[:, 0] * e2[:, 1] - e2[:, 0] * rel[:, 1]) / safe
    v = (e1[:, 0] * rel[:, 1] - rel[:, 0] * e1[:, 1]) / safe
    inside_bary = np.stack([1 - u - v, u, v], axis=1)
    inside = solvable & (inside_bary.min(axis=1) >= -1e-12)
    inside_bary = np.clip(inside_bary, 0, None)
    inside_bary /= np.where(inside, inside_bary.sum(axis=1), 1.0)[:, None]
    # outside (or a degenerate triangle): the closest point lies on one of the three edges
    vertices = np.stack([a, b, c], axis=1)
    bary = np.zeros((len(triangles), 3))
    dist = np.full(len(triangles), np.inf)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        p0, edge = vertices[:, i], vertices[:, j] - vertices[:, i]
        t = np.clip(np.einsum("nk,nk->n", p - p0, edge) / np.maximum(np.einsum("nk,nk->n", edge, edge), 1e-300), 0, 1)
        edge_dist = np.linalg.norm(p - (p0 + t[:, None] * edge), axis=1)
        closer = edge_dist < dist
        dist = np.where(closer, edge_dist, dist)
        bary[closer] = 0.0
        bary[closer, i], bary[closer, j] = 1 - t[closer], t[closer]
    return np.where(inside[:, None], inside_bary, bary), np.where(inside, 0.0, dist)


# Cells per axis of the cell-centred lattice over the ROI bounds on which the ROI area outside the hull is
# measured (the share of lattice points of the ROI that fall outside; an error of order 1 / ROI_LATTICE).
ROI_LATTICE = 1024
COVERAGE_SETS = ("roi_area", "grid", "heldout", "points")


def roi_lattice(scene) -> np.ndarray:
    """Cell centres (n, 2) of a ROI_LATTICE x ROI_LATTICE lattice over the ROI bounds that lie in the ROI."""
    lo, hi = scene.roi_bounds
    axes = [lo[k] + (np.arange(ROI_LATTICE) + 0.5) / ROI_LATTICE * (hi[k] - lo[k]) for k in range(2)]
    gx, gz = np.meshgrid(*axes, indexing="ij")
    lattice = np.stack([gx.ravel(), gz.ravel()], -1)
    return lattice[scene.in_roi(lattice)]


def coverage(scene, triangulation: Triangulation, inside_geometry: dict[str, int] | None = None) -> list[dict]:
    """How much of what is evaluated lies outside the probes' convex hull (where every probe method falls
    back to the closest triangle): one row per set, tidy.

    roi_area: lattice points of the ROI (see ROI_LATTICE), so share_outside is the share of the ROI's area;
    grid: the config's training grid; heldout: the random held-out points; points: A-D. `outside_names`
    lists the held-out points and points A-D outside. `inside_geometry` (set -> count), where given, is the
    number of the set's positions inside or touching geometry (dropped from the grid and held-out sets);
    None where not measured (always for roi_area)."""
    sets = {"roi_area": roi_lattice(scene)}
    named = {"grid": scene.grid, "heldout": scene.heldout, "points": scene.points}
    sets.update({name: np.array(list(positions.values())).reshape(-1, 2) for name, positions in named.items()})
    rows = []
    for name in COVERAGE_SETS:
        xz = sets[name]
        outside = ~triangulation.contains(xz) if len(xz) else np.zeros(0, dtype=bool)
        names = [n for n, out in zip(named[name], outside) if out] if name in ("heldout", "points") else []
        rows.append({"scene": scene.name, "set": name, "positions": len(xz), "outside": int(outside.sum()),
                     "share_outside": float(outside.mean()) if len(xz) else 0.0,
                     "inside_geometry": None if inside_geometry is None or name == "roi_area"
                     else int(inside_geometry.get(name, 0)),
                     "outside_names": " ".join(names)})
    return rows


def log_coverage(rows: list[dict], scene) -> None:
    """A warning for every set with positions outside the probes' hull or inside geometry; else one info."""
    quiet = True
    for row in rows:
        if row["outside"]:
            quiet = False
            what = ("of the ROI area", "lattice points") if row["set"] == "roi_area" else \
                (f"of the {row['positions']} {row['set']} positions", "positions")
            names = f": {row['outside_names']}" if row["outside_names"] else ""
            log.warning("%s: %.2f %% %s (%d %s) lie outside the probes' convex hull and use the nearest "
                        "triangle%s", scene.path, 100 * row["share_outside"], what[0], row["outside"], what[1], names)
        if row["inside_geometry"]:
            quiet = False
            log.warning("%s: %d of %d %s positions are inside or touching geometry (dropped by capture)",
                        scene.path, row["inside_geometry"], row["positions"], row["set"])
    if quiet:
        log.info("%s: the probes' convex hull covers the ROI, the training grid, the held-out points and "
                 "points A-D; no capture position is inside geometry", scene.path)
