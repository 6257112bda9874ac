"""Starting fast: `burnbake --help`, a warm 1-frame bake of the bunny and a first bake on a new
install (an empty numba cache), each as a new process of the installed command (wall time)."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import tempfile
import time


def command() -> list[str]:
    """The installed `burnbake` of this interpreter (its console script beside it), else the
    CLI through the interpreter."""
    script = pathlib.Path(sys.executable).parent / "burnbake"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from burnbake.cli.entry import main; sys.exit(main())"]


def _wall(cmd, cwd, env=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=cwd, env=env)
    return time.perf_counter() - t0


def bench_help(workdir: pathlib.Path, log=print) -> dict:
    """`burnbake --help`, best of five (what every command pays before its own work)."""
    times = [_wall(command() + ["--help"], workdir) for _ in range(5)]
    log(f"bench --help: {min(times):.3f} s")
    return {"case": "burnbake --help", "help_s": min(times)}


def _bake_cmd(mesh: pathlib.Path, workdir: pathlib.Path, name: str) -> list[str]:
    return command() + ["bake", str(mesh), "--preset", "wood", "--output",
                        str(workdir / f"{name}.usdc"), "--frames", "1:1", "--quiet",
                        "--device", "cpu"]


def bench_warm(mesh: pathlib.Path, workdir: pathlib.Path, log=print) -> dict:
    """Wall time of `burnbake bake MESH --frames 1:1` as a new process after one warm-up run
    (the bunny: 16 K triangles, 3000 + 1800 particles)."""
    cmd = _bake_cmd(mesh, workdir, "warm")
    times = [_wall(cmd, workdir) for _ in range(3)]
    log(f"bench warm 1-frame bake: {', '.join(f'{t:.2f}' for t in times)} s")
    return {"case": f"warm 1-frame bake of {mesh.name}", "first_s": times[0],
            "warm_s": min(times[1:])}


def bench_cold(mesh: pathlib.Path, workdir: pathlib.Path, log=print) -> dict:
    """The first bake on a new install: `burnbake bake MESH --frames 1:1` with an empty
    NUMBA_CACHE_DIR (every kernel a bake needs compiled), wall seconds, and the bake's own
    compile_seconds; then `burnbake warmup` into another empty cache (what a CI image pays)."""
    import json

    with tempfile.TemporaryDirectory(prefix="burnbake-cold-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        t0 = time.perf_counter()
        done = subprocess.run(_bake_cmd(mesh, workdir, "cold") + ["--json"], check=True,
                              capture_output=True, cwd=workdir, env=env, text=True)
        wall = time.perf_counter() - t0
        report = json.loads(done.stdout)
    with tempfile.TemporaryDirectory(prefix="burnbake-cold-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        warmup = _wall(command() + ["warmup", "--quiet"], workdir, env)
    log(f"bench first bake: {wall:.1f} s wall ({report['compile_seconds']:.1f} s compiling); "
        f"warmup {warmup:.1f} s")
    return {"case": f"first 1-frame bake of {mesh.name} (empty numba cache)", "wall_s": wall,
            "compile_s": report["compile_seconds"], "warmup_s": warmup}
