"""Backends: launchers only. The device is resolved once, at the top, by :func:`select_backend`.

The CPU backend is always there. CUDA is imported only when asked for (``--device cuda``, or
``auto`` on a machine with a CUDA driver), so a CPU bake never imports numba.cuda.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import sys

from burnbake.base.errors import InputError

DEVICES = ("auto", "cpu", "cuda")


def _driver_present() -> bool:
    """Whether the CUDA driver library loads (checked without importing numba.cuda)."""
    for name in ("libcuda.so.1", "libcuda.so", "nvcuda.dll"):
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


def cuda_problem(*, simulator: bool = True) -> str | None:
    """Why the CUDA backend cannot run here, or None when it can.

    simulator: whether numba's CUDA simulator (NUMBA_ENABLE_CUDASIM=1) counts as usable; it
    runs kernels as Python, so ``auto`` never picks it.
    """
    if importlib.util.find_spec("numba_cuda") is None:
        return "numba-cuda is not installed (pip install 'burnbake[cuda]')"
    sim = os.environ.get("NUMBA_ENABLE_CUDASIM", "0") not in ("", "0")
    if sim and not simulator:
        return "NUMBA_ENABLE_CUDASIM is set (the simulator is for tests)"
    if not sim and not _driver_present():
        return "no CUDA driver found"
    try:
        from numba import cuda

        if not cuda.is_available():
            return "no usable CUDA GPU found"
        if not sim and cuda.get_current_device().compute_capability < (7, 5):
            return "the GPU's compute capability is below 7.5"
    except Exception as e:  # a broken driver or toolkit: one line, not a traceback
        return f"CUDA failed to start: {type(e).__name__}: {e}".replace("\n", " ")
    return None


def select_backend(device: str = "auto", *, quiet: bool = False):
    """Resolve --device auto|cpu|cuda to a backend object.

    auto: CUDA when a GPU and the toolkit are usable, else the CPU; says which on stderr
    unless quiet. cuda without them: InputError (one line, exit 2).
    """
    if device not in DEVICES:
        raise InputError("--device", f"expected one of {', '.join(DEVICES)}, got {device!r}")
    problem = None
    if device != "cpu":
        problem = cuda_problem(simulator=device == "cuda")
        if problem is None:
            from burnbake.backends.cuda_backend import CudaBackend

            backend = CudaBackend()
            if device == "auto" and not quiet:
                print(f"burnbake: device auto: using {backend.summary}", file=sys.stderr)
            return backend
        if device == "cuda":
            raise InputError("--device cuda", f"no usable GPU: {problem}; use --device cpu")
    from burnbake.backends.cpu import CpuBackend

    backend = CpuBackend()
    if problem is not None:
        backend.summary = f"the CPU backend (no GPU: {problem})"
    if device == "auto" and not quiet:
        print(f"burnbake: device auto: using {backend.summary}", file=sys.stderr)
    return backend
