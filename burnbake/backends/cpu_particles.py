"""CPU launchers of the particle physics (MODEL §8): ``prange`` loops over pool slots.

``particles_step`` runs one step of both pools and takes arrays and scalars only, so the
backend's fused per-step loop can call it after the vertex and block passes of the same step. Each
kernel runs per-slot functions from burnbake.physics.particles for every slot i, the way a CUDA
launcher will: weights_kernel emission_weights per block, fire_kernel move_slot and fire_slot,
smoke_kernel move_slot and handoff_slot, smolder_kernel smolder_slot, the frame kernels the
looks. Each prange region costs a few µs of
launch on the CPU, so consecutive functions of one slot share one.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from burnbake.physics.jit import FASTMATH
from burnbake.physics.particles import (birth_chances, block_prefix, emission_weights, fire_look,
                                 fire_slot, handoff_slot, move_slot, smoke_look, smolder_slot)

# No NRT in the kernels: they and the physics they call allocate nothing (CUDA device code
# can't), and with NRT every call that passes arrays (a respawn's spawn_particle passes 23)
# costs two atomic reference counts per array on each side, contended across threads
_JIT = dict(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH,
            _nrt=False)
# the driver of both pools is sequential itself (prefix sums, allocated: NRT); its kernels run
# the prange loops
_SERIAL = dict(_JIT, parallel=False, _nrt=True)


@numba.njit(**_JIT)
def weights_kernel(n, member_ptr, members, heat_step, L, L0, delay, cooldown, weight,
                   fire_weight, smoke_weight):
    for b in prange(fire_weight.shape[0]):
        emission_weights(b, n, member_ptr, members, heat_step, L, L0, delay, cooldown, weight,
                         fire_weight, smoke_weight)


@numba.njit(**_JIT)
def fire_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup,
                dims, to_grid, mats, site, weight, chance, sdf, sdims, to_voxel, voxel_block,
                voxel_vertex, removed_step, clear):
    # move_slot then fire_slot per slot: both read and write slot i alone
    for i in prange(pos.shape[0]):
        move_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                  to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup, dims,
                  to_grid, rest, vpos, voxel_vertex, clear)
        fire_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                  member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                  lookup, dims, to_grid, mats, site, weight, chance)


@numba.njit(**_JIT)
def smoke_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                 to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup, dims,
                 to_grid, ids, fire_pos, fire_vel, fire_death, fire_params, rest, vpos,
                 voxel_vertex, clear):
    # move_slot then handoff_slot per slot (handoff reads the fire pool, complete by now)
    for q in prange(pos.shape[0]):
        move_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                  to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup, dims,
                  to_grid, rest, vpos, voxel_vertex, clear)
        handoff_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                     to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup,
                     dims, to_grid, ids, fire_pos, fire_vel, fire_death, fire_params)


@numba.njit(**_JIT)
def smolder_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                   member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, site, weight, chance):
    # a pass of its own: smoulder respawns only slots that handoff_slot left dead (a third
    # function in smoke_kernel would have no launcher whose arguments start with its own, which
    # tests/test_cuda_ptx.py needs to type it)
    for q in prange(pos.shape[0]):
        smolder_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                     member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                     lookup, dims, to_grid, mats, site, weight, chance)


@numba.njit(**_SERIAL)
def particles_step(n, fire_pos, fire_vel, fire_age, fire_life, fire_ids, fire_alive,
                   fire_death, fire_site, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_ids,
                   smoke_alive, smoke_death, smoke_site, fire_params, smoke_params, member_ptr,
                   members, rest, pos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup, dims,
                   to_grid, mats, delay, cooldown, seed, up, weight, sdf, sdims, to_voxel,
                   voxel_block, voxel_vertex, removed_step, fire_clear, smoke_clear):
    """Step n (≥ 1) of both pools, after the vertex pass (and the blocks' turns and removal)
    of step n.

    pos (V, 3) float32 and L the vertices after step n; mats (B, 3, 4) float64 the current
    block transforms; weight (V,) int32 area weights; sdf, sdims, to_voxel, voxel_block,
    voxel_vertex the interior (burnbake.model.interior); removed_step (B,) int32; fire_clear,
    smoke_clear (F,), (S,) float32 the slots' clearances (physics.inside). Pool and scene arrays as
    physics.particles.fire_slot documents them; dt, the densities, the area unit, the skinning
    and the delay and cooldown (the same as `delay`, `cooldown` here) are in the params. The
    births: density · burning area flames over a lifetime (a second's worth times dt),
    smolder_rate · cooling area puffs a second, shared among the dead slots.
    """
    nb = member_ptr.shape[0] - 1
    fire_weight = np.empty(nb, np.int64)
    smoke_weight = np.empty(nb, np.int64)
    weights_kernel(n, member_ptr, members, heat_step, L, L0, delay, cooldown, weight,
                   fire_weight, smoke_weight)
    fire_prefix = np.empty(nb + 1, np.int64)
    smoke_prefix = np.empty(nb + 1, np.int64)
    fire_total = block_prefix(fire_weight, fire_prefix)
    smoke_total = block_prefix(smoke_weight, smoke_prefix)
    fire_dead = 0
    for i in range(fire_alive.shape[0]):
        fire_dead += fire_alive[i] == 0
    smoke_dead = 0
    for q in range(smoke_alive.shape[0]):
        smoke_dead += smoke_alive[q] == 0
    fire_chance, smoke_chance = birth_chances(fire_total, smoke_total, fire_dead, smoke_dead,
                                              fire_params, smoke_params)
    fire_kernel(n, fire_pos, fire_vel, fire_age, fire_life, fire_alive, fire_death, fire_params,
                seed, up, fire_ids, fire_prefix, member_ptr, members, rest, pos, L, heat_step, L0,
                fan_ptr, fan_a, fan_c, lookup, dims, to_grid, mats, fire_site, weight,
                fire_chance, sdf, sdims, to_voxel, voxel_block, voxel_vertex, removed_step,
                fire_clear)
    # after the whole fire pool: smoke reads which flames died in this step
    smoke_kernel(n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive, smoke_death,
                 smoke_params, seed, up, sdf, sdims, to_voxel, voxel_block, removed_step, mats,
                 smoke_site, L, heat_step, L0, lookup, dims, to_grid, smoke_ids, fire_pos,
                 fire_vel, fire_death, fire_params, rest, pos, voxel_vertex, smoke_clear)
    smolder_kernel(n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive, smoke_death,
                   smoke_params, seed, up, smoke_ids, smoke_prefix, member_ptr, members, rest,
                   pos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup, dims, to_grid, mats,
                   smoke_site, weight, smoke_chance)


@numba.njit(**_JIT)
def fire_frame_kernel(vel, age, life, alive, params, ramp, up, velocities, scales,
                      orientations, temperature, colors, emission):
    for i in prange(vel.shape[0]):
        fire_look(i, vel, age, life, alive, params, ramp, up, velocities, scales, orientations,
                  temperature, colors, emission)


@numba.njit(**_JIT)
def smoke_frame_kernel(vel, age, life, alive, params, velocities, scales, opacity, colors):
    for i in prange(vel.shape[0]):
        smoke_look(i, vel, age, life, alive, params, velocities, scales, opacity, colors)
