"""Serial twins of the CPU launchers, and the choice between a launcher and its twin.

A ``prange`` region wakes every thread of numba's pool and waits for the last one. For a few
hundred blocks or a few thousand particles the work is smaller than that hand-off, and on a
machine with other CPU-bound work the region waits for a thread the scheduler gave to someone
else (a stall of a time slice, every step). So work under ``config.PARALLEL_MIN_ITEMS``
elements runs on the calling thread, in one of two ways that give the same arrays (every
element is written by its own iteration alone):

- inside numba (the fused per-step loop), on a serial twin: the same Python source compiled
  with ``parallel=False``, its ``prange`` a plain loop (:func:`serial`, swapped in for a
  callee launcher by :func:`variant`);
- from Python (:func:`pick`), on the serial twin too, and for a big region on one thread on
  the launcher itself with numba's thread count set to one for the call
  (:func:`threads_for`): OpenMP and TBB then run the region on the calling thread and wake
  nobody, and the code is the parallel compilation, which for the big per-vertex loops is
  the faster one (a serial compilation of the fused step ran a third slower on the bench's
  scene).

:func:`signatures` lists what a launcher and all its variants were compiled for.
"""

from __future__ import annotations

import contextlib
import threading

import numba

from burnbake.base import config
from burnbake.physics.jit import clone_function

# (original qualname, variant key) -> dispatcher; every twin made of a launcher, by launcher
_MADE: dict[tuple[str, str], object] = {}
_FAMILY: dict[str, list] = {}


def _options(kernel) -> dict:
    opts = {k: v for k, v in kernel.targetoptions.items() if k not in ("nopython", "boundscheck")}
    return dict(opts, cache=True)


def variant(kernel, key: str, *, parallel: bool, swaps: dict | None = None):
    """``kernel`` compiled again (once per key) with ``parallel`` and the callee launchers
    named in ``swaps`` (global name -> dispatcher) replaced; compiled lazily, on first call."""
    py = kernel.py_func
    name = py.__qualname__
    made = _MADE.get((name, key))
    if made is None:
        globs = dict(py.__globals__)
        globs.update(swaps or {})
        made = numba.njit(**dict(_options(kernel), parallel=parallel))(
            clone_function(py, globs, f"{name}__{key}"))
        _MADE[(name, key)] = made
        _FAMILY.setdefault(name, [kernel]).append(made)
    return made


def serial(kernel):
    """The launcher compiled without ``parallel``: its ``prange`` runs on the calling thread."""
    return variant(kernel, "serial", parallel=False)


def worth_parallel(n: int) -> bool:
    """Whether a region of ``n`` elements pays for waking the pool's threads."""
    return n >= config.PARALLEL_MIN_ITEMS and numba.get_num_threads() > 1


# the calling thread's cap on the threads a launch runs on (cap_threads), None for none
_CAP = threading.local()


@contextlib.contextmanager
def cap_threads(threads: int):
    """Launches on this thread inside run on at most ``threads`` of numba's threads, while
    the variants are still picked for the full count (worth_parallel): the same compiled
    kernels, so nothing new is compiled or loaded, and the same arrays (every element is
    written by its own iteration alone). A bake caps them while its writer thread is busy
    (burnbake.run.bake), so its kernels and the writer never ask for more cores than there are."""
    before = getattr(_CAP, "threads", None)
    _CAP.threads = max(1, int(threads))
    try:
        yield
    finally:
        _CAP.threads = before


class _Threads:
    """Calls a launcher with numba's thread count (thread-local) set to at most ``threads``,
    then restores it."""

    def __init__(self, kernel, threads: int):
        self.kernel = kernel
        self.threads = threads

    def __call__(self, *args):
        threads = numba.get_num_threads()
        if threads <= self.threads:
            return self.kernel(*args)
        numba.set_num_threads(self.threads)
        try:
            return self.kernel(*args)
        finally:
            numba.set_num_threads(threads)


def threads_for(kernel, parallel: bool):
    """``kernel`` as it is when ``parallel`` (on at most cap_threads' cap, when one is set),
    else run on one thread."""
    cap = getattr(_CAP, "threads", None)
    if not parallel:
        return _Threads(kernel, 1)
    return kernel if cap is None else _Threads(kernel, cap)


def pick(kernel, n: int):
    """``kernel`` for a region of ``n`` elements: on numba's threads when worth it; under
    ``config.PARALLEL_MIN_ITEMS`` its serial twin (the one the fused step's variants call for
    the same small region, so a bake compiles one copy of the per-element functions, not a
    second for the parallel launcher's unsigned loop index); a big region on one thread keeps
    the parallel compilation, the faster one for the big per-vertex loops."""
    if worth_parallel(n):
        return threads_for(kernel, True)
    if n < config.PARALLEL_MIN_ITEMS:
        return threads_for(serial(kernel), True)
    return threads_for(kernel, False)


def signatures(kernel) -> list:
    """Every signature ``kernel`` and the twins made of it were compiled for."""
    family = _FAMILY.get(kernel.py_func.__qualname__, [kernel])
    return [sig for k in family for sig in k.signatures]


# vertices per chunk of the CPU vertex pass (steps_kernel): each vertex writes only its own slots,
# so how the chunks are shared out changes no result. The CUDA pass needs no such schedule (its
# grid-stride loop interleaves the range by itself), so this lives here, beside the other ways
# a CPU region is shared out, not among the launchers that have CUDA twins.
VERTEX_CHUNK = 1024


@numba.njit(cache=True, nogil=True)
def vertex_chunks(vertex_count):
    """(chunks, stride): the vertex pass's chunks of VERTEX_CHUNK, and a stride coprime to
    their count near 0.618 of it, so that chunk (j · stride) mod chunks, j = 0, 1, 2, ...,
    visits every chunk once and any run of consecutive j (a thread's static share of a
    prange) is spread evenly over the whole range (the golden-ratio sequence)."""
    chunks = (vertex_count + VERTEX_CHUNK - 1) // VERTEX_CHUNK
    stride = max(1, (chunks * 618) // 1000)
    while True:
        a, b = stride, chunks
        while b:
            a, b = b, a % b
        if a <= 1:
            return chunks, stride
        stride += 1
