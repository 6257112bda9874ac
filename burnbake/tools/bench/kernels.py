"""The kernel step against the NumPy oracle and a bandwidth floor; blocks on and off."""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from burnbake.tools.bench.common import best_seconds, kernel_seconds, put_mid_bake, state_arrays


@numba.njit(parallel=True, cache=True, nogil=True)
def _floor_kernel(src, dst, ratio):
    # each output word is the sum of `ratio` input words: reads src once, writes dst once
    for j in prange(dst.shape[0]):
        acc = np.float32(0.0)
        base = j * ratio
        for k in range(ratio):
            acc += src[base + k]
        dst[j] = acc


def _step_bytes(model) -> tuple[int, int]:
    """Bytes one step must read and write at least once (every vertex BURNING)."""
    V = model.vertex_count
    read = (model.rest.nbytes  # positions in
            + 4 * V * 4  # L, heat_step, L0, vertex_block
            + model.meltability.nbytes + model.fan_ptr.nbytes
            + model.fan_a.nbytes + model.fan_c.nbytes)
    write = model.rest.nbytes + 4 * V  # positions out, L
    return read, write


def bench_kernel(name, rest_mesh, *, repeats=3, log=print, mid_bake=False) -> dict:
    """Kernel step against the NumPy oracle and the bandwidth floor: every vertex BURNING (the
    worst case), or with ``mid_bake`` the state half way through a default wood bake. Blocks
    are off here (the oracle's step has none); bench_blocks measures what they add."""
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset
    from burnbake.tools.oracles.steps import reference_step

    backend = CpuBackend()
    overrides = ["refine.max_edge=null", "heat.spread=single", "structure.enabled=false",
                 "particles.fire.count=0", "particles.smoke.count=0"]
    if not mid_bake:
        overrides += ["burn.burn_time=10000", "burn.ignition_delay=0"]
    preset = load_preset("wood", overrides)
    model, sim = prepare(rest_mesh, preset, backend, fps=24.0, substeps=2, seed=0)
    state = sim.state
    if mid_bake:
        put_mid_bake(model, state)
    else:
        state.heat_step[:] = 0  # everything inside the boundary and burning from step 1
    burning = float(np.mean(sim.burning_mask()))
    V = model.vertex_count
    log(f"bench {name}: {V:,} vertices, {model.face_count:,} triangles, {burning:.0%} burning")
    n = state.step
    L_saved = state.L.copy()

    def reset():
        # the same step every time, so a repeated measurement does not drift into a burnt mesh
        state.step = n
        np.copyto(state.L, L_saved)

    # one step a call, the reset before it untimed
    t_step = kernel_seconds(lambda: backend.step(model, state), reset, repeats)
    state.step = n
    t_ref = best_seconds(lambda: reference_step(model, state.pos, state.L, state.heat_step, n,
                                         state.drop),
                  1 if V > 200_000 else repeats, min_seconds=0.0)
    read, write = _step_bytes(model)
    ratio = max(1, int(round(read / write)))
    src = np.ones(write // 4 * ratio, np.float32)
    dst = np.empty(write // 4, np.float32)
    t_floor = best_seconds(lambda: _floor_kernel(src, dst, ratio), repeats)
    return {
        "case": name, "vertices": V, "triangles": model.face_count, "burning": burning,
        "step_ms": t_step * 1e3, "steps_per_s": 1.0 / t_step,
        "vertex_updates_per_s": V / t_step,
        "numpy_step_ms": t_ref * 1e3, "vs_numpy": t_ref / t_step,
        "floor_ms": t_floor * 1e3, "bytes_per_step": read + write,
        "vs_floor": t_step / t_floor,
    }


def bench_blocks(name, rest_mesh, *, repeats=3, log=print) -> dict:
    """Steps/s and frame-output time half way through a default wood bake, blocks off and on
    (particles off in both: bench_scene measures them).

    On: the blocks' counts, turns and removal test every step (MODEL §5–6), and the skinning
    onto the split output mesh every frame. The state is reset before each timed step, so
    every repeat sees the same vertices burn out.
    """
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset

    backend = CpuBackend()
    out = {"case": name}
    for label, on in (("off", False), ("on", True)):
        preset = load_preset("wood", ["refine.max_edge=null", "heat.spread=single",
                                      "particles.fire.count=0", "particles.smoke.count=0",
                                      f"structure.enabled={'true' if on else 'false'}"])
        model, sim = prepare(rest_mesh, preset, backend, fps=24.0, substeps=2, seed=0)
        state = sim.state
        put_mid_bake(model, state)
        n = state.step
        saved = state_arrays(state)

        def reset():
            state.step = n
            for k, a in saved.items():
                np.copyto(getattr(state, k), a)

        t_step = kernel_seconds(lambda: backend.step(model, state), reset, repeats)
        reset()
        backend.step(model, state, 8)  # a few steps in, so some blocks have turned
        t_frame = best_seconds(sim.outputs, repeats)
        out[f"step_ms_{label}"] = t_step * 1e3
        out[f"frame_ms_{label}"] = t_frame * 1e3
        out["vertices"] = model.vertex_count
        if on:
            out["blocks"] = model.block_count
            out["output_vertices"] = model.topology.vertex_count
    out["step_overhead"] = out["step_ms_on"] / out["step_ms_off"] - 1.0
    log(f"bench blocks {name}: {out['step_ms_off']:.3f} ms off, {out['step_ms_on']:.3f} ms on")
    return out
