"""Depth-aware probes: what each probe of the enclosing simplex saw, warped to the query point.

Every probe stores, beside its radiance, the radial depth and the surface normal along each pixel-centre
ray (panorama.read_geometry). Its pixels become world points, and neighbouring points are joined into a
mesh, two triangles a pixel quad, except where the surface is discontinuous. Seen from the query point,
each probe's mesh is ray cast through the query's pixel centres (Mitsuba's BVH, one per probe, built once:
the cost is the pixels', whatever the triangles' size on screen), radiance interpolated barycentrically
from the hit triangle's corners. A point-splat layer underneath keeps surfaces too thin to keep a triangle
(a column one pixel wide), and each probe's sky (rays that escaped) stays in its direction, infinitely far.
Each probe's nearest fragment per pixel is its view of the query's pixel.

Across probes, each is weighted by the paper's inverse-distance weight faded to zero as the query nears the
simplex's edge opposite it (`blend_weights`), and the nearest surface occludes the others in proportion to
its probe's weight: both go to zero before the query leaves the simplex, so no probe, and no surface only it
sees, pops in or out at an edge. Pixels no probe saw (disocclusions) are holes, filled from the plain blend
of the probes with the same weights.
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
from ..scene.backend import mitsuba
from ..scene.triangulation import Triangulation, idw_weights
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
# A probe's mesh shows one of its pixels when the pixel's own ray hits the mesh within this relative distance
# of the pixel's depth (float32 casting); the pixels it does not show keep a point splat.
SHOWN_TOLERANCE = 1e-4
# A probe's inverse-distance weight fades linearly to zero as its barycentric coordinate goes from this to 0
# (the query nears the simplex's edge opposite it): narrow enough to keep the IDW blend's accuracy inside the
# simplex (held-out MSE within 3 % of unfaded IDW weights in every default scene), wide enough to be smooth.
EDGE_FADE = 0.05
# A probe whose blend weight is below this fades its surfaces' occlusion of the other probes' out linearly
# (at this weight and above it occludes fully): near a simplex's edge, where its weight goes to zero, what
# only it sees fades out instead of vanishing at the edge.
OCCLUSION_FADE = 0.1


@dataclass
class Warp:
    """One query's reprojection: per-probe warped radiance and visibility, and the blended map.

    All maps are (height, width, ...) at the query's resolution; the probe axis comes first."""

    colours: torch.Tensor     # (k, h, w, 3) each probe's warped linear radiance (0 where it covers nothing)
    visibility: torch.Tensor  # (k, h, w) in [0, 1]: the probe covers the pixel and no nearer surface hides it
    depth: torch.Tensor       # (h, w) distance from the query to the nearest visible surface (+inf: sky or hole)
    hole: torch.Tensor        # (h, w) no probe covers the pixel: filled from the plain blend
    plain: torch.Tensor       # (h, w, 3) the probes' plain blend with the same weights, the hole fill
    result: torch.Tensor      # (h, w, 3) the reprojected map, linear HDR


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
        # the meshes are cast in float32 relative to the probes' centre: millimetres a kilometre away
        self.origin = self.positions.mean(dim=0)
        self._casters: list | None = None
        self._splat_pixels: list[torch.Tensor] = []
        self._triangles: dict[int, np.ndarray] = {}

    def triangles(self, k: int) -> np.ndarray:
        """Probe k's mesh: triangles (t, 3) of flat pixel indices (mesh_triangles), made once: the casters
        and the mesh export both use them."""
        if k not in self._triangles:
            h, w = self.height, self.width
            self._triangles[k] = mesh_triangles(self.positions[k].numpy(), self.points[k].numpy().reshape(h, w, 3),
                                                self.depths[k].reshape(h, w).astype(np.float64),
                                                self.normals[k].reshape(h, w, 3).astype(np.float64))
        return self._triangles[k]

    def cast(self, k: int, query: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(covered (p,), radial depth (p,), radiance (p, 3)) of each of the query's pixel-centre rays on probe
        k's mesh (MeshCaster.cast: first hits, or the probe's sky at infinity)."""
        self._build()
        return self._casters[k].cast(query - self.origin)

    def splat_pixels(self, k: int) -> torch.Tensor:
        """Probe k's surface pixels that keep a point splat: those its own mesh does not show from the probe
        itself (a column one pixel wide) and those on the mesh's border (fewer than the six triangles of an
        inner vertex), whose splats fill the cracks a broken surface opens from other viewpoints. Inside
        the mesh a splat would always lie behind it."""
        self._build()
        return self._splat_pixels[k]

    def _build(self) -> None:
        """Every probe's mesh and BVH at once, so that no query pays for building one."""
        if self._casters is not None:
            return
        self._casters, self._splat_pixels = [], []
        depths = torch.from_numpy(self.depths)
        for k in range(len(self.positions)):
            triangles = self.triangles(k)
            caster = MeshCaster(self.points[k] - self.origin, triangles, self.colours[k], ~self.valid[k],
                                self.directions)
            self._casters.append(caster)
            _, own, _ = caster.cast(self.positions[k] - self.origin)  # also compiles the probe's kernel
            shown = torch.isfinite(own) & ((own - depths[k]).abs() <= SHOWN_TOLERANCE * depths[k])
            inside = torch.from_numpy(np.bincount(triangles.reshape(-1), minlength=len(own)) == 6)
            self._splat_pixels.append(torch.nonzero(self.valid[k] & ~(shown & inside)).view(-1))


class MeshCaster:
    """One probe's triangle mesh in a Mitsuba scene of its own (its BVH), ray cast from any origin through a
    fixed set of directions: the preliminary intersection (distance, triangle, barycentrics, the fast path)
    and the corner colours' blend, in one Dr.Jit kernel."""

    def __init__(self, vertices: torch.Tensor, triangles: np.ndarray, colours: torch.Tensor, sky: torch.Tensor,
                 directions: torch.Tensor):
        """vertices (p, 3) a probe's pixels' points, triangles (t, 3) indices into them, colours (p, 3) its
        map, sky (p,) where it saw sky, directions (p, 3) the unit rays cast (the same pixels)."""
        self.mi, self.dr = mi, dr = mitsuba()
        self.scene, self.faces = None, mi.UInt32()
        if len(triangles):
            mesh = mitsuba_mesh(mi, vertices.numpy(), triangles)
            self.scene = mi.load_dict({"type": "scene", "mesh": mesh})
            self.faces = mi.traverse(mesh)["faces"]  # the mesh's own index buffer, for the colour gather
        self.colours = mi.Float(colours.float().numpy().ravel())
        self.sky = mi.Bool(sky.numpy())
        d = directions.numpy()
        self.directions = mi.Vector3f(mi.Float(d[:, 0]), mi.Float(d[:, 1]), mi.Float(d[:, 2]))
        self.sky_colour = dr.gather(mi.Color3f, self.colours, dr.arange(mi.UInt32, len(d)))
        dr.eval(self.faces, self.colours, self.sky, self.directions, self.sky_colour)
        self.count = len(d)

    def cast(self, origin: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(covered (p,), depth (p,), colour (p, 3)) of the rays from `origin` (3,): where a ray hits the mesh,
        the distance and the corners' colours blended; where it misses and the probe saw sky in that
        direction, the sky's colour at infinity; elsewhere not covered."""
        mi, dr = self.mi, self.dr
        if self.scene is None:
            depth, colour, covered = dr.full(mi.Float, math.inf, self.count), self.sky_colour, self.sky
        else:
            # opaque: the origin is not baked into the kernel as a literal: one compiled kernel for every query
            ray = mi.Ray3f(dr.opaque(mi.Point3f, origin.tolist()), self.directions)
            hit = self.scene.ray_intersect_preliminary(ray)
            valid = hit.is_valid()
            corners = [dr.gather(mi.UInt32, self.faces, hit.prim_index * 3 + c, valid) for c in range(3)]
            u, v = hit.prim_uv.x, hit.prim_uv.y
            blended = sum((dr.gather(mi.Color3f, self.colours, corner, valid) * weight
                           for corner, weight in zip(corners, (1 - u - v, u, v))), mi.Color3f(0))
            depth = dr.select(valid, hit.t, math.inf)
            colour = dr.select(valid, blended, dr.select(self.sky, self.sky_colour, 0))
            covered = valid | self.sky
            dr.eval(depth, colour, covered)
        return (torch.from_numpy(covered.numpy()), torch.from_numpy(depth.numpy()),
                torch.from_numpy(dr.ravel(colour).numpy().reshape(-1, 3)))


def mitsuba_mesh(mi, vertices: np.ndarray, triangles: np.ndarray, name: str = "probe"):
    """A Mitsuba mesh of vertices (v, 3) (stored as float32) and triangles (t, 3) of indices into them."""
    mesh = mi.Mesh(name, len(vertices), len(triangles))
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(np.ascontiguousarray(vertices, dtype=np.float32).ravel())
    params["faces"] = mi.UInt32(np.ascontiguousarray(triangles, dtype=np.uint32).ravel())
    params.update()
    return mesh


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


def _probe_view(geometry: ProbeGeometry, k: int, query: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(covered (p,), depth (p,), colour (p, 3)): probe k's nearest fragment in each of the query's pixels,
    from its mesh's first hits and its sky (ProbeGeometry.cast), and the point splats of its surface pixels
    the mesh does not show, behind them by SPLAT_STEPS pixel angles (surfaces too thin for a triangle)."""
    covered, depth, colour = geometry.cast(k, query)
    splats = geometry.splat_pixels(k)
    if len(splats):
        height, width = geometry.height, geometry.width
        row, col, distance = _latlong((geometry.points[k].index_select(0, splats) - query).float(), height, width)
        pixel = row.long().clamp(max=height - 1) * width + torch.remainder(col.floor().long(), width)
        behind = distance * (1 + SPLAT_STEPS * math.pi / height)
        depth = torch.minimum(depth, torch.full_like(depth, math.inf).scatter_reduce_(0, pixel, behind, "amin"))
        winners = behind <= depth.index_select(0, pixel)  # splats in front of the mesh, or where it is missing
        colour[pixel[winners]] = geometry.colours[k].index_select(0, splats[winners])
        covered[pixel[winners]] = True
    return covered, depth, colour


def warp(geometry: ProbeGeometry, probes: np.ndarray, weights: np.ndarray, position, plain: torch.Tensor) -> Warp:
    """Reproject probes (indices into `geometry`, with their blend weights, >= 0 and summing to 1) to
    `position` (x, y, z); `plain` (h, w, 3) is their plain blend, the fill for holes. The query map has the
    probes' size. A probe of weight 0 contributes nothing, so it is not cast."""
    height, width = geometry.height, geometry.width
    count, pixels = len(probes), height * width
    query = torch.as_tensor(np.asarray(position, dtype=np.float64))
    weight = torch.as_tensor(np.asarray(weights, dtype=np.float32))
    covered = torch.zeros(count, pixels, dtype=torch.bool)
    zbuffer = torch.full((count, pixels), math.inf)
    warped = torch.zeros(count, pixels, 3)
    for slot in range(count):
        if weight[slot] > 0:
            covered[slot], zbuffer[slot], warped[slot] = _probe_view(geometry, int(probes[slot]), query)
    # probe j hides probe i's fragment when j's surface is nearer by more than AGREE_STEPS pixel angles (a
    # hole of i is hidden by anything j covers), in proportion to j's confidence: its weight, faded below
    # OCCLUSION_FADE
    confidence = (weight / OCCLUSION_FADE).clamp(max=1)
    nearer = zbuffer[None, :, :] * (1 + AGREE_STEPS * math.pi / height) < zbuffer[:, None, :]  # [i, j]: j before i
    hides = covered[None, :, :] & (nearer | ~covered[:, None, :])
    visibility = torch.prod(1 - confidence[None, :, None] * hides, dim=1)  # (count, pixels)
    share = weight[:, None] * visibility
    candidates = torch.where(covered[..., None], warped, plain.reshape(1, pixels, 3))
    result = (share[..., None] * candidates).sum(0) / share.sum(0).clamp(min=1e-30)[:, None]
    visible = covered & (share > 0)
    near = torch.where(visible, zbuffer, torch.full_like(zbuffer, math.inf)).min(0).values
    hole = ~covered.any(0)
    shape = (height, width)
    return Warp(colours=warped.view(count, *shape, 3), visibility=(visibility * covered).view(count, *shape),
                depth=near.view(shape), hole=hole.view(shape), plain=plain.reshape(*shape, 3), result=result.view(*shape, 3))


class Reprojection(HdrMethod):
    """The `reproject` method: the enclosing simplex's probes warped to the query (see the module)."""

    name = REPROJECT
    variant = "Mitsuba ray casting + torch fp32"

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
        """(probe indices, blend_weights, position): the probes of the simplex around the query (the closest
        simplex outside the probes' hull)."""
        position = np.asarray(position, dtype=np.float64)
        coords = self.triangulation.coordinates(position)
        probes, barycentric = self.triangulation.locate(coords)
        return probes, blend_weights(idw_weights(self.triangulation.positions[probes], coords), barycentric), position

    def warp(self, prepared) -> Warp:
        probes, weights, position = prepared
        plain = torch.tensordot(torch.as_tensor(weights, dtype=torch.float32), self.probe_maps[probes], dims=1)
        return warp(self.geometry, probes, weights, position, plain)

    def run(self, prepared) -> np.ndarray:
        return self.warp(prepared).result.numpy()


def blend_weights(idw: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
    """The probes' weights: their IDW weights, each faded linearly to zero as its barycentric coordinate
    falls below EDGE_FADE, normalised to sum 1. At an edge the probe opposite it has weight 0, and the
    others' weights are the same from the simplices on both sides, so the blend is continuous there."""
    faded = idw * np.clip(np.asarray(barycentric) / EDGE_FADE, 0, 1)
    return faded / faded.sum()


def feature_channels(probes: int) -> int:
    """CNN3's input channels for a warp of `probes` probes (see features): 20 for a triangle's 3."""
    return 3 + 3 + 3 * probes + probes + 1 + 1


def features(warped: Warp, exposure: float, encoding: str) -> np.ndarray:
    """What CNN3 sees of one warp, (feature_channels(k), h, w) in [0, 1] for k probes: the reprojected map,
    the plain blend and each probe's warped map weighted by its visibility, in the training encoding
    (3 + 3 + 3k), each probe's visibility (k), the hole mask (1) and the nearest surface's nearness
    1 / (1 + depth in metres) (1; 0 for sky and holes)."""
    def unit(hdr: torch.Tensor) -> np.ndarray:
        return to_unit(encode(hdr.numpy(), exposure, encoding), encoding)

    maps = [unit(warped.result), unit(warped.plain)] + [unit(c) * v.numpy()[None] for c, v in
                                                        zip(warped.colours, warped.visibility)]
    masks = [warped.visibility.numpy(), warped.hole.float().numpy()[None],
             (1 / (1 + warped.depth)).numpy()[None]]
    return np.concatenate(maps + masks).astype(np.float32)
