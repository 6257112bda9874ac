"""`burnbake bench --device cuda|all`: the CUDA backend, timed by CUDA events.

Cases (full / --quick):
- the paper's scene (the bunny, wood, 3000 fire and 1800 smoke particles, 120 steps in): one
  fused launch of many steps, whole and with the stages switched on one by one (vertices;
  + blocks; + particles: the split is the differences, as bench.bench_scene's), and the same
  step as one launch per pass (what host-side launches would cost);
- a geodesic sphere of ~1 M vertices (100 K with --quick), every vertex BURNING: ms a step;
- a whole bake on the GPU against writing the same cache alone (bench.bench_bake), with the
  host↔device bytes per frame.

Each timing starts from the same saved state, copied to the device before the timed launch
(the copy is not timed). Needs a CUDA GPU (the simulator runs it too, with meaningless times).
"""

from __future__ import annotations

import numpy as np

GOALS = {
    "scene_steps_per_s": 20_000.0,  # the paper's scene, whole step, on an H100
    "step_ms_1m": 0.1,  # a 1 M-vertex step
}


def _gpu_steps(backend, model, state, count: int, repeats: int) -> float:
    """Best GPU milliseconds per step of ``count`` steps from ``state`` (restored each time)."""
    from numba import cuda

    from .backends.cuda_state import STATE_ARRAYS

    backend.to_host(state)
    saved = {k: getattr(state, k).copy() for k in STATE_ARRAYS}
    pools, n = state.pools.copy(), state.step
    best = float("inf")
    for i in range(repeats + 1):  # the first compiles
        for k, a in saved.items():
            setattr(state, k, a.copy())
        state.pools, state.step = pools.copy(), n
        backend.to_device(model, state)
        start, end = cuda.event(), cuda.event()
        start.record(backend.stream)
        backend.step(model, state, count)
        end.record(backend.stream)
        end.synchronize()
        if i:
            best = min(best, start.elapsed_time(end) / count)
    return best


def _backend():
    from .backends import select_backend

    return select_backend("cuda", quiet=True)


def _prepare(mesh, backend, overrides, steps_in: int = 0):
    from .baking import prepare
    from .preset import load_preset

    preset = load_preset("wood", ["refine.max_edge=null"] + list(overrides))
    model, sim = prepare(mesh, preset, backend, fps=24.0, substeps=2, seed=0)
    sim.advance(steps_in)
    return model, sim


def bench_cuda_scene(name, mesh, *, steps_in=120, count=200, repeats=3, overrides=(),
                     log=print) -> dict:
    """The paper's scene on the GPU: ms a step by stage (fused), and one launch per pass.
    overrides: preset overrides for every stage (tests shrink the pools)."""
    from . import config

    stages = (("vertices", ["structure.enabled=false", "particles.fire.count=0",
                            "particles.smoke.count=0"]),
              ("blocks", ["particles.fire.count=0", "particles.smoke.count=0"]),
              ("particles", []))
    out = {"case": name, "steps_in": steps_in, "count": count}
    for label, stage in stages:
        backend = _backend()
        model, sim = _prepare(mesh, backend, list(overrides) + stage, steps_in)
        out[f"{label}_ms"] = _gpu_steps(backend, model, sim.state, count, repeats)
        if label == "particles":
            config_fused = config.CUDA_FUSED_STEPS
            config.CUDA_FUSED_STEPS = False
            try:  # a few steps are enough: each is ~10 launches
                out["staged_ms"] = _gpu_steps(backend, model, sim.state, min(count, 20),
                                              repeats)
            finally:
                config.CUDA_FUSED_STEPS = config_fused
            out["fire_count"] = model.particles.fire_count
            out["smoke_count"] = model.particles.smoke_count
        out["vertices"] = model.vertex_count
        out["triangles"] = model.face_count
    out["steps_per_s"] = 1e3 / out["particles_ms"]
    log(f"bench cuda scene {name}: {out['particles_ms'] * 1e3:.1f} µs a whole step")
    return out


def bench_cuda_kernel(name, mesh, *, count=100, repeats=3, log=print) -> dict:
    """Every vertex BURNING (bench.bench_kernel's worst case), blocks and particles off."""
    backend = _backend()
    model, sim = _prepare(mesh, backend, ["heat.spread=single", "structure.enabled=false",
                                          "particles.fire.count=0", "particles.smoke.count=0",
                                          "burn.burn_time=100000", "burn.ignition_delay=0"])
    backend.to_host(sim.state)
    sim.state.heat_step[:] = 0  # everything inside the boundary and burning from step 1
    backend.to_device(model, sim.state)
    burning = float(np.mean(sim.burning_mask()))
    ms = _gpu_steps(backend, model, sim.state, count, repeats)
    V = model.vertex_count
    log(f"bench cuda {name}: {V:,} vertices, {burning:.0%} burning, {ms * 1e3:.1f} µs a step")
    return {"case": name, "vertices": V, "burning": burning, "step_ms": ms,
            "steps_per_s": 1e3 / ms, "vertex_updates_per_s": V / ms * 1e3}


def gpu_info() -> dict:
    """The current GPU: name, compute capability, SMs, numba-cuda's version."""
    import importlib.metadata

    from numba import cuda

    from .backends.cuda_backend import simulated

    dev = cuda.get_current_device()
    name = "simulator" if simulated() else dev.name
    return {"name": name.decode() if isinstance(name, bytes) else str(name),
            "compute_capability": ".".join(map(str, dev.compute_capability)),
            "sms": 0 if simulated() else int(dev.MULTIPROCESSOR_COUNT),
            "numba_cuda": importlib.metadata.version("numba-cuda")}


def run_cuda_bench(mesh, sphere, sphere_label, bake_case, *, quick: bool, log=print) -> dict:
    """The CUDA cases: bake_case(device) runs bench.bench_bake on that device."""
    scene = bench_cuda_scene("bunny", mesh, count=50 if quick else 200, log=log) \
        if mesh is not None else None
    kernel = bench_cuda_kernel(sphere_label, sphere, count=20 if quick else 100, log=log)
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
                     f"{sc['steps_per_s']:>14,.0f}{sc['particles_ms'] * 1e3:>14.1f}"
                     f"  >= {GOALS['scene_steps_per_s']:,.0f} steps/s")
    k = c["kernel"]
    cpu = cpu_kernels.get(k["case"])
    cpu = f"{cpu['steps_per_s']:,.0f}" if cpu else "-"
    lines.append(f"{k['case'] + ', all burning':<30}{k['vertices']:>11,}{cpu:>13}"
                 f"{k['steps_per_s']:>14,.0f}{k['step_ms'] * 1e3:>14.1f}"
                 f"  <= {GOALS['step_ms_1m'] * 1e3:.0f} µs a step at 1 M")
    if sc:
        v, bl, p = sc["vertices_ms"], sc["blocks_ms"], sc["particles_ms"]
        lines += ["", f"GPU step by stage, the paper's scene ({sc['fire_count']} fire + "
                  f"{sc['smoke_count']} smoke, {sc['steps_in']} steps in; one fused launch "
                  f"of {sc['count']} steps)",
                  f"{'stage':<26}{'µs/step':>9}{'share':>8}",
                  f"{'vertices (heat, burn, §4)':<26}{v * 1e3:>9.1f}{v / p:>8.0%}",
                  f"{'blocks (§5-6)':<26}{(bl - v) * 1e3:>9.1f}{(bl - v) / p:>8.0%}",
                  f"{'particles (§8)':<26}{(p - bl) * 1e3:>9.1f}{(p - bl) / p:>8.0%}",
                  f"{'whole step':<26}{p * 1e3:>9.1f}",
                  f"{'one launch per pass':<26}{sc['staged_ms'] * 1e3:>9.1f}"
                  f"  (x{sc['staged_ms'] / p:.1f}: host-side launches)"]
    b = c["bake"]
    lines += ["", f"{'bake on CUDA':<22}{'bake s':>8}{'simulate s':>12}{'write-only s':>14}"
              f"{'x write':>9}{'MB/frame back':>15}{'MB/frame in':>13}",
              f"{b['case']:<22}{b['bake_s']:>8.2f}{b['simulate_s']:>12.2f}"
              f"{b['write_only_s']:>14.2f}{b['vs_write']:>9.2f}"
              f"{b['bytes_to_host_per_frame'] / 1e6:>15.2f}"
              f"{b['bytes_to_device_per_frame'] / 1e6:>13.3f}"]
    return lines
