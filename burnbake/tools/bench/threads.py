"""The threads table: the paper's scene and a mid-size bake on 1..N threads, alone and busy."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import time

import numba
import numpy as np

from burnbake.tools.bench.common import geodesic_sphere, state_arrays


# A busy neighbour for the threads table: one CPU-bound process that ends by itself
_BUSY = "import time\nend = time.time() + {seconds}\nwhile time.time() < end:\n    pass\n"


class BusyNeighbour:
    """A CPU-burning subprocess for the duration of a ``with`` block (at most ``seconds``)."""

    def __init__(self, on: bool, seconds: float = 300.0):
        self.on, self.seconds, self.process = on, seconds, None

    def __enter__(self):
        if self.on:
            self.process = subprocess.Popen([sys.executable, "-c",
                                             _BUSY.format(seconds=self.seconds)])
            time.sleep(0.2)  # running before the timing starts
        return self

    def __exit__(self, *exc):
        if self.process is not None:
            self.process.kill()
            self.process.wait()


def bench_threads(rest_mesh, workdir: pathlib.Path, *, quick=False, log=print) -> dict:
    """Steps/s of the paper's scene (``rest_mesh``, particles on, 120 steps in) and the seconds
    of a whole mid-size bake (a ~40 K-vertex sphere, 48 frames; 10 K and 12 with --quick) on
    1..N threads (N: numba's pool), alone and beside one CPU-bound process."""
    import trimesh

    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import bake, prepare
    from burnbake.inputs.preset import load_preset

    backend = CpuBackend()
    model, sim = prepare(rest_mesh, load_preset("wood", ["refine.max_edge=null"]), backend,
                         fps=24.0, substeps=2, seed=0)
    sim.advance(120)
    state = sim.state
    saved = state_arrays(state)
    pools = state.pools.copy()
    n = state.step

    def scene(steps=48):
        for k, a in saved.items():
            np.copyto(getattr(state, k), a)
        for a, b in zip(state.pools.arrays() + state.pools.clears(),
                        pools.arrays() + pools.clears()):
            np.copyto(a, b)
        state.step = n
        t0 = time.perf_counter()
        for _ in range(steps // 2):
            backend.step(model, state, 2)  # a frame's call, as in a bake
        return steps / (time.perf_counter() - t0)

    v, f = geodesic_sphere(32 if quick else 63)
    mesh = workdir / "mid.ply"
    trimesh.Trimesh(v, f, process=False).export(mesh)
    frames = "1:12" if quick else "1:48"

    def whole(threads):
        t0 = time.perf_counter()
        bake(mesh, output=workdir / "mid.usdc", preset="wood", frames=frames, device="cpu",
             overrides=["refine.max_edge=null"], threads=threads)
        return time.perf_counter() - t0

    top = numba.config.NUMBA_NUM_THREADS
    previous = numba.get_num_threads()
    rows = []
    try:
        for busy in (False, True):
            with BusyNeighbour(busy):
                for k in range(1, top + 1):
                    numba.set_num_threads(k)
                    scene(8)
                    rate = float(np.median([scene() for _ in range(3 if quick else 5)]))
                    whole(k)  # warm: the variants for k threads compiled and loaded
                    seconds = min(whole(k) for _ in range(1 if quick else 2))
                    rows.append({"threads": k, "busy": busy, "scene_steps_per_s": rate,
                                 "bake_s": seconds})
                    log(f"bench threads {k}{' beside a busy process' if busy else ''}: "
                        f"{rate:,.0f} steps/s, bake {seconds:.2f} s")
    finally:
        numba.set_num_threads(previous)
    return {"scene": f"{rest_mesh.source} ({model.vertex_count:,} vertices, "
                     f"{model.particles.fire_count} + {model.particles.smoke_count} particles)",
            "bake": f"{len(v) // 1000}K-vertex sphere, frames {frames}", "rows": rows,
            "layer": numba.threading_layer(), "wait_policy": os.environ.get("OMP_WAIT_POLICY")}
