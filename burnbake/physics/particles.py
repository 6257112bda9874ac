"""Procedural fire and smoke: per-particle emission, motion and looks (MODEL §8).

Two fixed pools, each a struct of arrays indexed by slot (see burnbake.particles.Pool). A step
is a sequence of per-slot functions, each writing only its own slot and reading the other pool
only after that pool's passes are done (a gather: order-free, no atomics):

    move_slot (fire)  →  fire_slot  →  move_slot (smoke)  →  handoff_slot  →  smolder_slot

Consecutive functions of one pool read no other slot of it, so a launcher may run them for a
slot in one pass; only handoff_slot waits for the whole fire pool. Every per-slot function
takes move_slot's arguments first (slot, n, pool arrays, params, seed, up; handoff_slot stops
before up), then its own: one launcher's argument list then starts with each of the functions
it runs (how tests/test_cuda_ptx.py types an inlined function).

Only a slot dead since before the step respawns (dead_before), so a death is seen for a frame
and a dying flame's position is still there for the smoke pass. Every random choice is a hash
draw of (seed, stream, slot, step) (MODEL §9).

Emission without atomics: a step's burning counts per block are turned into a prefix sum once
(block_prefix, sequential: B is small); a dead slot draws one uniform u, takes k = ⌊u·total⌋,
finds the block holding k by binary search (probability ∝ the block's count) and the
(k − prefix[b])-th qualifying member of that block (uniform within it).

A pool's parameters are one (PARAM_COUNT,) float64 array in absolute units, indexed by the
constants below (burnbake.particles.ParticleParams builds it from the preset). Per-slot
compositions (inline) pass only scalars to the functions they call on every slot: under numba's
reference counting a call with array arguments costs atomic counts per array, contended across
threads (the CPU launchers run without it, but the calls still marshal every array).
"""

import math

import numpy as np

from ..jit import device
from . import BURNING, BURNT
from .blocks import skin_point
from .burn import vertex_state
from .noise import curl_noise
from .rng import STREAM_FIRE, STREAM_SMOKE, uniform
from .vertex import fan_normal

# params layout, shared by both pools
LIFETIME = 0  # s, the mean life
JITTER = 1  # life = lifetime·(1 + jitter·(2u − 1))
SIZE = 2  # units: fire's peak diameter, smoke's diameter at birth
OFFSET = 3  # units: spawn distance off the surface along the normal
SPEED = 4  # units/s: initial speed along the normal
BUOYANCY = 5  # units/s² along up
TURBULENCE = 6  # units/s²: RMS curl-noise acceleration per axis
FREQUENCY = 7  # noise lattice cells per unit
NOISE_SPEED = 8  # lattice cells per second the noise field drifts up by
DRAG = 9  # 1/s, towards the wind
WIND_X = 10  # units/s; WIND_X + 1, WIND_X + 2 for y and z
HANDOFF = 13  # fire: probability that a dying flame becomes smoke
GROWTH = 14  # smoke: diameter at death = size·(1 + growth)
OPACITY = 15  # smoke: opacity at birth, fading to 0
SMOLDER_RATE = 16  # smoke: 1/s, chance per second a dead slot respawns over cooling BURNT surface
DT = 17  # s, the step (both pools)
RESPAWN = 18  # fire: a dead slot respawns with probability respawn·dt/lifetime per step
PARAM_COUNT = 19

# A slot's hash draws at step n use step index n·DRAWS + one of these.
DRAW_SITE = 0  # where it spawns
DRAW_LIFE = 1  # its lifetime
DRAW_GATE = 2  # fire: the smoke hand-off when it dies; smoke: the smoulder respawn
DRAW_RESPAWN = 3  # fire: whether a dead slot respawns this step
DRAWS = 4

# A dead flame respawns with probability respawn·dt/lifetime per step (params[RESPAWN], the
# preset's particles.fire.respawn, 4 by default): about respawn/(1 + respawn) = 80% of the pool
# lives while the object burns, and births spread out instead of the whole pool flaring at the
# ignition vertex in one step and dying together a lifetime later.

# death_step of a slot that has not died since it last spawned (or never spawned)
ALIVE_OR_NEW = -1

# Fire colour ramp over temperature (linear RGB): 0 deep red, 0.5 orange, 1 yellow-white.
FIRE_COOL = (0.45, 0.04, 0.01)
FIRE_WARM = (1.0, 0.42, 0.05)
FIRE_HOT = (1.0, 0.93, 0.65)
SMOKE_GREY = 0.3  # smoke colour, all channels (linear)
# fire diameter = size · BUMP · x (1 − x)²: 0 at birth and death, the peak `size` at x = 1/3
BUMP = 6.75


@device
def block_prefix(counts, prefix):
    """prefix (B+1,) int64 ← running sums of counts (B,) int32 (prefix[0] = 0); returns the
    total. Sequential: run once per step before the per-slot pass (one thread on a GPU)."""
    total = 0
    prefix[0] = 0
    for b in range(counts.shape[0]):
        total += counts[b]
        prefix[b + 1] = total
    return total


@device
def pick_block(prefix, u):
    """(b, j) for a uniform u ∈ [0, 1): k = ⌊u·total⌋ lies in block b (prefix[b] ≤ k <
    prefix[b+1], so b is drawn with probability count_b / total) and is its j-th entry.
    Needs total = prefix[B] > 0."""
    nb = prefix.shape[0] - 1
    total = prefix[nb]
    k = np.int64(u * total)
    if k >= total:
        k = total - 1
    lo = 0
    hi = nb
    while hi - lo > 1:  # invariant: prefix[lo] ≤ k < prefix[hi]
        mid = (lo + hi) // 2
        if prefix[mid] <= k:
            lo = mid
        else:
            hi = mid
    return lo, k - prefix[lo]


@device
def emits(n1, hs, delay, lv, l0, cooldown, smoke):
    """Whether a vertex counts as an emitter in the state step n1 = n + 1 starts from: BURNING
    for fire; for smoke, BURNT and still cooling (the blocks' `smolder` tally, MODEL §5)."""
    state = vertex_state(n1, hs, delay, lv, l0)
    if not smoke:
        return state == BURNING
    return state == BURNT and n1 - (hs + delay + l0) < cooldown


@device
def nth_emitter(b, j, n1, member_ptr, members, heat_step, L, L0, delay, cooldown, smoke):
    """The j-th emitting member of block b in CSR order, or −1 if it has fewer than j + 1 (the
    counts and the vertex arrays disagree: then nothing spawns)."""
    seen = 0
    for m in range(member_ptr[b], member_ptr[b + 1]):
        v = members[m]
        if emits(n1, heat_step[v], delay, L[v], L0[v], cooldown, smoke):
            if seen == j:
                return v
            seen += 1
    return -1


@device
def surface_point(v, b, rest, pos, fan_ptr, fan_a, fan_c, lookup, dims, to_grid, mats, rigid,
                  up):
    """Vertex v's (of block b) deformed world position and unit normal (x, y, z, nx, ny, nz):
    its fan normal and internal position pos (V, 3) float32 (rest frame) moved by the block
    transforms."""
    nx, ny, nz = fan_normal(v, pos, fan_ptr, fan_a, fan_c)
    x, y, z, nx, ny, nz = skin_point(b, rigid, rest[v, 0], rest[v, 1], rest[v, 2],
                                     pos[v, 0], pos[v, 1], pos[v, 2], nx, ny, nz, lookup, dims,
                                     to_grid, mats)
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if length > 0.0:
        return x, y, z, nx / length, ny / length, nz / length
    # a collapsed fan: leave along up rather than write NaN
    return x, y, z, 1.0 if up == 0 else 0.0, 1.0 if up == 1 else 0.0, 1.0 if up == 2 else 0.0


@device
def draw_life(lifetime, jitter, u):
    """lifetime·(1 + jitter·(2u − 1)) seconds."""
    return lifetime * (1.0 + jitter * (2.0 * u - 1.0))


@device
def particle_id(n, slot, count):
    """Id of a particle spawned into slot `slot` at step n ≥ 1 of a pool of `count`: n·count +
    slot, unique per spawn. Slots that never spawned carry id = slot (< count), so they never
    collide with a real id."""
    return np.int64(n) * np.int64(count) + np.int64(slot)


@device
def spawn_particle(i, n, stream, pos, vel, age, life, ids, alive, death_step, params, prefix,
                   member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                   lookup, dims, to_grid, mats, delay, cooldown, rigid, seed, up, smoke):
    """Respawn dead slot i at step n over an emitting vertex (MODEL §8): its block drawn from
    prefix (B+1,) int64 (total > 0), the vertex uniformly among the block's emitters; it starts
    offset along the unit normal from the deformed world position, moving at speed along it.
    Returns whether it spawned. Not inlined: only slots that respawn get here."""
    u = uniform(seed, stream, i, n * DRAWS + DRAW_SITE)
    b, j = pick_block(prefix, u)
    v = nth_emitter(b, j, n + 1, member_ptr, members, heat_step, L, L0, delay, cooldown, smoke)
    if v < 0:
        return False
    # members are sorted by block, so v's own block is b
    x, y, z, nx, ny, nz = surface_point(v, b, rest, vpos, fan_ptr, fan_a, fan_c, lookup, dims,
                                        to_grid, mats, rigid, up)
    offset = params[OFFSET]
    speed = params[SPEED]
    pos[i, 0] = x + offset * nx
    pos[i, 1] = y + offset * ny
    pos[i, 2] = z + offset * nz
    vel[i, 0] = speed * nx
    vel[i, 1] = speed * ny
    vel[i, 2] = speed * nz
    age[i] = 0.0
    life[i] = draw_life(params[LIFETIME], params[JITTER],
                        uniform(seed, stream, i, n * DRAWS + DRAW_LIFE))
    ids[i] = particle_id(n, i, pos.shape[0])
    alive[i] = 1
    death_step[i] = ALIVE_OR_NEW
    return True


@device(inline=True)
def move_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up):
    """Age a live slot i by dt and move it through step n (MODEL §8):

        v' = v + (buoyancy·up + turbulence·curl_noise(x·frequency + drift·up) − drag·(v − wind))·dt
        x += ½(v + v')·dt

    with the noise field drifting up by noise_speed·t lattice cells at t = n·dt. x moves by the
    mean of the old and new velocity, so the stored velocity is the motion's rate at the step's
    end (what motion blur reads), not half a step behind it. The slot dies when its age reaches
    its life (death_step = n), keeping its last position and velocity (a dying flame hands
    them to smoke). A dead slot is left as it is.

    pos, vel (N, 3) float32 (world units, units/s); age, life (N,) float32 s; alive (N,) uint8;
    death_step (N,) int32; params (PARAM_COUNT,) float64; seed; up (axis index).
    """
    if not alive[i]:
        return
    dt = params[DT]
    a = np.float32(age[i] + dt)
    age[i] = a
    freq = params[FREQUENCY]
    drift = n * dt * params[NOISE_SPEED]
    sx = pos[i, 0] * freq
    sy = pos[i, 1] * freq
    sz = pos[i, 2] * freq
    if up == 0:
        sx += drift
    elif up == 1:
        sy += drift
    else:
        sz += drift
    cx, cy, cz = curl_noise(seed, sx, sy, sz)
    turbulence = params[TURBULENCE]
    drag = params[DRAG]
    vx = vel[i, 0]
    vy = vel[i, 1]
    vz = vel[i, 2]
    ax = turbulence * cx - drag * (vx - params[WIND_X])
    ay = turbulence * cy - drag * (vy - params[WIND_X + 1])
    az = turbulence * cz - drag * (vz - params[WIND_X + 2])
    buoyancy = params[BUOYANCY]
    if up == 0:
        ax += buoyancy
    elif up == 1:
        ay += buoyancy
    else:
        az += buoyancy
    wx = vx + ax * dt
    wy = vy + ay * dt
    wz = vz + az * dt
    vel[i, 0] = wx
    vel[i, 1] = wy
    vel[i, 2] = wz
    pos[i, 0] = pos[i, 0] + 0.5 * (vx + wx) * dt
    pos[i, 1] = pos[i, 1] + 0.5 * (vy + wy) * dt
    pos[i, 2] = pos[i, 2] + 0.5 * (vz + wz) * dt
    if a >= life[i]:
        alive[i] = 0
        death_step[i] = n


@device
def dead_before(n, alive, died):
    """Whether a slot (alive flag, death step) was dead at the start of step n: not alive, and
    not killed by this step's move pass. Only such slots respawn."""
    return alive == 0 and died != n


@device(inline=True)
def fire_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
              member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup,
              dims, to_grid, mats, delay, rigid):
    """After move_slot (of the same slot: a launcher may run both in one pass, as nothing else
    is read): fire slot i, dead since before step n, respawns at a BURNING vertex while
    anything burns, with probability respawn·dt/lifetime.

    move_slot's arguments, then ids (F,) int64 and prefix (B+1,) int64 from
    block_prefix(burning). The scene, read only: member_ptr (B+1,), members (V,) int32 (the
    block CSR); rest, vpos (V, 3) float32 rest and internally deformed positions after step n;
    L, heat_step, L0 (V,) int32 (L after step n); fan_ptr (V+1,), fan_a, fan_c (3T,) int32;
    lookup, dims, to_grid, mats as physics.blocks.skin_point takes them; delay (steps), rigid
    (bool).
    """
    if prefix[prefix.shape[0] - 1] == 0 or not dead_before(n, alive[i], death_step[i]):
        return
    if uniform(seed, STREAM_FIRE, i, n * DRAWS + DRAW_RESPAWN) >= (
            params[RESPAWN] * params[DT] / params[LIFETIME]):
        return
    spawn_particle(i, n, STREAM_FIRE, pos, vel, age, life, ids, alive, death_step, params,
                   prefix, member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a,
                   fan_c, lookup, dims, to_grid, mats, delay, 0, rigid, seed, up, False)


@device(inline=True)
def handoff_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, ids, fire_pos,
                 fire_vel, fire_death, fire_params):
    """After the fire pool's passes and smoke slot q's move_slot: smoke slot q, dead since
    before step n, takes over from the first fire slot f ∈ {q, q+S, q+2S, …} that died in step
    n and whose hand-off draw is below smoke_handoff (each flame maps to one smoke slot, so no
    two claim it), at the flame's last position and velocity. Pool arrays as fire_slot's (S
    slots); fire_pos, fire_vel (F, 3) float32, fire_death (F,) int32 and fire_params from the
    fire pool.
    """
    if not dead_before(n, alive[q], death_step[q]):
        return
    slots = pos.shape[0]
    handoff = fire_params[HANDOFF]
    for f in range(q, fire_pos.shape[0], slots):
        if fire_death[f] != n:
            continue
        if uniform(seed, STREAM_FIRE, f, n * DRAWS + DRAW_GATE) >= handoff:
            continue
        for c in range(3):
            pos[q, c] = fire_pos[f, c]
            vel[q, c] = fire_vel[f, c]
        age[q] = 0.0
        life[q] = draw_life(params[LIFETIME], params[JITTER],
                            uniform(seed, STREAM_SMOKE, q, n * DRAWS + DRAW_LIFE))
        ids[q] = particle_id(n, q, slots)
        alive[q] = 1
        death_step[q] = ALIVE_OR_NEW
        return


@device(inline=True)
def smolder_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                 member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                 lookup, dims, to_grid, mats, delay, cooldown, rigid):
    """After handoff_slot: smoke slot q, still dead since before step n, respawns with
    probability smolder_rate·dt over a cooling BURNT vertex, drawn from prefix (B+1,) int64 of
    the blocks' `smolder` counts as fire is from the burning ones. Arguments as fire_slot's;
    cooldown (steps) as the tally's.
    """
    if prefix[prefix.shape[0] - 1] == 0 or not dead_before(n, alive[q], death_step[q]):
        return
    chance = params[SMOLDER_RATE] * params[DT]
    if uniform(seed, STREAM_SMOKE, q, n * DRAWS + DRAW_GATE) < chance:
        spawn_particle(q, n, STREAM_SMOKE, pos, vel, age, life, ids, alive, death_step, params,
                       prefix, member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a,
                       fan_c, lookup, dims, to_grid, mats, delay, cooldown, rigid, seed, up, True)


@device
def life_fraction(age, life):
    """x = age / life clamped to [0, 1] (1 for a slot with no life)."""
    if life <= 0.0:
        return 1.0
    return min(max(age / life, 0.0), 1.0)


@device
def fire_color(temp):
    """Linear RGB of a flame at temperature temp ∈ [0, 1]: FIRE_COOL → FIRE_WARM → FIRE_HOT."""
    if temp < 0.5:
        s = 2.0 * temp
        return (FIRE_COOL[0] + s * (FIRE_WARM[0] - FIRE_COOL[0]),
                FIRE_COOL[1] + s * (FIRE_WARM[1] - FIRE_COOL[1]),
                FIRE_COOL[2] + s * (FIRE_WARM[2] - FIRE_COOL[2]))
    s = 2.0 * temp - 1.0
    return (FIRE_WARM[0] + s * (FIRE_HOT[0] - FIRE_WARM[0]),
            FIRE_WARM[1] + s * (FIRE_HOT[1] - FIRE_WARM[1]),
            FIRE_WARM[2] + s * (FIRE_HOT[2] - FIRE_WARM[2]))


@device(inline=True)
def fire_look(i, vel, age, life, alive, params, velocities, scales, temperature, colors):
    """Fire slot i's per-frame outputs: velocities (F, 3) float32 (units/s), scales (F,) float32
    diameters size·BUMP·x(1 − x)², temperature (F,) float32 1 − x, colors (F, 3) float32 from
    the ramp, x = age/life. A dead slot: zero velocity, scale and temperature (finite)."""
    if alive[i]:
        x = life_fraction(age[i], life[i])
        temp = 1.0 - x
        scale = params[SIZE] * BUMP * x * (1.0 - x) * (1.0 - x)
        for c in range(3):
            velocities[i, c] = vel[i, c]
    else:
        temp = 0.0
        scale = 0.0
        for c in range(3):
            velocities[i, c] = 0.0
    scales[i] = scale
    temperature[i] = temp
    r, g, b = fire_color(temp)
    colors[i, 0] = r
    colors[i, 1] = g
    colors[i, 2] = b


@device(inline=True)
def smoke_look(i, vel, age, life, alive, params, velocities, scales, opacity, colors):
    """Smoke slot i's per-frame outputs: velocities (S, 3) float32, scales (S,) float32
    diameters size·(1 + growth·x), opacity (S,) float32 opacity·(1 − x), colors (S, 3) float32
    SMOKE_GREY. A dead slot: zero velocity, scale and opacity."""
    if alive[i]:
        x = life_fraction(age[i], life[i])
        scales[i] = params[SIZE] * (1.0 + params[GROWTH] * x)
        opacity[i] = params[OPACITY] * (1.0 - x)
        for c in range(3):
            velocities[i, c] = vel[i, c]
    else:
        scales[i] = 0.0
        opacity[i] = 0.0
        for c in range(3):
            velocities[i, c] = 0.0
    for c in range(3):
        colors[i, c] = SMOKE_GREY
