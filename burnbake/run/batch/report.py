"""A batch's reports: the JSON report, the JUnit XML file CI systems display, the summary line.

Both files are written to a temporary beside the target and renamed into place.
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field
from pathlib import Path

from burnbake.base.errors import EXIT_FAILED, EXIT_OK

STATUSES = ("ok", "skipped", "failed")


@dataclass
class ExportRecord:
    """One export of a job's cache. status: ok (written), skipped (up to date), failed."""

    to: str  # vat or abc
    output: str
    status: str
    seconds: float
    bytes: int
    error: str | None


@dataclass
class JobRecord:
    """One job in the report. status: ok (baked), skipped (its cache was up to date), failed."""

    index: int
    name: str
    status: str
    seconds: float
    frames: int  # frames in the cache
    frame_range: str
    output: str
    key: str | None
    error: str | None
    mesh: str
    preset: str
    warnings: list = field(default_factory=list)
    exports: list[ExportRecord] = field(default_factory=list)
    threads: int = 0  # the bake's threads (0: not baked)


@dataclass
class BatchReport:
    """What ``burnbake batch --report`` writes; ``exit_code`` 0 all good, 1 a job failed."""

    manifest: str
    workers: int
    threads: int
    scheduler: str | None
    seconds: float = 0.0
    jobs: list[JobRecord] = field(default_factory=list)

    def count(self, status: str) -> int:
        return sum(1 for j in self.jobs if j.status == status)

    def count_exports(self, status: str) -> int:
        return sum(1 for j in self.jobs for e in j.exports if e.status == status)

    @property
    def exit_code(self) -> int:
        return EXIT_FAILED if self.count("failed") or self.count_exports("failed") else EXIT_OK

    def to_json(self) -> dict:
        out = asdict(self)
        out["counts"] = {s: self.count(s) for s in STATUSES}
        out["export_counts"] = {s: self.count_exports(s) for s in STATUSES}
        out["exit_code"] = self.exit_code
        return out

    def summary(self) -> str:
        where = "nothing to bake" if not self.workers and not self.scheduler else (
            f"on {self.scheduler}") if self.scheduler else (
            f"{self.workers} worker{'s' if self.workers != 1 else ''} x {self.threads} "
            f"thread{'s' if self.threads != 1 else ''}")
        exports = ""
        if any(j.exports for j in self.jobs):
            exports = (f"; exports: {self.count_exports('ok')} written, "
                       f"{self.count_exports('skipped')} up to date, "
                       f"{self.count_exports('failed')} failed")
        return (f"batch {self.manifest}: {len(self.jobs)} jobs, {self.count('ok')} baked, "
                f"{self.count('skipped')} up to date, {self.count('failed')} failed{exports} in "
                f"{self.seconds:.1f}s ({where})")


def _write(path, data: bytes) -> None:
    target = Path(path)
    temp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        temp.write_bytes(data)
        os.replace(temp, target)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


def write_json(report: BatchReport, path) -> None:
    _write(path, (json.dumps(report.to_json(), indent=2) + "\n").encode())


def junit_xml(report: BatchReport) -> bytes:
    """One testsuite named for the manifest, one testcase per job and one per export: a
    failure carries the error, an up-to-date job or export is a skipped testcase."""
    exports = [(j, e) for j in report.jobs for e in j.exports]
    counts = dict(tests=str(len(report.jobs) + len(exports)),
                  failures=str(report.count("failed") + report.count_exports("failed")),
                  errors="0", skipped=str(report.count("skipped") + report.count_exports("skipped")),
                  time=f"{report.seconds:.3f}")
    root = ET.Element("testsuites", name="burnbake batch", **counts)
    suite = ET.SubElement(root, "testsuite", name=Path(report.manifest).name, **counts)
    for j in report.jobs:
        case = ET.SubElement(suite, "testcase", classname="burnbake.run.batch", name=j.name,
                             time=f"{j.seconds:.3f}")
        if j.status == "failed":
            ET.SubElement(case, "failure", message=j.error or "failed",
                          type="BakeFailed").text = j.error or "failed"
        elif j.status == "skipped":
            ET.SubElement(case, "skipped", message=f"up to date: {j.output} (key {j.key})")
        out = ET.SubElement(case, "system-out")
        out.text = "\n".join([f"output: {j.output}", f"mesh: {j.mesh}", f"preset: {j.preset}",
                              f"frames: {j.frame_range}", f"key: {j.key}", *j.warnings])
    for j, e in exports:
        case = ET.SubElement(suite, "testcase", classname="burnbake.batch.export",
                             name=f"{j.name} ({e.to})", time=f"{e.seconds:.3f}")
        if e.status == "failed":
            ET.SubElement(case, "failure", message=e.error or "failed",
                          type="ExportFailed").text = e.error or "failed"
        elif e.status == "skipped":
            ET.SubElement(case, "skipped", message=f"up to date: {e.output} (key {j.key})")
        ET.SubElement(case, "system-out").text = "\n".join(
            [f"output: {e.output}", f"cache: {j.output}", f"bytes: {e.bytes}"])
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def write_junit(report: BatchReport, path) -> None:
    _write(path, junit_xml(report))
