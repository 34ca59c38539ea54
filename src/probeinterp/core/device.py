"""The hardware computations run on: which device to use, what it is called in the tables, and whether it
computes bf16 natively."""
from __future__ import annotations

import platform
from contextlib import contextmanager
from pathlib import Path

import torch


class DeviceError(RuntimeError):
    """A device the config asks for that this machine does not have."""


def select_device(requested: str) -> torch.device:
    """training.device: 'cpu', 'cuda', or 'auto' (CUDA where torch finds a GPU, else the CPU)."""
    if requested == "cuda" and not torch.cuda.is_available():
        raise DeviceError("training.device is 'cuda' but no CUDA device is available")
    if requested == "auto":
        requested = "cuda" if torch.cuda.is_available() else "cpu"
    return torch.device(requested)


def has_bf16_units(device) -> bool:
    """Whether `device` computes in bf16 natively: a GPU from compute capability 8.0 (Ampere) on, a CPU with
    AVX-512 BF16 or AMX. Elsewhere bf16 is emulated, several times slower than fp32 (`python -m
    probeinterp.evaluation.bench` times both), so bf16 is only ever chosen where this holds."""
    device = torch.device(device)
    if device.type == "cuda":
        return torch.cuda.get_device_capability(device) >= (8, 0)
    return bool(torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported())


def device_name(device) -> str:
    """The hardware a timing ran on, for the tables: the GPU's name, or the CPU's model."""
    device = torch.device(device)
    if device.type == "cuda":
        return f"cuda: {torch.cuda.get_device_name(device)}"
    model = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                  if line.startswith("model name")), None) if Path("/proc/cpuinfo").is_file() else None
    return f"cpu: {model or platform.processor() or platform.machine()}"


@contextmanager
def torch_threads(count: int | None):
    """torch's intra-op thread count set to `count` inside the block and restored after it (None: unchanged)."""
    previous = torch.get_num_threads()
    if count is not None:
        torch.set_num_threads(count)
    try:
        yield
    finally:
        if count is not None:
            torch.set_num_threads(previous)


# Idle worker threads keep spinning on the cores after their runtime's last task: Dr.Jit's (nanothread's
# NANOTHREAD_MAX_IDLE_MS) for 20 ms, OpenMP's (torch) for a while too. Whatever runs next shares the cores with
# them: CNN3's network on two threads, run right after each warp at 128 x 64, took 19 ms a frame with the warp,
# against 5.4 ms alone and 3.6 ms for the warp alone (room).
SPIN_SETTLE_S = 0.025
