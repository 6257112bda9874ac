"""Host side of the fire and smoke pools (MODEL §8): parameters, pool arrays, frame outputs.

Public API::

    ParticleParams.from_preset(preset, diagonal, dt) -> ParticleParams   # absolute units
    ParticlePools.empty(fire_count, smoke_count) -> ParticlePools
    ParticlePools.arrays() -> the 14 pool arrays in particles_step's order
    step_particles(pools, params, n, **scene)        # one step on the CPU (outside a fused loop)
    particle_frame(pools, params, n) -> (fire dict or None, smoke dict or None)

The physics is in burnbake.physics.particles, its CPU launchers in
burnbake.backends.cpu_particles. No pxr here: the dicts are what the USD writer takes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .physics import particles as P

# What particle_frame's dicts hold; both have positions, velocities, scales, ids, invisible_ids
# and colors, fire adds temperature and smoke opacity.
FIRE_KEYS = ("positions", "velocities", "scales", "ids", "invisible_ids", "temperature", "colors")
SMOKE_KEYS = ("positions", "velocities", "scales", "ids", "invisible_ids", "opacity", "colors")


def _pool_params(pool, wind, length: float, dt: float) -> np.ndarray:
    """(PARAM_COUNT,) float64 for one preset pool (Fire or Smoke) in absolute units."""
    p = np.zeros(P.PARAM_COUNT, np.float64)
    p[P.LIFETIME] = pool.lifetime
    p[P.JITTER] = pool.lifetime_jitter
    p[P.SIZE] = pool.size * length
    p[P.OFFSET] = pool.offset * length
    p[P.SPEED] = pool.speed * length
    p[P.BUOYANCY] = pool.buoyancy * length
    p[P.TURBULENCE] = pool.turbulence * length
    p[P.FREQUENCY] = pool.noise_frequency / length  # per D → per unit
    p[P.NOISE_SPEED] = pool.noise_speed
    p[P.DRAG] = pool.drag
    p[P.WIND_X:P.WIND_X + 3] = np.asarray(wind, np.float64) * length
    p[P.HANDOFF] = getattr(pool, "smoke_handoff", 0.0)
    p[P.GROWTH] = getattr(pool, "growth", 0.0)
    p[P.OPACITY] = getattr(pool, "opacity", 0.0)
    p[P.SMOLDER_RATE] = getattr(pool, "smolder_rate", 0.0)
    p[P.DT] = dt
    p[P.RESPAWN] = getattr(pool, "respawn", 0.0)
    return p


@dataclass(frozen=True, eq=False)  # arrays inside: compared and hashed by identity
class ParticleParams:
    """Resolved pool parameters. fire, smoke: (PARAM_COUNT,) float64 laid out as
    physics.particles' LIFETIME … DT, lengths in rest units; fire_count, smoke_count pool
    sizes; dt (s) the step (also params[DT])."""

    fire: np.ndarray
    smoke: np.ndarray
    fire_count: int
    smoke_count: int
    dt: float

    @classmethod
    def from_preset(cls, preset, diagonal: float, dt: float) -> "ParticleParams":
        """preset.particles with lengths, speeds and accelerations × D when preset.units is
        "relative" (noise frequencies, per D, ÷ D), as given when "absolute"."""
        length = float(diagonal) if preset.units == "relative" else 1.0
        cfg = preset.particles
        return cls(
            fire=_pool_params(cfg.fire, cfg.wind, length, dt),
            smoke=_pool_params(cfg.smoke, cfg.wind, length, dt),
            fire_count=int(cfg.fire.count),
            smoke_count=int(cfg.smoke.count),
            dt=float(dt),
        )


@dataclass
class Pool:
    """One pool, a struct of arrays over N slots (world units, seconds).

    pos, vel (N, 3) float32: position, velocity (units/s). age, life (N,) float32 s.
    ids (N,) int64: spawn_step·N + slot for a spawned particle (unique per spawn: a respawned
    slot gets a new id); a slot that never spawned has id = slot, which no spawn can take
    (spawn steps are ≥ 1). A dead slot keeps the id of its last particle. alive (N,) uint8.
    death_step (N,) int32: the step its last particle died in, −1 while alive or never spawned.
    A dead slot's arrays stay finite (its last particle's position, zeros if never spawned).
    """

    pos: np.ndarray
    vel: np.ndarray
    age: np.ndarray
    life: np.ndarray
    ids: np.ndarray
    alive: np.ndarray
    death_step: np.ndarray

    @classmethod
    def empty(cls, count: int) -> "Pool":
        return cls(
            pos=np.zeros((count, 3), np.float32),
            vel=np.zeros((count, 3), np.float32),
            age=np.zeros(count, np.float32),
            life=np.ones(count, np.float32),
            ids=np.arange(count, dtype=np.int64),
            alive=np.zeros(count, np.uint8),
            death_step=np.full(count, P.ALIVE_OR_NEW, np.int32),
        )

    @property
    def count(self) -> int:
        return len(self.ids)

    def arrays(self) -> tuple:
        return (self.pos, self.vel, self.age, self.life, self.ids, self.alive, self.death_step)

    def copy(self) -> "Pool":
        return Pool(*(a.copy() for a in self.arrays()))


@dataclass
class ParticlePools:
    """The fire and smoke pools (MODEL §8), part of the moving State."""

    fire: Pool
    smoke: Pool

    @classmethod
    def empty(cls, fire_count: int, smoke_count: int) -> "ParticlePools":
        return cls(fire=Pool.empty(int(fire_count)), smoke=Pool.empty(int(smoke_count)))

    def arrays(self) -> tuple:
        """fire's then smoke's (pos, vel, age, life, ids, alive, death_step): particles_step's
        arguments after n."""
        return self.fire.arrays() + self.smoke.arrays()

    def copy(self) -> "ParticlePools":
        return ParticlePools(self.fire.copy(), self.smoke.copy())


def step_particles(pools: ParticlePools, params: ParticleParams, n: int, *, burning, smolder,
                   member_ptr, members, rest, pos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, delay, cooldown, rigid, seed, up) -> None:
    """Step n (≥ 1) of both pools on the CPU, in place; the arguments as particles_step's
    (burning, smolder: the blocks' tally after vertex step n)."""
    from .backends.cpu_particles import particles_step

    if n < 1:
        raise ValueError(f"particle steps are numbered from 1, got {n}")
    particles_step(int(n), *pools.arrays(), params.fire, params.smoke, burning, smolder,
                   member_ptr, members, rest, pos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, int(delay), int(cooldown), bool(rigid),
                   int(seed), int(up))


def particle_frame(pools: ParticlePools, params: ParticleParams, n: int):
    """(fire, smoke) outputs of the pools at step n, each None when its pool has no slots.

    fire: positions (F, 3) float32, velocities (F, 3) float32 units/s, scales (F,) float32
    diameters, ids (F,) int64, invisible_ids (K,) int64 (the dead slots' ids), temperature (F,)
    float32, colors (F, 3) float32. smoke: the same with opacity (S,) float32 for temperature.
    Arrays are fresh copies (a writer thread may hold them). The looks depend on age and life
    only, so n is not read; it names the step the outputs belong to.
    """
    from .backends import twins
    from .backends.cpu_particles import fire_frame_kernel, smoke_frame_kernel

    out = []
    for pool, p, kernel, extra in ((pools.fire, params.fire, fire_frame_kernel, "temperature"),
                                   (pools.smoke, params.smoke, smoke_frame_kernel, "opacity")):
        N = pool.count
        if N == 0:
            out.append(None)
            continue
        velocities = np.empty((N, 3), np.float32)
        scales = np.empty(N, np.float32)
        values = np.empty(N, np.float32)
        colors = np.empty((N, 3), np.float32)
        kernel = twins.pick(kernel, N)  # a few thousand slots: one thread (backends.twins)
        kernel(pool.vel, pool.age, pool.life, pool.alive, p, velocities, scales, values, colors)
        out.append(pool_frame(pool.pos.copy(), pool.ids.copy(), pool.alive, velocities, scales,
                              values, colors, extra))
    return out[0], out[1]


def pool_frame(positions, ids, alive, velocities, scales, values, colors, extra: str) -> dict:
    """One pool's particle_frame dict from its arrays (held, not copied; alive (N,) uint8 picks
    the invisible ids); ``extra`` names values: "temperature" (fire) or "opacity" (smoke)."""
    return {"positions": positions, "velocities": velocities, "scales": scales, "ids": ids,
            "invisible_ids": ids[alive == 0].copy(), extra: values, "colors": colors}
