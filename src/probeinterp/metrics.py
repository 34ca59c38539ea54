"""Accuracy metrics on the paper's LDR images: MSE (0-255 scale), LPIPS (AlexNet, v0.1) and NVIDIA FLIP.

LPIPS needs torchvision's ImageNet AlexNet weights, which torchvision downloads into the torch hub cache
(`$TORCH_HOME/hub/checkpoints`) on first use. Where they are missing and cannot be fetched, LPIPS is
reported as unavailable, with the reason, and never computed with any other backbone.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from scipy import stats

ALEXNET_WEIGHTS = "alexnet-owt-7be5be79.pth"  # torchvision's AlexNet_Weights.IMAGENET1K_V1 file


class LpipsUnavailable(RuntimeError):
    pass


def mse(reference_ldr: np.ndarray, test_ldr: np.ndarray) -> float:
    """Mean over pixels and channels of squared differences of 0-255 values (the paper's tables)."""
    return float(np.mean((reference_ldr.astype(np.float64) - test_ldr.astype(np.float64)) ** 2))


def flip_map(reference_ldr: np.ndarray, test_ldr: np.ndarray) -> tuple[np.ndarray, float]:
    """Per-pixel FLIP error (h, w) and its mean, on sRGB LDR images."""
    import flip_evaluator

    error, mean, _ = flip_evaluator.evaluate(reference_ldr.astype(np.float32) / 255, test_ldr.astype(np.float32) / 255,
                                             "LDR", applyMagma=False)
    return np.asarray(error).reshape(reference_ldr.shape[:2]), float(mean)


def alexnet_weights_path() -> Path:
    return Path(torch.hub.get_dir()) / "checkpoints" / ALEXNET_WEIGHTS


class Lpips:
    """LPIPS as the paper used it: lpips.LPIPS(net='alex', version='0.1'), inputs scaled to [-1, 1].

    `random_backbone=True` exists only to test the plumbing (the package's shipped linear weights on an
    untrained AlexNet); such a metric refuses to be reported (`is_real` is False).
    """

    def __init__(self, random_backbone: bool = False):
        import lpips

        if not random_backbone and not alexnet_weights_path().is_file():
            raise LpipsUnavailable(
                f"AlexNet backbone weights not found at {alexnet_weights_path()} (torchvision downloads them on "
                f"first use; with no network, copy {ALEXNET_WEIGHTS} there or set TORCH_HOME)")
        self.is_real = not random_backbone
        self.model = lpips.LPIPS(net="alex", version="0.1", pretrained=True, pnet_rand=random_backbone, verbose=False)
        self.model.eval()

    @torch.inference_mode()
    def __call__(self, reference_ldr: np.ndarray, test_ldr: np.ndarray) -> float:
        def tensor(img):
            return torch.from_numpy(img.astype(np.float32) / 127.5 - 1).permute(2, 0, 1)[None]

        return float(self.model(tensor(reference_ldr), tensor(test_ldr)).item())


def lpips_or_reason() -> tuple[Lpips | None, str]:
    """The real LPIPS metric and status 'ok', or None and the reason it is unavailable."""
    try:
        return Lpips(), "ok"
    except LpipsUnavailable as err:
        return None, f"unavailable: {err}"


def bootstrap_mean(values: np.ndarray, samples: int, seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high) with a 95 % percentile-bootstrap interval; NaN bounds for fewer than 2 values."""
    values = np.asarray(values, dtype=np.float64)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    if len(values) < 2 or np.ptp(values) == 0:
        return float(values.mean()), float(values.min()), float(values.max())
    result = stats.bootstrap((values,), np.mean, n_resamples=samples, confidence_level=0.95, method="percentile",
                             rng=np.random.default_rng(seed))
    return float(values.mean()), float(result.confidence_interval.low), float(result.confidence_interval.high)
