"""Select Mitsuba's vectorised LLVM variant, pointing Dr.Jit at an LLVM it can use.

`llvm_ad_rgb` crashes inside LLVM 14/15 ("Cannot select ... fminimum"); LLVM 17+ works. Dr.Jit picks
the first libLLVM it finds, so we point DRJIT_LIBLLVM_PATH at a new enough one before importing it.
"""
from __future__ import annotations

import glob
import os
import re

VARIANT = "llvm_ad_rgb"
MIN_LLVM = 17
INSTALL_HINT = ("Mitsuba's llvm_ad_rgb variant needs LLVM >= 17. On Debian/Ubuntu: "
                "`sudo apt-get install libllvm19` (or run `make setup` as root), then retry; "
                "or set DRJIT_LIBLLVM_PATH to a libLLVM.so of version 17 or newer.")
SEARCH = ("/usr/lib/x86_64-linux-gnu/libLLVM*.so*", "/usr/lib/aarch64-linux-gnu/libLLVM*.so*",
          "/usr/lib/llvm-*/lib/libLLVM*.so*", "/usr/lib64/libLLVM*.so*")


class BackendError(RuntimeError):
    pass


def llvm_major(path: str) -> int | None:
    match = re.search(r"libLLVM[-.]?(?:so\.)?(\d+)", os.path.basename(path)) or re.search(r"llvm-(\d+)", path)
    return int(match.group(1)) if match else None


def find_llvm() -> str | None:
    """The newest libLLVM of version >= MIN_LLVM on this machine, or None."""
    candidates = [(llvm_major(p), p) for pattern in SEARCH for p in glob.glob(pattern)]
    usable = sorted((major, p) for major, p in candidates if major is not None and major >= MIN_LLVM)
    return usable[-1][1] if usable else None


def configure_llvm() -> str:
    """Make sure DRJIT_LIBLLVM_PATH names a usable LLVM; return it or raise BackendError with the fix."""
    chosen = os.environ.get("DRJIT_LIBLLVM_PATH")
    if chosen:
        major = llvm_major(chosen)
        if not os.path.isfile(chosen) or (major is not None and major < MIN_LLVM):
            raise BackendError(f"DRJIT_LIBLLVM_PATH={chosen} is missing or older than LLVM {MIN_LLVM}. {INSTALL_HINT}")
        return chosen
    found = find_llvm()
    if found is None:
        raise BackendError(f"no libLLVM >= {MIN_LLVM} found (looked in {', '.join(SEARCH)}). {INSTALL_HINT}")
    os.environ["DRJIT_LIBLLVM_PATH"] = found
    return found


def mitsuba(threads: int | None = None):
    """Import Mitsuba with the LLVM variant set (and Dr.Jit's thread pool sized), returning (mi, dr)."""
    configure_llvm()
    import drjit as dr
    import mitsuba as mi

    if not dr.has_backend(dr.JitBackend.LLVM):
        raise BackendError(f"Dr.Jit could not load {os.environ['DRJIT_LIBLLVM_PATH']}. {INSTALL_HINT}")
    mi.set_variant(VARIANT)
    if threads:
        dr.set_thread_count(threads)
    return mi, dr
