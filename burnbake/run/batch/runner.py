"""Running a planned batch: up-to-date skips, local worker processes or a Dask cluster.

Local jobs run in ``spawn``ed worker processes (never ``fork``: numba's and USD's threads do
not survive it), each taking jobs one after another. A job that raises fails alone; a worker
that dies (SIGKILL, a segfault) fails the job it held, its temporary file is removed, and a
new worker takes the remaining jobs. Bakes write a temporary and rename it into place, so a
dead job leaves the previous complete cache, or none, at its path.
"""

from __future__ import annotations

import multiprocessing
import signal
import time
from collections import deque
from multiprocessing.connection import wait
from pathlib import Path

from burnbake.base import config
from burnbake.base.errors import InputError
from burnbake.outputs.usd.target import (TargetBusy, TargetLock, save_siblings, target_files,
                                         temp_path)
from burnbake.run.batch.manifest import Job
from burnbake.run.batch.worker import serve

# how long stopped workers get to remove their temporaries before they are killed
STOP_GRACE_S = 10.0


def up_to_date(job: Job) -> bool:
    """The job's output exists and was baked from the same inputs key."""
    from burnbake.outputs.usd.reader import read_inputs_key

    return job.key is not None and read_inputs_key(job.output) == job.key


def _failed(job: Job, error: str, seconds: float = 0.0) -> dict:
    return dict(index=job.index, status="failed", seconds=seconds, key=job.key, error=error,
                warnings=[], steps_per_second=0.0)


def _death(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            what = f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            what = f"was killed by signal {-code}"
    else:
        what = f"exited with code {code}"
    return f"the worker process {what} during the bake; the previous cache, if any, is untouched"


def remove_temporaries(output: str, pid: int) -> list[Path]:
    """Remove the temporaries a dead worker ``pid`` left beside ``output`` (outputs/usd/target.py
    names them; a .usda bake has a crate one beside its text one, and a worker killed while USD
    saved leaves USD's sibling of it), and its lock file, unless another bake holds it now."""
    temp = temp_path(output, pid)
    gone = []
    temps = (temp, temp.with_suffix(".usdc"))
    for p in dict.fromkeys((*temps, *(s for t in temps for s in save_siblings(t)))):
        try:
            p.unlink()
            gone.append(p)
        except OSError:
            pass
    lock = target_files(output)[1]
    if lock.exists():
        try:  # taken and let go: release() deletes the file the dead worker left
            TargetLock(output, command="batch").acquire().release()
            gone.append(lock)
        except (TargetBusy, OSError):
            pass  # a live bake holds it, or the folder went away: not ours to remove
    return gone


class _Worker:
    def __init__(self, ctx, threads: int, number: int):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=serve, args=(child, threads), daemon=True,
                                   name=f"burnbake-batch-{number}")
        self.process.start()
        child.close()
        self.job: Job | None = None
        self.started = 0.0

    def give(self, job: Job | None) -> None:
        self.job, self.started = job, time.perf_counter()
        try:
            self.conn.send(None if job is None else job.to_dict())
        except (BrokenPipeError, OSError):
            pass  # it died; its sentinel says so

    def stop(self) -> None:
        if self.process.is_alive():
            self.process.terminate()


def run_local(jobs: list[Job], *, workers: int, threads: int, on_result) -> None:
    """Bake ``jobs`` on up to ``workers`` processes of ``threads`` threads each; calls
    ``on_result(job, result)`` as each finishes (in the order they finish)."""
    ctx = multiprocessing.get_context("spawn")
    pending = deque(jobs)
    pool: list[_Worker] = []  # alive, holding a job or about to get one
    retired: list[_Worker] = []  # told to exit, or dead
    try:
        while pending or pool:
            while pending and len(pool) < workers:
                pool.append(_Worker(ctx, threads, len(pool) + len(retired)))
            for w in list(pool):
                if w.job is None:
                    w.give(pending.popleft() if pending else None)
                    if w.job is None:  # nothing left for it: it exits
                        pool.remove(w)
                        retired.append(w)
            if not pool:
                break
            ready = set(wait([w.conn for w in pool] + [w.process.sentinel for w in pool]))
            for w in list(pool):
                message, died = w.conn in ready, w.process.sentinel in ready
                if not (message or died):
                    continue
                result = None
                if message:  # a result, or EOF when the process is gone
                    try:
                        result = w.conn.recv()
                    except (EOFError, OSError):
                        result = None
                job, w.job = w.job, None
                if result is None or died:
                    pool.remove(w)
                    retired.append(w)
                    w.process.join()
                if result is None:  # it died holding the job
                    remove_temporaries(job.output, w.process.pid)
                    result = _failed(job, _death(w.process.exitcode),
                                     time.perf_counter() - w.started)
                on_result(job, result)
    finally:
        for w in pool:
            w.stop()
        deadline = time.monotonic() + STOP_GRACE_S
        for w in pool + retired:
            w.process.join(max(0.0, deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            if w.job is not None:
                remove_temporaries(w.job.output, w.process.pid)


def run_dask(jobs: list[Job], *, scheduler: str, threads: int | None, on_result) -> int:
    """Send ``jobs`` to the Dask scheduler at ``scheduler`` (tcp://HOST:PORT); the workers
    need burnbake installed and the same paths. threads None: each worker's CPUs shared among
    its task threads. Returns the cluster's workers (as the scheduler counts them)."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError("--scheduler", "needs Dask's distributed scheduler, which is not "
                         "installed: pip install 'burnbake[farm]'") from None
    from burnbake.run.batch.worker import run_job

    try:
        client = Client(scheduler, timeout=config.DASK_CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as e:
        raise InputError("--scheduler", f"expected a reachable Dask scheduler, got "
                         f"{scheduler!r}: {e}") from None
    try:
        workers = len(client.scheduler_info().get("workers", {}))
        futures = {}
        for job in jobs:
            key = f"burnbake-{job.index}-{(job.key or 'nokey')[:16]}-{time.time_ns()}"
            futures[client.submit(run_job, job.to_dict(), threads, key=key, pure=False,
                                  retries=0)] = job
        for future in as_completed(list(futures), loop=client.loop):
            job = futures[future]
            try:
                result = future.result()
            except Exception as e:  # the worker died (KilledWorker), or the task was lost
                result = _failed(job, " ".join(f"{type(e).__name__}: {e}".split()))
            on_result(job, result)
    finally:
        client.close()
    return workers
