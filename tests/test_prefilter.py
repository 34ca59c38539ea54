import numpy as np
import OpenEXR
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.integrate import quad

from probeinterp.core.panorama import HALF_MAX, PanoramaError, pixel_directions, write_exr
from probeinterp.engine.prefilter import (
    CUBE_FACE_LAYOUT,
    box_pyramid,
    cube_face_directions,
    latlong_to_cube,
    level_heights,
    prefilter_ggx,
    read_prefiltered_exr,
    row_solid_angles,
    sample_chain,
    write_cube_exr,
    write_prefiltered_exr,
)

ROUGHNESS = (0.0, 0.25, 0.5, 0.75, 1.0)
AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


def random_map(height: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.1, 4.0, (height, 2 * height, 3)).astype(np.float32)


def ggx(cos_h, alpha):
    a2 = alpha**2
    return a2 / (np.pi * (cos_h**2 * (a2 - 1) + 1) ** 2)


def split_sum_normaliser(alpha: float) -> float:
    """W = integral over n.l > 0 of (n.l) D(h) / 4 d(omega_l) for v = n, taken over the half vector:
    d(omega_l) = 4 (n.h) d(omega_h) and n.l = 2 (n.h)^2 - 1 > 0 below 45 degrees."""
    def integrand(theta):
        return (2 * np.cos(theta) ** 2 - 1) * ggx(np.cos(theta), alpha) * np.cos(theta) * np.sin(theta) * 2 * np.pi
    return quad(integrand, 0, np.pi / 4, limit=200)[0]


def test_level_heights_halve_down_to_the_minimum():
    assert level_heights(64, 5) == [64, 32, 16, 8, 8]
    assert level_heights(256, 5) == [256, 128, 64, 32, 16]
    assert level_heights(96, 5) == [96, 48, 24, 12, 12]  # halving stops where it would go below 8
    assert level_heights(8, 3) == [8, 8, 8]
    assert level_heights(4, 2) == [4, 4]  # a map already below the minimum keeps its size


def test_constant_map_stays_constant_at_every_roughness():
    colour = np.array([0.5, 2.0, 7.0], np.float32)
    chain = prefilter_ggx(np.broadcast_to(colour, (32, 64, 3)), ROUGHNESS)
    assert [level.shape[0] for level in chain] == level_heights(32, len(ROUGHNESS))
    for level in chain:
        np.testing.assert_allclose(level, np.broadcast_to(colour, level.shape), rtol=1e-5)


def test_roughness_zero_is_the_map_box_downsampled_by_solid_angle():
    hdr = random_map(32)
    chain = prefilter_ggx(hdr, (0.0, 0.0, 0.0))
    np.testing.assert_array_equal(chain[0], hdr)
    pyramid = box_pyramid(hdr)
    for k in (1, 2):
        np.testing.assert_array_equal(chain[k], pyramid[k])
    # each halving keeps the radiance integrated over the sphere
    energy = [np.einsum("rcz,r->z", level, row_solid_angles(level.shape[0])) for level in pyramid]
    np.testing.assert_allclose(energy, np.broadcast_to(energy[0], np.shape(energy)), rtol=1e-5)


def test_tiny_roughness_is_continuous_with_zero():
    hdr = random_map(16)
    np.testing.assert_allclose(prefilter_ggx(hdr, [1e-300])[0], hdr, rtol=1e-5)


@pytest.mark.parametrize("roughness", [0.4, 0.7])
@pytest.mark.parametrize("samples, energy_tol, width_tol, profile_tol", [(64, 0.07, 0.15, 0.07),
                                                                          (256, 0.02, 0.06, 0.05)])
def test_a_bright_texel_spreads_by_the_split_sum_ggx_lobe(roughness, samples, energy_tol, width_tol, profile_tol):
    # alpha = roughness (not roughness^2) makes the lobe 1.2-1.9 times wider and the profile 30-75 % off
    height, row, col, radiance = 64, 31, 40, 1000.0
    hdr = np.zeros((height, 2 * height, 3), np.float32)
    hdr[row, col] = radiance
    prefiltered = prefilter_ggx(hdr, [roughness], samples=samples)[0][..., 0]

    alpha = roughness**2
    n = pixel_directions(height, 2 * height)
    l0 = n[row, col]
    half = n + l0
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    texel_energy = radiance * row_solid_angles(height)[row]
    cos_nl = n @ l0
    analytic = np.where(cos_nl > 0, texel_energy * cos_nl * ggx(np.sum(half * n, -1), alpha) / 4, 0.0)
    analytic /= split_sum_normaliser(alpha)
    solid_angle = np.broadcast_to(row_solid_angles(height)[:, None], prefiltered.shape)
    angle = np.arccos(np.clip(cos_nl, -1, 1))

    assert (analytic * solid_angle).sum() == pytest.approx(texel_energy, rel=1e-3)  # the reference itself
    assert (prefiltered * solid_angle).sum() == pytest.approx(texel_energy, rel=energy_tol)
    mean_angle = (angle * prefiltered * solid_angle).sum() / (prefiltered * solid_angle).sum()
    assert mean_angle == pytest.approx((angle * analytic * solid_angle).sum() / (analytic * solid_angle).sum(),
                                       rel=width_tol)
    rings = np.digitize(angle, np.linspace(0, np.pi / 2, 19))
    profile, expected = (np.array([(p[rings == k] * solid_angle[rings == k]).sum() / solid_angle[rings == k].sum()
                                   for k in range(1, 19)]) for p in (prefiltered, analytic))
    assert np.abs(profile - expected).max() < profile_tol * expected.max()


def test_prefiltering_wraps_across_the_longitude_seam():
    # turning the map half a turn about y (a symmetry of every pyramid level) turns the result with it:
    # what sits across the seam in one sits mid-map in the other
    hdr = random_map(16)
    turned = prefilter_ggx(np.roll(hdr, 16, axis=1), [0.6])[0]
    np.testing.assert_allclose(turned, np.roll(prefilter_ggx(hdr, [0.6])[0], 16, axis=1), rtol=1e-5)


def test_prefiltering_is_deterministic():
    hdr = random_map(16)
    for first, second in zip(prefilter_ggx(hdr, ROUGHNESS), prefilter_ggx(hdr, ROUGHNESS)):
        np.testing.assert_array_equal(first, second)


@settings(max_examples=30, deadline=None)
@given(st.sampled_from([1, 2, 4, 8]).flatmap(lambda h: arrays(np.float32, (h, 2 * h, 3),
                                                               elements=st.floats(0, HALF_MAX, width=32))),
       st.lists(st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0, 1)), min_size=1, max_size=4))
def test_any_tiny_map_and_roughness_gives_finite_radiance_within_the_maps_range(hdr, roughness):
    chain = prefilter_ggx(hdr, roughness, samples=16)
    assert [level.shape[0] for level in chain] == level_heights(hdr.shape[0], len(roughness))
    for level in chain:
        assert np.isfinite(level).all()
        # a weighted mean with positive weights: never outside the map's own range
        assert (level >= hdr.min() * (1 - 1e-5) - 1e-30).all() and (level <= hdr.max() * (1 + 1e-5)).all()


def test_half_max_radiance_does_not_overflow():
    chain = prefilter_ggx(np.full((8, 16, 3), HALF_MAX, np.float32), (0.0, 1.0))
    for level in chain:
        np.testing.assert_allclose(level, HALF_MAX, rtol=1e-5)


def test_sample_chain_interpolates_between_the_bracketing_levels():
    roughness = (0.0, 0.5, 1.0)
    chain = prefilter_ggx(random_map(16), roughness)
    centres = pixel_directions(*chain[1].shape[:2]).reshape(-1, 3)
    np.testing.assert_allclose(sample_chain(chain, roughness, centres, 0.5), chain[1].reshape(-1, 3), rtol=1e-5)
    directions = np.random.default_rng(1).normal(size=(50, 3))
    at = {r: sample_chain(chain, roughness, directions, r) for r in (0.5, 0.6, 1.0)}
    np.testing.assert_allclose(at[0.6], 0.8 * at[0.5] + 0.2 * at[1.0], rtol=1e-5)
    # beyond the chain's range: its last level
    np.testing.assert_allclose(sample_chain(chain[:2], roughness[:2], directions, 0.9),
                               sample_chain(chain[:2], roughness[:2], directions, 0.5), rtol=1e-6)


def test_cube_faces_see_the_direction_each_texel_looks_along():
    # the map's colour is its own direction, so every face texel must come back as its direction
    faces = latlong_to_cube(pixel_directions(64, 128).astype(np.float32), 16)
    directions = cube_face_directions(16)
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    assert faces.shape == (6, 16, 16, 3)
    # within the pole clamp: bilinear lookups above the first row's centre read the first row
    np.testing.assert_allclose(faces, directions, atol=0.02)


def test_each_face_centre_looks_along_its_axis():
    # a map whose value is the index of the cube face each direction belongs to, +X, -X, +Y, -Y, +Z, -Z
    d = pixel_directions(32, 64)
    major = np.abs(d).argmax(axis=-1)
    face_index = 2 * major + (np.take_along_axis(d, major[..., None], -1)[..., 0] < 0)
    faces = latlong_to_cube(np.repeat(face_index[..., None], 3, -1).astype(np.float32), 25)
    np.testing.assert_allclose(faces[:, 12, 12, 0], np.arange(6), atol=1e-6)
    centres = cube_face_directions(25)[:, 12, 12]
    np.testing.assert_allclose(centres / np.linalg.norm(centres, axis=-1, keepdims=True), AXES)


def test_faces_follow_the_opengl_cube_map_selection_table():
    # OpenGL 4.6 table 8.19: (major axis, sc, tc) per face, s = (sc / |ma| + 1) / 2, t = (tc / |ma| + 1) / 2
    table = {0: (0, lambda r: -r[2], lambda r: -r[1]), 1: (0, lambda r: r[2], lambda r: -r[1]),
             2: (1, lambda r: r[0], lambda r: r[2]), 3: (1, lambda r: r[0], lambda r: -r[2]),
             4: (2, lambda r: r[0], lambda r: -r[1]), 5: (2, lambda r: -r[0], lambda r: -r[1])}
    size = 6
    centres = (np.arange(size) + 0.5) / size
    for face, directions in enumerate(cube_face_directions(size)):
        r = np.moveaxis(directions, -1, 0)
        axis, sc, tc = table[face]
        selected = 2 * np.abs(r).argmax(axis=0) + (np.take_along_axis(r, np.abs(r).argmax(axis=0)[None], 0)[0] < 0)
        assert (selected == face).all()
        np.testing.assert_allclose((sc(r) / np.abs(r[axis]) + 1) / 2, np.broadcast_to(centres, (size, size)))
        np.testing.assert_allclose((tc(r) / np.abs(r[axis]) + 1) / 2, np.broadcast_to(centres[:, None], (size, size)))


def test_opengl_faces_are_mirror_images_of_openexr_envmap_cube():
    # ImfEnvmap.cpp CubeMap::direction: +X face pixel (column x, row y) -> (1, (s-1-y) / (s-1) * 2 - 1,
    # x / (s-1) * 2 - 1): column 0 looks towards -z; OpenGL's column 0 looks towards +z
    top_left = cube_face_directions(4)[0, 0, 0]
    assert top_left[1] > 0 and top_left[2] > 0  # OpenGL: up, towards +z
    size = 4
    openexr_top_left = np.array([1, (size - 1 - 0) / (size - 1) * 2 - 1, 0 / (size - 1) * 2 - 1])
    assert openexr_top_left[1] > 0 and openexr_top_left[2] < 0  # OpenEXR: up, towards -z


def test_chain_exr_round_trip_keeps_levels_roughness_and_attributes(tmp_path):
    chain = prefilter_ggx(random_map(16), ROUGHNESS)
    write_prefiltered_exr(tmp_path / "chain.exr", chain, ROUGHNESS, [1.5, 2.0, -3.25])
    levels, roughness = read_prefiltered_exr(tmp_path / "chain.exr")
    np.testing.assert_array_equal(roughness, ROUGHNESS)
    for back, level in zip(levels, chain, strict=True):
        np.testing.assert_allclose(back, level, rtol=1e-3)  # half precision
    with OpenEXR.File(str(tmp_path / "chain.exr")) as exr:
        assert [part.name() for part in exr.parts] == [f"roughness_{r:.2f}" for r in ROUGHNESS]
        for part, level in zip(exr.parts, chain):
            assert part.header["envmap"] == OpenEXR.ENVMAP_LATLONG
            np.testing.assert_allclose(part.header["capturePosition"], [1.5, 2.0, -3.25])
            assert part.channels["RGB"].pixels.dtype == np.float16
            assert part.channels["RGB"].pixels.shape == level.shape
    assert not list(tmp_path.glob(".*tmp*"))  # written through a temporary name, then renamed


def test_cube_exr_round_trip_stacks_the_faces_without_claiming_envmap_cube(tmp_path):
    chain = prefilter_ggx(random_map(16), (0.0, 0.5, 1.0))
    faces = [latlong_to_cube(level, level.shape[0] // 2) for level in chain]
    write_cube_exr(tmp_path / "cube.exr", faces, (0.0, 0.5, 1.0), [0, 1, 0])
    levels, roughness = read_prefiltered_exr(tmp_path / "cube.exr")
    np.testing.assert_array_equal(roughness, (0.0, 0.5, 1.0))
    for back, level in zip(levels, faces, strict=True):
        assert back.shape == level.shape
        np.testing.assert_allclose(back, level, rtol=1e-3)
    with OpenEXR.File(str(tmp_path / "cube.exr")) as exr:
        for part, level in zip(exr.parts, faces):
            assert "envmap" not in part.header and part.header["cubeFaceLayout"] == CUBE_FACE_LAYOUT
            assert part.channels["RGB"].pixels.shape == (6 * level.shape[1], level.shape[1], 3)


def test_sun_radiance_is_clamped_to_half_max_in_the_file(tmp_path):
    level = np.ones((8, 16, 3), np.float32)
    level[2, 3] = 1e6
    write_prefiltered_exr(tmp_path / "sun.exr", [level], [0.0], [0, 0, 0])
    back = read_prefiltered_exr(tmp_path / "sun.exr")[0][0]
    assert np.isfinite(back).all() and back.max() == pytest.approx(HALF_MAX)


def test_a_plain_panorama_is_not_a_prefiltered_file(tmp_path):
    write_exr(tmp_path / "plain.exr", np.ones((8, 16, 3), np.float32), [0, 0, 0])
    with pytest.raises(PanoramaError, match="plain.exr"):
        read_prefiltered_exr(tmp_path / "plain.exr")


def _nan_map():
    hdr = np.ones((8, 16, 3), np.float32)
    hdr[2, 3, 1] = np.nan
    return hdr


@pytest.mark.parametrize("call, message", [
    (lambda: prefilter_ggx(np.ones((8, 16, 3)), [0.5, 1.5]), r"roughness\[1\] = 1.5 is outside \[0, 1\]"),
    (lambda: prefilter_ggx(np.ones((8, 16, 3)), [-0.1]), r"roughness\[0\] = -0.1 "),
    (lambda: prefilter_ggx(np.ones((8, 16, 3)), [float("nan")]), r"roughness\[0\] = nan "),
    (lambda: prefilter_ggx(np.ones((8, 16, 3)), []), "non-empty"),
    (lambda: prefilter_ggx(np.ones((8, 16, 3)), 0.5), "non-empty sequence, got 0.5"),
    (lambda: prefilter_ggx(_nan_map(), [0.5]), r"hdr has 1 NaN/inf radiance values \(first nan at \(2, 3, 1\)\)"),
    (lambda: prefilter_ggx(np.full((8, 16, 3), np.inf), [0.5]), "hdr has 384 NaN/inf"),
    (lambda: prefilter_ggx(np.ones((8, 8, 3)), [0.5]), r"\(h, 2h, 3\) latlong map, got shape \(8, 8, 3\)"),
    (lambda: prefilter_ggx(np.ones((8, 16)), [0.5]), r"got shape \(8, 16\)"),
    (lambda: prefilter_ggx(np.ones((8, 16, 3)), [1.0], samples=1), "samples must be an integer >= 2, got 1"),
    (lambda: latlong_to_cube(np.ones((8, 16, 3)), 0), "face_size must be a positive integer, got 0"),
    (lambda: latlong_to_cube(_nan_map(), 4), "hdr has 1 NaN/inf"),
    (lambda: sample_chain([np.ones((8, 16, 3))] * 2, [0.5, 0.25], np.ones((1, 3)), 0.3), r"increase strictly"),
    (lambda: sample_chain([np.ones((8, 16, 3))], [0.5], np.ones((1, 3)), 2.0), r"roughness = 2.0 is outside"),
    (lambda: sample_chain([np.ones((8, 16, 3))], [0.5], np.ones(3), 0.5), r"directions must be \(n, 3\)"),
    (lambda: sample_chain([np.ones((8, 16, 3))], [0.5, 1.0], np.ones((1, 3)), 0.5), "1 levels but 2 roughness"),
    (lambda: write_prefiltered_exr("x.exr", [np.ones((8, 16, 3))], [0.5, 1.0], [0, 0, 0]), "1 levels but 2"),
    (lambda: write_prefiltered_exr("x.exr", [np.ones((8, 16, 3))] * 2, [0.501, 0.502], [0, 0, 0]), "clashing"),
    (lambda: write_cube_exr("x.exr", [np.ones((6, 4, 5, 3))], [0.5], [0, 0, 0]), r"faces_by_level\[0\] must be"),
])
def test_bad_inputs_name_the_bad_value(call, message):
    with pytest.raises(ValueError, match=message):
        call()
