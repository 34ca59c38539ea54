"""Delaunay decomposition of the probes, in the dimensions a scene varies in, and the weights that blend
one simplex's probes: triangles (3 probes) over a planar ROI, tetrahedra (4 probes) over a volume.

Coordinates are the ones that vary: (x, z) in a plane, (x, y, z) in a volume (AXES gives their world axes).
A query outside every simplex (outside the probes' convex hull) uses the simplex closest to it; its IDW
weights come from the true distances and its barycentric weights are those of the closest point on that
simplex, so both stay finite, non-negative and sum to 1.
"""
from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, Delaunay

from ..core.atomic import write_text

log = logging.getLogger(__name__)

EPSILON = 1e-9  # the paper's epsilon in w'_i = 1 / (||p_i - x|| + eps)
AXES = {2: (0, 2), 3: (0, 1, 2)}  # world axes (x, y, z) of a planar and a volume scene's coordinates
AXIS_NAMES = {2: ("x", "z"), 3: ("x", "y", "z")}
SIMPLEX = {2: "triangle", 3: "tetrahedron"}
SIMPLEX_NAMES = {2: "triangles", 3: "tetrahedra"}  # also their key in triangulation.json
DEGENERATE = {2: "collinear", 3: "coplanar"}
# Simplices with a volume below this share of their bounding box's are flat: Qhull's triangulated output
# has them where probes are cospherical (every cell of a regular 3-D lattice of probes); they cover nothing.
FLAT_SHARE = 1e-12
INSIDE_TOLERANCE = 1e-12  # barycentric coordinates down to -this count as inside


class TriangulationError(ValueError):
    pass


@dataclass(frozen=True)
class Triangulation:
    ids: list[str]
    positions: np.ndarray  # (n, d) probe coordinates: x, z in a plane, x, y, z in a volume
    simplices: np.ndarray  # (m, d + 1) indices into ids

    @property
    def dimension(self) -> int:
        return self.positions.shape[1]

    @property
    def simplex_name(self) -> str:
        return SIMPLEX_NAMES[self.dimension]

    @classmethod
    def build(cls, probes: dict[str, np.ndarray]) -> "Triangulation":
        ids = sorted(probes)
        positions = np.array([probes[i] for i in ids], dtype=np.float64)
        dimension = positions.shape[1] if positions.ndim == 2 else 0
        if dimension not in AXES:
            raise TriangulationError(f"probe coordinates must be (x, z) or (x, y, z), got shape {positions.shape}")
        if len(ids) < dimension + 1:
            raise TriangulationError(f"need at least {dimension + 1} probes in {dimension} dimensions, got {len(ids)}")
        # Delaunay on coordinates relative to the centroid, so 1e6-sized coordinates keep their precision
        try:
            delaunay = Delaunay(positions - positions.mean(axis=0))
        except Exception as err:  # scipy raises QhullError for collinear, coplanar or duplicate inputs
            raise TriangulationError(f"probes {ids} cannot be decomposed into {SIMPLEX_NAMES[dimension]} "
                                     f"({DEGENERATE[dimension]} or duplicate?): {err}") from err
        simplices = np.asarray(delaunay.simplices, dtype=np.int64)
        vertices = positions[simplices]
        volume = np.abs(np.linalg.det(vertices[:, 1:] - vertices[:, :1]))
        box = np.prod(np.ptp(vertices, axis=1), axis=1)
        return cls(ids, positions, simplices[volume > FLAT_SHARE * box])

    def to_dict(self) -> dict:
        names = AXIS_NAMES[self.dimension]
        return {"dimension": self.dimension,
                "probes": [{"id": i, **{a: float(v) for a, v in zip(names, p)}} for i, p in zip(self.ids, self.positions)],
                self.simplex_name: self.simplices.tolist()}

    def to_json(self, path: str | Path) -> None:
        write_text(path, json.dumps(self.to_dict(), indent=1))

    @classmethod
    def from_json(cls, path: str | Path) -> "Triangulation":
        return cls.from_dict(json.loads(Path(path).read_text()))

    @classmethod
    def from_dict(cls, data: dict) -> "Triangulation":
        dimension = data.get("dimension", 2)  # files written before volume scenes are planar
        ids = [p["id"] for p in data["probes"]]
        positions = np.array([[p[a] for a in AXIS_NAMES[dimension]] for p in data["probes"]], dtype=np.float64)
        return cls(ids, positions.reshape(-1, dimension), np.asarray(data[SIMPLEX_NAMES[dimension]], dtype=np.int64))

    @cached_property
    def _frames(self) -> tuple:
        """The simplices' barycentric_frames: locate runs once a prediction."""
        return barycentric_frames(self.positions[self.simplices])

    def coordinates(self, world) -> np.ndarray:
        """The coordinates (..., d) this decomposition works in, of world positions (..., 3)."""
        return np.asarray(world, dtype=np.float64)[..., list(AXES[self.dimension])]

    def world(self, coordinates, height: float = 0.0) -> np.ndarray:
        """World positions (n, 3) of coordinates (n, d); a plane's at `height`."""
        return to_world(coordinates, self.dimension, height)

    def locate(self, coords) -> tuple[np.ndarray, np.ndarray]:
        """(probe indices (d + 1,), barycentric weights (d + 1,)) of the simplex containing coords, or the
        closest one (the first in order among equally close ones). All simplices are tested at once."""
        coords = np.asarray(coords, dtype=np.float64)
        vertices = self.positions[self.simplices]
        bary, inside = inside_barycentric(vertices, coords, self._frames)
        if inside.any():
            best = int(np.flatnonzero(inside)[0])
            return self.simplices[best], bary[best]
        bary, dist = closest_barycentric(vertices, coords)
        best = int(np.flatnonzero(dist <= dist.min() * (1 + 1e-12))[0])
        return self.simplices[best], bary[best]

    def idw(self, coords) -> tuple[np.ndarray, np.ndarray]:
        """(probe indices, the paper's inverse-distance weights) for the simplex around coords."""
        simplex, _ = self.locate(coords)
        return simplex, idw_weights(self.positions[simplex], coords)

    def nearest(self, coords) -> int:
        return int(np.argmin(np.linalg.norm(self.positions - np.asarray(coords, dtype=np.float64), axis=1)))

    def contains(self, coords: np.ndarray) -> np.ndarray:
        """Which positions (n, d) lie inside the probes' convex hull, in or on some simplex: exactly those
        `locate` finds a simplex around (closest_barycentric distance 0); the others fall back to the closest
        simplex. Vectorised: one half-space test per hull facet; only positions within 1e-9 of the hull's
        size of its boundary are settled by closest_barycentric, one by one."""
        d = self.dimension
        coords = np.asarray(coords, dtype=np.float64).reshape(-1, d)
        centre = self.positions.mean(axis=0)  # relative coordinates keep precision far from the origin
        hull = ConvexHull(self.positions - centre)
        normals, offsets = hull.equations[:, :d], hull.equations[:, d]  # outward unit normals: n.x + c <= 0
        band = 1e-9 * float(np.ptp(self.positions, axis=0).max())
        relative = coords - centre
        farthest = np.full(len(coords), -np.inf)  # the largest signed distance outside any hull facet
        for normal, offset in zip(normals, offsets):  # a few hull facets, all positions at once
            farthest = np.maximum(farthest, relative @ normal + offset)
        inside = farthest < -band
        vertices = self.positions[self.simplices]
        for k in np.flatnonzero(np.abs(farthest) <= band):
            inside[k] = closest_barycentric(vertices, coords[k])[1].min() == 0.0
        return inside


def to_world(coordinates, dimension: int, height: float) -> np.ndarray:
    """World positions (n, 3) of coordinates (n, dimension) on AXES[dimension]; a plane's at `height`."""
    coordinates = np.asarray(coordinates, dtype=np.float64).reshape(-1, dimension)
    world = np.full((len(coordinates), 3), float(height))
    world[:, list(AXES[dimension])] = coordinates
    return world


def idw_weights(vertices: np.ndarray, coords) -> np.ndarray:
    """w'_i = 1 / (||p_i - x|| + eps), normalised to sum 1 (paper, section 3.2), for any number of probes.

    At a probe (distance 0) w' = 1e9 dominates; computed as a ratio of scaled values so that neither
    coordinates of 1e6 nor a query 1e-12 from a probe overflow or lose the normalisation.
    """
    distance = np.linalg.norm(np.asarray(vertices, np.float64) - np.asarray(coords, np.float64), axis=-1) + EPSILON
    scaled = distance.min() / distance  # = w'_i / max(w'), in (0, 1]
    return scaled / scaled.sum()


def _relative(simplices: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (m, k, d) and the point (m, d) relative to each simplex's centroid (precision with large
    coordinates), and each simplex's size squared (m,) for scale-free tolerances."""
    origin = simplices.mean(axis=1, keepdims=True)
    vertices = simplices - origin
    size = np.maximum(np.abs(vertices[:, 1:] - vertices[:, :1]).max(axis=(1, 2)), 1e-300) ** 2
    return vertices, np.asarray(point, dtype=np.float64) - origin[:, 0], size


def barycentric_frames(simplices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What inside_barycentric needs of each full-dimensional simplex (m, d + 1, d) for any point, once: its
    centroid (m, d) (precision with large coordinates), its first vertex relative to it (m, d), the inverse
    of its edge matrix (m, d, d) (the identity's for a flat simplex) and whether it is not flat (m,)."""
    simplices = np.asarray(simplices, dtype=np.float64)
    vertices, _, size = _relative(simplices, simplices[:, 0])
    edges = np.swapaxes(vertices[:, 1:] - vertices[:, :1], 1, 2)  # (m, d, d): columns are the edges
    d = edges.shape[1]
    solvable = np.abs(np.linalg.det(edges)) > 1e-12 * size ** (d / 2)
    inverse = np.linalg.inv(np.where(solvable[:, None, None], edges, np.eye(d)))
    return simplices.mean(axis=1), vertices[:, 0], inverse, solvable


def inside_barycentric(simplices: np.ndarray, point, frames: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """For each full-dimensional simplex (m, d + 1, d): the barycentric coordinates (m, d + 1) of the point
    and whether it lies inside (all of them >= -INSIDE_TOLERANCE; never for a flat simplex). Inside, they
    are clipped to >= 0 and renormalised. `frames`: the simplices' barycentric_frames, when kept."""
    origin, first, inverse, solvable = barycentric_frames(simplices) if frames is None else frames
    weights = np.einsum("mij,mj->mi", inverse, np.asarray(point, dtype=np.float64) - origin - first)
    bary = np.concatenate([1 - weights.sum(axis=1, keepdims=True), weights], axis=1)
    inside = solvable & (bary.min(axis=1) >= -INSIDE_TOLERANCE)
    clipped = np.clip(bary, 0, None)
    return np.where(inside[:, None], clipped / clipped.sum(axis=1, keepdims=True), bary), inside


def closest_barycentric(simplices: np.ndarray, point) -> tuple[np.ndarray, np.ndarray]:
    """For each full-dimensional simplex (m, d + 1, d): the barycentric coordinates (m, d + 1) of its point
    closest to `point`, and the distance (m,) to it (exactly 0 inside, to 1e-12 of the simplex's size)."""
    bary, inside = inside_barycentric(simplices, point)
    vertices, p, _ = _relative(simplices, point)
    face_bary, dist = _closest_on_boundary(vertices, p)
    return np.where(inside[:, None], bary, face_bary), np.where(inside, 0.0, dist)


def _closest_on_boundary(vertices: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest point of each simplex's boundary (m, k, d) to p (m, d): the closest over its facets (drop
    one vertex each), where a facet's closest point is the projection onto its affine hull when that falls
    inside it, else its own boundary's."""
    m, k, _ = vertices.shape
    bary, dist = np.zeros((m, k)), np.full(m, np.inf)
    for dropped in range(k):
        keep = [i for i in range(k) if i != dropped]
        facet = vertices[:, keep]
        if len(keep) == 1:
            facet_bary, facet_dist = np.ones((m, 1)), np.linalg.norm(p - facet[:, 0], axis=1)
        else:
            facet_bary, facet_dist = _projection(facet, p)
            outside = ~np.isfinite(facet_dist)
            if outside.any():
                inner_bary, inner_dist = _closest_on_boundary(facet[outside], p[outside])
                facet_bary[outside], facet_dist[outside] = inner_bary, inner_dist
        closer = facet_dist < dist
        dist = np.where(closer, facet_dist, dist)
        bary[closer] = 0.0
        bary[np.ix_(np.flatnonzero(closer), keep)] = facet_bary[closer]
    return bary, dist


def _projection(facet: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric coordinates (m, j) of p's projection onto each lower-dimensional simplex's (m, j, d)
    affine hull and the distance to it; the distance is inf where the projection falls outside the simplex
    (or the simplex is degenerate)."""
    edges = facet[:, 1:] - facet[:, :1]  # (m, j - 1, d)
    gram = edges @ np.swapaxes(edges, 1, 2)
    j = gram.shape[1]
    scale = np.maximum(np.abs(gram).max(axis=(1, 2)), 1e-300)
    solvable = np.abs(np.linalg.det(gram)) > 1e-12 * scale**j
    safe = np.where(solvable[:, None, None], gram, np.eye(j))
    relative = p - facet[:, 0]
    weights = np.linalg.solve(safe, (edges @ relative[..., None]))[..., 0]
    bary = np.concatenate([1 - weights.sum(axis=1, keepdims=True), weights], axis=1)
    foot = facet[:, 0] + np.einsum("mj,mjd->md", weights, edges)
    valid = solvable & (bary.min(axis=1) >= -INSIDE_TOLERANCE)
    clipped = np.clip(bary, 0, None)
    bary = clipped / np.maximum(clipped.sum(axis=1, keepdims=True), 1e-300)
    return bary, np.where(valid, np.linalg.norm(p - foot, axis=1), np.inf)
# Cells per axis, by dimension, of the cell-centred lattice over the ROI bounds on which the share of the
# ROI outside the hull is measured (the share of its lattice points outside; an error of order 1 / cells).
ROI_LATTICE = {2: 1024, 3: 128}
COVERAGE_SETS = ("roi_area", "grid", "heldout", "points")


def roi_lattice(scene) -> np.ndarray:
    """Cell centres (n, d) of the ROI_LATTICE lattice over the ROI bounds that lie in the ROI."""
    lo, hi = scene.roi_bounds
    cells = ROI_LATTICE[scene.dimension]
    axes = [lo[k] + (np.arange(cells) + 0.5) / cells * (hi[k] - lo[k]) for k in range(scene.dimension)]
    lattice = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, scene.dimension)
    return lattice[scene.in_roi(lattice)]


def coverage(scene, triangulation: Triangulation, inside_geometry: dict[str, int] | None = None) -> list[dict]:
    """How much of what is evaluated lies outside the probes' convex hull (where every probe method falls
    back to the closest simplex): one row per set, tidy.

    roi_area: lattice points of the ROI (see ROI_LATTICE), so share_outside is the share of the ROI's area
    (its volume in a volume scene);
    grid: the config's training grid; heldout: the random held-out points; points: A-D. `outside_names`
    lists the held-out points and points A-D outside. `inside_geometry` (set -> count), where given, is the
    number of the set's positions inside or touching geometry (dropped from the grid and held-out sets);
    None where not measured (always for roi_area)."""
    sets = {"roi_area": roi_lattice(scene)}
    named = {"grid": scene.grid, "heldout": scene.heldout, "points": scene.points}
    sets.update({name: np.array(list(positions.values())).reshape(-1, scene.dimension)
                 for name, positions in named.items()})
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
            log.warning("%s: %.2f %% %s (%d %s) lie outside the probes' convex hull and use the closest "
                        "of the %s%s", scene.path, 100 * row["share_outside"], what[0], row["outside"], what[1],
                        SIMPLEX_NAMES[scene.dimension], names)
        if row["inside_geometry"]:
            quiet = False
            log.warning("%s: %d of %d %s positions are inside or touching geometry (dropped by capture)",
                        scene.path, row["inside_geometry"], row["positions"], row["set"])
    if quiet:
        log.info("%s: the probes' convex hull covers the ROI, the training grid, the held-out points and "
                 "points A-D; no capture position is inside geometry", scene.path)
