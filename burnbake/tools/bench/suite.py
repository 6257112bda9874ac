"""run_bench: every case on the chosen device, as one JSON-able dict."""

from __future__ import annotations

import importlib
import os
import pathlib
import tempfile

import numba
import numpy as np

from burnbake.tools.bench.bake import bench_bake
from burnbake.tools.bench.common import geodesic_sphere
from burnbake.tools.bench.kernels import bench_blocks, bench_kernel
from burnbake.tools.bench.export import bench_export
from burnbake.tools.bench.preview import bench_preview
from burnbake.tools.bench.scene import bench_scene, bench_support
from burnbake.tools.bench.scenebake import bench_scene_bake
from burnbake.tools.bench.start import bench_cold, bench_help, bench_warm
from burnbake.tools.bench.targets import target_rows
from burnbake.tools.bench.threads import bench_threads

# Further cases, each a module with run_case(workdir, *, quick, log) -> dict (JSON-able) and
# format_lines(result) -> list[str]: their results land under "extra" by module name, their
# lines at the end of the table (before the targets): a new bench module hooks in here.
EXTRA_CASES: tuple[str, ...] = ()

GOALS = {
    "vs_numpy": 30.0,  # ≥ 30 × the NumPy step
    "updates_per_s_1m": 50e6,  # ≥ 50 M vertex-updates/s at 1 M vertices on 2 cores
    "bake_vs_write": 1.3,  # whole bake ≤ 1.3 × write-only
    "warm_1_frame_s": 2.0,  # warm 1-frame bake ≤ 2 s wall
    "scene_steps_per_s": 2000.0,  # the paper's bunny scene, whole step, ≥ 2000 steps/s
    "preview_fps": 30.0,  # burnbake preview of the bunny scene at 512x512, ≥ 30 frames/s
}


def _shared_models() -> pathlib.Path:
    """The nearest shared/models beside a folder above this checkout or the working folder
    (a worktree may sit deeper than the main checkout)."""
    for start in (pathlib.Path(__file__).resolve(), pathlib.Path.cwd().resolve()):
        for folder in start.parents:
            if (folder / "shared" / "models" / "bunny.ply").exists():
                return folder / "shared" / "models"
    return pathlib.Path.cwd().parent / "shared" / "models"


def run_bench(quick: bool = False, models=None, log=print, device: str = "cpu") -> dict:
    """Run every case on ``device`` (cpu, cuda, or all: both side by side); returns a JSON-able
    dict with the results, the goals and the machine. InputError for cuda without a GPU."""
    import trimesh

    from burnbake.inputs.mesh import from_arrays, load_mesh
    from burnbake.base.threads import available_cpus

    if device not in ("cpu", "cuda", "all"):
        from burnbake.base.errors import InputError

        raise InputError("--device", f"expected cpu, cuda or all, got {device!r}")
    if device != "cpu":
        from burnbake.backends import select_backend

        select_backend("cuda", quiet=True)  # no GPU: one line and exit 2, before any work

    models = pathlib.Path(models) if models else _shared_models()
    cpu = device in ("cpu", "all")
    kernels = []
    bunny = models / "bunny.ply"
    mesh = load_mesh(bunny) if bunny.exists() else None
    if mesh is not None and cpu:
        kernels.append(bench_kernel("bunny", mesh, log=log))
        kernels.append(bench_kernel("bunny mid-bake", mesh, log=log, mid_bake=True))
    elif mesh is None:
        log(f"bench: {bunny} not found; skipping the bunny case")
    freq = 100 if quick else 316
    v, f = geodesic_sphere(freq)
    sphere = from_arrays(v, f, source="sphere")
    label = f"sphere {len(v) / 1e6:.2f}M" if len(v) > 500_000 else f"sphere {len(v) // 1000}K"
    blocks = []
    scene = whole = cuda = support = None
    start = {}
    if cpu:
        kernels.append(bench_kernel(label, sphere, repeats=2 if quick else 3, log=log))
        kernels.append(bench_kernel(f"{label} mid-bake", sphere, repeats=2 if quick else 3,
                                    log=log, mid_bake=True))
        if mesh is not None:
            blocks.append(bench_blocks("bunny mid-bake", mesh, log=log))
            scene = bench_scene("bunny", mesh, log=log)
            support = bench_support("bunny", mesh, log=log)
        blocks.append(bench_blocks(f"{label} mid-bake", sphere, repeats=2 if quick else 3,
                                   log=log))
    with tempfile.TemporaryDirectory(prefix="burnbake-bench-") as tmp:
        tmp = pathlib.Path(tmp)
        frames = 24 if quick else 240
        view = threads = exported = scene_bake = None
        extra = {}
        if cpu:
            start = {"help": bench_help(tmp, log=log)}
            if mesh is not None:
                start["warm"] = bench_warm(bunny, tmp, log=log)
                if not quick:
                    start["cold"] = bench_cold(bunny, tmp, log=log)
                scene_bake = bench_scene_bake(bunny, tmp, frames=frames, log=log)
            whole = bench_bake(100, frames, tmp, log=log)
            view = bench_preview(bunny, tmp, frames=24 if quick else 60, log=log) \
                if bunny.exists() else None
            threads = bench_threads(mesh if bunny.exists() else sphere, tmp, quick=quick,
                                    log=log)
            exported = bench_export(tmp, quick=quick, log=log)
            for name in EXTRA_CASES:
                extra[name] = importlib.import_module(name).run_case(tmp, quick=quick, log=log)
        if device != "cpu":
            from burnbake.tools.bench.cuda import run_cuda_bench

            cuda = run_cuda_bench(mesh, sphere, label,
                                  lambda d: bench_bake(100, frames, tmp, log=log, device=d),
                                  quick=quick, log=log)
    results = {
        "quick": quick, "device": device, "load": os.getloadavg(),
        "machine": {"cpus": os.cpu_count(), "cpus_available": available_cpus(),
                    "numba_threads": numba.get_num_threads(),
                    "numba": numba.__version__, "numpy": np.__version__,
                    "trimesh": trimesh.__version__},
        "kernels": kernels, "blocks": blocks, "scene": scene, "support": support, "bake": whole,
        "threads": threads, "goals": GOALS, "cuda": cuda, "preview": view,
        "export": exported, "scene_bake": scene_bake, "extra": extra, **start,
    }
    results["targets"] = target_rows(results)
    return results
