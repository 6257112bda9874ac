"""Batch baking for CI and farms: a manifest of jobs, up-to-date skips, isolated workers, reports.

The package, by what its modules hold: manifest (the YAML schema, path checks, planning with
inputs keys), worker (one job's bake, in a worker process or a Dask task), runner (local
worker processes, Dask, cleaning up after dead workers), exports (a job's ``exports: [vat,
abc]`` after its bake), report (JSON, JUnit XML, summary).

    report = run_batch("assets.yaml", junit="junit.xml")   # BatchReport; .exit_code 0 or 1

Planning imports no numba, so an up-to-date batch returns in about the time Python takes to
start and USD to open the caches' layers.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from burnbake.base.errors import EXIT_BAD_INPUT, EXIT_OK

from burnbake.base.errors import InputError
from burnbake.base.threads import ENV, available_cpus, resolve_threads
from burnbake.run.batch.exports import run_exports
from burnbake.run.batch.manifest import Job, Manifest, load_manifest, plan
from burnbake.run.batch.report import BatchReport, JobRecord, junit_xml, write_json, write_junit
from burnbake.run.batch.runner import remove_temporaries, run_dask, run_local, up_to_date

__all__ = ["BatchReport", "DryRun", "Job", "JobRecord", "Manifest", "dry_run", "junit_xml",
           "load_manifest", "plan", "remove_temporaries", "run_batch", "share_cpus"]


def share_cpus(count: int, jobs: int | None = None, threads: int | None = None,
               cpus: int | None = None) -> tuple[int, int]:
    """(worker processes, threads each) for ``count`` jobs: the CPUs divided among the jobs
    that run at once (jobs × threads ≤ CPUs) unless both are given."""
    cpus = cpus or available_cpus()
    if jobs is not None:
        jobs = max(1, min(jobs, count))  # a worker more than the jobs would only start and exit
    if jobs is None and threads is None:
        jobs = max(1, min(cpus, count))
    if threads is None:
        threads = max(1, cpus // jobs)
    if jobs is None:
        jobs = max(1, min(count, cpus // threads))
    return jobs, threads


def _check_report_path(path, flag: str) -> None:
    """Refuse a --report / --junit path that cannot be written, before anything is baked."""
    if path is None:
        return
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise InputError(flag, f"expected a file to write, got the folder {path}")
    if not folder.is_dir():
        raise InputError(flag, f"expected a file in an existing folder, got {path} (no folder "
                               f"{folder})")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(flag, f"expected a file in a folder this user may write, got {path}")


def _record(job: Job, status: str, seconds: float, error=None, key=None, warnings=(),
            threads=0) -> JobRecord:
    return JobRecord(index=job.index, name=job.name, status=status, seconds=round(seconds, 3),
                     frames=job.frame_count, frame_range=f"{job.frames[0]}:{job.frames[1]}",
                     output=job.output, key=key or job.key, error=error, mesh=job.mesh,
                     preset=job.preset, warnings=list(warnings), threads=threads)


def _shown(path: str) -> str:
    """A path as the plan prints it: relative to the working folder when under it."""
    if not os.path.isabs(path):
        return path
    rel = os.path.relpath(path)
    return path if rel.startswith("..") else rel


@dataclass
class DryRun:
    """What ``batch --dry-run`` found: each planned job with what a run would do with it."""

    manifest: str
    jobs: list = field(default_factory=list)  # (Job, "bake" | "up to date" | the error)

    def count(self, what: str) -> int:
        return sum(1 for _, w in self.jobs if w == what)

    @property
    def errors(self) -> int:
        return len(self.jobs) - self.count("bake") - self.count("up to date")

    @property
    def exit_code(self) -> int:
        return EXIT_BAD_INPUT if self.errors else EXIT_OK

    def lines(self) -> list[str]:
        out = []
        for job, what in self.jobs:
            frames = f"frames {job.frames[0]}:{job.frames[1]}"
            if what == "bake":
                out.append(f"{job.name}: would bake {_shown(job.mesh)} ({_shown(job.preset)}, "
                           f"{frames}) -> {_shown(job.output)}")
            elif what == "up to date":
                out.append(f"{job.name}: up to date -> {_shown(job.output)}")
            else:
                out.append(f"{job.name}: ERROR {what}")
        return out

    def summary(self) -> str:
        n = len(self.jobs)
        return (f"batch {self.manifest} --dry-run: {n} job{'s' * (n != 1)}, "
                f"{self.count('bake')} to bake, {self.count('up to date')} up to date, "
                f"{self.errors} with errors; nothing was baked")


def dry_run(manifest, *, output_root=None, force: bool = False) -> DryRun:
    """Check ``manifest`` as run_batch would (InputError for a bad one), then load every job's
    mesh (a missing or unreadable one is that job's error, found before any bake), and say
    what a run would do with each job. Bakes and writes nothing."""
    from burnbake.inputs.mesh import load_mesh

    out = DryRun(manifest=str(manifest))
    for job in plan(load_manifest(manifest), manifest, output_root):
        what = job.error
        if what is None:
            try:
                load_mesh(job.mesh, up_axis=job.up_axis, count=False)
            except InputError as e:
                what = str(e)
        if what is None:
            what = "bake" if force or not up_to_date(job) else "up to date"
        out.jobs.append((job, what))
    return out


def run_batch(manifest, *, jobs: int | None = None, threads: int | None = None,
              output_root=None, force: bool = False, scheduler: str | None = None,
              report=None, junit=None, log=None) -> BatchReport:
    """Bake every job of ``manifest`` whose cache is not up to date (all with ``force``).

    jobs, threads: worker processes and threads each (default: share_cpus; BURNBAKE_THREADS
    counts as ``threads``). scheduler: a Dask scheduler address instead of local workers.
    report, junit: paths for the JSON report and the JUnit XML file. log: called with one
    line per finished job. Raises InputError (nothing baked) for a bad manifest; a failed job
    is in the report (exit_code 1).
    """
    t0 = time.perf_counter()
    _check_report_path(report, "--report")
    _check_report_path(junit, "--junit")
    if threads is not None or os.environ.get(ENV, "").strip():
        threads = resolve_threads(threads)
    planned = plan(load_manifest(manifest), manifest, output_root)
    todo = [j for j in planned if j.error is None and (force or not up_to_date(j))]
    baking = {j.index for j in todo}
    workers, per_job = share_cpus(max(1, len(todo)), jobs, threads)
    result = BatchReport(manifest=str(manifest), workers=workers if todo else 0,
                         threads=per_job, scheduler=scheduler)
    records: dict[int, JobRecord] = {}
    waiting = set(baking)

    def finish(job: Job, rec: JobRecord) -> None:
        records[job.index] = rec
        waiting.discard(job.index)
        if log is not None:
            what = {"ok": f"baked in {rec.seconds:.1f}s -> {rec.output}",
                    "skipped": f"up to date ({rec.output})",
                    "failed": f"FAILED after {rec.seconds:.1f}s: {rec.error}"}[rec.status]
            log(f"[{len(records)}/{len(planned)}] {rec.name}: {what}")

    for job in planned:
        if job.error is not None:
            finish(job, _record(job, "failed", 0.0, error=job.error))
        elif job.index not in baking:
            finish(job, _record(job, "skipped", 0.0))
    if todo:
        for job in todo:  # the output folder, inside the root (checked); the bake needs it
            Path(job.output).parent.mkdir(parents=True, exist_ok=True)

    def on_result(job: Job, r: dict) -> None:
        finish(job, _record(job, r["status"], r["seconds"], error=r.get("error"),
                            key=r.get("key"), warnings=r.get("warnings", ()),
                            threads=r.get("threads", 0)))

    try:
        if todo and scheduler:
            # the cluster's own workers, and the threads its tasks took
            result.workers = run_dask(todo, scheduler=scheduler, threads=threads,
                                      on_result=on_result)
            result.threads = max((r.threads for r in records.values() if r.threads),
                                 default=result.threads)
        elif todo:
            run_local(todo, workers=workers, threads=per_job, on_result=on_result)
        for job in planned:  # after every bake: exports need only the cache
            if job.exports:
                records[job.index].exports = run_exports(
                    job, baked=records[job.index].status != "failed", force=force, log=log)
    finally:  # interrupted or not, the reports say what happened to every job
        for job in planned:
            if job.index in waiting:
                records[job.index] = _record(job, "failed", 0.0,
                                             error="not run: the batch stopped before this job finished")
        result.jobs = [records[j.index] for j in planned]
        result.seconds = round(time.perf_counter() - t0, 3)
        if report is not None:
            write_json(result, report)
        if junit is not None:
            write_junit(result, junit)
    return result
