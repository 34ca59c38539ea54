"""Depth-aware probes: what each probe of the enclosing simplex saw, warped to the query point.

Every probe stores, beside its radiance, the radial depth and the surface normal along each pixel-centre
ray (panorama.read_geometry). Its pixels become world points, and neighbouring points are joined into a
mesh, two triangles a pixel quad, except where the surface is discontinuous. Seen from the query point,
each probe's mesh is ray cast through the query's pixel centres (Mitsuba's BVH, one per probe, built once:
the cost is the pixels', whatever the triangles' size on screen), radiance interpolated barycentrically
from the hit triangle's corners. A point-splat layer underneath keeps surfaces too thin to keep a triangle
(a column one pixel wide), each splat spread over the four pixels around it so that what it covers moves
continuously with the query, and each probe's sky (rays that escaped) stays in its direction, infinitely far.
Each probe's nearest fragment per pixel, and the share of the pixel it covers, is its view of the query's pixel.

Across probes, each is weighted by the paper's inverse-distance weight faded to zero as the query nears the
simplex's edge opposite it (`blend_weights`), and the nearest surface occludes the others in proportion to
its probe's weight and coverage: both go to zero before the query leaves the simplex, so no probe, and no
surface only it sees, pops in or out at an edge. Pixels no probe saw (disocclusions), and the share of a pixel
that splats leave open, are filled from the plain blend of the probes with the same weights.
"""
from __future__ import annotations

import functools
import math
import operator
import time
from functools import cached_property
from pathlib import Path

import numpy as np

from ..core.encoding import encode, to_unit
from ..core.names import REPROJECT
from ..core.panorama import box_downsample, pixel_directions, read_exr, read_geometry
from ..scene.backend import mitsuba
from ..scene.triangulation import Triangulation, idw_weights
from .protocol import HdrMethod

# Two neighbouring pixels lie on one surface when their depths differ by at most this many pixel angles
# (a relative step; 0.25 at 128 x 64) ... Chosen with AGREE_STEPS on the training grid's captures of the
# default scenes, against the render loop's jumps (docs/methods.md, "Why frames jumped").
CONTINUOUS_STEPS = 5.0
# ... or, for a surface seen at a grazing angle, when the tangent plane at one end of each edge predicts
# the depth at the other end within this relative tolerance (at a silhouette it does not).
TANGENT_TOLERANCE = 0.05
# Point splats sit this many pixel angles (relative depth) behind their point: a splat stands for its whole
# pixel, which at a corner or silhouette sees nearer surfaces than the pixel centre does, so the mesh must
# win on its own surface; a thin object well in front of what is behind it still wins.
SPLAT_STEPS = 2.0
# Probes whose surface lies within this many pixel angles (relative depth; 0.59 at 128 x 64) of the nearest
# see the same surface and are blended: a probe's mesh is a chord of the true surface, off by a pixel angle
# across a concave corner and by several where it saw foliage or a surface at a grazing angle, so the
# tolerance scales with the map's resolution; wider, fewer pixels flip between probes as the query moves.
AGREE_STEPS = 12.0
# The query's rays leave this fraction of a pixel below and beside the pixel centres, across the mesh's pixel
# quads, not along an edge: from a probe's own position a ray through a centre would pass exactly through a
# vertex of its mesh, where Embree's (not watertight) test lets about 7 % of them slip between the six triangles.
RAY_NUDGE = 1e-4
# A probe's inverse-distance weight fades linearly to zero as its barycentric coordinate goes from this to 0
# (the query nears the simplex's edge opposite it): narrow enough to keep the IDW blend's accuracy inside the
# simplex (held-out MSE within 3 % of unfaded IDW weights in every default scene), wide enough to be smooth.
EDGE_FADE = 0.05
# A probe whose blend weight is below this fades its surfaces' occlusion of the other probes' out linearly
# (at this weight and above it occludes fully): near a simplex's edge, where its weight goes to zero, what
# only it sees fades out instead of vanishing at the edge.
OCCLUSION_FADE = 0.1
# Cast as packets, the query's rays go out in square tiles of this many pixels a side: rays that leave side by
# side traverse a probe's BVH together (at 512 x 256, a cast 15 % faster than in rows).
RAY_TILE = 4


def _field(name: str, doc: str):
    """A Warp field: its Dr.Jit value (a list of them, one a probe, for the per-probe fields) read back as
    numpy when first asked for."""
    def read(self) -> np.ndarray:
        value = self._values[name]
        return np.stack([self._read(v) for v in value]) if isinstance(value, list) else self._read(value)
    read.__doc__ = doc
    return cached_property(read)


class Warp:
    """One query's reprojection: per-probe warped radiance and visibility, and the blended map, as numpy
    arrays (h, w, ...) at the query's resolution, the probe axis first, read from the frozen warp's Dr.Jit
    arrays when first asked for. A method's `run` has the warp compute the result alone (no other field)."""

    colours = _field("colours", "(k, h, w, 3) each probe's warped linear radiance: its nearest fragment's "
                                 "(splats in front of its mesh: their share over it), 0 where it covers nothing.")
    visibility = _field("visibility", "(k, h, w) in [0, 1]: the share of the pixel the probe covers that no nearer "
                                       "surface hides.")
    depth = _field("depth", "(h, w) distance from the query to the nearest visible surface (+inf: sky or hole).")
    hole = _field("hole", "(h, w) bool: no probe covers any of the pixel, so it is the plain blend.")
    plain = _field("plain", "(h, w, 3) the probes' plain blend with the same weights, the hole fill.")
    result = _field("result", "(h, w, 3) the reprojected map, linear HDR.")

    def __init__(self, height: int, width: int, values: dict):
        self.height, self.width, self._values = height, width, values

    def _read(self, value) -> np.ndarray:
        _, dr = mitsuba()
        flat = dr.ravel(value).numpy()  # Color3f: interleaved r g b per pixel
        return flat.reshape(self.height, self.width, *(() if len(flat) == self.height * self.width else (-1,)))


class ProbeGeometry:
    """The probes of one scene as world-space meshes: points, radiance, validity and triangles."""

    def arrays(self) -> dict[str, np.ndarray]:
        """What rebuilds this geometry (ProbeGeometry(**arrays)): for a model file that predicts anywhere."""
        n = len(self.depths)
        return {"maps": self.colours.reshape(n, self.height, self.width, 3),
                "depths": self.depths.reshape(n, self.height, self.width),
                "normals": self.normals.reshape(n, self.height, self.width, 3),
                "positions": self.positions}

    def __init__(self, maps: np.ndarray, depths: np.ndarray, normals: np.ndarray, positions: np.ndarray):
        """maps (n, h, w, 3) linear radiance, depths (n, h, w) radial (+inf: escaped), normals (n, h, w, 3),
        positions (n, 3) the capture positions."""
        n, h, w, _ = maps.shape
        self.height, self.width = h, w
        self.positions = np.asarray(positions, dtype=np.float64)
        self.directions = pixel_directions(h, w).reshape(h * w, 3)
        self.cast_directions = pixel_directions(h, w, np.full((h, w, 2), RAY_NUDGE)).reshape(h * w, 3)
        depths = np.asarray(depths, dtype=np.float64).reshape(n, h * w)
        self.valid = np.isfinite(depths)
        self.depths, self.normals = depths.astype(np.float32), np.asarray(normals, dtype=np.float32)
        # float64: points 1 km from the origin keep millimetres
        self.points = self.positions[:, None] + np.where(self.valid, depths, 0)[..., None] * self.directions
        self.colours = np.ascontiguousarray(maps, dtype=np.float32).reshape(n, h * w, 3)
        # the meshes are cast, and the splats projected, in float32 relative to the probes' centre:
        # millimetres a kilometre away
        self.origin = self.positions.mean(axis=0)
        self._views: list[ProbeView] | None = None
        self._arrays: ProbeArrays | None = None
        # the warp's kernels after the casts (blend_casts), recorded once per layout of their inputs (which
        # probes are cast, whether the simplex has splats) and replayed without tracing again: one a geometry,
        # whose map size its kernels hold as literals
        self.frozen_warp = None
        self._triangles: dict[int, np.ndarray] = {}

    def triangles(self, k: int) -> np.ndarray:
        """Probe k's mesh: triangles (t, 3) of flat pixel indices (mesh_triangles), made once: the casters
        and the mesh export both use them."""
        if k not in self._triangles:
            h, w = self.height, self.width
            self._triangles[k] = mesh_triangles(self.positions[k], self.points[k].reshape(h, w, 3),
                                                self.depths[k].reshape(h, w).astype(np.float64),
                                                self.normals[k].reshape(h, w, 3).astype(np.float64))
        return self._triangles[k]

    def view(self, k: int) -> "ProbeView":
        """Probe k's mesh and BVH (every probe's built at once, with their arrays, so that no query pays for one),
        all cast in the packet mode this machine runs faster (faster_packet_mode)."""
        if self._views is None:
            rays = cast_rays(self.cast_directions, self.height, self.width)  # every caster's, in each mode's order
            self._views = [ProbeView(self, k, rays) for k in range(len(self.positions))]
            coherent = faster_packet_mode([view.caster for view in self._views], [self.relative(point) for point in
                                                                                  self.between_neighbours()])
            for view in self._views:
                view.caster.coherent = coherent
            self._arrays = ProbeArrays(self, self._views)  # after the mode: the warp reads its rays' order
        return self._views[k]

    def between_neighbours(self) -> np.ndarray:
        """(n, 3) for each probe, the midpoint to its nearest other probe: where a query sees its mesh from."""
        if len(self.positions) == 1:
            return self.positions.copy()
        distance = np.linalg.norm(self.positions[:, None] - self.positions[None], axis=-1)
        np.fill_diagonal(distance, np.inf)
        return (self.positions + self.positions[distance.argmin(axis=1)]) / 2

    @property
    def probe_arrays(self) -> "ProbeArrays":
        """Every probe's Dr.Jit arrays, one set (ProbeArrays)."""
        self.view(0)
        return self._arrays

    def cast(self, k: int, query) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(covered (p,), radial depth (p,), radiance (p, 3)) of each of the query's rays (RAY_NUDGE off the
        pixel centres) on probe k's mesh alone (MeshCaster.cast: first hits, or the probe's sky at infinity), as
        numpy arrays."""
        _, dr = mitsuba()
        covered, depth, colour = self.view(k).caster.cast(self.relative(query))
        return covered.numpy(), depth.numpy(), dr.ravel(colour).numpy().reshape(-1, 3)

    def relative(self, point) -> list[float]:
        """A world point relative to the probes' centre, the frame the meshes and splats are in."""
        return (np.asarray(point, dtype=np.float64) - self.origin).tolist()


class ProbeView:
    """What probe k of a geometry shows from any query: its mesh's first hits (MeshCaster) and its sky, and
    which of its surface pixels keep a point splat (ProbeArrays, spread_splats): those that are not inner
    vertices of its mesh (fewer than six triangles), in no triangle (a column one pixel wide) or on the mesh's
    border, whose splats fill the cracks a broken surface opens from other viewpoints. Inside the mesh a splat
    would always lie behind it. (From the probe itself the mesh is a height field over the pixels' directions,
    so it shows every vertex of its triangles.)"""

    def __init__(self, geometry: ProbeGeometry, k: int, rays: dict[bool, CastRays]):
        triangles = geometry.triangles(k)
        vertices = geometry.points[k] - geometry.origin
        self.caster = MeshCaster(vertices, triangles, geometry.colours[k], ~geometry.valid[k], rays)
        inside = np.bincount(triangles.reshape(-1), minlength=len(vertices)) == 6
        self.splat_pixels = np.flatnonzero(geometry.valid[k] & ~inside)
        self.caster.trace(geometry.relative(geometry.positions[k]))  # compiles the cast kernel the warp runs


class ProbeArrays:
    """Every probe's Dr.Jit arrays in one set a geometry, what the warp reads after the casts: the meshes'
    index buffers one after another, the maps, the sky masks and the point splats (ProbeView.splat_pixels),
    each probe's at an offset. One layout for every simplex, so the frozen warp records its kernels once per
    pattern of probes cast, not once a simplex."""

    def __init__(self, geometry: ProbeGeometry, views: list[ProbeView]):
        self.mi, self.dr = mi, dr = mitsuba()
        self.pixels = pixels = geometry.height * geometry.width
        faces = [view.caster.faces.numpy() for view in views]
        face_starts = np.cumsum([0] + [len(f) for f in faces])
        self.splat_counts = [len(view.splat_pixels) for view in views]
        self.splat_starts = np.cumsum([0] + self.splat_counts)
        points = [geometry.points[k][view.splat_pixels] - geometry.origin for k, view in enumerate(views)]
        colours = [geometry.colours[k][view.splat_pixels] for k, view in enumerate(views)]
        # each ends in one unused entry: a frozen function cannot take an empty array (no triangle or no splat)
        self.values = {"faces": mi.UInt32(np.concatenate(faces + [np.zeros(3)]).astype(np.uint32)),
                       "maps": _vectors(mi, geometry.colours.reshape(-1, 3), mi.Color3f),
                       "sky": mi.Bool(~geometry.valid.reshape(-1)),
                       "slot": views[0].caster.rays.slot,  # every probe casts in the same order
                       "splat_points": _vectors(mi, np.concatenate(points + [np.zeros((1, 3))]), mi.Point3f),
                       "splat_colours": _vectors(mi, np.concatenate(colours + [np.zeros((1, 3))]), mi.Color3f)}
        # each probe's offsets into them, opaque scalars (not literals: one kernel for every probe)
        self.offsets = [{"face": dr.opaque(mi.UInt32, int(face)), "pixel": dr.opaque(mi.UInt32, k * pixels)}
                        for k, face in enumerate(face_starts[:-1])]
        dr.eval(*self.values.values(), *(value for offset in self.offsets for value in offset.values()))
        self._simplices: dict[tuple[int, ...], dict | None] = {}

    def lanes(self, probes) -> dict | None:
        """A simplex's probes' splats (None without any): their indices, the first buffer pixel of each one's
        probe (its place in the simplex x pixels) and one lane a splat corner (4 a splat), made once a simplex."""
        probes = tuple(int(k) for k in probes)
        if probes not in self._simplices:
            mi, dr = self.mi, self.dr
            splats = np.concatenate([np.arange(self.splat_starts[k], self.splat_starts[k + 1]) for k in probes])
            base = np.repeat(np.arange(len(probes)) * self.pixels, [self.splat_counts[k] for k in probes])
            lanes = None
            if len(splats):
                lanes = {"splat": _owned(mi.UInt32, splats), "base": _owned(mi.UInt32, base),
                         "corner": dr.arange(mi.UInt32, 4 * len(splats))}
                dr.eval(*lanes.values())
            self._simplices[probes] = lanes
        return self._simplices[probes]


def shade(hit, slot, pixels: int, faces, maps, sky, offsets: dict | None = None) -> tuple:
    """(covered (p,), depth (p,), colour (p, 3)) Dr.Jit arrays in pixel order, unevaluated, of one probe's
    preliminary hits (t, triangle, u, v; None: the probe has no mesh) of the query's `pixels` rays in cast
    order (CastRays.slot: where each pixel's ray is in it, None: in pixel order): where a ray hits the mesh,
    the distance and the corners' colours blended; where it misses and the probe saw sky in that direction,
    the sky's colour at infinity; elsewhere not covered. `faces`, `maps` and `sky` hold the probe's index
    buffer, map and sky mask at `offsets` (ProbeArrays), or alone."""
    mi, dr = mitsuba()
    face0, pixel0 = (offsets["face"], offsets["pixel"]) if offsets else (0, 0)
    index = dr.arange(mi.UInt32, pixels) + pixel0
    saw_sky = dr.gather(mi.Bool, sky, index)
    sky_colour = dr.select(saw_sky, dr.gather(mi.Color3f, maps, index), 0)
    if hit is None:
        return saw_sky, dr.full(mi.Float, math.inf, pixels), sky_colour
    t, prim, u, v = hit if slot is None else (dr.gather(type(value), value, slot) for value in hit)
    valid = t < math.inf  # +inf where the ray missed
    corners = [dr.gather(mi.UInt32, faces, face0 + prim * 3 + c, valid) for c in range(3)]
    blended = sum((dr.gather(mi.Color3f, maps, pixel0 + corner, valid) * weight
                   for corner, weight in zip(corners, (1 - u - v, u, v))), mi.Color3f(0))
    return valid | saw_sky, t, dr.select(valid, blended, sky_colour)


def spread_splats(arrays: dict, lanes: dict, query, probes: int, height: int, width: int) -> list[tuple]:
    """Each of a simplex's `probes` probes' (alpha, depth, colour) Dr.Jit arrays over the query's pixels,
    unevaluated but for the scatters: the share of each pixel its point splats cover (0-1), their depth and
    colour, for all the probes at once (one projection and one accumulation kernel, into one buffer of
    probes x pixels). `arrays` and `lanes` are ProbeArrays.values and .lanes; `query` is an opaque Point3f
    relative to the geometry's origin. Splats lie SPLAT_STEPS pixel angles behind their point.

    A splat is spread over the four pixels around where it lands (smoothstep-bilinear weights), so a
    pixel's splat coverage is the sum (at most 1) of the weights of the splats on its nearest splatted
    surface (within AGREE_STEPS pixel angles of the nearest), and it changes continuously as the query
    moves: a splat landing in one pixel alone would hop from pixel to pixel, a flicker of the splats' whole
    contrast."""
    mi, dr = mitsuba()
    splat = lanes["splat"]
    offset = dr.gather(mi.Point3f, arrays["splat_points"], splat) - query
    distance = dr.norm(offset)
    safe = dr.select(distance > 0, distance, 1)
    # the splat's position in pixel units, relative to the pixel centres (at half-integers)
    row = dr.acos(dr.clip(offset.y / safe, -1, 1)) * (height / math.pi) - 0.5
    col = (math.pi - dr.atan2(offset.x, offset.z)) * (width / (2 * math.pi)) - 0.5
    behind = distance * (1 + SPLAT_STEPS * math.pi / height)
    dr.eval(row, col, behind)  # the projection once a splat: its trigonometry is the cost
    # one lane per splat and pixel around it, four a splat: the corner's row and column offsets (0 or 1)
    corner_splat, corner = lanes["corner"] >> 2, lanes["corner"] & 3
    corner_row, corner_col = corner >= 2, (corner & 1) == 1
    row, col, behind = (dr.gather(mi.Float, value, corner_splat) for value in (row, col, behind))
    row0, col0 = dr.floor(row), dr.floor(col)
    # smoothstep, not linear, weights: still a partition of unity, continuous, but a splat near a pixel
    # centre stays in that pixel (held-out MSE as the single-pixel splats' in every scene, 1 % higher
    # with linear weights in corridor)
    fraction_row, fraction_col = (f * f * (3 - 2 * f) for f in (row - row0, col - col0))
    weight = (dr.select(corner_row, fraction_row, 1 - fraction_row)
              * dr.select(corner_col, fraction_col, 1 - fraction_col))
    r = dr.clip(mi.Int32(row0) + dr.select(corner_row, 1, 0), 0, height - 1)  # the poles keep it
    c = mi.Int32(col0) + dr.select(corner_col, 1, 0)
    c = dr.select(c < 0, c + width, dr.select(c >= width, c - width, c))
    pixel = dr.gather(mi.UInt32, lanes["base"], corner_splat) + mi.UInt32(r * width + c)
    lands = weight > 0
    pixels = height * width
    atomic = dr.ReduceMode.Direct  # plain atomics: the default copies the pixel buffers once a thread
    depth = dr.full(mi.Float, math.inf, probes * pixels)
    dr.scatter_reduce(dr.ReduceOp.Min, depth, behind, pixel, lands, mode=atomic)
    dr.eval(depth)
    agree = 1 + AGREE_STEPS * math.pi / height
    on_front = lands & (behind <= dr.gather(mi.Float, depth, pixel) * agree)
    colour = dr.gather(mi.Color3f, arrays["splat_colours"], dr.gather(mi.UInt32, splat, corner_splat))
    weight_sum, colour_sum = dr.zeros(mi.Float, probes * pixels), dr.zeros(mi.Color3f, probes * pixels)
    dr.scatter_reduce(dr.ReduceOp.Add, weight_sum, weight, pixel, on_front, mode=atomic)
    dr.scatter_reduce(dr.ReduceOp.Add, colour_sum, colour * weight, pixel, on_front, mode=atomic)
    dr.eval(weight_sum, colour_sum)
    index = dr.arange(mi.UInt32, pixels)
    layers = []
    for i in range(probes):
        at = index + i * pixels
        total = dr.gather(mi.Float, weight_sum, at)
        layers.append((dr.minimum(total, 1), dr.gather(mi.Float, depth, at),
                       dr.gather(mi.Color3f, colour_sum, at) / dr.maximum(total, 1e-30)))
    return layers


def nearest_fragment(mesh: tuple, splats: tuple | None) -> tuple:
    """(coverage, depth, colour) Dr.Jit arrays over the query's pixels of one probe: the share of each pixel it
    covers (0-1) and its nearest fragment there, of its mesh (MeshCaster.cast) or its splats (spread_splats).
    A mesh hit or the probe's sky covers its pixel; splats in front of the mesh cover their share over it, in
    front of the probe's sky only their share."""
    mi, dr = mitsuba()
    covered, mesh_depth, mesh_colour = mesh
    coverage = mi.Float(covered)
    if splats is None:
        return coverage, mesh_depth, mesh_colour
    alpha, splat_depth, splat_colour = splats
    front = (alpha > 0) & (splat_depth < mesh_depth)  # splats in front of the mesh, or where it is missing
    # over the mesh, the splats' open share shows the mesh; over the probe's sky (no surface) it stays
    # open, for the other probes' surfaces or the fill
    mesh_hit = dr.isfinite(mesh_depth)
    colour = dr.select(front, dr.select(mesh_hit, alpha * splat_colour + (1 - alpha) * mesh_colour, splat_colour),
                       mesh_colour)
    coverage = dr.select(front, dr.select(mesh_hit, 1, alpha), coverage)
    # over the mesh, the depth goes from the mesh's to the splats' with their share: a splat spread onto the
    # next pixel of a surface seen at a grazing angle, farther there than the splat's offset, barely moves it
    depth = dr.select(front, dr.select(mesh_hit, alpha * splat_depth + (1 - alpha) * mesh_depth, splat_depth),
                      mesh_depth)
    return coverage, depth, colour


def _owned(kind, array: np.ndarray):
    """A Dr.Jit array of `kind` holding a copy of `array` in its own memory, not mapped from numpy's: the frozen
    warp records its kernels again whenever an input's alignment changes, and numpy's buffers have any."""
    _, dr = mitsuba()
    return kind(np.asarray(array)) + dr.opaque(kind, 0)


def _vectors(mi, array: np.ndarray, kind):
    """A Dr.Jit 3-vector array (Point3f, Color3f, ...) of a numpy array (n, 3), as float32."""
    columns = np.ascontiguousarray(np.asarray(array, dtype=np.float32).T)
    return kind(*(mi.Float(c) for c in columns))


class CastRays:
    """The query's unit rays, one a pixel, in the order one packet mode casts them, and `slot`: where each
    pixel's ray is in that order (None: in pixel order), to bring the hits back to pixel order."""

    def __init__(self, directions: np.ndarray, order: np.ndarray | None = None):
        """directions (p, 3) in pixel order; `order` (p,) the pixels in the order their rays are cast."""
        mi, dr = mitsuba()
        self.slot = None if order is None else mi.UInt32(np.argsort(order))
        self.directions = _vectors(mi, directions if order is None else directions[order], mi.Vector3f)
        dr.eval(self.directions, self.slot)


def cast_rays(directions: np.ndarray, height: int, width: int) -> dict[bool, CastRays]:
    """The rays of a height x width query map (directions (p, 3)) for each packet mode (MeshCaster.coherent):
    packets tile by tile (tile_order), single rays in pixel order (a ray traversed alone gains nothing from
    its neighbours, and its hits need no gather back: a warp 4-7 % faster at 128 x 64 on an AMD EPYC)."""
    return {True: CastRays(directions, tile_order(height, width)), False: CastRays(directions)}


class MeshCaster:
    """One probe's triangle mesh in a Mitsuba scene of its own (its BVH), ray cast from any origin through a
    fixed set of directions: the preliminary intersection (distance, triangle, barycentrics, the fast path),
    one Dr.Jit kernel a probe, compiled once, then shaded (`shade`). `coherent`: Embree traverses the rays as
    packets (they share an origin and go out tile by tile) rather than one by one (in pixel order); the hits
    are the same."""

    coherent = True

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, colours: np.ndarray, sky: np.ndarray,
                 rays: dict[bool, CastRays]):
        """vertices (p, 3) a probe's pixels' points, triangles (t, 3) indices into them, colours (p, 3) its
        map, sky (p,) where it saw sky; `rays` the unit rays cast (the same pixels) in each packet mode's
        order (cast_rays), the results coming back in pixel order."""
        self.mi, self.dr = mi, dr = mitsuba()
        self.scene, self.faces = None, mi.UInt32()
        if len(triangles):
            mesh = mitsuba_mesh(mi, vertices, triangles)
            self.scene = mi.load_dict({"type": "scene", "mesh": mesh})
            self.faces = mi.traverse(mesh)["faces"]  # the mesh's own index buffer, for the colour gather
        self.map = _vectors(mi, colours, mi.Color3f)  # the probe's own map
        self.sky = mi.Bool(np.asarray(sky, dtype=bool))
        self._rays = rays
        dr.eval(self.faces, self.map, self.sky)

    @property
    def rays(self) -> CastRays:
        """The rays in the order this caster's packet mode casts them."""
        return self._rays[self.coherent]

    def trace(self, origin) -> tuple | None:
        """(t, triangle, u, v) Dr.Jit arrays, evaluated, in cast order: the first hits of the rays from `origin`
        (x, y, z or an opaque Point3f) on the mesh (t = +inf where a ray misses); None without a mesh."""
        if self.scene is None:
            return None
        mi, dr = self.mi, self.dr
        # opaque: the origin is not baked into the kernel as a literal: one compiled kernel for every query
        origin = origin if isinstance(origin, mi.Point3f) else dr.opaque(mi.Point3f, list(origin))
        hit = self.scene.ray_intersect_preliminary(mi.Ray3f(origin, self.rays.directions), coherent=self.coherent)
        dr.eval(hit.t, hit.prim_index, hit.prim_uv)  # the cast alone: shading gathers from it
        return hit.t, hit.prim_index, hit.prim_uv.x, hit.prim_uv.y

    def cast(self, origin) -> tuple:
        """(covered (p,), depth (p,), colour (p, 3)) Dr.Jit arrays, evaluated: `shade` of the rays from `origin`."""
        shaded = shade(self.trace(origin), self.rays.slot, self.dr.width(self.sky), self.faces, self.map, self.sky)
        self.dr.eval(*shaded)
        return shaded


def faster_packet_mode(casters: list["MeshCaster"], origins: list, repeats: int = 3) -> bool:
    """Whether the casters' rays, each from its origin, are cast faster as coherent packets than one by one on
    this machine, timed (the least of `repeats` casts of a simplex's worth of meshes, the first four, each mode's
    kernel compiled first). Which wins depends on the CPU's vector width: a third less time coherent on 16-lane
    AVX-512, 20-35 % more on 8-lane AVX2 (an AMD EPYC). No mesh: coherent (nothing is cast)."""
    pairs = [(caster, origin) for caster, origin in zip(casters, origins) if caster.scene is not None][:4]
    if not pairs:
        return True
    _, dr = mitsuba()

    def cast_all(coherent: bool) -> float:
        start = time.perf_counter()
        for caster, origin in pairs:
            caster.coherent = coherent
            caster.trace(origin)
        dr.sync_thread()  # Dr.Jit's kernels run asynchronously: the casts' end
        return time.perf_counter() - start

    cast_all(True), cast_all(False)  # compiles both kernels
    seconds = {True: [], False: []}
    for _ in range(repeats):  # the two modes alternating, so that a drift of the machine's speed hits both
        for mode in seconds:
            seconds[mode].append(cast_all(mode))
    return min(seconds[True]) <= min(seconds[False])


def tile_order(height: int, width: int, tile: int = RAY_TILE) -> np.ndarray:
    """The flat pixel indices of a height x width map tile by tile (tile x tile pixels, the last row and
    column of tiles cut short), rows of tiles first, each tile's pixels row by row."""
    rows, cols = np.divmod(np.arange(height * width), width)
    return np.lexsort((cols % tile, rows % tile, cols // tile, rows // tile))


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


def warp(geometry: ProbeGeometry, probes: np.ndarray, weights: np.ndarray, position, everything: bool = True) -> Warp:
    """Reproject probes (indices into `geometry`, with their blend weights, >= 0 and summing to 1) to
    `position` (x, y, z); what no probe covers of a pixel (a hole, or the part of a pixel the splats leave
    open) is filled from the probes' plain blend with the same weights. The query map has the probes' size.
    A probe of weight 0 contributes nothing, so it is not cast. After each probe's cast, the warp's kernels
    (blend_casts) run frozen: recorded once per layout of their inputs and replayed, not traced again; the
    query and the weights are opaque inputs, not literals, so new queries and simplices run the kernels
    already compiled. `everything`: every Warp field, or the result alone (what a prediction reads)."""
    mi, dr = mitsuba()
    query = dr.opaque(mi.Point3f, geometry.relative(position))
    arrays = geometry.probe_arrays
    hits = cast_probes(geometry, probes, weights, query)
    if geometry.frozen_warp is None:
        geometry.frozen_warp = dr.freeze(blend_casts)
    values = geometry.frozen_warp(arrays.values, hits, [arrays.offsets[int(k)] for k in probes],
                                  arrays.lanes(probes), query, [dr.opaque(mi.Float, float(w)) for w in weights],
                                  geometry.height, geometry.width, everything)
    return Warp(geometry.height, geometry.width, values)


SKIPPED = "skipped"  # a probe of weight 0's place among the casts: not cast


def cast_probes(geometry: ProbeGeometry, probes: np.ndarray, weights: np.ndarray, query) -> list:
    """Each probe's preliminary hits of the query's rays (MeshCaster.trace, evaluated; SKIPPED where its
    weight is 0): the warp's ray casts, the part of a call whose cost is Embree's per ray. `query`: a point
    relative to the geometry's origin (ProbeGeometry.relative), or an opaque Point3f of it."""
    return [geometry.view(int(k)).caster.trace(query) if w > 0 else SKIPPED for k, w in zip(probes, weights)]


def blend_casts(arrays: dict, hits: list, offsets: list, lanes: dict | None, query, weights: list, height: int,
                width: int, everything: bool) -> dict:
    """Warp's values from the probes' casts (MeshCaster.trace, None without a mesh, SKIPPED for a probe of
    weight 0), their `offsets` into ProbeArrays' `arrays` and their splats' `lanes` (None: no splats): a pure
    function of Dr.Jit arrays, so that dr.freeze can record it."""
    mi, dr = mitsuba()
    pixels = height * width
    # probe j hides what probe i covers of a pixel when j's surface is nearer by more than AGREE_STEPS pixel
    # angles, and hides what i leaves open (filled from the plain blend) wherever j covers; in both, by the
    # share of the pixel j covers times j's confidence: its weight, faded below OCCLUSION_FADE
    confidence = [dr.minimum(w / OCCLUSION_FADE, 1) for w in weights]
    layers = (spread_splats(arrays, lanes, query, len(hits), height, width) if lanes is not None
              else [None] * len(hits))
    nothing = dr.zeros(mi.Float, pixels), dr.full(mi.Float, math.inf, pixels), dr.zeros(mi.Color3f, pixels)
    views = [nothing if hit is SKIPPED else
             nearest_fragment(shade(hit, arrays["slot"], pixels, arrays["faces"], arrays["maps"], arrays["sky"], at),
                              layer)
             for hit, at, layer in zip(hits, offsets, layers)]
    index = dr.arange(mi.UInt32, pixels)
    maps = [dr.gather(mi.Color3f, arrays["maps"], index + at["pixel"]) for at in offsets]
    plain = sum((w * m for w, m in zip(weights, maps)), mi.Color3f(0))
    agree = 1 + AGREE_STEPS * math.pi / height
    visibility, open_visibility = [], []
    for i, (_, depth_i, _) in enumerate(views):
        visible, open_visible = mi.Float(1), mi.Float(1)
        for j, (coverage_j, depth_j, _) in enumerate(views):
            if j != i:
                strength = confidence[j] * coverage_j
                visible *= dr.select(depth_j * agree < depth_i, 1 - strength, 1)
                open_visible *= 1 - strength
        visibility.append(visible)
        open_visibility.append(open_visible)
    covered_shares = [w * c * v for w, (c, _, _), v in zip(weights, views, visibility)]
    open_shares = [w * (1 - c) * v for w, (c, _, _), v in zip(weights, views, open_visibility)]
    blended = (sum((share * colour for share, (_, _, colour) in zip(covered_shares, views)), mi.Color3f(0))
               + sum(open_shares, mi.Float(0)) * plain)
    result = blended / dr.maximum(sum(covered_shares + open_shares, mi.Float(0)), 1e-30)
    if not everything:
        return {"result": dr.ravel(result)}  # interleaved r g b in the blend's kernel: read with no kernel of its own
    near = mi.Float(math.inf)
    for share, (_, depth, _) in zip(covered_shares, views):
        near = dr.minimum(near, dr.select(share > 0, depth, math.inf))
    hole = functools.reduce(operator.and_, (coverage == 0 for coverage, _, _ in views))
    return {"colours": [colour for _, _, colour in views],
            "visibility": [c * v for v, (c, _, _) in zip(visibility, views)],
            "depth": near, "hole": hole, "plain": plain, "result": result}


class Reprojection(HdrMethod):
    """The `reproject` method: the enclosing simplex's probes warped to the query (see the module).

    Its map has the probes' size, or with `map_height` an integer fraction of it (probes captured finer than
    the map, docs/methods.md "Probes finer than the map"): the warp then runs at the probes' size, so that each
    map pixel gets `supersampling` x `supersampling` rays, and its result is box-filtered to the map, as a capture
    integrates a pixel. `warp` (CNN3's features) stays at the probes' size."""

    name = REPROJECT

    def __init__(self, geometry: ProbeGeometry, triangulation: Triangulation, inputs_label: str = "captured probes",
                 map_height: int | None = None):
        self.geometry, self.triangulation, self.inputs_label = geometry, triangulation, inputs_label
        self._map_height = map_height or geometry.height
        self.supersampling = geometry.height // self._map_height
        if self.supersampling < 1 or self.supersampling * self._map_height != geometry.height:
            raise ValueError(f"reproject: a map of height {self._map_height} from probes of height "
                             f"{geometry.height}: the probes' height must be a multiple of the map's")

    @property
    def map_height(self) -> int:
        return self._map_height

    @property
    def variant(self) -> str:
        k = self.supersampling
        finer = f", probes at {k}x the map, {k}x{k} rays a pixel" if k > 1 else ""
        return f"Mitsuba ray casting + Dr.Jit fp32{finer}"

    @classmethod
    def from_files(cls, probes_dir: str | Path, triangulation: Triangulation,
                   map_height: int | None = None) -> "Reprojection":
        maps, depths, normals, positions = [], [], [], []
        for i in triangulation.ids:
            path = Path(probes_dir) / f"{i}.exr"
            rgb, position = read_exr(path)
            depth, normal = read_geometry(path)
            if position is None:
                raise ValueError(f"{path}: no capturePosition attribute; re-capture the probes")
            maps.append(rgb), depths.append(depth), normals.append(normal), positions.append(position)
        return cls(ProbeGeometry(np.stack(maps), np.stack(depths), np.stack(normals), np.stack(positions)),
                   triangulation, map_height=map_height)

    def prepare(self, position) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(probe indices, blend_weights, position): the probes of the simplex around the query (the closest
        simplex outside the probes' hull)."""
        position = np.asarray(position, dtype=np.float64)
        coords = self.triangulation.coordinates(position)
        probes, barycentric = self.triangulation.locate(coords)
        return probes, blend_weights(idw_weights(self.triangulation.positions[probes], coords), barycentric), position

    def warp(self, prepared) -> Warp:
        probes, weights, position = prepared
        return warp(self.geometry, probes, weights, position)

    def run(self, prepared) -> np.ndarray:
        probes, weights, position = prepared
        result = warp(self.geometry, probes, weights, position, everything=False).result
        if self.supersampling == 1:
            return result
        return box_downsample(result.transpose(2, 0, 1)[None], self._map_height)[0].transpose(1, 2, 0)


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
    def unit(hdr: np.ndarray) -> np.ndarray:
        return to_unit(encode(hdr, exposure, encoding), encoding)

    maps = [unit(warped.result), unit(warped.plain)] + [unit(c) * v[None] for c, v in
                                                        zip(warped.colours, warped.visibility)]
    masks = [warped.visibility, warped.hole.astype(np.float32)[None], (1 / (1 + warped.depth))[None]]
    return np.concatenate(maps + masks).astype(np.float32)
