"""Equirectangular panoramas: the direction <-> pixel convention, OpenEXR I/O and the paper's LDR encoding.

Convention (OpenEXR's ImfEnvmap latitude-longitude): row 0 looks up (+y); longitude runs from +pi at the
left edge to -pi at the right; longitude 0 looks along +z and +pi/2 along +x.
"""
from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
import OpenEXR

from .atomic import atomic_path

HALF_MAX = float(np.finfo(np.float16).max)
# What channel Z of a probe panorama holds (EXR's usual Z is camera depth along the view axis, not this)
DEPTH_CONVENTION = "radial distance in metres from the capture position along each pixel-centre ray; +inf: escapes"


class PanoramaError(ValueError):
    """A panorama file that cannot be used; the message names the file."""


def pixel_directions(height: int, width: int, jitter: np.ndarray | None = None) -> np.ndarray:
    """Unit view directions (height, width, 3) through pixel centres (or centre + jitter in [-0.5, 0.5))."""
    rows, cols = np.meshgrid(np.arange(height) + 0.5, np.arange(width) + 0.5, indexing="ij")
    if jitter is not None:
        rows, cols = rows + jitter[..., 0], cols + jitter[..., 1]
    return latlong_to_direction(*pixel_to_latlong(rows, cols, height, width))


def pixel_to_latlong(row, col, height: int, width: int):
    """Continuous pixel coordinates (0 at the top-left corner) -> (latitude, longitude) in radians."""
    lat = np.pi / 2 - np.asarray(row) / height * np.pi
    lon = np.pi - np.asarray(col) / width * 2 * np.pi
    return lat, lon


def latlong_to_direction(lat, lon) -> np.ndarray:
    cos_lat = np.cos(lat)
    return np.stack([cos_lat * np.sin(lon), np.sin(lat), cos_lat * np.cos(lon)], axis=-1)


def direction_to_pixel(direction, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Integer (row, col) of the pixel that sees `direction` (any non-zero length)."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    lat = np.arcsin(np.clip(d[..., 1], -1.0, 1.0))
    lon = np.arctan2(d[..., 0], d[..., 2])
    row = np.clip(np.floor((np.pi / 2 - lat) / np.pi * height), 0, height - 1).astype(int)
    col = np.floor((np.pi - lon) / (2 * np.pi) * width).astype(int) % width
    return row, col


def write_exr(path: str | os.PathLike, rgb: np.ndarray, position, depth: np.ndarray | None = None,
              normals: np.ndarray | None = None) -> None:
    """Write an HDR panorama as half-float RGB with the latlong envmap attribute and capture position.

    Radiance above the half-float maximum (a sun) is clamped to it rather than stored as inf. A probe's
    geometry goes beside it, RGB untouched: `depth` (h, w) as the float32 channel `Z` in the DEPTH_CONVENTION
    named by the header attribute `depthConvention`, `normals` (h, w, 3) as half channels N.X, N.Y, N.Z.
    The file is written under a temporary name and renamed, so a killed job never leaves a partial EXR behind.
    """
    path = Path(path)
    rgb = np.asarray(rgb, dtype=np.float32)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[1] != 2 * rgb.shape[0]:
        raise PanoramaError(f"{path}: expected an (h, 2h, 3) panorama, got shape {rgb.shape}")
    if not np.isfinite(rgb).all():
        raise PanoramaError(f"{path}: refusing to write NaN/Inf radiance")
    header = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "type": OpenEXR.scanlineimage,
        "envmap": OpenEXR.ENVMAP_LATLONG,
        "capturePosition": np.asarray(position, dtype=np.float32).reshape(3),
    }
    # OpenEXR reads the buffer as C-ordered rows whatever the strides: a transposed view must be copied
    channels = {"RGB": np.ascontiguousarray(np.clip(rgb, 0.0, HALF_MAX), dtype=np.float16)}
    if depth is not None:
        depth = np.asarray(depth, dtype=np.float32)
        if depth.shape != rgb.shape[:2] or np.isnan(depth).any() or (depth < 0).any():
            raise PanoramaError(f"{path}: depth must be {rgb.shape[:2]}, non-negative, no NaN")
        channels["Z"] = np.ascontiguousarray(depth)
        header["depthConvention"] = DEPTH_CONVENTION
    if normals is not None:
        normals = np.asarray(normals, dtype=np.float16)
        if normals.shape != rgb.shape or not np.isfinite(normals).all():
            raise PanoramaError(f"{path}: normals must be finite and {rgb.shape}")
        channels.update({f"N.{axis}": np.ascontiguousarray(normals[..., k]) for k, axis in enumerate("XYZ")})
    with atomic_path(path) as tmp, OpenEXR.File(header, channels) as exr:
        exr.write(str(tmp))


def read_exr(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a panorama -> (float32 rgb (h, w, 3), capture position or None). Bad files raise PanoramaError."""
    path = Path(path)
    if not path.is_file():
        raise PanoramaError(f"{path}: no such panorama")
    try:
        with OpenEXR.File(str(path)) as exr:
            position = exr.header().get("capturePosition")
            position = None if position is None else np.array(position, dtype=np.float64)
            channels = exr.channels()
            if "RGB" in channels:
                rgb = np.asarray(channels["RGB"].pixels, dtype=np.float32)
            else:
                rgb = np.stack([np.asarray(channels[c].pixels, dtype=np.float32) for c in "RGB"], -1)
    except Exception as err:  # OpenEXR raises plain RuntimeError/KeyError for truncated or foreign files
        raise PanoramaError(f"{path}: not a readable RGB OpenEXR file ({err})") from err
    if not np.isfinite(rgb).all():
        bad = int((~np.isfinite(rgb)).any(axis=-1).sum())
        raise PanoramaError(f"{path}: {bad} pixels are NaN or Inf")
    return rgb, position


def read_geometry(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """A probe's stored geometry -> (radial depth (h, w) float32, +inf where the ray escapes; unit normals
    (h, w, 3) float32, zero where it escapes). A panorama captured without them raises PanoramaError."""
    path = Path(path)
    try:
        with OpenEXR.File(str(path)) as exr:
            convention = exr.header().get("depthConvention")
            channels = exr.channels()
            depth = np.asarray(channels["Z"].pixels, dtype=np.float32) if "Z" in channels else None
            normals = (np.stack([np.asarray(channels[f"N.{a}"].pixels, dtype=np.float32) for a in "XYZ"], -1)
                       if all(f"N.{a}" in channels for a in "XYZ") else None)
    except Exception as err:
        raise PanoramaError(f"{path}: not a readable OpenEXR file ({err})") from err
    if depth is None or normals is None or convention != DEPTH_CONVENTION:
        raise PanoramaError(f"{path}: no probe geometry (channels Z and N.X/N.Y/N.Z with depthConvention "
                            f"'{DEPTH_CONVENTION}'); re-capture the probes with this version")
    if np.isnan(depth).any() or (depth < 0).any():
        raise PanoramaError(f"{path}: channel Z has NaN or negative depths")
    return depth, normals


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    linear = np.clip(linear, 0.0, None)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1 / 2.4) - 0.055)


def ldr_formula(scaled: np.ndarray) -> np.ndarray:
    """round(255 * clip(srgb(x), 0, 1)) of exposed float32 radiance as uint8, computed in float32; NaN gives 0,
    +inf 255. The definition of the paper's LDR encoding: to_ldr gives the same codes from a table.

    Float32 moves a pixel by one level against float64 only where the float64 value lies within float32 rounding
    of a .5 tie (2 pixels of 393 216 in uniform random radiance)."""
    scaled = np.asarray(scaled, dtype=np.float32)
    # clipping before the encoding equals clipping after it: srgb is increasing and srgb(1) = 1
    scaled = np.clip(np.nan_to_num(scaled, nan=0.0, posinf=1.0), 0.0, 1.0)
    return np.round(255 * srgb_encode(scaled)).astype(np.uint8)


# to_ldr's table has an entry per float32 bit pattern's top LDR_TABLE_BITS bits (sign, exponent, 7 mantissa
# bits): 65 536 entries, 256 KiB, within a core's L2 cache. Each entry's range of radiance is narrower than an
# 8-bit level there, everywhere in [0, 1], so the code steps at most once inside it.
LDR_TABLE_BITS = 16
_LOW_BITS = 32 - LDR_TABLE_BITS
_NO_STEP = 1 << _LOW_BITS  # above every low part: the entry's code holds over all of its range
# to_ldr converts this many values at a time through scratch arrays allocated once a call: with temporaries the
# size of a whole 512 x 256 map, the same steps took 1.1 or 5.5 ms a call by the allocator's state (its page
# faults), in chunks 0.8-0.9 ms.
LDR_CHUNK = 1 << 16


@functools.cache
def ldr_table() -> np.ndarray:
    """(2^LDR_TABLE_BITS,) uint32: for the float32 bit patterns whose top bits are an entry's index, the code
    ldr_formula gives the first of them, shifted up by _LOW_BITS + 1, and the low bits of the first pattern of
    the next code (_NO_STEP where the code holds over the whole entry). Found by bisection on ldr_formula itself,
    so that to_ldr gives its codes exactly (checked on all 2^32 patterns once, tests/test_panorama.py near every
    step). The one step down is the +inf entry's, from 255 to its NaNs' 0, which to_ldr's uint8 wraps."""
    first = np.arange(1 << LDR_TABLE_BITS, dtype=np.uint64) << _LOW_BITS
    last = first + _NO_STEP - 1
    with np.errstate(invalid="ignore"):
        def code(bits: np.ndarray) -> np.ndarray:
            return ldr_formula(bits.astype(np.uint32).view(np.float32))
        start, end = code(first), code(last)
        steps = np.flatnonzero(start != end)
        if ((end[steps] - start[steps]) != 1).any():  # uint8: 0 - 255 is 1
            raise RuntimeError("ldr_table: an entry's code steps by more than one level")
        below, above = first[steps], last[steps]  # bisection: the first pattern of the next code lies in (below, above]
        while (above - below > 1).any():
            middle = (below + above) // 2
            moved = code(middle) != start[steps]
            below, above = np.where(moved, below, middle), np.where(moved, middle, above)
    step_at = np.full(len(first), _NO_STEP, dtype=np.uint32)
    step_at[steps] = (above - first[steps]).astype(np.uint32)
    return (start.astype(np.uint32) << (_LOW_BITS + 1)) | step_at


def to_ldr(hdr: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """The paper's LDR image: round(255 * clip(srgb(hdr * 2^exposure), 0, 1)) as uint8; NaN gives 0, +inf 255.

    Every method's maps, in metrics and in timing alike, go through this one conversion: the codes of
    ldr_formula, looked up in ldr_table by the exposed radiance's bit pattern, LDR_CHUNK values at a time.
    """
    hdr = np.asarray(hdr, dtype=np.float32)
    flat = hdr.reshape(-1)
    ldr = np.empty(flat.shape, np.uint8)
    size = min(LDR_CHUNK, len(flat))
    scaled, entry, step_at, steps = (np.empty(size, dtype) for dtype in (np.float32, np.uint32, np.uint32, bool))
    table, scale = ldr_table(), np.float32(2.0**exposure)
    for start in range(0, len(flat), LDR_CHUNK):
        n = min(LDR_CHUNK, len(flat) - start)
        value, code, step, up = scaled[:n], entry[:n], step_at[:n], steps[:n]
        bits = value.view(np.uint32)
        np.multiply(flat[start:start + n], scale, out=value)
        np.right_shift(bits, _LOW_BITS, out=code)
        np.take(table, code, out=code, mode="clip")  # in place: each entry replaces its own index
        np.bitwise_and(bits, _NO_STEP - 1, out=bits)
        np.bitwise_and(code, 2 * _NO_STEP - 1, out=step)
        np.greater_equal(bits, step, out=up)
        np.right_shift(code, _LOW_BITS + 1, out=code)
        np.add(code, up, out=code)
        ldr[start:start + n] = code  # to uint8: +inf's entry steps from 255 to 256, its NaNs' 0
    return ldr.reshape(hdr.shape)


def signed_error(test_ldr: np.ndarray, truth_ldr: np.ndarray) -> np.ndarray:
    """An LDR image's error map against the truth: mid-grey where they agree, half the signed difference
    per channel around it (the paper's error-map figure and the viewer show the same)."""
    difference = test_ldr.astype(np.float64) - truth_ldr.astype(np.float64)
    return np.clip(127.5 + difference / 2, 0, 255).astype(np.uint8)


def box_downsample(maps: np.ndarray, height: int) -> np.ndarray:
    """(n, 3, h, 2h) maps averaged over square blocks to (n, 3, height, 2 height); h must be a multiple."""
    n, c, h, w = maps.shape
    factor = h // height
    if factor < 1 or factor * height != h:
        raise ValueError(f"cannot box-filter maps of height {h} to height {height}: not an integer fraction")
    mean = maps.reshape(n, c, height, factor, w // factor, factor).astype(np.float32).mean(axis=(3, 5))
    return np.round(mean).astype(maps.dtype) if maps.dtype == np.uint8 else mean.astype(maps.dtype)
