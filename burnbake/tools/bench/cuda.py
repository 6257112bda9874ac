"""`burnbake bench --device cuda|all`: the CUDA backend, timed by CUDA events.

Cases (full / --quick):
- the paper's scene (the bunny, wood, 3000 fire and 1800 smoke particles, 120 steps in), as
  bench.bench_scene on the CPU: each stage's kernels on their own (vertices; blocks;
  particles), the whole fused step, and by the host's clock a frame's launch of `substeps`
  steps and the step as one launch per pass (what Python's launches cost);
- a geodesic sphere of ~1 M vertices (100 K with --quick), every vertex BURNING: µs a step;
- a whole bake on the GPU against writing the same cache alone (bench.bench_bake), with the
  host↔device bytes per frame.

Each timing starts from the same saved state, restored on the device before the timed launch
(untimed). Needs a CUDA GPU (the simulator runs it too, with meaningless times).
"""

from __future__ import annotations

import time

import numpy as np

GOALS = {
    "scene_steps_per_s": 20_000.0,  # the paper's scene, whole step, on an H100
    "step_ms_1m": 0.1,  # a 1 M-vertex step
}


def _spacer_kernel():
    from numba import cuda

    @cuda.jit
    def spacer(ms):
        # keeps the GPU busy while the host queues the timed launches behind it
        for _ in range(ms):
            cuda.nanosleep(1_000_000)

    return spacer


def _gpu_time(backend, fn, before, repeats: int) -> float:
    """Best GPU milliseconds of ``fn``'s launches, bracketed by CUDA events; ``before()`` (the
    state fn starts from) is enqueued ahead of each, outside the brackets. A spacer kernel
    first holds the GPU while the host queues them all, so the events time the kernels, not
    how fast Python launches them."""
    from numba import cuda

    from burnbake.backends.cuda_backend import simulated

    before()
    fn()  # compiles
    backend.stream.synchronize()
    if not simulated():
        _spacer_kernel()[1, 1, backend.stream](20 + 2 * repeats)
    pairs = []
    for _ in range(repeats):
        before()
        start, end = cuda.event(), cuda.event()
        start.record(backend.stream)
        fn()
        end.record(backend.stream)
        pairs.append((start, end))
    pairs[-1][1].synchronize()
    return min(start.elapsed_time(end) for start, end in pairs)


def _wall_time(backend, fn, before, repeats: int) -> float:
    """Best host milliseconds of ``fn`` until the GPU is done (launches included)."""
    best = float("inf")
    for i in range(repeats + 1):  # the first compiles
        before()
        backend.stream.synchronize()
        t0 = time.perf_counter()
        fn()
        backend.stream.synchronize()
        if i:
            best = min(best, (time.perf_counter() - t0) * 1e3)
    return best


def _backend():
    from burnbake.backends import select_backend

    return select_backend("cuda", quiet=True)


def _prepare(mesh, backend, overrides, steps_in: int = 0):
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset

    preset = load_preset("wood", ["refine.max_edge=null"] + list(overrides))
    model, sim = prepare(mesh, preset, backend, fps=24.0, substeps=2, seed=0)
    sim.advance(steps_in)
    return model, sim


def bench_cuda_scene(name, mesh, *, steps_in=120, repeats=5, overrides=(), log=print) -> dict:
    """The paper's scene on the GPU, as bench.bench_scene on the CPU: each stage's kernels
    timed on their own from the same saved state (the stages before it run untimed first),
    then the whole fused step; also a frame's launch of `substeps` steps and the step as one
    launch per pass, by the host's clock (what Python's launches cost). overrides: preset
    overrides (tests shrink the pools)."""
    from burnbake.base import config
    from burnbake.tools.bench.scene import stage_times

    backend = _backend()
    model, sim = _prepare(mesh, backend, overrides, steps_in)
    state = sim.state
    restore = backend.saved(model, state)
    out = {"case": name, "steps_in": steps_in}
    out.update(stage_times(backend, model, state, restore,
                           lambda fn, before: _gpu_time(backend, fn, before, repeats)))
    substeps = model.substeps
    out["frame_step_ms"] = _wall_time(
        backend, lambda: backend.step(model, state, substeps), restore, repeats) / substeps
    fused, config.CUDA_FUSED_STEPS = config.CUDA_FUSED_STEPS, False
    try:
        out["staged_ms"] = _wall_time(backend, lambda: backend.step(model, state), restore,
                                      repeats)
    finally:
        config.CUDA_FUSED_STEPS = fused
    restore()
    backend.to_host(state)
    out["fire_live"] = int(state.pools.fire.alive.sum())
    out["smoke_live"] = int(state.pools.smoke.alive.sum())
    out["fire_count"] = model.particles.fire_count
    out["smoke_count"] = model.particles.smoke_count
    out["vertices"] = model.vertex_count
    out["triangles"] = model.face_count
    out["burning"] = float(np.mean(sim.burning_mask()))
    out["steps_per_s"] = 1e3 / out["step_ms"]
    log(f"bench cuda scene {name}: {out['step_ms'] * 1e3:.1f} µs a whole step (GPU)")
    return out


def bench_cuda_kernel(name, mesh, *, repeats=5, log=print) -> dict:
    """Every vertex BURNING (bench.bench_kernel's worst case), blocks and particles off: one
    fused step's GPU time."""
    backend = _backend()
    model, sim = _prepare(mesh, backend, ["heat.spread=single", "structure.enabled=false",
                                          "particles.fire.count=0", "particles.smoke.count=0",
                                          "burn.burn_time=10000", "burn.ignition_delay=0"])
    backend.to_host(sim.state)
    sim.state.heat_step[:] = 0  # everything inside the boundary and burning from step 1
    backend.to_device(model, sim.state)
    burning = float(np.mean(sim.burning_mask()))
    restore = backend.saved(model, sim.state)
    ms = _gpu_time(backend, lambda: backend.step(model, sim.state), restore, repeats)
    V = model.vertex_count
    log(f"bench cuda {name}: {V:,} vertices, {burning:.0%} burning, {ms * 1e3:.1f} µs a step")
    return {"case": name, "vertices": V, "burning": burning, "step_ms": ms,
            "steps_per_s": 1e3 / ms, "vertex_updates_per_s": V / ms * 1e3}


def gpu_info() -> dict:
    """The current GPU: name, compute capability, SMs, numba-cuda's version."""
    import importlib.metadata

    from numba import cuda

    from burnbake.backends.cuda_backend import simulated

    dev = cuda.get_current_device()
    name = "simulator" if simulated() else dev.name
    return {"name": name.decode() if isinstance(name, bytes) else str(name),
            "compute_capability": ".".join(map(str, dev.compute_capability)),
            "sms": 0 if simulated() else int(dev.MULTIPROCESSOR_COUNT),
            "numba_cuda": importlib.metadata.version("numba-cuda")}


def run_cuda_bench(mesh, sphere, sphere_label, bake_case, *, quick: bool, log=print) -> dict:
    """The CUDA cases: bake_case(device) runs bench.bench_bake on that device."""
    repeats = 3 if quick else 5
    scene = bench_cuda_scene("bunny", mesh, repeats=repeats, log=log) \
        if mesh is not None else None
    kernel = bench_cuda_kernel(sphere_label, sphere, repeats=repeats, log=log)
    return {"gpu": gpu_info(), "scene": scene, "kernel": kernel, "bake": bake_case("cuda"),
            "goals": GOALS}


def format_cuda_table(r: dict) -> list[str]:
    """The CUDA section of bench.format_table, CPU figures beside where the run has them."""
    c, g = r["cuda"], r["cuda"]["gpu"]
    cpu_scene, cpu_kernels = r.get("scene"), {k["case"]: k for k in r.get("kernels") or ()}
    lines = ["", f"CUDA: {g['name']} (compute capability {g['compute_capability']}, "
             f"{g['sms']} SMs; numba-cuda {g['numba_cuda']}; GPU times from CUDA events)",
             f"{'case':<30}{'vertices':>11}{'CPU steps/s':>13}{'CUDA steps/s':>14}"
             f"{'CUDA µs/step':>14}  goal"]
    sc = c.get("scene")
    if sc:
        cpu = f"{cpu_scene['steps_per_s']:,.0f}" if cpu_scene else "-"
        lines.append(f"{'paper scene: ' + sc['case']:<30}{sc['vertices']:>11,}{cpu:>13}"
                     f"{sc['steps_per_s']:>14,.0f}{sc['step_ms'] * 1e3:>14.1f}"
                     f"  >= {GOALS['scene_steps_per_s']:,.0f} steps/s")
    k = c["kernel"]
    cpu = cpu_kernels.get(k["case"])
    cpu = f"{cpu['steps_per_s']:,.0f}" if cpu else "-"
    lines.append(f"{k['case'] + ', all burning':<30}{k['vertices']:>11,}{cpu:>13}"
                 f"{k['steps_per_s']:>14,.0f}{k['step_ms'] * 1e3:>14.1f}"
                 f"  <= {GOALS['step_ms_1m'] * 1e3:.0f} µs a step at 1 M")
    if sc:
        total = sc["stages_ms"]
        lines += ["", f"GPU step by stage, the paper's scene ({sc['fire_count']} fire + "
                  f"{sc['smoke_count']} smoke, {sc['fire_live']} + {sc['smoke_live']} alive, "
                  f"{sc['burning']:.0%} burning, {sc['steps_in']} steps in; CUDA events, each "
                  f"stage on its own)",
                  f"{'stage':<30}{'µs/step':>9}{'share':>8}"]
        for key, label in (("vertices", "vertices (heat, burn, §4)"), ("blocks", "blocks (§5-6)"),
                           ("particles", "particles (§8)")):
            us = sc[f"{key}_ms"] * 1e3
            lines.append(f"{label:<30}{us:>9.1f}{us / (total * 1e3):>8.0%}")
        lines += [f"{'the stages, one by one':<30}{total * 1e3:>9.1f}",
                  f"{'whole step (fused, one launch)':<30}{sc['step_ms'] * 1e3:>9.1f}"
                  f"{'':>8}  = {sc['steps_per_s']:,.0f} steps/s",
                  f"{'a frame as a bake launches it':<30}{sc['frame_step_ms'] * 1e3:>9.1f}"
                  f"{'':>8}  host clock, per step (launch included)",
                  f"{'one launch per pass':<30}{sc['staged_ms'] * 1e3:>9.1f}"
                  f"{'':>8}  host clock (Python's launches)"]
    b = c["bake"]
    lines += ["", f"{'bake on CUDA':<22}{'bake s':>8}{'simulate s':>12}{'replay s':>14}"
              f"{'x replay':>9}{'MB/frame back':>15}{'MB/frame in':>13}",
              f"{b['case']:<22}{b['bake_s']:>8.2f}{b['simulate_s']:>12.2f}"
              f"{b['write_only_s']:>14.2f}{b['vs_write']:>9.2f}"
              f"{b['bytes_to_host_per_frame'] / 1e6:>15.2f}"
              f"{b['bytes_to_device_per_frame'] / 1e6:>13.3f}"]
    return lines
