"""The training encodings of an HDR map: `ldr` (the paper's 8-bit sRGB image) or `log_hdr` (log1p of exposed
radiance, float16), and back to linear radiance. Networks see and predict them scaled to [0, 1]."""
from __future__ import annotations

import numpy as np

from .panorama import HALF_MAX, to_ldr

LOG_SCALE = float(np.log1p(HALF_MAX))


def encode(hdr: np.ndarray, exposure: float, encoding: str) -> np.ndarray:
    """HDR (h, w, 3) -> the stored training encoding, channels first (3, h, w)."""
    if encoding == "ldr":
        return to_ldr(hdr, exposure).transpose(2, 0, 1)
    exposed = np.clip(hdr * 2.0**exposure, 0, HALF_MAX)
    return (np.log1p(exposed) / LOG_SCALE).astype(np.float16).transpose(2, 0, 1)


def to_unit(stored: np.ndarray, encoding: str) -> np.ndarray:
    """Stored encoding -> float32 in [0, 1], what the networks see and predict."""
    return stored.astype(np.float32) / 255.0 if encoding == "ldr" else stored.astype(np.float32)


def decode(unit: np.ndarray, exposure: float, encoding: str) -> np.ndarray:
    """Network output in [0, 1], channels first -> linear HDR (h, w, 3) that to_ldr maps back to it."""
    unit = np.clip(np.asarray(unit, dtype=np.float64), 0.0, 1.0).transpose(1, 2, 0)
    if encoding == "ldr":
        linear = np.where(unit <= 0.04045, unit / 12.92, ((unit + 0.055) / 1.055) ** 2.4)
    else:
        linear = np.expm1(unit * LOG_SCALE)
    return (linear / 2.0**exposure).astype(np.float32)
