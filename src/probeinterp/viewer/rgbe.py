"""HDR maps for the browser: Ward's RGBE (8-bit mantissas sharing one exponent byte), stored as a greyscale
PNG of the four planes R, G, B, E stacked vertically. Greyscale, because a browser premultiplies an RGBA
image's colour by its alpha when a canvas reads it back, which would garble an exponent kept in alpha;
planar, because PNG's row filters then see smooth planes. static/viewer.js decodes it (decodeRgbe)."""
from __future__ import annotations

import io

import numpy as np
from PIL import Image

EXPONENT_BIAS = 128
# a pixel whose brightest channel is below 2^MIN_EXPONENT is stored as black: its exponent byte would be < 1
MIN_EXPONENT = 1 - EXPONENT_BIAS
MAX_EXPONENT = 255 - EXPONENT_BIAS


def encode_rgbe(hdr: np.ndarray) -> np.ndarray:
    """Linear radiance (h, w, 3), finite and non-negative -> RGBE bytes (h, w, 4). Each channel keeps 8 bits
    relative to the pixel's brightest one (error below 1/256 of it); values beyond 2^127 are clamped."""
    hdr = np.asarray(hdr, dtype=np.float64)
    if hdr.ndim != 3 or hdr.shape[2] != 3:
        raise ValueError(f"RGBE: expected an (h, w, 3) image, got shape {hdr.shape}")
    if not np.isfinite(hdr).all() or (hdr < 0).any():
        raise ValueError("RGBE: radiance must be finite and non-negative")
    brightest = np.minimum(hdr.max(axis=-1), np.ldexp(1.0 - 2.0**-9, MAX_EXPONENT))
    _, exponent = np.frexp(brightest)  # brightest = mantissa * 2^exponent, mantissa in [0.5, 1)
    stored = (brightest > 0) & (exponent >= MIN_EXPONENT)
    exponent = np.where(stored, exponent, 0)
    scale = np.ldexp(256.0, -exponent)[..., None]
    mantissas = np.clip(np.floor(np.minimum(hdr, brightest[..., None]) * scale), 0, 255)
    rgbe = np.concatenate([mantissas, (exponent + EXPONENT_BIAS)[..., None]], axis=-1)
    return np.where(stored[..., None], rgbe, 0).astype(np.uint8)


def decode_rgbe(rgbe: np.ndarray) -> np.ndarray:
    """RGBE bytes (h, w, 4) -> linear radiance (h, w, 3) float32: each mantissa at the middle of its step."""
    rgbe = np.asarray(rgbe)
    exponent = rgbe[..., 3].astype(np.int64) - EXPONENT_BIAS
    scale = np.where(rgbe[..., 3] > 0, np.ldexp(1.0 / 256, exponent), 0.0)[..., None]
    return ((rgbe[..., :3].astype(np.float64) + 0.5) * scale).astype(np.float32)


def rgbe_png(hdr: np.ndarray) -> bytes:
    """An HDR map as the viewer's planar greyscale RGBE PNG (4h x w)."""
    rgbe = encode_rgbe(hdr)
    planes = np.concatenate([rgbe[..., k] for k in range(4)], axis=0)
    buffer = io.BytesIO()
    Image.fromarray(planes, mode="L").save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()
