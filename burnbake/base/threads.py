"""How many threads a bake runs numba's kernels on, and applying that before numba starts them.

The count is ``--threads N``, else ``BURNBAKE_THREADS``, else ``NUMBA_NUM_THREADS`` when set,
else the CPUs this process may use: its affinity mask and its cgroup's CPU quota (a container
limited to 2 CPUs on a 64-core host gets 2, where ``os.cpu_count()`` says 64). Imports no
numba until :func:`apply_threads`, so a batch parent can plan without it.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

from burnbake.base.errors import InputError

ENV = "BURNBAKE_THREADS"


def _read(path) -> str | None:
    try:
        return Path(path).read_text()
    except OSError:
        return None


def _mounts(mountinfo: str) -> list[tuple[str, str, str, set]]:
    """(fstype, mount root, mount point, super options) of every cgroup mount."""
    out = []
    for line in mountinfo.splitlines():
        left, sep, right = line.partition(" - ")
        fields, tail = left.split(), right.split()
        if not sep or len(fields) < 5 or len(tail) < 3 or not tail[0].startswith("cgroup"):
            continue
        out.append((tail[0], fields[3], fields[4], set(tail[2].split(","))))
    return out


def _limit(text: str | None, v2: bool, period_text: str | None = None) -> float | None:
    """CPUs allowed by one cgroup's quota file(s), or None when unlimited or unreadable."""
    if text is None:
        return None
    try:
        if v2:  # cpu.max: "QUOTA PERIOD" or "max PERIOD"
            fields = text.split()
            if fields[0] == "max":
                return None
            quota, period = int(fields[0]), int(fields[1]) if len(fields) > 1 else 100_000
        else:  # cpu.cfs_quota_us (-1: unlimited) and cpu.cfs_period_us
            quota, period = int(text.strip()), int((period_text or "").strip())
    except (ValueError, IndexError):
        return None
    return quota / period if quota > 0 and period > 0 else None


def cgroup_cpus(proc: str = "/proc/self", read=_read) -> float | None:
    """The CPU quota of this process's cgroups (v2 cpu.max, v1 cfs quota/period), the tightest
    over the cgroup and its parents; None without one."""
    groups, mountinfo = read(f"{proc}/cgroup"), read(f"{proc}/mountinfo")
    if not groups or not mountinfo:
        return None
    best = None
    for fstype, root, point, opts in _mounts(mountinfo):
        v2 = fstype == "cgroup2"
        for line in groups.splitlines():
            parts = line.split(":", 2)
            if len(parts) != 3:
                continue
            hid, controllers, path = parts
            if v2 != (hid == "0" and controllers == ""):
                continue
            if not v2 and ("cpu" not in controllers.split(",") or "cpu" not in opts):
                continue
            # the cgroup's folder under this mount, then each parent up to the mount point
            rel = path[len(root):] if root != "/" and path.startswith(root) else path
            folder = Path(point) / rel.lstrip("/")
            while True:
                if v2:
                    cpus = _limit(read(folder / "cpu.max"), True)
                else:
                    cpus = _limit(read(folder / "cpu.cfs_quota_us"), False,
                                  read(folder / "cpu.cfs_period_us"))
                if cpus is not None:
                    best = cpus if best is None else min(best, cpus)
                if folder == Path(point) or folder == folder.parent:
                    break
                folder = folder.parent
    return best


def available_cpus() -> int:
    """The CPUs this process may use: its affinity, capped by its cgroup quota (rounded down:
    threads that meet at a barrier every step should not outnumber the CPU time they get)."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        cpus = os.cpu_count() or 1
    quota = cgroup_cpus()
    if quota is not None:
        cpus = min(cpus, max(1, math.floor(quota)))
    return max(1, cpus)


def _count(value, where: str) -> int:
    try:
        n = int(str(value).strip())
    except ValueError:
        n = 0
    if n < 1 or str(value).strip() != str(n):
        raise InputError(where, f"expected a whole number of threads >= 1, got {value!r}")
    return n


def resolve_threads(threads=None, environ=None, warn=None) -> int:
    """--threads, else BURNBAKE_THREADS, else NUMBA_NUM_THREADS, else available_cpus().

    A count above the CPUs this process may use is clamped to them, and ``warn`` (if given) is
    called with one line saying so: 100,000 threads crashed the process (OpenMP's thread
    creation fails, or numba's pool segfaults), and threads beyond the CPUs only wait for each
    other at every parallel loop."""
    env = os.environ if environ is None else environ
    if threads is not None:
        n, where = _count(threads, "--threads"), "--threads"
    elif env.get(ENV, "").strip():
        n, where = _count(env[ENV], ENV), ENV
    elif env.get("NUMBA_NUM_THREADS", "").strip():
        n, where = _count(env["NUMBA_NUM_THREADS"], "NUMBA_NUM_THREADS"), "NUMBA_NUM_THREADS"
    else:
        return available_cpus()
    cpus = available_cpus()
    if n > cpus:
        if warn is not None:
            warn(f"{where}: {n:,} threads asked for, but this process may use {cpus} CPU"
                 f"{'s' * (cpus != 1)}; using {cpus}")
        n = cpus
    return n


# NUMBA_NUM_THREADS as prepare_environment set it where nobody had (not a count asked for)
_OURS: str | None = None


def asked_for(threads=None, environ=None) -> bool:
    """Whether the count was asked for (--threads, BURNBAKE_THREADS or NUMBA_NUM_THREADS)
    rather than taken from the CPUs this process may use (the default a bake may lower).
    A NUMBA_NUM_THREADS that prepare_environment set itself does not count."""
    env = os.environ if environ is None else environ
    numba_env = env.get("NUMBA_NUM_THREADS", "").strip()
    ours = env is os.environ and _OURS is not None and numba_env == _OURS
    return threads is not None or bool(env.get(ENV, "").strip()) or bool(numba_env and not ours)


def prepare_environment(threads: int) -> None:
    """Before numba is imported (a new process): size its pool to ``threads`` and let idle
    threads sleep at once. OpenMP's default spins waiting threads, which on a machine shared
    with other CPU-bound work takes cores from them and from this bake's own main thread (the
    bench's threads table shows it); OMP_WAIT_POLICY set by the user is kept."""
    global _OURS
    if "numba" not in sys.modules:
        if not os.environ.get("NUMBA_NUM_THREADS", "").strip():
            _OURS = str(int(threads))
        os.environ["NUMBA_NUM_THREADS"] = str(int(threads))
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def apply_threads(threads=None, warn=None) -> int:
    """Resolve the count (``warn``: see resolve_threads) and set it for numba's kernels on this
    thread; returns it."""
    n = resolve_threads(threads, warn=warn)
    where = "--threads" if threads is not None else ENV
    prepare_environment(n)
    import numba

    pool = numba.config.NUMBA_NUM_THREADS
    if n > pool:
        raise InputError(where, f"expected at most {pool} (numba's thread pool in this process, "
                                f"NUMBA_NUM_THREADS), got {n}")
    numba.set_num_threads(n)
    return n
