"""CUDA launchers of the particle physics (MODEL §8): grid-stride twins of cpu_particles.py.

The same per-slot functions as the CPU kernels, compiled for the GPU by ``jit.cuda_device``.
``particles_step`` is the host driver of one step of both pools on a stream (the staged step
loop; the fused cuda.steps_kernel runs the same passes between grid syncs). The step's birth
chances come from sums over blocks and slots: the emitting weights per block and the dead
slots per chunk are parallel passes (each thread writes its own element, no atomics), their
prefix and totals one thread on the device (birth_pass), never a copy to the host. The chances
then stay on the device: the CUDA fire_kernel and smolder_kernel read ``chance`` as a (1,)
float64 device array where the CPU twins take the number.
"""

from __future__ import annotations

from numba import cuda

from burnbake.physics.jit import cuda_device
from burnbake.physics import particles as _particles

block_prefix = cuda_device(_particles.block_prefix)
birth_chances = cuda_device(_particles.birth_chances)
emission_weights = cuda_device(_particles.emission_weights)
move_slot = cuda_device(_particles.move_slot)
fire_slot = cuda_device(_particles.fire_slot)
handoff_slot = cuda_device(_particles.handoff_slot)
smolder_slot = cuda_device(_particles.smolder_slot)
fire_look = cuda_device(_particles.fire_look)
smoke_look = cuda_device(_particles.smoke_look)

_JIT = dict(cache=True)


@cuda.jit(device=True)
def dead_chunk(c, alive, dead):
    """dead[c] ← how many slots of chunk c are dead (alive (N,) uint8 cut into dead.shape[0]
    chunks of ⌈N / chunks⌉ slots): the CPU particles_step's count, a chunk per thread."""
    chunks = dead.shape[0]
    size = (alive.shape[0] + chunks - 1) // chunks
    count = 0
    for i in range(c * size, min((c + 1) * size, alive.shape[0])):
        if alive[i] == 0:
            count += 1
    dead[c] = count


@cuda.jit(device=True)
def birth_pass(fire_emitting, smoke_emitting, fire_prefix, smoke_prefix, fire_dead, smoke_dead,
               fire_params, smoke_params, fire_chance, smoke_chance):
    """The step's emission prefix sums (B+1,) int64 over the blocks' emitting weights (B,)
    int64 and its birth chances ((1,) float64 each) from the dead slots' chunk counts (int32),
    as the CPU particles_step works them out. One thread."""
    fire_total = block_prefix(fire_emitting, fire_prefix)
    smoke_total = block_prefix(smoke_emitting, smoke_prefix)
    fd = 0
    for c in range(fire_dead.shape[0]):
        fd += fire_dead[c]
    sd = 0
    for c in range(smoke_dead.shape[0]):
        sd += smoke_dead[c]
    fc, sc = birth_chances(fire_total, smoke_total, fd, sd, fire_params, smoke_params)
    fire_chance[0] = fc
    smoke_chance[0] = sc


@cuda.jit(**_JIT)
def weights_kernel(n, member_ptr, members, heat_step, L, L0, delay, cooldown, weight,
                   fire_weight, smoke_weight):
    for b in range(cuda.grid(1), fire_weight.shape[0], cuda.gridsize(1)):
        emission_weights(b, n, member_ptr, members, heat_step, L, L0, delay, cooldown, weight,
                         fire_weight, smoke_weight)


@cuda.jit(**_JIT)
def dead_kernel(fire_alive, smoke_alive, fire_dead, smoke_dead):
    for c in range(cuda.grid(1), max(fire_dead.shape[0], smoke_dead.shape[0]),
                   cuda.gridsize(1)):
        if c < fire_dead.shape[0]:
            dead_chunk(c, fire_alive, fire_dead)
        if c < smoke_dead.shape[0]:
            dead_chunk(c, smoke_alive, smoke_dead)


@cuda.jit(**_JIT)
def prefix_kernel(fire_emitting, smoke_emitting, fire_prefix, smoke_prefix, fire_dead,
                  smoke_dead, fire_params, smoke_params, fire_chance, smoke_chance):
    if cuda.grid(1) == 0:
        birth_pass(fire_emitting, smoke_emitting, fire_prefix, smoke_prefix, fire_dead,
                   smoke_dead, fire_params, smoke_params, fire_chance, smoke_chance)


@cuda.jit(**_JIT)
def fire_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup,
                dims, to_grid, mats, site, weight, chance, sdf, sdims, to_voxel, voxel_block,
                voxel_vertex, removed_step, clear):
    c = chance[0]  # (1,) on the device (birth_pass)
    for i in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        move_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                  to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup, dims,
                  to_grid, rest, vpos, voxel_vertex, clear)
        fire_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                  member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                  lookup, dims, to_grid, mats, site, weight, c)


@cuda.jit(**_JIT)
def smoke_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                 to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup, dims,
                 to_grid, ids, fire_pos, fire_vel, fire_death, fire_params, rest, vpos,
                 voxel_vertex, clear):
    for q in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        move_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                  to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup, dims,
                  to_grid, rest, vpos, voxel_vertex, clear)
        handoff_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                     to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup,
                     dims, to_grid, ids, fire_pos, fire_vel, fire_death, fire_params)


@cuda.jit(**_JIT)
def smolder_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                   member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, site, weight, chance):
    c = chance[0]  # (1,) on the device (birth_pass)
    for q in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        smolder_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                     member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                     lookup, dims, to_grid, mats, site, weight, c)


def particles_step(launch, n, fire_pos, fire_vel, fire_age, fire_life, fire_ids, fire_alive,
                   fire_death, fire_site, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_ids,
                   smoke_alive, smoke_death, smoke_site, fire_params, smoke_params, member_ptr,
                   members, rest, pos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup, dims,
                   to_grid, mats, delay, cooldown, seed, up, weight, sdf, sdims, to_voxel,
                   voxel_block, voxel_vertex, removed_step, fire_emitting, smoke_emitting, fire_prefix,
                   smoke_prefix, fire_dead, smoke_dead, fire_chance, smoke_chance, fire_clear,
                   smoke_clear):
    """Step n of both pools: the CPU particles_step's arguments but the clearances (device
    arrays) after ``launch(kernel, elements)`` (cuda_backend's: a configured kernel on the
    bake's stream), then the scratch: the blocks' emitting weights (B,) int64 and prefix sums
    (B+1,) int64, the dead slots per chunk (int32) and the birth chances (1,) float64, per
    pool; then the clearances (F,), (S,) float32. Only
    enqueues: nothing here waits for the GPU."""
    nb = member_ptr.shape[0] - 1
    launch(weights_kernel, nb)(n, member_ptr, members, heat_step, L, L0, delay, cooldown, weight,
                               fire_emitting, smoke_emitting)
    launch(dead_kernel, max(fire_dead.shape[0], smoke_dead.shape[0]))(
        fire_alive, smoke_alive, fire_dead, smoke_dead)
    launch(prefix_kernel, 1)(fire_emitting, smoke_emitting, fire_prefix, smoke_prefix,
                             fire_dead, smoke_dead, fire_params, smoke_params, fire_chance,
                             smoke_chance)
    launch(fire_kernel, fire_pos.shape[0])(
        n, fire_pos, fire_vel, fire_age, fire_life, fire_alive, fire_death, fire_params, seed,
        up, fire_ids, fire_prefix, member_ptr, members, rest, pos, L, heat_step, L0, fan_ptr,
        fan_a, fan_c, lookup, dims, to_grid, mats, fire_site, weight, fire_chance, sdf, sdims,
        to_voxel, voxel_block, voxel_vertex, removed_step, fire_clear)
    launch(smoke_kernel, smoke_pos.shape[0])(
        n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive, smoke_death, smoke_params,
        seed, up, sdf, sdims, to_voxel, voxel_block, removed_step, mats, smoke_site, L,
        heat_step, L0, lookup, dims, to_grid, smoke_ids, fire_pos, fire_vel, fire_death,
        fire_params, rest, pos, voxel_vertex, smoke_clear)
    launch(smolder_kernel, smoke_pos.shape[0])(
        n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive, smoke_death, smoke_params,
        seed, up, smoke_ids, smoke_prefix, member_ptr, members, rest, pos, L, heat_step, L0,
        fan_ptr, fan_a, fan_c, lookup, dims, to_grid, mats, smoke_site, weight, smoke_chance)


@cuda.jit(**_JIT)
def fire_frame_kernel(vel, age, life, alive, params, ramp, up, velocities, scales,
                      orientations, temperature, colors, emission):
    for i in range(cuda.grid(1), vel.shape[0], cuda.gridsize(1)):
        fire_look(i, vel, age, life, alive, params, ramp, up, velocities, scales, orientations,
                  temperature, colors, emission)


@cuda.jit(**_JIT)
def smoke_frame_kernel(vel, age, life, alive, params, velocities, scales, opacity, colors):
    for i in range(cuda.grid(1), vel.shape[0], cuda.gridsize(1)):
        smoke_look(i, vel, age, life, alive, params, velocities, scales, opacity, colors)
