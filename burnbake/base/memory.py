"""The address space a bake needs, checked against ``ulimit -v`` (RLIMIT_AS) before it starts.

Under a limit too low for numba's compiler, USD and the kernels' thread pool, the bake did not
fail: it segfaulted (with nothing on stderr, a temporary and a lock left behind). Stdlib only.
"""

from __future__ import annotations

from burnbake.base import config
from burnbake.base.errors import BurnbakeError


def address_space_needed(threads: int) -> int:
    """Bytes of address space a bake maps before its mesh counts: about 1.8 GB measured for a
    one-thread bake of a small mesh (VmPeak: mostly numba/LLVM, USD and the interpreter's
    reserved arenas), and a thread's stack and arena for each more thread."""
    return config.BAKE_ADDRESS_SPACE + max(0, int(threads) - 1) * config.THREAD_ADDRESS_SPACE


def check_address_space(threads: int, limit: int | None = None) -> None:
    """BurnbakeError (exit 1, one line) when RLIMIT_AS is below what a bake needs. ``limit``:
    the soft limit in bytes (default: this process's); unlimited passes."""
    if limit is None:
        try:
            import resource
        except ImportError:  # not POSIX: no such limit
            return
        limit = resource.getrlimit(resource.RLIMIT_AS)[0]
        if limit == resource.RLIM_INFINITY:
            return
    need = address_space_needed(threads)
    if limit < need:
        raise BurnbakeError(
            f"the address space limit (ulimit -v) is {limit / 2**30:.2f} GiB; a bake with "
            f"{threads} thread{'s' * (threads != 1)} needs at least {need / 2**30:.2f} GiB "
            "(numba's compiler, USD and the kernels' threads, before the mesh): raise the limit "
            "to bake here; nothing was written")
