"""The paper's scene in a real bake: `burnbake bake bunny.ply --preset wood` over 240 frames, as
a user runs it, and where its time goes (the issue's 744 steps/s in `bench` against 193-605 in a
bake).

Each variant is a whole in-process bake (the kernels already loaded), its steps/s the bake
report's (steps / the seconds inside the simulation's calls): on the default threads; on one
thread; on the default threads with the writer thread's work dropped (the frames still made,
not written: what the writer sharing the cores costs the steps); and with one thread while the
writer runs alone on the other core's share.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import time

import numba


@contextlib.contextmanager
def _no_writing():
    """Bakes inside write nothing: the writer thread takes each frame and drops it (the cache
    file is still created and committed, empty of samples)."""
    import burnbake.run.bake as baking

    real = baking._WriterThread.put

    def drop(self, frame, arrays):
        if self.error is not None:
            raise self.error

    baking._WriterThread.put = drop
    try:
        yield
    finally:
        baking._WriterThread.put = real


def bench_scene_bake(mesh: pathlib.Path, workdir: pathlib.Path, *, frames: int = 240,
                     log=print) -> dict:
    """Steps/s of a wood bake of ``mesh`` (everything on: look, support, particles) over
    ``frames`` frames: default threads, one thread, and each without the writer's work. Two
    runs of each, the better kept (the spread says how much the machine's load moved it)."""
    from burnbake.run.bake import bake

    top = numba.config.NUMBA_NUM_THREADS
    previous = numba.get_num_threads()
    rows = []

    def once(threads, write):
        t0 = time.perf_counter()
        with contextlib.nullcontext() if write else _no_writing():
            # the default row as a user gets it: no count asked for (a small mesh's default
            # leaves the writer a core, run/bake.py), unless the environment asks for one
            r = bake(mesh, output=workdir / "scene.usdc", preset="wood", frames=f"1:{frames}",
                     device="cpu", threads=None if threads == top else threads)
        return {"steps_per_s": r.steps_per_second, "simulate_s": r.simulate_seconds,
                "frame_s": r.frame_seconds, "bake_s": time.perf_counter() - t0,
                "steps": r.steps, "kernel_threads": r.threads}

    try:
        once(top, True)  # warm: the kernels for this thread count loaded
        for threads in sorted({top, 1}, reverse=True):
            for write in (True, False):
                runs = [once(threads, write) for _ in range(2)]
                best = max(runs, key=lambda x: x["steps_per_s"])
                best.update(threads=threads, writing=write,
                            spread=min(x["steps_per_s"] for x in runs) / best["steps_per_s"])
                rows.append(best)
                log(f"bench scene bake: {threads} thread(s), "
                    f"{'writing' if write else 'not writing'}: "
                    f"{best['steps_per_s']:,.0f} steps/s, bake {best['bake_s']:.2f} s")
    finally:
        numba.set_num_threads(previous)
    default = next(x for x in rows if x["threads"] == top and x["writing"])
    return {"case": f"{mesh.name}, wood, {frames} frames", "threads": top, "rows": rows,
            "steps_per_s": default["steps_per_s"], "load": os.getloadavg()[0]}
