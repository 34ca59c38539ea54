"""Depth-aware probes: what each probe of the enclosing simplex saw, warped to the query point.

Every probe stores, beside its radiance, the radial depth and the surface normal along each pixel-centre
ray (panorama.read_geometry). Its pixels become world points, and neighbouring points are joined into a
mesh, two triangles a pixel quad, except where the surface is discontinuous. Seen from the query point,
each probe's mesh is rasterised in the latlong image (depth and radiance interpolated barycentrically), with
a point-splat layer underneath for surfaces too thin to keep a triangle (a column one pixel wide), and each
probe's sky (rays that escaped) kept in its direction, infinitely far. A z-buffer per probe keeps its
nearest surface; across probes, only those that agree with the nearest surface of all are blended, with
their IDW weights. Pixels no probe saw (disocclusions) are holes, filled from the plain IDW blend.

Everything is vectorised in torch: every (triangle, candidate pixel of its box) pair is enumerated at once
and tested with one ray-triangle intersection.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..core.encoding import encode, to_unit
from ..core.names import REPROJECT
from ..core.panorama import pixel_directions, read_exr, read_geometry
from ..scene.triangulation import Triangulation
from .protocol import HdrMethod

# Two neighbouring pixels lie on one surface when their depths differ by at most this many pixel angles
# (a relative step) ...
CONTINUOUS_STEPS = 3.0
# ... or, for a surface seen at a grazing angle, when the tangent plane at one end of each edge predicts
# the depth at the other end within this relative tolerance (at a silhouette it does not).
TANGENT_TOLERANCE = 0.05
# Point splats sit this many pixel angles (relative depth) behind their point: a splat stands for its whole
# pixel, which at a corner or silhouette sees nearer surfaces than the pixel centre does, so the mesh must
# win on its own surface; a thin object well in front of what is behind it still wins.
SPLAT_STEPS = 2.0
# Probes whose surface lies within this many pixel angles (relative depth) of the nearest see the same
# surface and are blended: a probe's mesh is a chord of the true surface, off by up to about a pixel angle
# across a concave corner, so the tolerance scales with the map's resolution.
AGREE_STEPS = 2.0


@dataclass
class Warp:
    """One query's reprojection: per-probe warped radiance and masks, and the blended map.

    All maps are (height, width, ...) at the query's resolution; the probe axis comes first."""

    colours: torch.Tensor    # (3, h, w, 3) each probe's warped linear radiance (0 where it covers nothing)
    agrees: torch.Tensor     # (3, h, w) the probe covers the pixel and its surface is the nearest of all (blended)
    depth: torch.Tensor      # (h, w) distance from the query to the nearest surface (+inf: sky or hole)
    hole: torch.Tensor       # (h, w) no probe covers the pixel: filled from the IDW blend
    idw: torch.Tensor        # (h, w, 3) the plain IDW blend, the hole fill
    result: torch.Tensor     # (h, w, 3) the reprojected map, linear HDR


class ProbeGeometry:
    """The probes of one scene as world-space meshes: points, radiance, validity and triangles."""

    def arrays(self) -> dict[str, np.ndarray]:
        """What rebuilds this geometry (ProbeGeometry(**arrays)): for a model file that predicts anywhere."""
        n = len(self.depths)
        return {"maps": self.colours.numpy().reshape(n, self.height, self.width, 3),
                "depths": self.depths.reshape(n, self.height, self.width),
                "normals": self.normals.reshape(n, self.height, self.width, 3),
                "positions": self.positions.numpy()}

    def __init__(self, maps: np.ndarray, depths: np.ndarray, normals: np.ndarray, positions: np.ndarray):
        """maps (n, h, w, 3) linear radiance, depths (n, h, w) radial (+inf: escaped), normals (n, h, w, 3),
        positions (n, 3) the capture positions."""
        n, h, w, _ = maps.shape
        self.height, self.width = h, w
        self.positions = torch.as_tensor(np.asarray(positions, dtype=np.float64))
        directions = pixel_directions(h, w).reshape(1, h * w, 3)
        self.directions = torch.from_numpy(directions[0].astype(np.float32))
        depths = np.asarray(depths, dtype=np.float64).reshape(n, h * w)
        self.valid = torch.from_numpy(np.isfinite(depths))
        self.depths, self.normals = depths.astype(np.float32), np.asarray(normals, dtype=np.float32)
        points = np.asarray(positions, dtype=np.float64)[:, None] + np.where(np.isfinite(depths), depths, 0)[..., None] * directions
        self.points = torch.from_numpy(points)  # float64: points 1 km from the origin keep millimetres
        self.colours = torch.from_numpy(np.ascontiguousarray(maps, dtype=np.float32).reshape(n, h * w, 3))
        self.surface_pixels = [torch.nonzero(v).view(-1) for v in self.valid]
        self.sky_pixels = [torch.nonzero(~v).view(-1) for v in self.valid]
        self._meshes: dict[int, tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = {}

    def mesh(self, k: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Probe k's (triangles (t, 3), edges e1, e2 (t, 3) in world space), built on first use: a query
        touches three probes, and the edges do not depend on it (float32 is ample for an edge)."""
        if k not in self._meshes:
            h, w = self.height, self.width
            points = self.points[k].numpy()
            triangles = torch.from_numpy(mesh_triangles(self.positions[k].numpy(), points.reshape(h, w, 3),
                                                        self.depths[k].reshape(h, w).astype(np.float64),
                                                        self.normals[k].reshape(h, w, 3).astype(np.float64)))
            corner = self.points[k][triangles[:, 0]]
            self._meshes[k] = (triangles, (self.points[k][triangles[:, 1]] - corner).float(),
                               (self.points[k][triangles[:, 2]] - corner).float())
        return self._meshes[k]


def mesh_triangles(origin: np.ndarray, points: np.ndarray, depth: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Triangles (t, 3) of flat pixel indices joining the pixel quads of one probe at `origin` (columns wrap
    around the seam), kept where all three points hit a surface and the surface is continuous: their depths
    differ by at most CONTINUOUS_STEPS pixel angles, or each edge is predicted by a tangent plane, one end's
    depth within TANGENT_TOLERANCE of where the other end's plane (its point and normal) meets its ray.
    (Constants chosen on held-out points of each default scene at 128 x 64: docs/methods.md.)"""
    h, w = depth.shape
    index = np.arange(h * w).reshape(h, w)
    right = np.roll(index, -1, axis=1)
    a, b, c, d = index[:-1], right[:-1], index[1:], right[1:]  # quad corners: a b / c d
    triangles = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)])
    flat_depth, flat_normals = depth.reshape(-1), normals.reshape(-1, 3)
    rays = (points.reshape(-1, 3) - origin) / np.where(np.isfinite(flat_depth), flat_depth, 1.0)[:, None]
    z = flat_depth[triangles]
    finite = np.isfinite(z).all(axis=1)
    triangles, z = triangles[finite], z[finite]
    continuous = z.max(axis=1) / z.min(axis=1) - 1 <= CONTINUOUS_STEPS * math.pi / h
    # the depth along ray j of the plane through point i with normal n_i: z_i (n_i . d_i) / (n_i . d_j)
    offset = z * np.einsum("tvj,tvj->tv", flat_normals[triangles], rays[triangles])
    predicted_by_plane = np.ones(len(triangles), dtype=bool)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        agree = np.zeros(len(triangles), dtype=bool)
        for src, dst in ((i, j), (j, i)):
            facing = np.einsum("tj,tj->t", flat_normals[triangles[:, src]], rays[triangles[:, dst]])
            with np.errstate(divide="ignore", invalid="ignore"):
                predicted = offset[:, src] / facing
            agree |= np.abs(predicted - z[:, dst]) <= TANGENT_TOLERANCE * z[:, dst]
        predicted_by_plane &= agree
    return triangles[continuous | predicted_by_plane]


def _latlong(vectors: torch.Tensor, height: int, width: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Continuous (row, col) pixel coordinates and length of direction vectors (..., 3), float32."""
    distance = vectors.norm(dim=-1)
    safe = torch.where(distance > 0, distance, torch.ones_like(distance))
    row = torch.acos((vectors[..., 1] / safe).clamp(-1, 1)) * (height / math.pi)
    col = (math.pi - torch.atan2(vectors[..., 0], vectors[..., 2])) * (width / (2 * math.pi))
    return row.float(), col.float(), distance.float()


def _rasterise(vertices, row, col, colour, triangles, edges, directions, height: int, width: int):
    """Fragments (pixel index, depth, colour) of triangles (t, 3) over vertices (v, 3) relative to the query,
    with their latlong coordinates (row, col) and edges (e1, e2): every pixel whose centre ray (`directions`, (h w, 3)) hits a
    triangle, with the radial distance of the hit and the barycentric colour. A ray-triangle intersection per
    candidate pixel, so large triangles are as exact as small ones; a triangle's candidates are the pixel box
    of its vertices, widened in latitude for the bulge of its edges, and every column if it covers a pole."""
    flat = triangles.reshape(-1)
    r, c = row.index_select(0, flat).view(-1, 3), col.index_select(0, flat).view(-1, 3)
    c = c[:, :1] + torch.remainder(c - c[:, :1] + width / 2, width) - width / 2  # unwrap across the seam
    v0, (e1, e2) = vertices.index_select(0, triangles[:, 0]), edges
    # great-circle edges bow toward the pole: tan(extreme latitude) = tan(vertex latitude) / cos(half the
    # longitude span) bounds the rows an edge reaches. Only a triangle spanning half the longitudes or more
    # can contain a pole (its vertices lie in no half-circle): those few are tested, and searched from the
    # pole across every column.
    half_span = (c.max(1).values - c.min(1).values) * (math.pi / width)
    lat = math.pi / 2 - r * (math.pi / height)
    reach = torch.cos(half_span).clamp(min=1e-6)
    top = torch.atan(torch.tan(lat.max(1).values.clamp(min=0)) / reach).maximum(lat.max(1).values)
    bottom = torch.atan(torch.tan(lat.min(1).values.clamp(max=0)) / reach).minimum(lat.min(1).values)
    wide = torch.nonzero(half_span >= math.pi / 2).view(-1)
    north, south = torch.zeros_like(half_span, dtype=torch.bool), torch.zeros_like(half_span, dtype=torch.bool)
    if len(wide):
        pole = [_hits(torch.tensor([0.0, sign, 0.0]).expand(len(wide), 3), v0[wide], e1[wide], e2[wide])[0]
                for sign in (1.0, -1.0)]
        # a wide triangle that contains neither pole lies near one (its edges bow toward it): search from
        # that pole; only one straddling the equator is searched wholly
        neither = ~(pole[0] | pole[1])
        upper, lower = (lat[wide] > 0).all(1), (lat[wide] < 0).all(1)
        north[wide] = pole[0] | (neither & ~lower)
        south[wide] = pole[1] | (neither & ~upper)
    lo = torch.where(north, 0.0, (math.pi / 2 - top) * (height / math.pi))
    hi = torch.where(south, float(height), (math.pi / 2 - bottom) * (height / math.pi))
    i0, i1 = torch.ceil(lo - 0.5).clamp(min=0), torch.floor(hi - 0.5).clamp(max=height - 1)
    full = north | south
    j0 = torch.where(full, 0.0, torch.ceil(c.min(1).values - 0.5))
    j1 = torch.where(full, float(width - 1), torch.floor(c.max(1).values - 0.5))
    rows, cols = (i1 - i0 + 1).long().clamp(min=0), (j1 - j0 + 1).long().clamp(min=0)
    # every candidate (triangle, pixel of its box) at once: triangle ids repeated, offsets within the box
    candidates = rows * cols
    tri = torch.repeat_interleave(torch.arange(len(triangles)), candidates)
    local = torch.arange(len(tri)) - torch.repeat_interleave(torch.cumsum(candidates, 0) - candidates, candidates)
    box_cols = cols[tri]
    pixel = ((i0[tri].long() + local // box_cols) * width
             + torch.remainder(j0[tri].long() + local % box_cols, width))
    hit, distance, u, v = _hits(directions.index_select(0, pixel), v0.index_select(0, tri),
                                e1.index_select(0, tri), e2.index_select(0, tri))
    found = torch.nonzero(hit).view(-1)
    tri, pixel, u, v = (x.index_select(0, found) for x in (tri, pixel, u, v))
    corners = colour.index_select(0, triangles.index_select(0, tri).view(-1)).view(-1, 3, 3)
    weights = torch.stack([1 - u - v, u, v], -1)
    return pixel, distance.index_select(0, found), torch.einsum("fv,fvc->fc", weights, corners)


def _hits(direction, v0, e1, e2, eps: float = 1e-6):
    """Moller-Trumbore for rays from the origin: (hit, distance, u, v) of unit rays `direction` (f, 3)
    against triangles v0 + u e1 + v e2. The edges are inclusive, so shared edges are not left uncovered."""
    p = torch.linalg.cross(direction, e2)
    det = (e1 * p).sum(-1)
    safe = torch.where(det.abs() > 1e-20, det, torch.ones_like(det))
    origin = -v0
    u = (origin * p).sum(-1) / safe
    q = torch.linalg.cross(origin, e1)
    v = (direction * q).sum(-1) / safe
    distance = (e2 * q).sum(-1) / safe
    hit = (det.abs() > 1e-20) & (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps) & (distance > 0)
    return hit, distance, u, v


def warp(geometry: ProbeGeometry, probes: np.ndarray, weights: np.ndarray, position, idw: torch.Tensor) -> Warp:
    """Reproject probes (indices into `geometry`, with their IDW weights) to `position` (x, y, z); `idw`
    (h, w, 3) is their plain blend, the fill for holes. The query map has the probes' size."""
    height, width = geometry.height, geometry.width
    count, pixels = len(probes), height * width
    query = torch.as_tensor(np.asarray(position, dtype=np.float64))
    keys, depths, colours = [], [], []
    for slot, k in enumerate(np.asarray(probes).tolist()):
        valid, sky = geometry.surface_pixels[k], geometry.sky_pixels[k]
        relative = (geometry.points[k] - query).float()
        row, col, distance = _latlong(relative, height, width)
        colour = geometry.colours[k]
        triangles, *edges = geometry.mesh(k)
        pixel, depth, radiance = _rasterise(relative, row, col, colour, triangles, edges,
                                            geometry.directions, height, width)
        # point splats of every surface pixel, behind the mesh; the sky where the probe saw it, at infinity
        splat = (row.index_select(0, valid).long().clamp(max=height - 1) * width
                 + torch.remainder(col.index_select(0, valid).floor().long(), width))
        keys.append(slot * pixels + torch.cat([pixel, splat, sky]))
        depths.append(torch.cat([depth, distance.index_select(0, valid) * (1 + SPLAT_STEPS * math.pi / height),
                                 torch.full((len(sky),), math.inf)]))
        colours.append(torch.cat([radiance, colour.index_select(0, valid), colour.index_select(0, sky)]))
    key, depth, colour = torch.cat(keys), torch.cat(depths), torch.cat(colours)
    zbuffer = torch.full((count * pixels,), math.inf).scatter_reduce_(0, key, depth, "amin")
    nearest = torch.nonzero(depth <= zbuffer.index_select(0, key)).view(-1)
    key, colour = key.index_select(0, nearest), colour.index_select(0, nearest)
    hits = torch.bincount(key, minlength=count * pixels).float()
    summed = torch.zeros(count * pixels, 3).index_add_(0, key, colour)
    covered = hits > 0
    warped = summed / hits.clamp(min=1)[:, None]
    zbuffer, covered = zbuffer.view(count, pixels), covered.view(count, pixels)
    near = torch.where(covered, zbuffer, torch.full_like(zbuffer, math.inf)).min(0).values
    agrees = covered & (zbuffer <= near * (1 + AGREE_STEPS * math.pi / height))
    blend = torch.as_tensor(np.asarray(weights, dtype=np.float32))[:, None] * agrees + 1e-9 * agrees
    total = blend.sum(0)
    hole = total == 0
    mixed = (blend[..., None] * warped.view(count, pixels, 3)).sum(0) / total.clamp(min=1e-30)[:, None]
    idw_flat = idw.reshape(pixels, 3)
    result = torch.where(hole[:, None], idw_flat, mixed)
    shape = (height, width)
    return Warp(colours=warped.view(count, *shape, 3), agrees=agrees.view(count, *shape), depth=torch.where(hole, math.inf, near).view(shape),
                hole=hole.view(shape), idw=idw_flat.view(*shape, 3), result=result.view(*shape, 3))


class Reprojection(HdrMethod):
    """The `reproject` method: the enclosing simplex's probes warped to the query (see the module)."""

    name = REPROJECT
    variant = "torch fp32"

    def __init__(self, geometry: ProbeGeometry, triangulation: Triangulation, inputs_label: str = "captured probes"):
        self.geometry, self.triangulation, self.inputs_label = geometry, triangulation, inputs_label
        self.probe_maps = geometry.colours.view(-1, geometry.height, geometry.width, 3)

    @property
    def map_height(self) -> int:
        return self.geometry.height

    @classmethod
    def from_files(cls, probes_dir: str | Path, triangulation: Triangulation) -> "Reprojection":
        maps, depths, normals, positions = [], [], [], []
        for i in triangulation.ids:
            path = Path(probes_dir) / f"{i}.exr"
            rgb, position = read_exr(path)
            depth, normal = read_geometry(path)
            if position is None:
                raise ValueError(f"{path}: no capturePosition attribute; re-capture the probes")
            maps.append(rgb), depths.append(depth), normals.append(normal), positions.append(position)
        return cls(ProbeGeometry(np.stack(maps), np.stack(depths), np.stack(normals), np.stack(positions)),
                   triangulation)

    def prepare(self, position) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(probe indices, IDW weights, position): the probes of the simplex around the query."""
        position = np.asarray(position, dtype=np.float64)
        probes, weights = self.triangulation.idw(self.triangulation.coordinates(position))
        return probes, weights, position

    def warp(self, prepared) -> Warp:
        probes, weights, position = prepared
        idw = torch.tensordot(torch.as_tensor(weights, dtype=torch.float32), self.probe_maps[probes], dims=1)
        return warp(self.geometry, probes, weights, position, idw)

    def run(self, prepared) -> np.ndarray:
        return self.warp(prepared).result.numpy()


def feature_channels(probes: int) -> int:
    """CNN3's input channels for a warp of `probes` probes (see features): 20 for a triangle's 3."""
    return 3 + 3 + 3 * probes + probes + 1 + 1


def features(warped: Warp, exposure: float, encoding: str) -> np.ndarray:
    """What CNN3 sees of one warp, (feature_channels(k), h, w) in [0, 1] for k probes: the reprojected map,
    the IDW map and each probe's warped map in the training encoding (3 + 3 + 3k), whether each probe agrees
    with the nearest surface (k), the hole mask (1) and the nearest surface's nearness 1 / (1 + depth in
    metres) (1; 0 for sky and holes)."""
    def unit(hdr: torch.Tensor) -> np.ndarray:
        return to_unit(encode(hdr.numpy(), exposure, encoding), encoding)

    maps = [unit(warped.result), unit(warped.idw)] + [unit(c) * a.numpy()[None] for c, a in
                                                      zip(warped.colours, warped.agrees)]
    masks = [warped.agrees.float().numpy(), warped.hole.float().numpy()[None],
             (1 / (1 + warped.depth)).numpy()[None]]
    return np.concatenate(maps + masks).astype(np.float32)
