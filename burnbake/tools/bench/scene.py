"""The paper's scene (each stage on its own, the whole step, the look's share) and support."""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from burnbake.physics.inside import keep_outside
from burnbake.physics.pool import DT as P_DT
from burnbake.tools.bench.common import best_seconds, kernel_seconds, state_arrays


def stage_times(backend, model, state, restore, time_ms) -> dict:
    """Milliseconds of one step's stages, each on its own from the state the earlier ones leave
    (vertices_ms, blocks_ms, particles_ms, their sum stages_ms), and of the whole step
    (step_ms), each timed by time_ms(fn, before) from restore()'s state: the CPU's and the CUDA
    bench's split of the paper's scene."""
    stages = [("vertices", backend.vertex_stage), ("blocks", backend.blocks_stage),
              ("particles", backend.particles_stage)]
    out = {}
    for i, (label, stage) in enumerate(stages):
        def before(earlier=stages[:i]):
            restore()
            for _, run in earlier:
                run(model, state)

        out[f"{label}_ms"] = time_ms(lambda: stage(model, state), before)
    out["stages_ms"] = sum(out[f"{label}_ms"] for label, _ in stages)
    out["step_ms"] = time_ms(lambda: backend.step(model, state), restore)
    return out


def bench_scene(name, rest_mesh, *, steps_in: int = 120, repeats=5, log=print) -> dict:
    """The paper's scene: a wood bake of ``rest_mesh`` ignited at its base, ``steps_in`` steps
    in (the bunny: ~60% of it burning, the pools full). Each stage's kernels are timed on their
    own from the same saved state (the stages before it run untimed first): vertices (heat,
    burn, internal deformation), blocks (tally, turns, removal), particles (block transforms,
    3000 fire and 1800 smoke); then the whole fused step, also timed directly.
    """
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset

    backend = CpuBackend()
    model, sim = prepare(rest_mesh, load_preset("wood", ["refine.max_edge=null"]), backend,
                         fps=24.0, substeps=2, seed=0)
    sim.advance(steps_in)
    state = sim.state
    saved = state_arrays(state)
    pools = state.pools.copy()
    n = state.step

    def restore():
        for k, a in saved.items():
            np.copyto(getattr(state, k), a)
        for a, b in zip(state.pools.arrays() + state.pools.clears(),
                        pools.arrays() + pools.clears()):
            np.copyto(a, b)
        state.step = n

    out = {"case": name, "steps_in": steps_in}
    out.update(stage_times(backend, model, state, restore,
                           lambda fn, before: kernel_seconds(fn, before, repeats) * 1e3))
    restore()
    out["fire_live"] = int(pools.fire.alive.sum())
    out["smoke_live"] = int(pools.smoke.alive.sum())
    out["fire_count"] = model.particles.fire_count
    out["smoke_count"] = model.particles.smoke_count
    out["vertices"] = model.vertex_count
    out["triangles"] = model.face_count
    out["burning"] = float(np.mean(sim.burning_mask()))
    out["frame_ms"] = best_seconds(sim.outputs, repeats) * 1e3
    out.update(_look_costs(model, sim, backend, repeats))
    out["steps_per_s"] = 1e3 / out["step_ms"]
    log(f"bench scene {name}: {out['step_ms']:.3f} ms a whole step")
    return out


@numba.njit(parallel=True, cache=True, nogil=True)
def _inside_kernel(n, pos, vel, alive, death, params, up, sdf, sdims, to_voxel, voxel_block,
                   removed_step, mats, lookup, dims, to_grid, rest, vpos, voxel_vertex, site,
                   clear):
    # the particles' inside test alone, over every live slot (as move_slot runs it for a slot
    # whose clearance has run out)
    for i in prange(pos.shape[0]):
        if alive[i]:
            keep_outside(i, n, pos, vel, alive, death, params, up, sdf, sdims, to_voxel,
                         voxel_block, removed_step, mats, lookup, dims, to_grid, rest, vpos,
                         voxel_vertex, site[i], clear)


def _look_costs(model, sim, backend, repeats) -> dict:
    """What the look's work costs (issue 9), in ms: per step, the particles' inside test (over
    both pools' live slots) and the emitting-area pass; per frame, the surface's albedo and
    glow (the welded frame pass), the creased normals (the output pass) and the flames'
    shapes and glow (particle_frame)."""
    from burnbake.backends.cpu_particles import weights_kernel
    from burnbake.model.build import FrameOutputs
    from burnbake.backends.cpu_pools import particle_frame
    from burnbake.model.particles import interior_arrays

    state, g = sim.state, model.blocks
    out = {}
    sdf, sdims, to_voxel, voxel_block, voxel_vertex = interior_arrays(model.interior)
    pools = [(p.pos.copy(), p.vel.copy(), p.alive.copy(), p.death_step.copy(), p.site, params)
             for p, params in ((state.pools.fire, model.particles.fire),
                               (state.pools.smoke, model.particles.smoke))]

    def inside():
        for pos, vel, alive, death, site, params in pools:
            _inside_kernel(state.step, pos, vel, alive, death, params, model.up, sdf, sdims,
                           to_voxel, voxel_block, state.removed_step, state.mats, g.lookup,
                           g.dims, g.to_grid, model.rest, state.pos, voxel_vertex, site,
                           np.zeros(len(pos), np.float32))

    out["inside_ms"] = best_seconds(inside, repeats) * 1e3
    # what the step itself tests: the live slots whose clearance outlasts their next move skip
    # it (MODEL §8's shortcut; the move taken as |v|·dt)
    live = skipped = 0
    for pool, params in ((state.pools.fire, model.particles.fire),
                         (state.pools.smoke, model.particles.smoke)):
        alive = pool.alive == 1
        move = np.linalg.norm(pool.vel, axis=1) * params[P_DT]
        live += int(alive.sum())
        skipped += int((alive & (pool.age > 0) & (pool.clear > move)).sum())
    out["inside_skipped"] = skipped / max(live, 1)
    fire_w = np.empty(g.count, np.int64)
    smoke_w = np.empty(g.count, np.int64)

    def weights():
        weights_kernel(state.step, g.member_ptr, g.members, state.heat_step, state.L, model.L0,
                       model.delay, model.cooldown, model.weight, fire_w, smoke_w)

    out["weights_ms"] = best_seconds(weights, repeats) * 1e3
    welded = FrameOutputs.empty(model.vertex_count)
    out["look_frame_ms"] = best_seconds(lambda: backend.frame(model, state, welded), repeats) * 1e3
    data = sim.outputs()
    out["normals_frame_ms"] = best_seconds(lambda: backend.output(model, welded, data.mesh),
                                    repeats) * 1e3
    out["flames_frame_ms"] = best_seconds(
        lambda: particle_frame(state.pools, model.particles, state.step, model.flame_ramp,
                               model.up), repeats) * 1e3
    return out


def bench_support(name, rest_mesh, *, frames_in: int = 110, repeats=5, log=print) -> dict:
    """What support (MODEL §5.6) costs late in a default wood bake, when the object has broken
    into pieces and some are falling: one whole step (particles off) with support on and, on
    the same state, off (the paper's blocks), each from the same saved state."""
    import dataclasses

    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset

    backend = CpuBackend()
    preset = load_preset("wood", ["particles.fire.count=0", "particles.smoke.count=0"])
    model, sim = prepare(rest_mesh, preset, backend, fps=24.0, substeps=preset.substeps, seed=0)
    sim.advance(frames_in * model.substeps)
    state = sim.state
    saved = state_arrays(state)
    n = state.step

    def restore():
        for k, a in saved.items():
            np.copyto(getattr(state, k), a)
        state.step = n

    out = {"case": name, "frames_in": frames_in, "vertices": model.vertex_count,
           "blocks": model.block_count, "pieces": int(state.piece.max()) + 1,
           "removed": int(state.removed().sum()), "broken": int((state.link == 0).sum() // 2)}
    centre = np.einsum("bij,bj->bi", state.mats[:, :, :3], model.blocks.midpoint)
    centre += state.mats[:, :, 3]
    speed = np.linalg.norm(state.body[:, 7:10] + np.cross(state.body[:, 10:13], centre), axis=1)
    out["moving"] = len(np.unique(state.piece[(speed > 1e-3 * model.diagonal)
                                              & (state.piece >= 0)]))
    for label, m in (("on", model), ("off", dataclasses.replace(model, support=False))):
        out[f"step_ms_{label}"] = kernel_seconds(lambda m=m: backend.step(m, state), restore,
                                               repeats) * 1e3
    restore()
    out["overhead"] = out["step_ms_on"] / out["step_ms_off"] - 1.0
    log(f"bench support {name}: {out['step_ms_on']:.3f} ms on, {out['step_ms_off']:.3f} off")
    return out
