"""Backends: launchers only. The device is resolved once, at the top, by :func:`select_backend`.

The CPU backend is always there. CUDA is imported only when asked for, so a CPU bake never
imports numba.cuda.
"""

from __future__ import annotations

import sys

from ..errors import InputError

DEVICES = ("auto", "cpu", "cuda")


def select_backend(device: str = "auto", *, quiet: bool = False):
    """Resolve --device auto|cpu|cuda to a backend object."""
    if device not in DEVICES:
        raise InputError("--device", f"expected one of {', '.join(DEVICES)}, got {device!r}")
    if device == "cuda":
        raise InputError(
            "--device cuda",
            "this version of burnbake has no CUDA backend (bakes run on the CPU); use --device cpu",
        )
    from .cpu import CpuBackend

    if device == "auto" and not quiet:
        print("burnbake: device auto: using the CPU backend", file=sys.stderr)
    return CpuBackend()
