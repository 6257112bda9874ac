"""A job's exports (manifest ``exports: [vat, abc]``): run after its bake, in the batch's own
process, each skipped while it is up to date with the cache.

An export is up to date when it exists and records the inputs key the cache was baked from:
a VAT folder in its NAME.json (``inputs_hash``, and the batch's precision), an Alembic file
through the Alembic exporter's ``read_inputs_key`` (without one it is always redone).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from burnbake.base.errors import BurnbakeError
from burnbake.run.batch.manifest import Job
from burnbake.run.batch.report import ExportRecord

PRECISION = "half"  # what a batch's VAT is written as (burnbake export's default)


def export_key(path: str, to: str) -> str | None:
    """The inputs key an existing export records, or None (absent, unreadable, no key)."""
    p = Path(path)
    if to == "vat":
        try:
            meta = json.loads((p / f"{_stem(p)}.json").read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(meta, dict) or meta.get("precision") != PRECISION:
            return None
        key = meta.get("inputs_hash")
        return key if isinstance(key, str) else None
    try:
        from burnbake.outputs.abc import read_inputs_key
    except ImportError:
        return None
    return read_inputs_key(path) if p.is_file() else None


def _stem(folder: Path) -> str:
    # NAME is the cache's stem, which the export folder shares (OUTPUT_STEM.vat)
    return folder.with_suffix("").name


def run_exports(job: Job, *, baked: bool, force: bool = False, log=None) -> list[ExportRecord]:
    """Run ``job``'s exports of its cache (``baked``: the bake succeeded or was up to date;
    else each export is a failure that did not run)."""
    from burnbake.outputs.export import export

    records = []
    for to in job.exports:
        target = job.export_path(to)
        if not baked:
            records.append(ExportRecord(to=to, output=target, status="failed", seconds=0.0,
                                        bytes=0, error="not run: the bake failed"))
            continue
        if not force and job.key is not None and export_key(target, to) == job.key:
            records.append(ExportRecord(to=to, output=target, status="skipped", seconds=0.0,
                                        bytes=0, error=None))
        else:
            t0 = time.perf_counter()
            try:
                report = export(job.output, to=to, output=target,
                                **({"precision": PRECISION} if to == "vat" else {}))
                records.append(ExportRecord(to=to, output=target, status="ok",
                                            seconds=round(report.seconds, 3),
                                            bytes=report.bytes, error=None))
            except BurnbakeError as e:  # bad input (no alembic extra) is this export's failure
                records.append(ExportRecord(to=to, output=target, status="failed",
                                            seconds=round(time.perf_counter() - t0, 3),
                                            bytes=0, error=str(e)))
        if log is not None:
            r = records[-1]
            what = {"ok": f"exported in {r.seconds:.1f}s -> {r.output} ({r.bytes / 1e6:.1f} MB)",
                    "skipped": f"up to date ({r.output})",
                    "failed": f"FAILED: {r.error}"}[r.status]
            log(f"{job.name}: export {to}: {what}")
    return records
