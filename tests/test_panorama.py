import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from probeinterp.core.panorama import (
    PanoramaError,
    direction_to_pixel,
    latlong_to_direction,
    pixel_directions,
    read_exr,
    LDR_TABLE_BITS,
    ldr_formula,
    ldr_table,
    to_ldr,
    write_exr,
)


@pytest.mark.parametrize("name, direction, col", [
    ("+z", (0, 0, 1), 64),   # longitude 0: the centre column
    ("+x", (1, 0, 0), 32),   # longitude +pi/2: a quarter from the left
    ("-x", (-1, 0, 0), 96),  # longitude -pi/2: three quarters
    ("-z", (0, 0, -1), 0),   # longitude +-pi: the left edge
])
def test_horizontal_axes_land_on_their_columns(name, direction, col):
    # axis directions sit on pixel corners; nudge them a hair right and down into a definite pixel
    lat, lon = -1e-6, np.arctan2(direction[0], direction[2]) - 1e-6
    assert direction_to_pixel(latlong_to_direction(lat, lon), 64, 128) == (32, col), name


def test_up_and_down_are_top_and_bottom_rows():
    assert direction_to_pixel((0, 1, 0), 64, 128)[0] == 0
    assert direction_to_pixel((0, -1, 0), 64, 128)[0] == 63


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 31), st.integers(0, 63))
def test_pixel_centre_roundtrip(row, col):
    d = pixel_directions(32, 64)[row, col]
    assert np.isclose(np.linalg.norm(d), 1.0)
    assert direction_to_pixel(d, 32, 64) == (row, col)


def test_exr_roundtrip_keeps_attributes(tmp_path):
    import OpenEXR

    rgb = np.random.default_rng(0).uniform(0, 4, (16, 32, 3)).astype(np.float32)
    write_exr(tmp_path / "p.exr", rgb, [1.5, 2.0, -3.25])
    back, position = read_exr(tmp_path / "p.exr")
    assert back.shape == rgb.shape
    np.testing.assert_allclose(back, rgb, rtol=1e-3)  # half precision
    np.testing.assert_allclose(position, [1.5, 2.0, -3.25])
    with OpenEXR.File(str(tmp_path / "p.exr")) as exr:
        assert exr.header()["envmap"] == OpenEXR.ENVMAP_LATLONG
        assert exr.channels()["RGB"].pixels.dtype == np.float16
    assert not list(tmp_path.glob(".*tmp*"))  # written through a temporary name, then renamed


def test_non_contiguous_arrays_are_written_in_pixel_order(tmp_path):
    channels_first = np.random.default_rng(1).uniform(0, 1, (3, 16, 32)).astype(np.float32)
    view = channels_first.transpose(1, 2, 0)  # what a network's (3, h, w) output becomes
    assert not view.flags["C_CONTIGUOUS"]
    write_exr(tmp_path / "v.exr", view, [0, 0, 0])
    np.testing.assert_allclose(read_exr(tmp_path / "v.exr")[0], view, rtol=1e-3, atol=1e-4)


def test_sun_radiance_is_clamped_not_inf(tmp_path):
    rgb = np.zeros((8, 16, 3), np.float32)
    rgb[2, 3] = 1e5
    write_exr(tmp_path / "sun.exr", rgb, [0, 0, 0])
    back, _ = read_exr(tmp_path / "sun.exr")
    assert np.isfinite(back).all() and back.max() == pytest.approx(65504)


def test_truncated_exr_is_named(tmp_path):
    write_exr(tmp_path / "p.exr", np.ones((8, 16, 3), np.float32), [0, 0, 0])
    data = (tmp_path / "p.exr").read_bytes()
    (tmp_path / "cut.exr").write_bytes(data[: len(data) // 2])
    with pytest.raises(PanoramaError, match="cut.exr"):
        read_exr(tmp_path / "cut.exr")


def test_nan_pixels_are_refused_with_the_file_name(tmp_path):
    import OpenEXR

    rgb = np.ones((8, 16, 3), np.float16)
    rgb[1, 1, 0] = np.nan
    with OpenEXR.File({"type": OpenEXR.scanlineimage}, {"RGB": rgb}) as exr:
        exr.write(str(tmp_path / "nan.exr"))
    with pytest.raises(PanoramaError, match=r"nan.exr: 1 pixels are NaN"):
        read_exr(tmp_path / "nan.exr")
    with pytest.raises(PanoramaError, match="refusing"):
        write_exr(tmp_path / "out.exr", rgb.astype(np.float32), [0, 0, 0])


TIE_BAND = 1e-4  # of one 8-bit level


def reference_ldr(linear, exposure: float) -> np.ndarray:
    """round(255 * clip(srgb(x * 2^e), 0, 1)) in float64, from the sRGB definition (IEC 61966-2-1)."""
    x = np.asarray(linear, dtype=np.float64) * 2.0**exposure
    encoded = np.empty_like(x)
    low = x <= 0.0031308
    encoded[low] = 12.92 * x[low]
    encoded[~low] = 1.055 * x[~low] ** (1 / 2.4) - 0.055
    return np.round(255 * np.clip(encoded, 0.0, 1.0)), 255 * np.clip(encoded, 0.0, 1.0)


def assert_matches_reference(values, exposure):
    expected, unrounded = reference_ldr(values, exposure)
    got = to_ldr(values, exposure).astype(np.float64)
    # to_ldr may compute in float32: that may move a value by one level only where the float64 value lies
    # within float32 rounding of a .5 tie (measured at most 2.7e-5 of a level; 1e-4 allowed), nowhere else
    tie = np.abs(unrounded - np.floor(unrounded) - 0.5) < TIE_BAND
    bad = (got != expected) & ~(tie & (np.abs(got - expected) <= 1))
    assert not bad.any(), (np.asarray(values)[bad][:5], exposure, got[bad][:5], expected[bad][:5])


radiance = st.floats(0, 1e5, allow_nan=False)
exposure_value = st.floats(-10, 10, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(radiance, min_size=1, max_size=32), exposure_value)
def test_ldr_equals_the_srgb_reference_formula(values, exposure):
    assert_matches_reference(np.array(values, dtype=np.float64), exposure)
    as_float32 = np.array(values, dtype=np.float32)  # what a panorama holds
    assert_matches_reference(as_float32, exposure)


def test_ldr_equals_the_reference_over_every_code_and_exposure():
    values = np.concatenate([[0.0], np.geomspace(1e-9, 1e5, 20001)])
    for exposure in np.linspace(-10, 10, 81):
        assert_matches_reference(values, float(exposure))
    assert set(np.unique(to_ldr(values))) == set(range(256))  # the sweep reaches every 8-bit code


@settings(max_examples=300, deadline=None)
@given(radiance, radiance, exposure_value, exposure_value)
def test_ldr_is_monotone_in_radiance_and_in_exposure(a, b, e1, e2):
    (a, b), (e1, e2) = sorted((a, b)), sorted((e1, e2))
    assert to_ldr(np.array([a]), e1)[0] <= to_ldr(np.array([b]), e1)[0]
    assert to_ldr(np.array([a]), e1)[0] <= to_ldr(np.array([a]), e2)[0]


@settings(max_examples=200, deadline=None)
@given(st.lists(radiance, min_size=2, max_size=64), exposure_value)
def test_ldr_of_sorted_radiance_is_sorted(values, exposure):
    ldr = to_ldr(np.sort(np.array(values)), exposure).astype(int)
    assert (np.diff(ldr) >= 0).all()


@settings(max_examples=300, deadline=None)
@given(radiance, exposure_value)
def test_ldr_maps_black_to_0_and_exposed_radiance_of_1_or_more_to_255(value, exposure):
    assert to_ldr(np.zeros(1), exposure)[0] == 0
    if value * 2.0**exposure >= 1.0:
        assert to_ldr(np.array([value]), exposure)[0] == 255


@pytest.mark.parametrize("exposure", range(-10, 11))
def test_ldr_saturates_exactly_at_exposed_radiance_1(exposure):
    assert to_ldr(np.array([2.0**-exposure]), exposure)[0] == 255  # exactly 1 after exposure
    assert to_ldr(np.array([0.99 * 2.0**-exposure]), exposure)[0] < 255  # srgb(0.99) * 255 = 253.9


def codes_both_ways(bits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """to_ldr and ldr_formula of the float32 values with these bit patterns (NaNs among them)."""
    values = np.asarray(bits, dtype=np.uint64).astype(np.uint32).view(np.float32)
    with np.errstate(invalid="ignore"):
        return to_ldr(values), ldr_formula(values)


def test_ldr_table_gives_the_formulas_codes_at_every_step_and_entry_edge():
    """Where the table could be wrong: around each entry's first pattern and each code's first pattern
    (the whole 2^32 patterns were checked once by a script: equal everywhere)."""
    low_bits = 32 - LDR_TABLE_BITS
    table = ldr_table()
    entries = np.arange(1 << LDR_TABLE_BITS, dtype=np.uint64)
    stepping = entries[(table & ((2 << low_bits) - 1)) < (1 << low_bits)]
    assert 256 <= len(stepping) <= 257  # 255 codes' steps, +inf's to NaN, and a step that may fall on an edge
    starts = np.concatenate([entries << low_bits,
                             (stepping << low_bits) + (table[stepping] & ((1 << low_bits) - 1))])
    near = (starts[:, None].astype(np.int64) + np.arange(-64, 65)).ravel()
    fast, formula = codes_both_ways(near[(near >= 0) & (near < 2**32)])
    np.testing.assert_array_equal(fast, formula)


def test_ldr_table_gives_the_formulas_codes_on_random_patterns_and_specials():
    rng = np.random.default_rng(7)
    fast, formula = codes_both_ways(rng.integers(0, 2**32, 10**6, dtype=np.uint64))
    np.testing.assert_array_equal(fast, formula)
    specials = np.array([np.nan, -np.nan, np.inf, -np.inf, -0.0, 0.0, np.finfo(np.float32).tiny, 1e-45, -1e-45,
                         np.nextafter(np.float32(1), np.float32(0)), 1.0, np.nextafter(np.float32(1), np.float32(2)),
                         np.finfo(np.float32).max, -np.finfo(np.float32).max], dtype=np.float32)
    np.testing.assert_array_equal(to_ldr(specials), ldr_formula(specials))
    assert to_ldr(specials).tolist()[:4] == [0, 0, 255, 0]


@pytest.mark.parametrize("exposure", [-7.25, 0.0, 3.5])
def test_ldr_of_maps_keeps_their_shape_and_exposes_before_the_lookup(exposure):
    hdr = np.random.default_rng(3).gamma(0.5, 2.0, (4, 8, 3))
    np.testing.assert_array_equal(to_ldr(hdr, exposure), ldr_formula(hdr.astype(np.float32) * np.float32(2.0**exposure)))
    assert to_ldr(hdr, exposure).shape == (4, 8, 3) and to_ldr(np.zeros((0, 3))).shape == (0, 3)


def test_ldr_known_values():
    assert to_ldr(np.array([0.0]))[0] == 0
    assert to_ldr(np.array([1.0]))[0] == 255
    assert to_ldr(np.array([0.5]), exposure=1)[0] == 255
    assert to_ldr(np.array([0.2158605]))[0] == 128  # sRGB(0.2159) = 128 / 255
    assert to_ldr(np.array([np.inf, np.nan]))[0] == 255
