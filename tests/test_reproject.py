"""Depth-aware reprojection against scenes whose panoramas are known exactly (analytic ray casting)."""
import numpy as np
import pytest
import torch
from conftest import base_scene_spec

from probeinterp.capture.render import PanoramaRenderer, capture, scene_geometry
from probeinterp.core.panorama import PanoramaError, pixel_directions, read_exr, read_geometry, write_exr
from probeinterp.evaluation.timing import timing_twin
from probeinterp.methods.registry import build_model
from probeinterp.methods.reproject import (RAY_NUDGE, CastRays, MeshCaster, ProbeGeometry, Reprojection,
                                          faster_packet_mode, feature_channels, features, tile_order, warp)
from probeinterp.scene.triangulation import Triangulation

H = 64


def texture(points: np.ndarray) -> np.ndarray:
    """Radiance painted on every surface: smooth in world space, so a warp's only error is resampling."""
    x, y, z = np.moveaxis(points, -1, 0)
    return np.stack([0.5 + 0.4 * np.sin(0.9 * x + 0.3 * y), 0.5 + 0.4 * np.cos(0.7 * z - 0.2 * x),
                     0.3 + 0.2 * np.sin(0.5 * (x + y + z))], -1).astype(np.float32)


def cast(position, boxes, height=H, nudge=0.0):
    """(radiance, radial depth, normals) seen from `position` through pixel centres of a latlong map (moved by
    `nudge` pixels down and across, as the warp's rays are: RAY_NUDGE), in a world of axis-aligned boxes
    (lo, hi, inside): the viewer inside a box sees its walls, outside its faces."""
    d = pixel_directions(height, 2 * height, np.full((height, 2 * height, 2), nudge))
    o = np.asarray(position, dtype=np.float64)
    best = np.full(d.shape[:2], np.inf)
    normal = np.zeros(d.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo, hi, inside in boxes:
            t1, t2 = (np.asarray(lo) - o) / d, (np.asarray(hi) - o) / d
            near, far = np.minimum(t1, t2), np.maximum(t1, t2)
            t_in, t_out = near.max(-1), far.min(-1)
            t = np.where(inside, t_out, np.where((t_in <= t_out) & (t_in > 0), t_in, np.inf))
            axis = np.where(inside, far.argmin(-1), near.argmax(-1))
            closer = t < best
            best = np.where(closer, t, best)
            face = np.eye(3)[axis] * -np.sign(np.take_along_axis(d, axis[..., None], -1))
            normal = np.where(closer[..., None], face, normal)
    hit = np.isfinite(best)
    points = o + np.where(hit, best, 0)[..., None] * d
    radiance = np.where(hit[..., None], texture(points), np.float32(0.05))  # a constant sky
    return radiance, best.astype(np.float32), normal * hit[..., None]


ROOM = ((-6.0, 0.0, -6.0), (6.0, 4.0, 6.0), True)
PROBES = np.array([[-2.0, 1.5, -2.0], [2.5, 1.5, -1.5], [0.0, 1.5, 2.5]])


# a box floating against the sky, and three probes in front of it that see only its front face
FLOATING_BOX = ((-0.5, 1.0, 3.0), (0.5, 2.0, 4.0), False)
BOX_PROBES = np.array([[-0.2, 1.5, 0.0], [0.2, 1.5, 0.0], [0.0, 1.7, -0.2]])


def one_triangle(probes=PROBES) -> Triangulation:
    """The triangulation of three probes a, b, c: one triangle."""
    return Triangulation(["a", "b", "c"], probes[:, [0, 2]], np.array([[0, 1, 2]]))


def geometry_of(boxes, probes=PROBES, height=H) -> ProbeGeometry:
    maps, depths, normals = zip(*(cast(p, boxes, height) for p in probes))
    return ProbeGeometry(np.stack(maps), np.stack(depths), np.stack(normals), probes)


def reproject(geometry, query, weights=(1 / 3, 1 / 3, 1 / 3)):
    return warp(geometry, np.arange(len(geometry.positions)), np.asarray(weights), query)


def test_a_probe_at_the_query_reproduces_itself():
    geometry = geometry_of([ROOM])
    result = reproject(geometry, PROBES[1], weights=(0.0, 1.0, 0.0))
    error = np.abs(result.result - cast(PROBES[1], [ROOM], nudge=RAY_NUDGE)[0]).max(axis=-1)
    assert not result.hole.any()
    # exact up to the rays' nudge (the corners' blend RAY_NUDGE pixels from a corner, against the texture
    # there: 7e-5 at most), except where another probe's mesh, a chord across a concave corner of the room,
    # stands more than AGREE_STEPS pixel angles in front of the corner: there it is the nearest surface
    # (1 pixel here)
    assert (error > 1e-4).mean() < 1e-3 and error.max() < 0.01


@pytest.mark.parametrize("height, width", [(8, 16), (6, 10), (1, 3)])
def test_tile_order_visits_every_pixel_once_tile_by_tile(height, width):
    order = tile_order(height, width, tile=4)
    assert sorted(order) == list(range(height * width))
    rows, cols = np.divmod(order, width)
    tiles = (rows // 4) * ((width + 3) // 4) + cols // 4
    assert (np.diff(tiles) >= 0).all()  # a tile's pixels are cast together, the cut-short tiles too


def test_rays_cast_tile_by_tile_come_back_in_pixel_order():
    geometry = geometry_of([ROOM, FLOATING_BOX])
    k, query = 0, geometry.relative([0.3, 1.4, 0.2])
    probe = (geometry.points[k] - geometry.origin, geometry.triangles(k), geometry.colours[k], ~geometry.valid[k])
    tiled, in_pixel_order = CastRays(geometry.directions, tile_order(H, 2 * H)), CastRays(geometry.directions)
    assert in_pixel_order.slot is None  # nothing to gather back
    in_tiles, in_rows = (MeshCaster(*probe, {True: rays, False: rays}) for rays in (tiled, in_pixel_order))
    for a, b in zip(in_tiles.cast(query), in_rows.cast(query)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_either_packet_mode_casts_the_same_hits_and_the_geometry_picks_one():
    geometry = geometry_of([ROOM, FLOATING_BOX])
    caster, query = geometry.view(0).caster, geometry.relative([0.3, 1.4, 0.2])
    assert isinstance(caster.coherent, bool)  # timed when the views were built (faster_packet_mode)
    assert all(geometry.view(k).caster.coherent == caster.coherent for k in range(3))
    casts = []
    for coherent in (True, False):
        caster.coherent = coherent
        casts.append([np.asarray(value) for value in caster.cast(query)])
    for a, b in zip(*casts):  # covered, depth, colour: a missed ray's triangle index is undefined, so not these
        np.testing.assert_array_equal(a, b)
    assert faster_packet_mode([], []) is True  # no mesh: nothing to time


def test_reprojection_in_a_box_room_is_exact_up_to_resampling():
    geometry = geometry_of([ROOM])
    query = np.array([0.3, 1.2, -0.4])  # lower than the probes and between them: every wall moves
    truth = cast(query, [ROOM])[0]
    result = reproject(geometry, query)
    error = np.abs(result.result - truth).mean()
    idw_error = np.abs(result.plain - truth).mean()
    assert result.hole.mean() < 0.01
    assert error < 0.005 and error < 0.05 * idw_error, (error, idw_error)
    # the nearest surface is at the true distance (walls are planes), except near the room's edges and
    # corners, where the meshes are chords of the corner and their cracks are splats, which lie SPLAT_STEPS
    # pixel angles (10 % at this size) behind and spread to the next pixel
    true_depth = cast(query, [ROOM], nudge=RAY_NUDGE)[1]
    relative = np.abs(result.depth / true_depth - 1)
    assert np.quantile(relative, 0.9) < 1e-5 and relative.max() < 0.15


def test_an_occluder_is_kept_in_front_and_its_disocclusion_is_a_hole():
    """Three probes see a floating box against the sky; seen from beside them, the sky the box hid from
    every probe is a hole, filled from the IDW blend, and the box itself is drawn where it now is."""
    geometry = geometry_of([FLOATING_BOX], BOX_PROBES)
    query = np.array([1.5, 1.5, 0.5])
    truth, depth, normals = cast(query, [FLOATING_BOX])
    result = reproject(geometry, query)
    hole = result.hole
    assert hole.any()
    assert np.isinf(depth[hole]).all()  # holes are where the truth sees sky: behind the box from every probe
    np.testing.assert_allclose(result.result[hole], result.plain[hole])
    # the face the probes saw (facing -z) is drawn where the query sees it, with its own texture; the face
    # facing +x, which no probe saw, cannot be (the probes' sky shows there: a limitation of any warp)
    front = np.isfinite(depth) & (normals[..., 2] < -0.5)
    drawn = np.isfinite(result.depth)
    assert front.sum() > 20 and (front & drawn).sum() >= 0.9 * front.sum()  # silhouette pixels may miss
    # its texture where the probes cover the whole pixel: at the silhouette, splats cover a share of it over
    # the sky, which the truth, sampled at the pixel centre, does not
    inside = front & (result.visibility.max(axis=0) > 0.99)
    assert inside.sum() >= 0.8 * front.sum()
    assert np.abs(result.result[inside] - truth[inside]).mean() < 0.02


def test_a_thin_object_survives_as_point_splats():
    """A pole one pixel wide has no triangle of its own; its splats keep it in front of the wall."""
    pole = ((1.95, 0.0, 4.0), (2.0, 4.0, 4.05), False)
    geometry = geometry_of([ROOM, pole])
    query = np.array([0.0, 1.5, -0.5])
    _, depth, _ = cast(query, [ROOM, pole])
    on_pole = depth < 5.0
    warped = reproject(geometry, query).depth
    assert on_pole.any() and (warped[on_pole] < 5.5).mean() > 0.5


def test_a_thin_objects_splats_move_smoothly_with_the_query():
    """A pole under a pixel wide against the sky is all splats. Seen from a query moving a tenth of a pixel
    a step, each splat covers the pixels around it by its bilinear share, so no pixel changes by more than a
    part of the pole's contrast at any step (0.35 of it here, where the three probes' splats land a fraction
    of a pixel apart), and the pole stays drawn. (A splat drawn into one pixel hops whole pixels: steps that
    change a pixel by the full contrast, the render loop's flicker.)"""
    pole = ((1.9, 0.0, 4.0), (2.02, 4.0, 4.12), False)
    geometry = geometry_of([pole])
    assert all(len(geometry.triangles(k)) == 0 for k in range(len(PROBES)))
    start = np.array([0.0, 1.5, -0.5])
    maps = [reproject(geometry, start + [0.02 * step, 0.0, 0.0]).result for step in range(21)]
    sky = cast(start, [])[0]
    contrast = np.abs(maps[0] - sky).max()
    assert contrast > 0.5
    assert max(np.abs(b - a).max() for a, b in zip(maps, maps[1:])) < 0.5 * contrast
    assert min(np.abs(m - sky).max() for m in maps) > 0.5 * contrast


def test_the_reprojection_method_matches_the_warp_and_is_timed_on_resized_probes():
    geometry = geometry_of([ROOM])
    triangulation = one_triangle()
    method = Reprojection(geometry, triangulation)
    query = np.array([0.3, 1.2, -0.4])
    prepared = method.prepare(query)
    assert method.run(prepared).shape == (H, 2 * H, 3)
    assert method.to_image(method.run(prepared), 0.0).dtype == np.uint8
    bigger = timing_twin(method, 2 * H)
    assert bigger.map_height == 2 * H and bigger.run(bigger.prepare(query)).shape == (2 * H, 4 * H, 3)
    # with the scene's own geometry at that size, the walls stay whole: pixel-repeated blocks of the captured
    # depth break planes into steps, whose borders keep splats a capture at that size would not have
    cast_twin = timing_twin(method, 2 * H, probe_geometry=lambda positions, height: tuple(
        np.stack(part) for part in zip(*(cast(p, [ROOM], height)[1:] for p in positions))))
    np.testing.assert_array_equal(cast_twin.geometry.depths[0], cast(PROBES[0], [ROOM], 2 * H)[1].ravel())
    assert "cast in the scene" in cast_twin.inputs_label and "upsampled" in bigger.inputs_label
    for k in range(3):
        assert len(cast_twin.geometry.view(k).splat_pixels) < 0.7 * len(bigger.geometry.view(k).splat_pixels)
        assert len(cast_twin.geometry.triangles(k)) > len(bigger.geometry.triangles(k))
    unit = features(method.warp(prepared), 0.0, "ldr")
    assert unit.shape == (feature_channels(3), H, 2 * H) and unit.min() >= 0 and unit.max() <= 1


def test_probes_finer_than_the_map_are_warped_at_their_size_and_box_filtered_as_a_capture_integrates():
    h, query = 16, np.array([0.3, 1.2, -0.4])
    triangulation = one_triangle()
    plain = Reprojection(geometry_of([ROOM], height=h), triangulation)
    fine = Reprojection(geometry_of([ROOM], height=2 * h), triangulation, map_height=h)
    assert (fine.map_height, fine.supersampling, plain.supersampling) == (h, 2, 1) and "2x2 rays" in fine.variant
    mapped = fine.predict(query)
    assert mapped.shape == (h, 2 * h, 3)
    full = fine.warp(fine.prepare(query)).result  # the warp itself stays at the probes' size (CNN3's features)
    np.testing.assert_allclose(mapped, full.reshape(h, 2, 2 * h, 2, 3).mean(axis=(1, 3)), atol=1e-6)
    # against the pixel-integrated truth (8 x 8 rays a pixel), four rays a pixel on finer probes err 3.5 x less
    # than one ray through each pixel centre, and less than the exact radiance at the pixel centres
    truth = cast(query, [ROOM], 8 * h)[0].reshape(h, 8, 2 * h, 8, 3).mean(axis=(1, 3))
    fine_error, plain_error = (np.abs(m - truth).mean() for m in (mapped, plain.predict(query)))
    assert fine_error < 0.4 * plain_error and fine_error < np.abs(cast(query, [ROOM], h)[0] - truth).mean()
    twin = timing_twin(fine, 2 * h)  # timed at another size, the probes stay twice as fine
    assert twin.map_height == 2 * h and twin.geometry.height == 4 * h and twin.supersampling == 2
    with pytest.raises(ValueError, match="a map of height 24 from probes of height 32"):
        Reprojection(fine.geometry, triangulation, map_height=24)


def test_cnn3_starts_as_the_reprojection_it_refines():
    model = build_model("cnn3", H, width=4, fc_out=0, in_features=feature_channels(3))
    inputs = torch.rand(2, feature_channels(3), H, 2 * H)
    torch.testing.assert_close(model(inputs), inputs[:, :3])


def test_probe_geometry_round_trips_through_the_exr_and_rgb_is_untouched(tmp_path):
    rgb, depth, normals = cast(PROBES[0], [((-0.5, 1.0, 3.0), (0.5, 2.0, 4.0), False)])
    write_exr(tmp_path / "p.exr", rgb, PROBES[0], depth, normals)
    read_rgb, position = read_exr(tmp_path / "p.exr")
    np.testing.assert_allclose(read_rgb, rgb, rtol=1e-3)
    read_depth, read_normals = read_geometry(tmp_path / "p.exr")
    np.testing.assert_array_equal(read_depth, depth)  # float32, +inf kept
    assert np.isinf(read_depth).any()
    np.testing.assert_allclose(read_normals, normals, atol=1e-3)
    write_exr(tmp_path / "plain.exr", rgb, PROBES[0])
    with pytest.raises(PanoramaError, match="plain.exr.*no probe geometry"):
        read_geometry(tmp_path / "plain.exr")
    with pytest.raises(PanoramaError, match="depth"):
        write_exr(tmp_path / "bad.exr", rgb, PROBES[0], np.full_like(depth, np.nan), normals)


def test_captured_probes_store_the_depth_of_hits_and_inf_for_misses(make_scene, tmp_path):
    """A 2 m cube beside the ROI, along -x of a probe: the pixel looking at it stores the distance to its
    face, a pixel looking up at the empty sky stores +inf."""
    spec = base_scene_spec()
    spec["geometry"] = {"objects": [{"shape": "cube", "placement": "array", "count": 1, "start": [-5.0, 0.0],
                                     "step": [0, 0], "elevation": [0.0, 0.0],
                                     "size": {"x": [2, 2], "y": [2, 2], "z": [2, 2]}, "clearance": 0}]}
    scene = make_scene(spec)
    capture(scene, "probes", tmp_path / "probes", height=H, spp=1, max_depth=1)
    name, position = min(scene.positions("probes").items(), key=lambda item: np.abs(item[1][[0, 2]]).sum())
    depth, normals = read_geometry(tmp_path / "probes" / f"{name}.exr")
    renderer = PanoramaRenderer(scene, H, 1, 1)
    direct_depth, _ = renderer.geometry(position)
    np.testing.assert_array_equal(depth, direct_depth)
    # the timing twins' source of probe geometry at any size is the same cast
    depths, cast_normals = scene_geometry(scene, 1)(np.stack([position, position]), H)
    assert depths.shape == (2, H, 2 * H) and cast_normals.shape == (2, H, 2 * H, 3)
    np.testing.assert_array_equal(depths[1], direct_depth)
    assert np.isinf(depth[0]).all()  # the top row looks at the sky
    ahead = depth[H // 2 - 1, 3 * H // 2]  # just above the horizon, looking along -x
    assert position[0] == 0 and ahead == pytest.approx(4.0, rel=0.05)
    assert np.abs(normals[H // 2 - 1, 3 * H // 2] - [1, 0, 0]).max() < 1e-3


def _edge_maps(geometry, probes, simplices, point) -> list[np.ndarray]:
    """The map at `point` from each simplex alone (a triangulation of that one simplex)."""
    names = [str(k) for k in range(len(probes))]
    return [Reprojection(geometry, Triangulation(names, probes[:, [0, 2]], np.array([simplex]))).predict(point)
            for simplex in simplices]


def test_on_a_simplex_edge_both_simplices_give_the_same_map(monkeypatch):
    """Four probes, two triangles sharing an edge, a pillar that hides part of the room from some probes. On the
    shared edge the probe opposite it in either triangle has weight 0 and no say in what is visible, so the two
    triangles give the same map there, and a query crossing the edge sees no jump (each triangle's map moves
    continuously with the query inside it). With the paper's IDW weights, which do not vanish at an edge, the
    two maps differ there."""
    pillar = ((-1.23, 0.0, 1.06), (-0.47, 4.0, 1.82), False)
    probes = np.array([[-3.0, 1.5, 2.0], [0.0, 1.5, -2.0], [0.0, 1.5, 2.5], [3.0, 1.5, 0.0]])
    geometry = geometry_of([ROOM, pillar], probes)
    simplices = [[0, 1, 2], [1, 3, 2]]  # sharing the edge x = 0 from probe 1 to probe 2
    for point in ([0.0, 1.2, 0.31], [0.0, 1.2, -1.5], [0.0, 1.2, 2.2]):
        first, second = _edge_maps(geometry, probes, simplices, np.array(point))
        np.testing.assert_allclose(first, second, atol=1e-5)
    monkeypatch.setattr("probeinterp.methods.reproject.blend_weights", lambda idw, barycentric: idw)
    first, second = _edge_maps(geometry, probes, simplices, np.array([0.0, 1.2, 0.31]))
    assert np.abs(first - second).mean() > 1e-3  # 2.5e-3: as much as five steps of 4 mm change the map


def test_once_warmed_the_warp_compiles_no_kernel_for_new_queries():
    """The query and the weights are kernel inputs, not literals, so new queries in either triangle run the
    kernels already compiled (a compile costs 10-30 ms). Dr.Jit also keys a kernel on which of its inputs
    are 32-byte aligned, so a warm-up of 20 queries meets nearly every variant: at most one compile is left
    in the next 20 (a kernel compiled per query would be 20 or more)."""
    from probeinterp.scene.backend import mitsuba

    _, dr = mitsuba()
    probes = np.array([[-3.0, 1.5, 2.0], [0.0, 1.5, -2.0], [0.0, 1.5, 2.5], [3.0, 1.5, 0.0]])
    triangulation = Triangulation(["a", "b", "c", "d"], probes[:, [0, 2]], np.array([[0, 1, 2], [1, 3, 2]]))
    method = Reprojection(geometry_of([ROOM], probes, height=16), triangulation)
    rng = np.random.default_rng(0)
    queries = np.c_[rng.uniform(-2, 2, 40), rng.uniform(1.0, 1.4, 40), rng.uniform(-1, 2, 40)]
    assert {tuple(method.prepare(q)[0]) for q in queries[20:]} == {(0, 1, 2), (1, 3, 2)}
    for position in queries[:20]:
        method.run(method.prepare(position))
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history()  # clears it
        for position in queries[20:]:
            method.run(method.prepare(position))
        kernels = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert len(kernels) >= 100 and sum(not k["cache_hit"] for k in kernels) <= 1


def test_the_frozen_warp_is_recorded_once_per_pattern_of_probes_cast():
    """The warp's kernels after the casts are replayed, not traced again: recorded once per pattern of probes
    cast (a probe of weight 0 is not), whichever triangle and query, so a second pass records nothing."""
    probes = np.array([[-3.0, 1.5, 2.0], [0.0, 1.5, -2.0], [0.0, 1.5, 2.5], [3.0, 1.5, 0.0]])
    triangulation = Triangulation(["a", "b", "c", "d"], probes[:, [0, 2]], np.array([[0, 1, 2], [1, 3, 2]]))
    method = Reprojection(geometry_of([ROOM], probes, height=16), triangulation)
    rng = np.random.default_rng(1)
    queries = np.c_[rng.uniform(-2, 2, 30), rng.uniform(1.0, 1.4, 30), rng.uniform(-1, 2, 30)]
    prepared = [method.prepare(q) for q in queries]
    assert {tuple(p[0]) for p in prepared} == {(0, 1, 2), (1, 3, 2)}
    for p in prepared:
        method.run(p)
    recordings = method.geometry.frozen_warp.n_recordings
    assert recordings <= len({tuple(p[1] > 0) for p in prepared})
    for p in prepared:
        method.run(p)
    assert method.geometry.frozen_warp.n_recordings == recordings


def test_exported_probe_meshes_render_in_mitsuba_as_the_warp_sees_them(tmp_path):
    from probeinterp.engine.meshes import check_probe_meshes, export_probe_meshes

    geometry = geometry_of([ROOM])
    triangulation = one_triangle()
    method = Reprojection(geometry, triangulation)
    info = export_probe_meshes(method, tmp_path)
    assert sorted(p.name for p in tmp_path.glob("*.ply")) == ["a.ply", "b.ply", "c.ply"]
    assert info["probes"]["b"]["position"] == PROBES[1].tolist() and "barycentric" in info["blend"]["weights"]
    report = check_probe_meshes(method, tmp_path, [0.3, 1.2, -0.4])
    for row in report["probes"]:
        assert row["shared_coverage"] > 0.99 and row["relative_difference"] < 1e-3, row


def test_exported_meshes_seen_from_behind_render_as_the_warp_sees_them(tmp_path):
    """Probes in front of a floating box mesh only its front face, a sheet; a query behind the box sees that
    sheet from its back, as the warp does (a one-sided render, an area emitter, saw those pixels black)."""
    from probeinterp.engine.meshes import check_probe_meshes, export_probe_meshes

    method = Reprojection(geometry_of([FLOATING_BOX], BOX_PROBES), one_triangle(BOX_PROBES))
    export_probe_meshes(method, tmp_path)
    report = check_probe_meshes(method, tmp_path, [0.0, 1.5, 5.5])
    for row in report["probes"]:
        assert row["pixels"] > 20 and row["relative_difference"] < 1e-3, row


def test_the_warp_benchmark_times_reproject_beside_idw_on_a_scenes_probes(tmp_path):
    from probeinterp.evaluation.bench import warp_times

    (tmp_path / "room" / "probes").mkdir(parents=True)
    for name, position in zip("abc", PROBES):
        rgb, depth, normals = cast(position, [ROOM], height=32)
        write_exr(tmp_path / "room" / "probes" / f"{name}.exr", rgb, position, depth, normals)
    one_triangle().to_json(tmp_path / "room" / "triangulation.json")
    rows = warp_times(tmp_path / "room", [32, 64], repeats=2)
    assert [row["map_size"] for row in rows] == ["64x32", "128x64"]
    assert all(row["reproject_ms"] > 0 and row["idw_ms"] > 0 and row["reproject_vs_idw"] > 0 for row in rows)
    assert all(row["casts_ms"] > 0 and row["casts_vs_idw"] == row["casts_ms"] / row["idw_ms"] for row in rows)
