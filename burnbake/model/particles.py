"""Host side of the fire and smoke pools (MODEL §8): parameters, pool arrays, frame outputs.

Public API::

    ParticleParams.for_scene(fire_table, smoke_table, counts, dt, **scene) -> ParticleParams
    ParticlePools.empty(fire_count, smoke_count) -> ParticlePools
    ParticlePools.arrays() -> the 16 pool arrays in particles_step's order
    area_weights(vertices, faces) -> (weights (V,) int32, area unit)
    interior_arrays(interior) -> the inside test's arrays as the kernels take them
    pool_frame(positions, ids, alive, looks) -> one pool's frame dict

The physics is in burnbake.physics.particles, its CPU launchers in
burnbake.backends.cpu_particles, and the host calls that step the pools and take their frame
outputs on the CPU in burnbake.backends.cpu_pools. No pxr here: the dicts are what the USD writer takes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from burnbake.base.vectors import face_cross
from burnbake.physics import particles as P

# What particle_frame's dicts hold; both have positions, velocities, scales, ids, invisible_ids
# and colors, fire adds temperature, orientations and emission, smoke opacity.
FIRE_KEYS = ("positions", "velocities", "scales", "ids", "invisible_ids", "temperature", "colors",
             "orientations", "emission")
SMOKE_KEYS = ("positions", "velocities", "scales", "ids", "invisible_ids", "opacity", "colors")
# Total area weight of a mesh: per-vertex weights are its share of the surface in units of
# area / AREA_QUANTA (at least 1), so sums over a million vertices stay well inside int64
AREA_QUANTA = 1 << 24


def area_weights(vertices, faces) -> tuple[np.ndarray, float]:
    """(weights (V,) int32, unit): each vertex's share of the rest surface (a third of each
    incident triangle's area) in units of total area / AREA_QUANTA, rounded, at least 1; unit
    in units² per weight. What flames are drawn by (∝ area, however the mesh is cut)."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    area = 0.5 * np.linalg.norm(face_cross(v, f), axis=1)
    share = np.bincount(f.reshape(-1), np.repeat(area / 3.0, 3), len(v))
    total = float(area.sum())
    unit = total / AREA_QUANTA if total > 0 else 1.0
    return np.maximum(1, np.rint(share / unit)).astype(np.int32), unit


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
    def for_scene(cls, fire_table, smoke_table, fire_count: int, smoke_count: int, dt: float, *,
                  area_unit: float = 1.0, margin: float = 0.0, deep: float = 0.0,
                  floor: float = 0.0, use_floor: bool = False, delay: int = 0,
                  cooldown: int = 1, rigid: bool = False) -> "ParticleParams":
        """The pools' tables (model.params.particle_tables) with the scene's entries: area_unit
        (units² per area weight, area_weights), margin and deep (units: how far outside the
        interior test keeps particles, and how deep one is culled), floor (units along up) and
        use_floor; the model's delay and cooldown (steps: the emitters' states) and rigid (its
        skinning: where spawn sites are)."""
        pools = [np.array(fire_table, np.float64), np.array(smoke_table, np.float64)]
        for p in pools:
            p[P.AREA_UNIT] = area_unit
            p[P.MARGIN] = margin
            p[P.DEEP] = deep
            p[P.FLOOR] = floor
            p[P.USE_FLOOR] = 1.0 if use_floor else 0.0
            p[P.DELAY] = delay
            p[P.COOLDOWN] = cooldown
            p[P.RIGID] = 1.0 if rigid else 0.0
        return cls(fire=pools[0], smoke=pools[1], fire_count=int(fire_count),
                   smoke_count=int(smoke_count), dt=float(dt))


@dataclass
class Pool:
    """One pool, a struct of arrays over N slots (world units, seconds).

    pos, vel (N, 3) float32: position, velocity (units/s). age, life (N,) float32 s.
    ids (N,) int64: spawn_step·N + slot for a spawned particle (unique per spawn: a respawned
    slot gets a new id); a slot that never spawned has id = slot, which no spawn can take
    (spawn steps are ≥ 1). A dead slot keeps the id of its last particle. alive (N,) uint8.
    death_step (N,) int32: the step its last particle died in, −1 while alive or never spawned.
    site (N,) int32: the vertex a flame burns from (−1: smoke, or never spawned).
    clear (N,) float32: how far the slot may still move before its inside test runs again
    (physics.inside.keep_outside leaves it; not in arrays(): the kernels take both pools'
    clearances after their other arguments, ParticlePools.clears()).
    A dead slot's arrays stay finite (its last particle's position, zeros if never spawned).
    """

    pos: np.ndarray
    vel: np.ndarray
    age: np.ndarray
    life: np.ndarray
    ids: np.ndarray
    alive: np.ndarray
    death_step: np.ndarray
    site: np.ndarray
    clear: np.ndarray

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
            site=np.full(count, -1, np.int32),
            clear=np.zeros(count, np.float32),
        )

    @property
    def count(self) -> int:
        return len(self.ids)

    def arrays(self) -> tuple:
        return (self.pos, self.vel, self.age, self.life, self.ids, self.alive, self.death_step,
                self.site)

    def copy(self) -> "Pool":
        return Pool(*(a.copy() for a in self.arrays()), clear=self.clear.copy())


@dataclass
class ParticlePools:
    """The fire and smoke pools (MODEL §8), part of the moving State."""

    fire: Pool
    smoke: Pool

    @classmethod
    def empty(cls, fire_count: int, smoke_count: int) -> "ParticlePools":
        return cls(fire=Pool.empty(int(fire_count)), smoke=Pool.empty(int(smoke_count)))

    def arrays(self) -> tuple:
        """fire's then smoke's (pos, vel, age, life, ids, alive, death_step, site):
        particles_step's arguments after n."""
        return self.fire.arrays() + self.smoke.arrays()

    def clears(self) -> tuple:
        """(fire's clear, smoke's clear): the steps kernels' last pool arguments."""
        return self.fire.clear, self.smoke.clear

    def copy(self) -> "ParticlePools":
        return ParticlePools(self.fire.copy(), self.smoke.copy())


def interior_arrays(interior):
    """(sdf, dims, to_voxel, voxel_block, voxel_vertex) of a burnbake.model.interior.Interior as the
    kernels take them; for None, a one-voxel grid with no block, so nothing is ever inside."""
    if interior is None:
        return (np.zeros(8, np.float32), np.full(3, 2, np.int32), np.zeros((3, 4)),
                np.full(8, -1, np.int32), np.full(8, -1, np.int32))
    return (interior.sdf, interior.dims, interior.to_voxel, interior.voxel_block,
            interior.voxel_vertex)


def pool_frame(positions, ids, alive, looks: dict) -> dict:
    """One pool's particle_frame dict: its positions and ids (held, not copied), the ids of
    its dead slots (alive (N,) uint8) and its look arrays (FIRE_KEYS', SMOKE_KEYS' others)."""
    return dict(looks, positions=positions, ids=ids, invisible_ids=ids[alive == 0].copy())
