"""`burnbake bench`'s export case: the wood crate's VAT against its USD cache, time and bytes.

Goals (issue 20): the crate's 240-frame VAT (half) is at most 15% of its USD cache's bytes,
and its export takes under 10 s on the 2-core machine. Wall and process CPU seconds are both
kept: on a shared machine the CPU time says what the export costs when the wall is someone
else's.
"""

from __future__ import annotations

import os
import pathlib
import time

GOAL_RATIO = 0.15
GOAL_SECONDS = 10.0
CRATE = pathlib.Path(__file__).resolve().parents[3] / "examples" / "crate.obj"


def bench_export(workdir: pathlib.Path, *, quick: bool = False, cache=None, log=print) -> dict:
    """Bake the crate (wood, 240 frames; 24 with ``quick``) unless ``cache`` is given, then
    export it to VAT at each precision; per precision: wall and CPU seconds, bytes and their
    share of the cache's."""
    from burnbake.outputs.export import export
    from burnbake.run.bake import bake

    workdir = pathlib.Path(workdir)
    if cache is None:
        cache = workdir / "crate.usdc"
        log(f"bench export: baking the crate ({24 if quick else 240} frames)")
        bake(CRATE, output=cache, preset="wood", frames="1:24" if quick else "1:240",
             device="cpu", quiet=True)
    cache = pathlib.Path(cache)
    export(cache, to="vat", output=workdir / "warm.vat", frames="1", layers="mesh")  # imports
    rows = []
    for precision in ("half", "float", "png16"):
        wall, cpu = time.perf_counter(), time.process_time()
        report = export(cache, to="vat", output=workdir / f"crate_{precision}.vat",
                        precision=precision)
        rows.append({"precision": precision, "seconds": time.perf_counter() - wall,
                     "cpu_seconds": time.process_time() - cpu, "bytes": report.bytes,
                     "ratio": report.ratio, "files": len(report.files)})
        log(f"bench export: {precision}: {rows[-1]['seconds']:.1f}s, "
            f"{report.bytes / 1e6:.1f} MB ({report.ratio:.1%} of the cache)")
    half = rows[0]
    return {"case": f"crate, {len(report.frames)} frames", "cache_bytes": report.cache_bytes,
            "vertices": _vertices(workdir / "crate_half.vat"), "rows": rows,
            "load": os.getloadavg()[0],
            "meets_ratio": half["ratio"] <= GOAL_RATIO, "meets_seconds": half["seconds"] < GOAL_SECONDS}


def _vertices(folder: pathlib.Path) -> int:
    import json

    meta = json.loads(next(folder.glob("*.json")).read_text())
    return int(meta.get("mesh", {}).get("vertex_count", 0))


def format_export(r: dict | None) -> list[str]:
    """The export table's lines for format_table (none without a result)."""
    if not r:
        return []
    lines = ["", f"export --to vat: {r['case']}, {r['vertices']:,} vertices, USD cache "
             f"{r['cache_bytes'] / 1e6:.1f} MB (load average {r['load']:.1f})",
             f"{'precision':<10}{'wall s':>8}{'cpu s':>8}{'MB':>9}{'of cache':>10}"]
    for row in r["rows"]:
        lines.append(f"{row['precision']:<10}{row['seconds']:>8.2f}{row['cpu_seconds']:>8.2f}"
                     f"{row['bytes'] / 1e6:>9.1f}{row['ratio']:>10.1%}")
    lines.append(f"goals (half): <= {GOAL_RATIO:.0%} of the cache "
                 f"({'met' if r['meets_ratio'] else 'NOT met'}), < {GOAL_SECONDS:.0f} s "
                 f"({'met' if r['meets_seconds'] else 'NOT met'})")
    return lines
