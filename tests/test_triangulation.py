import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from probeinterp.scene.triangulation import EPSILON, Triangulation, TriangulationError, idw_weights

SQUARE = {"P00": np.array([0.0, 0.0]), "P01": np.array([1.0, 0.0]), "P02": np.array([0.0, 1.0]),
          "P03": np.array([1.0, 1.0]), "P04": np.array([0.5, 0.4])}


def test_known_set_triangulates_into_four_triangles(tmp_path):
    tri = Triangulation.build(SQUARE)
    assert len(tri.simplices) == 4
    assert all(4 in t for t in tri.simplices)  # every triangle uses the interior probe
    tri.to_json(tmp_path / "t.json")
    back = Triangulation.from_json(tmp_path / "t.json")
    assert back.ids == tri.ids and np.array_equal(back.simplices, tri.simplices)


def test_collinear_probes_are_refused():
    with pytest.raises(TriangulationError, match="collinear"):
        Triangulation.build({f"P{i}": np.array([i, 2.0 * i]) for i in range(4)})


def test_paper_formula_inside_a_triangle():
    vertices = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    x = np.array([1.0, 1.0])
    w_prime = 1 / (np.linalg.norm(vertices - x, axis=1) + EPSILON)
    np.testing.assert_allclose(idw_weights(vertices, x), w_prime / w_prime.sum(), rtol=1e-12)


@pytest.mark.parametrize("offset", [0.0, 1e-12])
def test_query_at_a_probe_reproduces_it(offset):
    tri = Triangulation.build(SQUARE)
    idx, w = tri.idw(SQUARE["P04"] + offset)
    assert np.isfinite(w).all() and w.sum() == pytest.approx(1.0)
    assert w[list(idx).index(4)] > 1 - 1e-6


def test_query_outside_the_hull_uses_the_nearest_triangle():
    tri = Triangulation.build(SQUARE)
    idx, bary = tri.locate([3.0, 0.5])
    assert set(idx) >= {1, 3}  # the triangle on the right edge
    assert bary.min() >= 0 and bary.sum() == pytest.approx(1)
    _, w = tri.idw([3.0, 0.5])
    assert np.isfinite(w).all() and w.sum() == pytest.approx(1)


coordinate = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=3), st.tuples(coordinate, coordinate))
def test_idw_weights_are_finite_and_normalised_at_any_scale(vertices, query):
    w = idw_weights(np.array(vertices), np.array(query))
    assert np.isfinite(w).all() and (w >= 0).all()
    assert w.sum() == pytest.approx(1.0, abs=1e-12)


def test_large_coordinates_keep_precision():
    offset = np.array([1e6, -1e6])
    probes = {k: v * 10 + offset for k, v in SQUARE.items()}
    tri = Triangulation.build(probes)
    _, bary = tri.locate(offset + [2.0, 1.0])
    assert bary.sum() == pytest.approx(1) and bary.min() >= 0


def test_sliver_triangle_stays_finite():
    sliver = {"P0": np.array([0.0, 0.0]), "P1": np.array([10.0, 0.0]), "P2": np.array([5.0, 1e-7])}
    tri = Triangulation.build(sliver)
    for query in ([5.0, 5e-8], [5.0, 1.0], [20.0, -3.0]):
        idx, bary = tri.locate(query)
        _, w = tri.idw(query)
        assert np.isfinite(bary).all() and np.isfinite(w).all()
        assert bary.sum() == pytest.approx(1) and w.sum() == pytest.approx(1)


# A convex quad with one Delaunay triangulation: the circumcircle of (Q0, Q1, Q2) is centred at (2, 1),
# radius sqrt(5), and Q3 lies outside it, so the triangles are (Q0, Q1, Q2) and (Q1, Q2, Q3).
QUAD = {"Q0": np.array([0.0, 0.0]), "Q1": np.array([4.0, 0.0]), "Q2": np.array([1.0, 3.0]),
        "Q3": np.array([5.0, 4.0])}


def weights_by_id(tri: Triangulation, indices, weights) -> dict[str, float]:
    """{probe id: weight}, every probe of the triangulation present (0 where unused)."""
    out = dict.fromkeys(tri.ids, 0.0)
    for i, w in zip(indices, weights):
        out[tri.ids[i]] += float(w)
    return out


def point(**weights) -> np.ndarray:
    return sum(w * QUAD[name] for name, w in weights.items())


@pytest.mark.parametrize("case, xz, expected", [
    ("vertex Q1", QUAD["Q1"], {"Q1": 1.0}),
    ("vertex Q3", QUAD["Q3"], {"Q3": 1.0}),
    ("midpoint of outer edge Q0-Q2", point(Q0=0.5, Q2=0.5), {"Q0": 0.5, "Q2": 0.5}),
    ("midpoint of shared edge Q1-Q2", point(Q1=0.5, Q2=0.5), {"Q1": 0.5, "Q2": 0.5}),
    ("centroid of Q0 Q1 Q2", [5 / 3, 1.0], {"Q0": 1 / 3, "Q1": 1 / 3, "Q2": 1 / 3}),
    ("centroid of Q1 Q2 Q3", [10 / 3, 7 / 3], {"Q1": 1 / 3, "Q2": 1 / 3, "Q3": 1 / 3}),
    ("(0.2, 0.3, 0.5) in Q0 Q1 Q2", [1.7, 1.5], {"Q0": 0.2, "Q1": 0.3, "Q2": 0.5}),
    ("(0.2, 0.3, 0.5) in Q1 Q2 Q3", [3.6, 2.9], {"Q1": 0.2, "Q2": 0.3, "Q3": 0.5}),
])
def test_locate_gives_hand_computed_barycentric_weights(case, xz, expected):
    tri = Triangulation.build(QUAD)
    assert sorted(map(sorted, tri.simplices.tolist())) == [[0, 1, 2], [1, 2, 3]]  # the quad's triangulation
    indices, bary = tri.locate(np.asarray(xz, dtype=np.float64))
    got = weights_by_id(tri, indices, bary)
    assert got == pytest.approx(dict(dict.fromkeys(tri.ids, 0.0), **expected), abs=1e-9), case


@pytest.mark.parametrize("case, xz, expected", [
    # below the bottom edge Q0-Q1 (z = 0): the foot of the perpendicular
    ("below the midpoint of Q0-Q1", [2.0, -1.0], {"Q0": 0.5, "Q1": 0.5}),
    ("below (3, 0)", [3.0, -2.0], {"Q0": 0.25, "Q1": 0.75}),
    # left of edge Q0-Q2: (-1.5, 2) projects to (0.45, 1.35) = 0.55 Q0 + 0.45 Q2
    ("left of Q0-Q2", [-1.5, 2.0], {"Q0": 0.55, "Q2": 0.45}),
    # beyond a corner the closest point is the corner itself
    ("beyond corner Q0", [-1.0, -1.0], {"Q0": 1.0}),
    ("beyond corner Q3", [6.0, 6.0], {"Q3": 1.0}),
])
def test_outside_the_hull_barycentric_weights_are_those_of_the_closest_point(case, xz, expected):
    tri = Triangulation.build(QUAD)
    indices, bary = tri.locate(np.array(xz))
    got = weights_by_id(tri, indices, bary)
    assert got == pytest.approx(dict(dict.fromkeys(tri.ids, 0.0), **expected), abs=1e-9), case
    closest = sum(w * QUAD[name] for name, w in got.items())
    hull_distance = min(np.linalg.norm(np.array(xz) - point(**{a: 1 - t, b: t}))
                        for a, b in (("Q0", "Q1"), ("Q1", "Q3"), ("Q3", "Q2"), ("Q2", "Q0"))
                        for t in np.linspace(0, 1, 2001))
    assert np.linalg.norm(np.array(xz) - closest) == pytest.approx(hull_distance, abs=1e-2)


# Probes whose Delaunay triangles are (A, B, C) and (A, B, D): D lies outside the circumcircle of
# (A, B, C) (centre (5, 2.4375), radius 5.56; D is 6.44 from it), so the long edge A-B stays. A query just
# above A-B lies in triangle (A, B, C), yet D below the edge is nearer to it than A, B or C.
KITE = {"A": np.array([0.0, 0.0]), "B": np.array([10.0, 0.0]), "C": np.array([5.0, 8.0]),
        "D": np.array([5.0, -4.0])}


@pytest.mark.parametrize("xz", [[5.0, 0.5], [4.8, 0.5], [5.3, 0.2]])
def test_nearest_is_the_nearest_of_all_probes_not_of_the_enclosing_triangle(xz):
    tri = Triangulation.build(KITE)
    d = tri.ids.index("D")
    indices, bary = tri.locate(xz)
    assert d not in indices and bary.min() > 0  # strictly inside a triangle that does not use D
    distances = {i: float(np.linalg.norm(KITE[i] - xz)) for i in tri.ids}
    assert min(distances, key=distances.get) == "D"
    assert tri.nearest(xz) == d


@pytest.mark.parametrize("xz, inside", [
    ([2.0, 1.0], True),            # inside Q0 Q1 Q2
    ([10 / 3, 7 / 3], True),       # inside Q1 Q2 Q3
    ([2.0, 0.0], True),            # on the outer edge Q0-Q1
    ([5.0, 4.0], True),            # the vertex Q3
    ([2.0, -1e-6], False),         # just below Q0-Q1
    ([-1.5, 2.0], False),          # left of Q0-Q2
    ([4.5, 1.0], False),           # right of Q1-Q3: x = 4 + z / 4 there
    ([4.2, 1.0], True),
])
def test_contains_is_the_convex_hull(xz, inside):
    tri = Triangulation.build(QUAD)
    assert tri.contains(np.array([xz])).tolist() == [inside]


# on and next to the hull's edges and vertices too: (t, offset) along Q0-Q1, Q1-Q3, Q3-Q2, Q2-Q0
HULL = [("Q0", "Q1"), ("Q1", "Q3"), ("Q3", "Q2"), ("Q2", "Q0")]
near_edge = st.tuples(st.integers(0, 3), st.floats(0, 1), st.sampled_from([0.0, 1e-13, -1e-13, 1e-10, -1e-10, 1e-3]))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-2, 7), st.floats(-2, 6)), max_size=30), st.lists(near_edge, max_size=30))
def test_contains_agrees_with_locate(queries, edge_queries):
    """Inside the hull locate finds a triangle around the query (distance 0); outside it the nearest."""
    from probeinterp.scene.triangulation import closest_barycentric
    tri = Triangulation.build(QUAD)
    on_edges = []
    for edge, t, offset in edge_queries:
        a, b = QUAD[HULL[edge][0]], QUAD[HULL[edge][1]]
        outward = np.array([(b - a)[1], -(b - a)[0]]) / np.linalg.norm(b - a)  # the hull runs anticlockwise
        on_edges.append(a + t * (b - a) + offset * outward)
    xz = np.array([*queries, *on_edges]).reshape(-1, 2)
    inside = tri.contains(xz)
    for q, flag in zip(xz, inside):
        _, dist = closest_barycentric(tri.positions[tri.simplices], q)
        assert flag == (dist.min() == 0.0), (q.tolist(), dist.min())


def test_contains_far_from_the_origin():
    offset = np.array([1e6, -1e6])
    tri = Triangulation.build({k: v * 10 + offset for k, v in QUAD.items()})
    assert tri.contains(offset + np.array([[20.0, 10.0], [20.0, -0.01], [45.0, 10.0]])).tolist() == [True, False, False]


def test_coverage_counts_what_lies_outside_the_hull(make_scene, caplog):
    """Probes at three corners of the 10 m square ROI: the hull is the triangle x + z <= 10."""
    from conftest import base_scene_spec

    from probeinterp.scene.triangulation import COVERAGE_SETS, coverage, log_coverage
    spec = base_scene_spec()
    spec["probes"]["positions"] = [[0, 0], [10, 0], [0, 10]]
    scene = make_scene(spec)
    tri = Triangulation.build(scene.probes)
    rows = {row["set"]: row for row in coverage(scene, tri, {"grid": 2, "heldout": 1, "points": 0})}
    assert list(rows) == list(COVERAGE_SETS)
    assert rows["roi_area"]["share_outside"] == pytest.approx(0.5, abs=2e-3)  # exact: 50 of 100 m2
    assert rows["roi_area"]["inside_geometry"] is None
    # grid 0.5 .. 9.5 step 1: i + j >= 10 of the 10 x 10 indices lie outside, 45 of them
    assert (rows["grid"]["positions"], rows["grid"]["outside"], rows["grid"]["inside_geometry"]) == (100, 45, 2)
    assert rows["grid"]["share_outside"] == pytest.approx(0.45)
    # A (2.5, 2.5) is inside; B (6.5, 7.5), C (3.1, 7.7), D (8.2, 1.9) are not
    assert (rows["points"]["outside"], rows["points"]["outside_names"]) == (3, "B C D")
    held = scene.heldout
    outside = sorted(n for n, p in held.items() if p.sum() > 10)
    assert rows["heldout"]["outside"] == len(outside) and rows["heldout"]["outside_names"].split() == outside
    assert all(row["scene"] == "testscene" for row in rows.values())
    with caplog.at_level("WARNING"):
        log_coverage(list(rows.values()), scene)
    assert "testscene.yaml: 45.00 % of the 100 grid positions (45 positions) lie outside" in caplog.text
    assert "B C D" in caplog.text and "2 of 100 grid positions are inside or touching geometry" in caplog.text


@pytest.mark.parametrize("config_name", ["config", "mini", "paper"])
def test_shipped_probes_cover_the_roi_and_everything_evaluated(config_name):
    from conftest import REPO

    from probeinterp.scene.config import load_config, load_scene
    from probeinterp.scene.triangulation import coverage
    config = dict(load_config(REPO / "config" / f"{config_name}.yaml"), scenes_dir=str(REPO / "scenes"))
    for name in ("building", "room", "forest", "corridor", "city"):
        scene = load_scene(name, config)
        rows = coverage(scene, Triangulation.build(scene.probes))
        assert {row["set"]: row["outside"] for row in rows} == dict.fromkeys(("roi_area", "grid", "heldout", "points"), 0), name


def test_a_planar_scene_keeps_its_inputs_and_triangles():
    """building under the default config, pinned by the code before volume scenes existed (commit 87cb556):
    probes, triangles, grid and held-out positions, CNN1's inputs, and every probe method's simplex and
    weights at A-D and five held-out points."""
    from conftest import REPO

    from probeinterp.scene.config import load_config, load_scene
    from probeinterp.scene.normalisation import Normalisation
    pin = json.loads((REPO / "tests" / "data" / "pinned_building.json").read_text())
    scene = load_scene("building", dict(load_config(REPO / pin["config"]), scenes_dir=str(REPO / "scenes")))
    tri = Triangulation.build(scene.probes)
    assert scene.dimension == 2 and {k: v.tolist() for k, v in scene.probes.items()} == pin["probes"]
    assert tri.simplices.tolist() == pin["triangles"] and tri.to_dict()["triangles"] == pin["triangles"]
    assert len(scene.grid) == pin["grid_count"] and len(scene.objects) == pin["objects"]
    assert {k: v.tolist() for k, v in list(scene.grid.items())[:5]} == pin["grid_first"]
    assert {k: v.tolist() for k, v in list(scene.heldout.items())[:5]} == pin["heldout_first"]
    normalisation = Normalisation.for_scene(scene)
    queries = {**{f"point {k}": v for k, v in scene.positions("points").items()},
               **{f"heldout {k}": v for k, v in list(scene.positions("heldout").items())[:5]}}
    assert list(queries) == list(pin["queries"])
    for name, position in queries.items():
        expected = pin["queries"][name]
        coords = tri.coordinates(position)
        (simplex, bary), (idw_simplex, idw) = tri.locate(coords), tri.idw(coords)
        assert position.tolist() == expected["position"], name
        assert normalisation(position)[0].tolist() == expected["coords"], name
        assert simplex.tolist() == idw_simplex.tolist() == expected["simplex"], name
        assert idw.tolist() == expected["idw"], name  # bit for bit: IDW depends on the simplex alone
        np.testing.assert_allclose(bary, expected["barycentric"], rtol=0, atol=1e-12, err_msg=name)
        assert tri.nearest(coords) == expected["nearest"], name


LATTICE = {f"L{i:02d}": p for i, p in enumerate(
    np.stack(np.meshgrid([0.0, 1.0, 2.0], [0.0, 0.5, 1.0], [0.0, 1.0, 2.0], indexing="ij"), -1).reshape(-1, 3))}


def test_a_probe_lattice_decomposes_into_tetrahedra_without_flat_ones(tmp_path):
    """A regular lattice is cospherical in every cell: Qhull adds flat tetrahedra there, which are dropped;
    the rest fill the box exactly."""
    tri = Triangulation.build(LATTICE)
    vertices = tri.positions[tri.simplices]
    volumes = np.abs(np.linalg.det(vertices[:, 1:] - vertices[:, :1])) / 6
    assert tri.dimension == 3 and tri.simplices.shape[1] == 4
    assert volumes.min() > 1e-3 and volumes.sum() == pytest.approx(2 * 1 * 2)
    tri.to_json(tmp_path / "t.json")
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["dimension"] == 3 and "tetrahedra" in data and set(data["probes"][0]) == {"id", "x", "y", "z"}
    back = Triangulation.from_json(tmp_path / "t.json")
    assert back.ids == tri.ids and np.array_equal(back.simplices, tri.simplices)
    assert np.array_equal(back.positions, tri.positions)


def test_coplanar_probes_are_refused_in_a_volume():
    flat = {f"P{i}": np.array([x, 2.0, z]) for i, (x, z) in enumerate([(0, 0), (1, 0), (0, 1), (1, 1), (0.4, 0.3)])}
    with pytest.raises(TriangulationError, match="tetrahedra .*coplanar"):
        Triangulation.build(flat)
    with pytest.raises(TriangulationError, match="at least 4 probes"):
        Triangulation.build({f"P{i}": np.eye(3)[i] for i in range(3)})


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(0, 2), st.floats(0, 1), st.floats(0, 2)))
def test_inside_a_volume_the_barycentric_weights_rebuild_the_point(xyz):
    tri = Triangulation.build(LATTICE)
    x = np.array(xyz)
    simplex, bary = tri.locate(x)
    assert len(simplex) == 4 and bary.min() >= 0 and bary.sum() == pytest.approx(1)
    np.testing.assert_allclose(bary @ tri.positions[simplex], x, atol=1e-9)
    assert tri.contains(x[None]).tolist() == [True]
    idw_simplex, w = tri.idw(x)
    assert np.array_equal(idw_simplex, simplex) and w.min() >= 0 and w.sum() == pytest.approx(1)


@pytest.mark.parametrize("query, closest", [
    ([3.0, 0.5, 1.0], [2.0, 0.5, 1.0]),    # beyond the face x = 2: the foot of the perpendicular
    ([3.0, 2.0, 1.0], [2.0, 1.0, 1.0]),    # beyond the edge x = 2, y = 1
    ([-1.0, -1.0, -1.0], [0.0, 0.0, 0.0]),  # beyond a corner: the corner probe alone
])
def test_outside_a_volume_the_closest_point_of_the_hull_is_used(query, closest):
    tri = Triangulation.build(LATTICE)
    simplex, bary = tri.locate(np.array(query))
    assert bary.min() >= 0 and bary.sum() == pytest.approx(1)
    np.testing.assert_allclose(bary @ tri.positions[simplex], closest, atol=1e-9)
    assert tri.contains(np.array([query])).tolist() == [False]


tetrahedron = st.lists(st.tuples(*[st.floats(-10, 10)] * 3), min_size=4, max_size=4)


@settings(max_examples=200, deadline=None)
@given(tetrahedron, st.tuples(*[st.floats(-30, 30)] * 3))
def test_closest_point_of_a_tetrahedron_is_optimal(vertices, query):
    """The convex-projection condition: c is the closest point of a simplex to p if and only if
    (p - c) . (v - c) <= 0 for every vertex v."""
    from probeinterp.scene.triangulation import closest_barycentric
    vertices, p = np.array(vertices), np.array(query)
    size = np.ptp(vertices, axis=0).max()
    if size < 1e-3 or abs(np.linalg.det(vertices[1:] - vertices[0])) < 1e-3 * size**3:
        return  # flat tetrahedra are dropped by build
    bary, dist = closest_barycentric(vertices[None], p)
    assert bary.min() >= 0 and bary.sum() == pytest.approx(1)
    c = bary[0] @ vertices
    assert dist[0] == pytest.approx(0.0 if dist[0] == 0 else np.linalg.norm(p - c), abs=1e-9)
    assert ((vertices - c) @ (p - c)).max() <= 1e-7 * max(1.0, np.linalg.norm(p - c)) * size


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-1, 3), st.floats(-0.5, 1.5), st.floats(-1, 3)), max_size=20))
def test_contains_agrees_with_locate_in_a_volume(queries):
    from probeinterp.scene.triangulation import closest_barycentric
    tri = Triangulation.build(LATTICE)
    corners = [np.array(v) + offset for v in ([0, 0, 0], [2, 1, 2], [1, 0.5, 0]) for offset in (0, 1e-13, -1e-13, 1e-10)]
    x = np.array([*queries, *corners]).reshape(-1, 3)
    for q, flag in zip(x, tri.contains(x)):
        _, dist = closest_barycentric(tri.positions[tri.simplices], q)
        assert flag == (dist.min() == 0.0), (q.tolist(), dist.min())


def test_coverage_of_a_volume_counts_the_heights_the_probes_miss(make_scene, caplog):
    """Probes up to 3.5 m in a 0.5-4.5 m volume: the top quarter of its height lies outside their hull."""
    from conftest import volume_scene_spec

    from probeinterp.scene.triangulation import coverage, log_coverage
    spec = volume_scene_spec()
    spec["probes"]["grids"][0]["max"] = [10, 3.5, 10]
    spec["points"]["D"] = [8.2, 3.4, 1.9]
    scene = make_scene(spec)
    rows = {row["set"]: row for row in coverage(scene, Triangulation.build(scene.probes))}
    assert rows["roi_area"]["share_outside"] == pytest.approx(0.25, abs=0.01)
    # grid levels 0.5 .. 4.5 m, 25 points each: the level at 4.5 m is outside
    assert (rows["grid"]["positions"], rows["grid"]["outside"]) == (125, 25)
    held = {n: p for n, p in scene.heldout.items() if p[1] > 3.5}
    assert rows["heldout"]["outside_names"].split() == sorted(held) and rows["points"]["outside"] == 0
    with caplog.at_level("WARNING"):
        log_coverage(list(rows.values()), scene)
    assert "use the closest of the tetrahedra" in caplog.text
