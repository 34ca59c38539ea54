"""Equirectangular panoramas: the direction <-> pixel convention, OpenEXR I/O and the paper's LDR encoding.

Convention (OpenEXR's ImfEnvmap latitude-longitude): row 0 looks up (+y); longitude runs from +pi at the
left edge to -pi at the right; longitude 0 looks along +z and +pi/2 along +x.
"""
from __future__ import annotations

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


def to_ldr(hdr: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """The paper's LDR image: round(255 * clip(srgb(hdr * 2^exposure), 0, 1)) as uint8; NaN gives 0, +inf 255.

    Every method's maps, in metrics and in timing alike, go through this one conversion. It computes in
    float32 (7x faster than float64 at 512 x 256), which moves a pixel by one level only where the float64
    value lies within float32 rounding of a .5 tie (2 pixels of 393 216 in uniform random radiance).
    """
    scaled = np.asarray(hdr, dtype=np.float32) * np.float32(2.0**exposure)
    # clipping before the encoding equals clipping after it: srgb is increasing and srgb(1) = 1
    scaled = np.clip(np.nan_to_num(scaled, nan=0.0, posinf=1.0), 0.0, 1.0)
    return np.round(255 * srgb_encode(scaled)).astype(np.uint8)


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
