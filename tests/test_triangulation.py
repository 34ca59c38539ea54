import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from probeinterp.triangulation import EPSILON, Triangulation, TriangulationError, idw_weights

SQUARE = {"P00": np.array([0.0, 0.0]), "P01": np.array([1.0, 0.0]), "P02": np.array([0.0, 1.0]),
          "P03": np.array([1.0, 1.0]), "P04": np.array([0.5, 0.4])}


def test_known_set_triangulates_into_four_triangles(tmp_path):
    tri = Triangulation.build(SQUARE)
    assert len(tri.triangles) == 4
    assert all(4 in t for t in tri.triangles)  # every triangle uses the interior probe
    tri.to_json(tmp_path / "t.json")
    back = Triangulation.from_json(tmp_path / "t.json")
    assert back.ids == tri.ids and np.array_equal(back.triangles, tri.triangles)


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
