"""Engine-style prefiltered environment maps (the paper's open work, section 5.3.4): a GGX mip chain of a
latlong probe, its OpenGL-layout cube faces, their OpenEXR files, and the rough-mirror lookup a render loop
shades with.

Roughness is perceptual roughness in [0, 1] with GGX alpha = roughness**2 (the UE4 / Unity / Filament
convention). Level k of a chain holds roughness[k] at height h / 2**k, halving while the height stays even
and at least MIN_LEVEL_HEIGHT (like an engine's specular cube mip chain; a map already smaller keeps its size).
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import OpenEXR
from scipy import sparse

from ..core.atomic import atomic_path
from ..core.panorama import HALF_MAX, PanoramaError, pixel_to_latlong

DEFAULT_SAMPLES = 64
MIN_LEVEL_HEIGHT = 8
ROUGHNESS_CONVENTION = "perceptual roughness; GGX alpha = roughness^2"
CUBE_FACE_LAYOUT = ("OpenGL / Unity face order +X, -X, +Y, -Y, +Z, -Z stacked top to bottom; face row i, "
                    "column j is the OpenGL texel (s, t) = ((j + 0.5) / size, (i + 0.5) / size)")
# Krivanek & Colbert add one level; against an 8192-sample reference, half a level gave lower error at 64
# samples both on a textured map (less blur) and on single-texel suns (no more fireflies)
FIS_BIAS = 0.5
# Keeps the GGX density finite where roughness**2 underflows; such a lobe is far narrower than any texel
MIN_ALPHA = 1e-12
# Samples per lookup chunk of a level: keeps the per-sample temporaries cache-sized
_CHUNK = 1 << 16


class _Levels:
    """Latlong maps of any sizes flattened into one array, so that one sparse product reads texels of many
    levels. Each map is padded with its last and first columns (the longitude seam) and its first and last
    rows repeated (clamping at the poles), so the four texels of a bilinear lookup never need wrapping."""

    def __init__(self, maps: Sequence[np.ndarray]):
        self.heights = np.array([m.shape[0] for m in maps])
        padded = [np.pad(np.concatenate([m[:, -1:], m, m[:, :1]], axis=1), ((1, 1), (0, 0), (0, 0)), mode="edge")
                  for m in maps]
        self.offsets = np.r_[0, np.cumsum([p.shape[0] * p.shape[1] for p in padded])[:-1]]
        self.flat = np.concatenate([p.reshape(-1, 3) for p in padded]).astype(np.float32, copy=False)

    def lookup(self, u: np.ndarray, v: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Radiance (..., 3) at map coordinates u (0: left edge, 1: right, wrapping), v (0: top, 1: bottom),
        blending bilinear lookups in the two levels around the fractional `level` (clamped to those held)."""
        shape = np.broadcast_shapes(np.shape(u), np.shape(v), np.shape(level))
        index = np.empty((8,) + shape, np.intp)
        weight = np.empty((8,) + shape, np.float32)
        self.taps(np.asarray(u, np.float32), np.asarray(v, np.float32), level, index, weight)
        return self.weighted_sum(index.reshape(8, -1).T.copy(), weight.reshape(8, -1).T.copy()).reshape(shape + (3,))

    def taps(self, u, v, level, index: np.ndarray, weight: np.ndarray, scale=1.0) -> None:
        """Write the lookup's flat texel indices and weights (times `scale`) into index[k] and weight[k],
        k < 8: four bilinear taps in each of the two levels. Callers choose the memory layout."""
        level = np.clip(np.asarray(level, dtype=np.float32), 0, len(self.heights) - 1)
        lower = np.floor(level)
        upper = np.minimum(lower + 1, len(self.heights) - 1)
        t = (level - lower) * np.float32(scale)
        self._bilinear_taps(u, v, lower.astype(np.intp), np.float32(scale) - t, index[:4], weight[:4])
        self._bilinear_taps(u, v, upper.astype(np.intp), t, index[4:], weight[4:])

    def _bilinear_taps(self, u, v, level, level_weight, index, weight) -> None:
        height = self.heights[level]
        width = 2 * height
        # coordinates in the padded map: texel centres at integer + 0.5, shifted one texel by the padding
        x = (u - np.floor(u)) * width.astype(np.float32) + np.float32(0.5)
        y = v * height.astype(np.float32) + np.float32(0.5)
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = x - x0, y - y0
        stride = width + 2
        base = self.offsets[level] + y0.astype(np.intp) * stride + x0.astype(np.intp)
        for k, offset in enumerate((0, 1, stride, stride + 1)):
            np.add(base, offset, out=index[k])
        upper_row, lower_row = level_weight * (1 - fy), level_weight * fy
        for k, (row_weight, col_weight) in enumerate(((upper_row, 1 - fx), (upper_row, fx),
                                                      (lower_row, 1 - fx), (lower_row, fx))):
            np.multiply(row_weight, col_weight, out=weight[k])

    def weighted_sum(self, index: np.ndarray, weight: np.ndarray) -> np.ndarray:
        """Rows (n, 3): sum over k of weight[n, k] * texel index[n, k], one sparse matrix product."""
        rows, per_row = index.shape
        matrix = sparse.csr_array((weight.ravel(), index.ravel(), np.arange(rows + 1) * per_row),
                                  shape=(rows, len(self.flat)))
        return matrix @ self.flat


def direction_to_uv(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Continuous latlong coordinates (u, v) in [0, 1] of `direction` (..., 3): the fractional counterpart of
    panorama.direction_to_pixel (col = u * width, row = v * height)."""
    d = np.asarray(direction, dtype=np.float64)
    lat = np.arctan2(d[..., 1], np.hypot(d[..., 0], d[..., 2]))
    lon = np.arctan2(d[..., 0], d[..., 2])
    return (np.pi - lon) / (2 * np.pi), (np.pi / 2 - lat) / np.pi


def row_solid_angles(height: int) -> np.ndarray:
    """Solid angle of one texel in each row of a (height, 2 * height) latlong map."""
    lat_edges = pixel_to_latlong(np.arange(height + 1), 0, height, 2 * height)[0]
    return -np.diff(np.sin(lat_edges)) * (2 * np.pi / (2 * height))


def box_pyramid(hdr: np.ndarray) -> list[np.ndarray]:
    """The map and its 2x2 box halvings (while the height is even), each texel the solid-angle-weighted mean
    of the four it covers: a latlong texel's solid angle shrinks towards the poles, so a plain mean would
    overweight them."""
    pyramid = [np.asarray(hdr, dtype=np.float32)]
    while pyramid[-1].shape[0] % 2 == 0:
        fine = pyramid[-1]
        height = fine.shape[0]
        weights = row_solid_angles(height).reshape(height // 2, 2)
        weights = (weights / (2 * weights.sum(axis=1, keepdims=True))).astype(np.float32)[..., None, None]
        pairs = fine[:, 0::2] + fine[:, 1::2]
        pyramid.append(pairs[0::2] * weights[:, 0] + pairs[1::2] * weights[:, 1])
    return pyramid


def level_heights(height: int, count: int) -> list[int]:
    """Heights of a `count`-level chain: halving while even and at least MIN_LEVEL_HEIGHT, then constant."""
    heights = [height]
    while len(heights) < count and heights[-1] % 2 == 0 and heights[-1] // 2 >= MIN_LEVEL_HEIGHT:
        heights.append(heights[-1] // 2)
    return heights + [heights[-1]] * (count - len(heights))


def hammersley_ggx(alpha: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Split-sum (N = V = R) GGX samples in the frame whose z is the normal: (light directions (m, 3) above the
    horizon, pdf (m,) of each over solid angle), from a centred Hammersley set of `samples` half vectors."""
    index = np.arange(samples)
    radical_inverse = np.zeros(samples)
    bits, scale = index.copy(), 0.5
    while bits.any():
        radical_inverse += (bits & 1) * scale
        bits, scale = bits >> 1, scale / 2
    u = (index + 0.5) / samples
    a2 = max(alpha, MIN_ALPHA) ** 2
    cos_h2 = (1 - u) / (1 - (1 - a2) * u)
    cos_h, sin_h = np.sqrt(cos_h2), np.sqrt(a2 * u / (1 - (1 - a2) * u))  # 1 - cos_h2 without cancellation
    phi = 2 * np.pi * radical_inverse
    # l = reflect(-v, h) with v = n: l = 2 (n.h) h - n
    light = np.stack([2 * cos_h * sin_h * np.cos(phi), 2 * cos_h * sin_h * np.sin(phi), 2 * cos_h2 - 1], -1)
    # D(h) = a2 / (pi ((n.h)^2 (a2 - 1) + 1)^2), written without the cancellation at small alpha
    ggx = (1 - (1 - a2) * u) ** 2 / (np.pi * a2)
    above = light[:, 2] > 0
    # with v = n the Jacobian of reflection, 1 / (4 v.h), cancels the n.h of the half-vector pdf: pdf = D / 4
    return light[above], ggx[above] / 4


def prefilter_ggx(hdr: np.ndarray, roughness: Sequence[float], samples: int = DEFAULT_SAMPLES) -> list[np.ndarray]:
    """GGX-prefiltered mip chain of a linear HDR latlong map (h, 2h, 3): level k (see level_heights) holds
    roughness[k] (alpha = roughness**2).

    Split-sum approximation (N = V = R, UE4's prefiltered radiance): each texel averages radiance over
    GGX-sampled light directions l weighted by n.l. The `samples` half vectors form a fixed centred
    Hammersley set (those whose l falls below the horizon are dropped), so the result is deterministic.
    Filtered importance sampling (Krivanek & Colbert 2008) reads each sample trilinearly from box_pyramid at
    the level whose texel solid angle (at the sample's latitude) matches the sample's share
    1 / (samples * pdf), FIS_BIAS levels blurrier and never sharper than the output level, so that few
    samples give no fireflies. Roughness 0 gives the map itself, box-downsampled to its level's size.
    """
    hdr = _checked_map(hdr, "hdr")
    roughness = _checked_roughness(roughness)
    # from two samples on, the first half vector (u = 1 / (2 samples)) reflects above the horizon
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ValueError(f"samples must be an integer >= 2, got {samples!r}")
    pyramid = box_pyramid(hdr)
    levels = _Levels(pyramid)
    chain = []
    for height, value in zip(level_heights(hdr.shape[0], len(roughness)), roughness):
        pyramid_level = int(np.log2(hdr.shape[0] // height))
        if value == 0.0:
            chain.append(pyramid[pyramid_level].copy())
        else:
            chain.append(_prefilter_level(levels, row_solid_angles(hdr.shape[0]), height, pyramid_level,
                                          value**2, samples))
    return chain


def _prefilter_level(levels: _Levels, texel_solid_angle: np.ndarray, height: int, pyramid_level: int,
                     alpha: float, samples: int) -> np.ndarray:
    """One level of the chain. A latlong row is symmetric under rotation about y, so with each texel's
    tangent frame east/north/normal the samples' latitudes and mip levels are shared by the whole row and
    only their longitudes shift with the column."""
    light, pdf = hammersley_ggx(alpha, samples)
    weights = (light[:, 2] / light[:, 2].sum()).astype(np.float32)
    lat = pixel_to_latlong(np.arange(height) + 0.5, 0, height, 2 * height)[0][:, None]
    # frame of the texel at longitude 0: east = +x, north = (0, cos, -sin), normal = (0, sin, cos)
    world = np.stack([np.broadcast_to(light[:, 0], (height, len(light))),
                      light[:, 1] * np.cos(lat) + light[:, 2] * np.sin(lat),
                      -light[:, 1] * np.sin(lat) + light[:, 2] * np.cos(lat)], axis=-1)
    u_shift, v = direction_to_uv(world)
    u_shift -= 0.5  # u of a direction at longitude 0, whatever the column's own longitude
    source_rows = np.minimum((v * len(texel_solid_angle)).astype(np.intp), len(texel_solid_angle) - 1)
    mip = 0.5 * np.log2(1.0 / (samples * pdf) / texel_solid_angle[source_rows]) + FIS_BIAS
    mip = np.maximum(mip, pyramid_level).astype(np.float32)
    width = 2 * height
    u_columns = ((np.arange(width) + 0.5) / width).astype(np.float32)
    u_shift, v = u_shift.astype(np.float32), v.astype(np.float32)
    out = np.empty((height, width, 3), np.float32)
    rows_per_chunk = max(1, _CHUNK // (width * len(weights)))
    for start in range(0, height, rows_per_chunk):
        rows = slice(start, start + rows_per_chunk)
        chunk = out[rows]
        # each texel's taps of all samples side by side: one row of the sparse product per output texel
        index = np.empty((chunk.shape[0], width, 8, len(weights)), np.intp)
        tap_weight = np.empty(index.shape, np.float32)
        levels.taps(u_columns[None, :, None] + u_shift[rows, None, :], v[rows, None, :], mip[rows, None, :],
                    np.moveaxis(index, 2, 0), np.moveaxis(tap_weight, 2, 0), scale=weights)
        chunk[:] = levels.weighted_sum(index.reshape(chunk.shape[0] * width, -1),
                                       tap_weight.reshape(chunk.shape[0] * width, -1)).reshape(chunk.shape)
    return out


def sample_chain(levels: Sequence[np.ndarray], roughness_levels: Sequence[float], directions: np.ndarray,
                 roughness: float) -> np.ndarray:
    """Radiance (n, 3) a rough mirror of `roughness` reflects along `directions` (n, 3): bilinear in the two
    chain levels whose roughness brackets it, linear between them (clamped to the chain's range)."""
    roughness_levels = _checked_roughness(roughness_levels)
    if len(levels) != len(roughness_levels):
        raise ValueError(f"{len(levels)} levels but {len(roughness_levels)} roughness values")
    if len(roughness_levels) > 1 and not (np.diff(roughness_levels) > 0).all():
        raise ValueError(f"roughness_levels must increase strictly, got {list(roughness_levels)}")
    if not 0.0 <= roughness <= 1.0:
        raise ValueError(f"roughness = {float(roughness)} is outside [0, 1]")
    directions = np.asarray(directions, dtype=np.float64)
    if directions.ndim != 2 or directions.shape[1] != 3:
        raise ValueError(f"directions must be (n, 3), got shape {directions.shape}")
    chain = _Levels([_checked_map(m, f"levels[{k}]") for k, m in enumerate(levels)])
    level = np.interp(roughness, roughness_levels, np.arange(len(roughness_levels)))
    u, v = direction_to_uv(directions)
    return chain.lookup(u, v, np.full(len(directions), level))


def cube_face_directions(face_size: int) -> np.ndarray:
    """Texel-centre directions (6, s, s, 3), not normalised, of OpenGL cube faces (OpenGL 4.6, section 8.13,
    table 8.19 "Selection of cube map images"): face row i, column j is the texel (s, t) = ((j + 0.5) / size,
    (i + 0.5) / size), so row 0 is t = 0, the first row glTexImage2D uploads; sc = 2s - 1, tc = 2t - 1.

        +X: ( 1, -tc, -sc)   row 0 looks up (+y), column 0 towards +z
        -X: (-1, -tc,  sc)   row 0 up, column 0 towards -z
        +Y: ( sc, 1,   tc)   row 0 towards -z, column 0 towards -x
        -Y: ( sc, -1, -tc)   row 0 towards +z, column 0 towards -x
        +Z: ( sc, -tc,  1)   row 0 up, column 0 towards -x
        -Z: (-sc, -tc, -1)   row 0 up, column 0 towards +x
    """
    tc, sc = np.meshgrid((np.arange(face_size) + 0.5) / face_size * 2 - 1,
                         (np.arange(face_size) + 0.5) / face_size * 2 - 1, indexing="ij")
    one = np.ones_like(sc)
    return np.stack([np.stack(axes, axis=-1) for axes in [
        (one, -tc, -sc), (-one, -tc, sc), (sc, one, tc), (sc, -one, -tc), (sc, -tc, one), (-sc, -tc, -one)]])


def latlong_to_cube(hdr: np.ndarray, face_size: int) -> np.ndarray:
    """Cube faces (6, s, s, 3) of a latlong map in OpenGL / Unity face order +X, -X, +Y, -Y, +Z, -Z and
    OpenGL's orientation (cube_face_directions), taking the Mitsuba world's (x, y, z) as the cube's axes; an
    engine with a left-handed world (Unity) mirrors one axis when it places the probe.

    OpenEXR's envmap = cube is another layout: its faces are the mirror images of OpenGL's (ImfEnvmap.cpp:
    +X column 0 looks towards -z, +Y row 0 towards +z) and its outermost texel centres lie on the cube's
    edges, so these faces are not written as envmap = cube. Each face texel takes a trilinear lookup in
    box_pyramid at the level whose texel height squared equals the face texel's solid angle: plain bilinear
    where face texels are smaller than the map's, area-filtered where they are larger (no supersampling).
    """
    hdr = _checked_map(hdr, "hdr")
    if isinstance(face_size, bool) or not isinstance(face_size, (int, np.integer)) or face_size < 1:
        raise ValueError(f"face_size must be a positive integer, got {face_size!r}")
    directions = cube_face_directions(face_size)
    face_texel_solid_angle = (2 / face_size) ** 2 / np.linalg.norm(directions, axis=-1) ** 3
    u, v = direction_to_uv(directions)
    # by texel height, not solid angle: a latlong texel is pi / h high at every latitude but narrows with
    # cos(latitude), so matching solid angles would blur the polar faces in latitude by up to sqrt(h) texels
    level = np.maximum(0.5 * np.log2(face_texel_solid_angle / (np.pi / hdr.shape[0]) ** 2), 0.0)
    return _Levels(box_pyramid(hdr)).lookup(u, v, level)


def write_prefiltered_exr(path: str | os.PathLike, levels: Sequence[np.ndarray], roughness: Sequence[float],
                          position) -> None:
    """Write a chain as a multi-part EXR, one latlong part per level (named roughness_0.50 and so on, with the
    float attribute `roughness`, envmap = latlong and `capturePosition`), half-float RGB clamped to HALF_MAX,
    through a temporary name like panorama.write_exr."""
    maps = [_checked_map(m, f"levels[{k}]") for k, m in enumerate(levels)]
    _write_parts(path, maps, roughness, position, {"envmap": OpenEXR.ENVMAP_LATLONG})


def write_cube_exr(path: str | os.PathLike, faces_by_level: Sequence[np.ndarray], roughness: Sequence[float],
                   position) -> None:
    """Write cube faces per level (each (6, s, s, 3), latlong_to_cube's layout) as a multi-part EXR, one part
    per level with its faces stacked top to bottom (s x 6s) and the layout in the attribute `cubeFaceLayout`;
    otherwise like write_prefiltered_exr."""
    stacked = []
    for k, faces in enumerate(faces_by_level):
        faces = np.asarray(faces, dtype=np.float32)
        if faces.ndim != 4 or faces.shape[0] != 6 or faces.shape[1] != faces.shape[2] or faces.shape[3] != 3:
            raise ValueError(f"faces_by_level[{k}] must be (6, s, s, 3), got shape {faces.shape}")
        _check_finite(faces, f"faces_by_level[{k}]")
        stacked.append(faces.reshape(-1, faces.shape[2], 3))
    _write_parts(path, stacked, roughness, position, {"cubeFaceLayout": CUBE_FACE_LAYOUT})


def _write_parts(path, images: list[np.ndarray], roughness, position, layout: dict) -> None:
    roughness = _checked_roughness(roughness)
    if len(images) != len(roughness):
        raise ValueError(f"{len(images)} levels but {len(roughness)} roughness values")
    names = [f"roughness_{r:.2f}" for r in roughness]
    if len(set(names)) != len(names):
        raise ValueError(f"roughness values {list(roughness)} give clashing part names {names}")
    # every part of a multi-part file must share the display window: level 0's
    display_window = (np.zeros(2, np.int32), np.array(images[0].shape[1::-1], np.int32) - 1)
    parts = [OpenEXR.Part({
        "type": OpenEXR.scanlineimage,
        "compression": OpenEXR.ZIP_COMPRESSION,
        "displayWindow": display_window,
        "capturePosition": np.asarray(position, dtype=np.float32).reshape(3),
        "roughness": float(value),
        "roughnessConvention": ROUGHNESS_CONVENTION,
        **layout,
    }, {"RGB": np.ascontiguousarray(np.clip(image, 0.0, HALF_MAX), dtype=np.float16)}, name=name)
        for image, value, name in zip(images, roughness, names)]
    with atomic_path(path) as tmp, OpenEXR.File(parts) as exr:
        exr.write(str(tmp))


def read_prefiltered_exr(path: str | os.PathLike) -> tuple[list[np.ndarray], np.ndarray]:
    """Read a file of write_prefiltered_exr or write_cube_exr -> (float32 levels: (h, 2h, 3) latlong or
    (6, s, s, 3) cube faces, roughness per level). Bad files raise PanoramaError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise PanoramaError(f"{path}: no such prefiltered map")
    levels, roughness = [], []
    try:
        with OpenEXR.File(str(path)) as exr:
            for part in exr.parts:
                rgb = np.asarray(part.channels["RGB"].pixels, dtype=np.float32)
                if "cubeFaceLayout" in part.header:
                    rgb = rgb.reshape(6, rgb.shape[1], rgb.shape[1], 3)
                levels.append(rgb)
                roughness.append(part.header["roughness"])
    except Exception as err:  # OpenEXR raises plain RuntimeError/KeyError for truncated or foreign files
        raise PanoramaError(f"{path}: not a prefiltered OpenEXR file ({err!r})") from err
    if not all(np.isfinite(level).all() for level in levels):
        raise PanoramaError(f"{path}: NaN or Inf radiance")
    return levels, np.array(roughness, dtype=np.float64)


def _checked_map(hdr, name: str) -> np.ndarray:
    hdr = np.asarray(hdr, dtype=np.float32)
    if hdr.ndim != 3 or hdr.shape[2] != 3 or hdr.shape[0] < 1 or hdr.shape[1] != 2 * hdr.shape[0]:
        raise ValueError(f"{name} must be an (h, 2h, 3) latlong map, got shape {hdr.shape}")
    _check_finite(hdr, name)
    return hdr


def _check_finite(image: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(image)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name} has {int(bad.sum())} NaN/inf radiance values (first {image[first]} at {first})")


def _checked_roughness(roughness) -> np.ndarray:
    values = np.asarray(roughness, dtype=np.float64)
    if values.ndim != 1 or len(values) == 0:
        raise ValueError(f"roughness must be a non-empty sequence, got {roughness!r}")
    for k, value in enumerate(values):
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"roughness[{k}] = {float(value)} is outside [0, 1]")
    return values


def write_engine_maps(hdr: np.ndarray, position, ggx_path: str | os.PathLike | None, cube_path: str | os.PathLike | None,
                      roughness: Sequence[float], samples: int = DEFAULT_SAMPLES, cube_size: int | None = None) -> None:
    """What an engine loads for a probe at `position`: the GGX chain of `hdr` for `roughness` as latlong
    parts (`ggx_path`) and as cube faces (`cube_path`, level 0's face `cube_size`, default a quarter of the
    map's width so that a face texel is about a latlong texel, halving with each level like the chain)."""
    chain = prefilter_ggx(hdr, roughness, samples)
    if ggx_path is not None:
        write_prefiltered_exr(ggx_path, chain, roughness, position)
    if cube_path is not None:
        face = cube_size or max(1, np.asarray(hdr).shape[1] // 4)
        write_cube_exr(cube_path, [latlong_to_cube(level, max(1, face * level.shape[0] // chain[0].shape[0]))
                                   for level in chain], roughness, position)
