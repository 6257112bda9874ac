"""CUDA launchers of the particle physics (MODEL §8): grid-stride twins of cpu_particles.py.

The same per-slot functions as the CPU kernels, compiled for the GPU by ``jit.cuda_device``.
``particles_step`` is the host driver of one step of both pools on a stream (the staged step
loop; the fused cuda.steps_kernel runs the same passes between grid syncs). The prefix sums
over blocks are sequential and tiny: one thread on the device, never a copy to the host.
"""

from __future__ import annotations

from numba import cuda

from ..jit import cuda_device
from ..physics import particles as _particles

block_prefix = cuda_device(_particles.block_prefix)
move_slot = cuda_device(_particles.move_slot)
fire_slot = cuda_device(_particles.fire_slot)
handoff_slot = cuda_device(_particles.handoff_slot)
smolder_slot = cuda_device(_particles.smolder_slot)
fire_look = cuda_device(_particles.fire_look)
smoke_look = cuda_device(_particles.smoke_look)

_JIT = dict(cache=True)


@cuda.jit(device=True)
def emission_prefix(burning, smolder, fire_prefix, smoke_prefix):
    """fire_prefix, smoke_prefix (B+1,) int64 ← the running sums of the tally's burning and
    smolder (B,) int32 counts; smoke's all zero once nothing burns (the CPU particles_step's
    rule: nothing emits then, smouldering embers included). One thread."""
    burning_total = block_prefix(burning, fire_prefix)
    block_prefix(smolder, smoke_prefix)
    if burning_total == 0:
        for b in range(smoke_prefix.shape[0]):
            smoke_prefix[b] = 0


@cuda.jit(**_JIT)
def prefix_kernel(burning, smolder, fire_prefix, smoke_prefix):
    if cuda.grid(1) == 0:
        emission_prefix(burning, smolder, fire_prefix, smoke_prefix)


@cuda.jit(**_JIT)
def fire_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup,
                dims, to_grid, mats, delay, rigid):
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        move_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up)
        fire_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                  member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                  lookup, dims, to_grid, mats, delay, rigid)


@cuda.jit(**_JIT)
def smoke_kernel(n, pos, vel, age, life, alive, death_step, params, seed, ids, fire_pos,
                 fire_vel, fire_death, fire_params, up):
    for q in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        move_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up)
        handoff_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, ids, fire_pos,
                     fire_vel, fire_death, fire_params)


@cuda.jit(**_JIT)
def smolder_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                   member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, delay, cooldown, rigid):
    for q in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        smolder_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                     member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                     lookup, dims, to_grid, mats, delay, cooldown, rigid)


def particles_step(launch, n, fire_pos, fire_vel, fire_age, fire_life, fire_ids, fire_alive,
                   fire_death, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_ids,
                   smoke_alive, smoke_death, fire_params, smoke_params, burning, smolder,
                   member_ptr, members, rest, pos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, delay, cooldown, rigid, seed, up, fire_prefix,
                   smoke_prefix):
    """Step n of both pools: the CPU particles_step's arguments (device arrays) after
    ``launch(kernel, elements)`` (cuda_backend's: a configured kernel on the bake's stream),
    and the prefix sums' scratch. Only enqueues: nothing here waits for the GPU."""
    launch(prefix_kernel, 1)(burning, smolder, fire_prefix, smoke_prefix)
    launch(fire_kernel, fire_pos.shape[0])(
        n, fire_pos, fire_vel, fire_age, fire_life, fire_alive, fire_death, fire_params, seed,
        up, fire_ids, fire_prefix, member_ptr, members, rest, pos, L, heat_step, L0, fan_ptr,
        fan_a, fan_c, lookup, dims, to_grid, mats, delay, rigid)
    launch(smoke_kernel, smoke_pos.shape[0])(
        n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive, smoke_death, smoke_params,
        seed, smoke_ids, fire_pos, fire_vel, fire_death, fire_params, up)
    launch(smolder_kernel, smoke_pos.shape[0])(
        n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive, smoke_death, smoke_params,
        seed, up, smoke_ids, smoke_prefix, member_ptr, members, rest, pos, L, heat_step, L0,
        fan_ptr, fan_a, fan_c, lookup, dims, to_grid, mats, delay, cooldown, rigid)


@cuda.jit(**_JIT)
def fire_frame_kernel(vel, age, life, alive, params, velocities, scales, temperature, colors):
    for i in range(cuda.grid(1), vel.shape[0], cuda.gridsize(1)):
        fire_look(i, vel, age, life, alive, params, velocities, scales, temperature, colors)


@cuda.jit(**_JIT)
def smoke_frame_kernel(vel, age, life, alive, params, velocities, scales, opacity, colors):
    for i in range(cuda.grid(1), vel.shape[0], cuda.gridsize(1)):
        smoke_look(i, vel, age, life, alive, params, velocities, scales, opacity, colors)
