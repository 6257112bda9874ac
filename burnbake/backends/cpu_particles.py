"""CPU launchers of the particle physics (MODEL §8): ``prange`` loops over pool slots.

``particles_step`` runs one step of both pools and takes arrays and scalars only, so the
backend's fused per-step loop can call it after the blocks' tally of the same step. Each
kernel runs per-slot functions from burnbake.physics.particles for every slot i, the way a CUDA
launcher will: fire_kernel move_slot and fire_slot, smoke_kernel move_slot and handoff_slot,
smolder_kernel smolder_slot, the frame kernels the looks. Each prange region costs a few µs of
launch on the CPU, so consecutive functions of one slot share one.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from ..jit import FASTMATH
from ..physics.particles import (block_prefix, fire_look, fire_slot, handoff_slot, move_slot,
                                 smoke_look, smolder_slot)

# No NRT in the kernels: they and the physics they call allocate nothing (CUDA device code
# can't), and with NRT every call that passes arrays (a respawn's spawn_particle passes 23)
# costs two atomic reference counts per array on each side, contended across threads
_JIT = dict(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH,
            _nrt=False)
# the driver of both pools is sequential itself (prefix sums, allocated: NRT); its kernels run
# the prange loops
_SERIAL = dict(_JIT, parallel=False, _nrt=True)


@numba.njit(**_JIT)
def fire_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup,
                dims, to_grid, mats, delay, rigid):
    # move_slot then fire_slot per slot: both read and write slot i alone
    for i in prange(pos.shape[0]):
        move_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up)
        fire_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                  member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                  lookup, dims, to_grid, mats, delay, rigid)


@numba.njit(**_JIT)
def smoke_kernel(n, pos, vel, age, life, alive, death_step, params, seed, ids, fire_pos,
                 fire_vel, fire_death, fire_params, up):
    # move_slot then handoff_slot per slot (handoff reads the fire pool, complete by now)
    for q in prange(pos.shape[0]):
        move_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up)
        handoff_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, ids, fire_pos,
                     fire_vel, fire_death, fire_params)


@numba.njit(**_JIT)
def smolder_kernel(n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                   member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, delay, cooldown, rigid):
    # a pass of its own: smoulder respawns only slots that handoff_slot left dead (a third
    # function in smoke_kernel would have no launcher whose arguments start with its own, which
    # tests/test_cuda_ptx.py needs to type it)
    for q in prange(pos.shape[0]):
        smolder_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                     member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                     lookup, dims, to_grid, mats, delay, cooldown, rigid)


@numba.njit(**_SERIAL)
def particles_step(n, fire_pos, fire_vel, fire_age, fire_life, fire_ids, fire_alive,
                   fire_death, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_ids,
                   smoke_alive, smoke_death, fire_params, smoke_params, burning, smolder,
                   member_ptr, members, rest, pos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, delay, cooldown, rigid, seed, up):
    """Step n (≥ 1) of both pools, after the vertex pass and the blocks' tally of step n.

    burning, smolder (B,) int32: the tally's counts for step n + 1; pos (V, 3) float32 and L
    the vertices after step n; mats (B, 3, 4) float64 the current block transforms. Pool and
    scene arrays as physics.particles.fire_slot documents them; dt is in the params.
    """
    nb = burning.shape[0]
    fire_prefix = np.empty(nb + 1, np.int64)
    smoke_prefix = np.empty(nb + 1, np.int64)
    burning_total = block_prefix(burning, fire_prefix)
    block_prefix(smolder, smoke_prefix)
    if burning_total == 0:
        smoke_prefix[:] = 0  # nothing emits once nothing burns, smouldering embers included
    fire_kernel(n, fire_pos, fire_vel, fire_age, fire_life, fire_alive, fire_death, fire_params,
                seed, up, fire_ids, fire_prefix, member_ptr, members, rest, pos, L, heat_step,
                L0, fan_ptr, fan_a, fan_c, lookup, dims, to_grid, mats, delay, rigid)
    # after the whole fire pool: smoke reads which flames died in this step
    smoke_kernel(n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive, smoke_death,
                 smoke_params, seed, smoke_ids, fire_pos, fire_vel, fire_death, fire_params, up)
    smolder_kernel(n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive, smoke_death,
                   smoke_params, seed, up, smoke_ids, smoke_prefix, member_ptr, members, rest,
                   pos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup, dims, to_grid, mats,
                   delay, cooldown, rigid)


@numba.njit(**_JIT)
def fire_frame_kernel(vel, age, life, alive, params, velocities, scales, temperature, colors):
    for i in prange(vel.shape[0]):
        fire_look(i, vel, age, life, alive, params, velocities, scales, temperature, colors)


@numba.njit(**_JIT)
def smoke_frame_kernel(vel, age, life, alive, params, velocities, scales, opacity, colors):
    for i in prange(vel.shape[0]):
        smoke_look(i, vel, age, life, alive, params, velocities, scales, opacity, colors)
