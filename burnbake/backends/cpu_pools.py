"""The pools' host calls on the CPU (MODEL §8): one step of both pools outside a fused loop, and
a frame's outputs. The kernels are burnbake.backends.cpu_particles'; the pools and their
parameters are burnbake.model.particles'.
"""

from __future__ import annotations

import numpy as np

from burnbake.backends import twins
from burnbake.backends.cpu_particles import (fire_frame_kernel, particles_step,
                                             smoke_frame_kernel)
from burnbake.model.particles import ParticleParams, ParticlePools, interior_arrays, pool_frame


def step_particles(pools: ParticlePools, params: ParticleParams, n: int, *, member_ptr,
                   members, rest, pos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup, dims,
                   to_grid, mats, delay, cooldown, seed, up, weight, interior,
                   removed_step) -> None:
    """Step n (≥ 1) of both pools on the CPU, in place; the arguments as particles_step's
    (interior: a burnbake.model.interior.Interior, or None for no interior test)."""
    if n < 1:
        raise ValueError(f"particle steps are numbered from 1, got {n}")
    particles_step(int(n), *pools.arrays(), params.fire, params.smoke, member_ptr, members,
                   rest, pos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup, dims, to_grid,
                   mats, int(delay), int(cooldown), int(seed), int(up), weight,
                   *interior_arrays(interior), removed_step, *pools.clears())


def particle_frame(pools: ParticlePools, params: ParticleParams, n: int, ramp, up: int = 1):
    """(fire, smoke) outputs of the pools at step n, each None when its pool has no slots.

    fire: positions (F, 3) float32, velocities (F, 3) float32 units/s, scales (F, 3) float32
    (width, height, width of the flame prototype, which stands along +Y), orientations (F, 4)
    float32 unit quaternions (i, j, k, real) turning it onto the velocity, ids (F,) int64,
    invisible_ids (K,) int64 (the dead slots' ids), temperature (F,) float32, emission (F, 3)
    float32 linear HDR (ramp (R, 3) float32, the flame ramp, at the temperature), colors (F, 3)
    float32 its hue. smoke: positions, velocities, scales (S,) float32 diameters, ids,
    invisible_ids, opacity (S,) float32 and colors. Arrays are fresh copies (a writer thread may
    hold them). The looks depend on age, life and velocity only, so n is not read; it names the
    step the outputs belong to. up: the axis a still flame stands along.
    """
    fire = smoke = None
    pool, p = pools.fire, params.fire
    F = pool.count
    if F:
        looks = dict(velocities=np.empty((F, 3), np.float32), scales=np.empty((F, 3), np.float32),
                     orientations=np.empty((F, 4), np.float32),
                     temperature=np.empty(F, np.float32), colors=np.empty((F, 3), np.float32),
                     emission=np.empty((F, 3), np.float32))
        kernel = twins.pick(fire_frame_kernel, F)  # a few thousand slots: one thread (twins)
        kernel(pool.vel, pool.age, pool.life, pool.alive, p, np.ascontiguousarray(ramp, np.float32),
               int(up), looks["velocities"], looks["scales"], looks["orientations"],
               looks["temperature"], looks["colors"], looks["emission"])
        fire = pool_frame(pool.pos.copy(), pool.ids.copy(), pool.alive, looks)
    pool, p = pools.smoke, params.smoke
    S = pool.count
    if S:
        looks = dict(velocities=np.empty((S, 3), np.float32), scales=np.empty(S, np.float32),
                     opacity=np.empty(S, np.float32), colors=np.empty((S, 3), np.float32))
        kernel = twins.pick(smoke_frame_kernel, S)
        kernel(pool.vel, pool.age, pool.life, pool.alive, p, looks["velocities"],
               looks["scales"], looks["opacity"], looks["colors"])
        smoke = pool_frame(pool.pos.copy(), pool.ids.copy(), pool.alive, looks)
    return fire, smoke
