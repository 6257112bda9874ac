"""What runs in a worker: one job's bake (a local worker process or a Dask task).

:func:`run_job` takes a Job as plain data and returns its result as plain data; nothing it
raises escapes, except an interruption. :func:`serve` is a local worker process's loop. This
module imports numba only inside them, after the thread pool is sized.
"""

from __future__ import annotations

import os
import signal
import time


class Cancelled(BaseException):
    """SIGTERM: the batch is being stopped; the bake unwinds and removes its temporary."""


def _cancel(signum, frame):
    raise Cancelled()


def _dask_threads() -> int:
    """On a Dask worker: the CPUs of its machine shared among the worker's task threads."""
    from burnbake.base.threads import available_cpus

    try:
        from distributed import get_worker

        share = get_worker().state.nthreads
    except (ImportError, ValueError, AttributeError):
        share = 1
    return max(1, available_cpus() // max(1, share))


def run_job(job: dict, threads: int | None = None) -> dict:
    """Bake one job (a manifest.Job as a dict). Returns {index, status "ok" | "failed",
    seconds, key, error, warnings, steps_per_second, pid}; threads None: see _dask_threads."""
    from burnbake.base.errors import BurnbakeError
    from burnbake.base.threads import prepare_environment

    t0 = time.perf_counter()
    out = dict(index=job["index"], status="failed", seconds=0.0, key=job.get("key"), error=None,
               warnings=[], steps_per_second=0.0, pid=os.getpid())
    try:
        threads = threads or _dask_threads()
        out["threads"] = threads
        prepare_environment(threads)
        from burnbake.run.bake import bake

        report = bake(job["mesh"], output=job["output"], preset=job["preset"],
                      frames=tuple(job["frames"]), fps=job["fps"], substeps=job["substeps"],
                      seed=job["seed"], ignite=[tuple(p) for p in job["ignite"]],
                      overrides=list(job["overrides"]), device=job["device"],
                      up_axis=job["up_axis"], meters_per_unit=job["meters_per_unit"],
                      threads=threads, quiet=True)
        out.update(status="ok", key=report.inputs_hash, warnings=list(report.warnings),
                   steps_per_second=report.steps_per_second)
        if job.get("key") and report.inputs_hash != job["key"]:
            out["warnings"].append("the cache's inputs key differs from the planned one; "
                                   "the next run will bake this job again")
    except BurnbakeError as e:  # InputError included: one line naming the file and key
        out["error"] = " ".join(str(e).split())
    except Exception as e:  # a crash in the bake is this job's failure, not the batch's
        out["error"] = " ".join(f"{type(e).__name__}: {e}".split())
    out["seconds"] = time.perf_counter() - t0
    return out


def serve(conn, threads: int) -> None:
    """A local worker process: jobs in on ``conn``, results out, until it receives None.

    SIGINT is left to the parent (a Ctrl-C reaches the whole process group; the parent then
    stops the workers with SIGTERM, which unwinds the bake so its temporary file is removed).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _cancel)
    from burnbake.base.threads import prepare_environment

    prepare_environment(threads)  # before numba is imported in this process
    try:
        while True:
            try:
                job = conn.recv()
            except EOFError:  # the parent is gone
                return
            if job is None:
                return
            conn.send(run_job(job, threads))
    except Cancelled:
        return
