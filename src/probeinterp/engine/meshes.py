"""The probes as meshes an engine can load: one PLY per probe (world-space vertices, linear HDR radiance as
float vertex colour), written by Mitsuba, and a JSON file saying how `reproject` blends them.

An engine reprojects with them as the method does: rasterise (or ray cast) the meshes of the simplex around
the query into the query's cube map or latlong map, one depth buffer per probe, then blend per pixel with
the rule in `reprojection.json`. The export is checked by an independent renderer: Mitsuba renders each
exported mesh from a point through its full intersection and its `vertex_color` attribute (not the
method's own preliminary-intersection path), and the render must match the method's warp of that probe.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..core.atomic import atomic_path, write_text
from ..core.panorama import DEPTH_CONVENTION, pixel_directions, read_exr
from ..methods.reproject import (
    AGREE_STEPS,
    EDGE_FADE,
    OCCLUSION_FADE,
    RAY_NUDGE,
    SPLAT_STEPS,
    ProbeGeometry,
    Reprojection,
    mitsuba_mesh,
)
from ..scene.backend import mitsuba

MESH_FORMAT = ("binary PLY: float32 x y z world-space positions (Mitsuba's world, y up, metres); vertex_color "
               "r g b float32 linear HDR radiance as the probe captured it; triangles of vertex indices")
# The independent render may differ from the method's warp of a probe by this much (mean absolute linear
# radiance, relative to the mean radiance) on pixels both cover: float32 ray casting in both, and
# silhouette pixels where one path hits and the other grazes the next triangle.
MAX_RELATIVE_DIFFERENCE = 0.01
MIN_SHARED_COVERAGE = 0.99  # of the pixels either covers, both must cover this share


class MeshExportError(RuntimeError):
    """Exported meshes that do not reproduce the method's warp; the message names the folder."""


def blend_rule(geometry: ProbeGeometry) -> dict:
    """How `reproject` turns the simplex's per-probe views into one map, for an engine."""
    h = geometry.height
    return {
        "weights": "the paper's IDW weights over the enclosing Delaunay simplex (the closest one outside the "
                   "probes' hull), each times min(1, b_i / " f"{EDGE_FADE}" "), b_i the query's barycentric "
                   "coordinate, then normalised to sum 1; a probe of weight 0 is not rendered",
        "per_probe": "rasterise probe i's mesh from the query, both faces (no back-face culling: the "
                     "triangles wind as the probe's pixel grid does, so some are seen from behind): its "
                     "nearest surface per pixel (depth d_i, "
                     "interpolated vertex colour c_i, coverage a_i = 1); the surface pixels that are not inner "
                     "vertices of the mesh (in fewer than 6 triangles: its border, and one-pixel-wide objects "
                     f"in none) are also drawn as points {SPLAT_STEPS} pixel angles behind their distance, "
                     "each spread over the 4 pixels around it by smoothstep-bilinear weights: a pixel's splat "
                     "coverage is min(1, the sum of "
                     f"the weights of the points within {AGREE_STEPS} pixel angles of its nearest point), its "
                     "colour their weighted mean, drawn over the mesh where nearer; where the probe saw sky "
                     "(no vertex) its own map's colour is at infinity",
        "occlusion": f"probe j hides what probe i covers of a pixel when d_j (1 + {AGREE_STEPS} pi / H) < d_i, "
                     f"H = {h} map rows, and what i leaves open (1 - a_i) wherever j covers, with strength "
                     f"a_j min(1, w_j / {OCCLUSION_FADE}); visibility_i = prod over j of (1 - strength_j "
                     "hides_ij), open_i the same for i's open share",
        "blend": "map = (sum_i w_i (a_i visibility_i c_i + (1 - a_i) open_i P)) / sum_i w_i (a_i visibility_i "
                 "+ (1 - a_i) open_i), P the plain blend sum_i w_i probe_i (the fill of holes)",
    }


def _mesh(mi, geometry: ProbeGeometry, k: int):
    mesh = mitsuba_mesh(mi, geometry.points[k], geometry.triangles(k), f"probe{k}")
    mesh.add_attribute("vertex_color", 3, mi.Float(geometry.colours[k].ravel()))
    return mesh


def export_probe_meshes(reprojection: Reprojection, out_dir: str | Path) -> dict:
    """Write `<out_dir>/<probe id>.ply` for every probe and `<out_dir>/reprojection.json` (the files, the
    probes' positions, the triangulation and blend_rule); returns the JSON's contents."""
    mi, _ = mitsuba()
    geometry, triangulation = reprojection.geometry, reprojection.triangulation
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    for k, probe in enumerate(triangulation.ids):
        path = out_dir / f"{probe}.ply"
        with atomic_path(path) as tmp:
            _mesh(mi, geometry, k).write_ply(str(tmp))
        files[probe] = {"file": path.name, "position": geometry.positions[k].tolist()}
    info = {"format": MESH_FORMAT, "depth_convention": DEPTH_CONVENTION, "map_size": [geometry.width, geometry.height],
            "probes": files, "triangulation": triangulation.to_dict(), "blend": blend_rule(geometry)}
    write_text(out_dir / "reprojection.json", json.dumps(info, indent=2) + "\n")
    return info


def render_meshes(paths: list[Path], position, height: int) -> list[np.ndarray]:
    """Each PLY in `paths` rendered alone by Mitsuba from `position` through the warp's rays, the pixel centres
    of a latlong map (height, 2 height) nudged by RAY_NUDGE (exact centres from a probe's own position pass
    through its mesh's vertices, where Embree lets some slip between the triangles): its interpolated vertex
    colour where a ray first hits it, from either side, NaN where none does."""
    mi, dr = mitsuba()
    d = pixel_directions(height, 2 * height, np.full((height, 2 * height, 2), RAY_NUDGE)).reshape(-1, 3)
    renders = []
    for path in paths:
        scene = mi.load_dict({"type": "scene", "mesh": {"type": "ply", "filename": str(path)}})
        ray = mi.Ray3f(mi.Point3f(*[float(c) for c in position]),
                       mi.Vector3f(mi.Float(d[:, 0]), mi.Float(d[:, 1]), mi.Float(d[:, 2])))
        si = scene.ray_intersect(ray)
        # the attribute itself, not an area emitter of it: emitters are one-sided, and a probe's triangles face
        # wherever its pixel grid winds them, so a query beside a grazing surface sees some from behind
        hit = si.is_valid()
        radiance = dr.select(hit, si.shape.eval_attribute_3("vertex_color", si, hit), mi.Color3f(math.nan))
        renders.append(np.asarray(radiance.numpy()).T.reshape(height, 2 * height, 3))
    return renders


def check_probe_meshes(reprojection: Reprojection, out_dir: str | Path, position) -> dict:
    """Render the exported meshes of the simplex around `position` with Mitsuba and compare each with the
    method's warp of that probe (its mesh's first hits, splats and sky aside). Raises MeshExportError beyond
    MAX_RELATIVE_DIFFERENCE or below MIN_SHARED_COVERAGE; returns the measured differences."""
    geometry = reprojection.geometry
    probes, _, position = reprojection.prepare(position)
    mesh_views = [geometry.cast(int(k), position)[1:] for k in probes]  # (depth, colour); +inf depth: no hit
    paths = [Path(out_dir) / f"{reprojection.triangulation.ids[int(k)]}.ply" for k in probes]
    renders = render_meshes(paths, position, geometry.height)
    rows = []
    for k, path, render, (depth, colour) in zip(probes, paths, renders, mesh_views):
        ours = np.isfinite(depth)
        theirs = np.isfinite(render).all(axis=-1).reshape(-1)
        both = ours & theirs
        shared = both.sum() / max(1, (ours | theirs).sum())
        warped = colour[both]
        diff = np.abs(warped - render.reshape(-1, 3)[both]).mean() if both.any() else 0.0
        scale = max(float(warped.mean()) if both.any() else 1.0, 1e-6)
        rows.append({"probe": path.stem, "pixels": int(both.sum()), "shared_coverage": float(shared),
                     "mean_abs_difference": float(diff), "relative_difference": float(diff / scale)})
        if shared < MIN_SHARED_COVERAGE or diff / scale > MAX_RELATIVE_DIFFERENCE:
            raise MeshExportError(f"{out_dir}: Mitsuba's render of {path.name} from {np.round(position, 3).tolist()} "
                                  f"differs from the warp: coverage shared {shared:.4f} (min {MIN_SHARED_COVERAGE}), "
                                  f"relative difference {diff / scale:.4f} (max {MAX_RELATIVE_DIFFERENCE})")
    return {"position": np.asarray(position).tolist(), "probes": rows}


def export_checked(probes_dir: str | Path, triangulation, out_dir: str | Path, heldout_dir: str | Path,
                   report_path: str | Path) -> dict:
    """Export a scene's probe meshes and check them from the first held-out point of `heldout_dir` (its
    panorama's capture position); the report is written only when the check passes."""
    renders = sorted(Path(heldout_dir).glob("*.exr"))
    if not renders:
        raise MeshExportError(f"{heldout_dir}: no held-out panorama to check the meshes from")
    position = read_exr(renders[0])[1]
    reprojection = Reprojection.from_files(probes_dir, triangulation)
    info = export_probe_meshes(reprojection, out_dir)
    report = dict(check_probe_meshes(reprojection, out_dir, position), files=len(info["probes"]))
    write_text(report_path, json.dumps(report, indent=2) + "\n")
    return report
