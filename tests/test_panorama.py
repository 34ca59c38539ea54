import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from probeinterp.panorama import (PanoramaError, direction_to_pixel, latlong_to_direction, pixel_directions,
                                  read_exr, to_ldr, write_exr)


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


@settings(max_examples=100, deadline=None)
@given(st.floats(0, 1e5, allow_nan=False), st.floats(-10, 10))
def test_ldr_is_finite_and_in_range(value, exposure):
    ldr = to_ldr(np.full((2, 4, 3), value, np.float32), exposure)
    assert ldr.dtype == np.uint8
    assert 0 <= ldr.min() <= ldr.max() <= 255


def test_ldr_known_values():
    assert to_ldr(np.array([0.0]))[0] == 0
    assert to_ldr(np.array([1.0]))[0] == 255
    assert to_ldr(np.array([0.5]), exposure=1)[0] == 255
    assert to_ldr(np.array([0.2158605]))[0] == 128  # sRGB(0.2159) = 128 / 255
    assert to_ldr(np.array([np.inf, np.nan]))[0] == 255
