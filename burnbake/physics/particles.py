"""Procedural fire and smoke: per-particle emission, motion and looks (MODEL §8).

Two fixed pools, each a struct of arrays indexed by slot (see burnbake.model.particles.Pool). A step
is a sequence of per-slot functions, each writing only its own slot and reading the other pool
only after that pool's passes are done (a gather: order-free, no atomics):

    move_slot (fire)  →  fire_slot  →  move_slot (smoke)  →  handoff_slot  →  smolder_slot

Consecutive functions of one pool read no other slot of it, so a launcher may run them for a
slot in one pass; only handoff_slot waits for the whole fire pool. Every per-slot function
takes the pool's arguments first (slot, n, pool arrays, params, seed, up), then its own:
move_slot the interior, handoff_slot (after move_slot's) the fire pool, fire_slot and
smolder_slot the scene. A launcher's argument list then starts with those of the function it
is typed by (tests/test_cuda_ptx.py types an inlined function that way: the smoke kernel
types move_slot and handoff_slot). Inlined functions take at most 30 arguments (numba passes
more as a *args closure, which its inliner refuses), so the model's delay, cooldown and
skinning ride in the params.

A flame needs fuel: each remembers its site (the vertex it started from) and, once that has
stopped burning, goes out within FLAME_FADE of its lifetime, so the fire dies down with the
burning area instead of a lifetime after it.

Only a slot dead since before the step respawns (dead_before), so a death is seen for a frame
and a dying flame's position is still there for the smoke pass. Every random choice is a hash
draw of (seed, stream, slot, step) (MODEL §9).

The fire grows with the front: a step's births are density · (burning area) · dt / lifetime
(capped by the dead slots), so the live count settles on density · area, capped by the pool,
and a fresh ignition is a small flame; each dead slot respawns with the probability births /
dead, which the driver works out once per step (emission_weights, birth_chance). Smoke
smoulders off cooling char the same way, smolder_rate puffs a second per unit of its area.

Emission without atomics: every vertex has an integer area weight (its share of the rest
surface in quanta); a step's emitting weight per block is a per-block gather
(emission_weights) turned into a prefix sum once (block_prefix, sequential: B is small); a
dead slot draws one uniform u, takes k = ⌊u·total⌋, finds the block holding k by binary search
and the member of that block holding k − prefix[b] in the running sum of its emitters'
weights: a site is drawn with probability ∝ its area, so flames cover the burning surface
evenly however it is triangulated.

Outside the object: after moving, a particle inside the rest surface (the voxel signed
distance of burnbake.model.interior, read in the rest frame of the particle's site's block, so it
follows blocks as they tilt and pieces as they fall, moved back by the melt there, and empty
where a block was removed: keep_outside in physics/inside.py) is pushed back out along
the distance's gradient to MARGIN off the surface, its inward velocity removed; one deeper than
DEEP is culled (recorded as dead since the step before, so no smoke takes over
from inside the body). Particles stay above the floor too. No flame starts on a surface facing
down (FACING_DOWN): there is no air under it for a flame, and buoyancy would drive it in.

A pool's parameters are one (PARAM_COUNT,) float64 array in absolute units, indexed by the
constants below (burnbake.model.particles.ParticleParams builds it from the preset). Per-slot
compositions (inline) pass only scalars to the functions they call on every slot: under numba's
reference counting a call with array arguments costs atomic counts per array, contended across
threads (the CPU launchers run without it, but the calls still marshal every array).
"""

import math

import numpy as np

from burnbake.physics.jit import device
from burnbake.physics import BURNING, BURNT
from burnbake.physics.blocks import skin_point
from burnbake.physics.burn import vertex_state
from burnbake.physics.look import glow_color
from burnbake.physics.noise import curl_noise
from burnbake.physics.rng import STREAM_FIRE, STREAM_SMOKE, uniform
from burnbake.physics.vertex import fan_normal
from burnbake.physics.inside import keep_above_floor, keep_outside
# the pools' parameter layout, also read from here (P.LIFETIME …)
from burnbake.physics.pool import (  # noqa: F401
    LIFETIME, JITTER, SIZE, OFFSET, SPEED, BUOYANCY, TURBULENCE,
    FREQUENCY, NOISE_SPEED, DRAG, WIND_X, HANDOFF, GROWTH, OPACITY, SMOLDER_RATE, DT, DENSITY,
    AREA_UNIT, MARGIN, FLOOR, USE_FLOOR, DEEP, DELAY, COOLDOWN, RIGID, COLOR_R, PARAM_COUNT,
    DRAW_SITE, DRAW_LIFE, DRAW_GATE, DRAW_RESPAWN, DRAWS, ALIVE_OR_NEW)


# fire diameter = size · BUMP · x (1 − x)²: 0 at birth and death, the peak `size` at x = 1/3
BUMP = 6.75
# A flame is FLAME_ASPECT times as tall as wide at rest, FLAME_STRETCH more per multiple of
# its terminal rise speed (buoyancy / drag) it moves at, at most FLAME_ASPECT_MAX
FLAME_ASPECT = 2.0
FLAME_STRETCH = 0.6
FLAME_ASPECT_MAX = 4.0
# No flame starts where the outward normal's up component is below this (a face looking down)
FACING_DOWN = -0.5
# A flame whose site has stopped burning goes out within this share of its lifetime
FLAME_FADE = 0.25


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


@device(inline=True)
def emission_weights(b, n, member_ptr, members, heat_step, L, L0, delay, cooldown, weight,
                     fire_weight, smoke_weight):
    """Block b's emitting area after step n, in area weights: fire_weight, smoke_weight (B,)
    int64 ← the sums of weight (V,) int32 over its members BURNING, and BURNT and cooling, in
    the state step n + 1 starts from. A gather over the block's members (the CSR member_ptr,
    members): no atomics."""
    fw = 0
    sw = 0
    for m in range(member_ptr[b], member_ptr[b + 1]):
        v = members[m]
        hs = heat_step[v]
        lv = L[v]
        l0 = L0[v]
        if emits(n + 1, hs, delay, lv, l0, cooldown, False):
            fw += weight[v]
        elif emits(n + 1, hs, delay, lv, l0, cooldown, True):
            sw += weight[v]
    fire_weight[b] = fw
    smoke_weight[b] = sw


@device
def birth_chance(rate, dt, dead):
    """The probability a dead slot respawns this step so that the pool gains `rate` particles
    a second on average: rate·dt / dead, at most 1 (then every dead slot does)."""
    if dead <= 0:
        return 0.0
    return min(1.0, rate * dt / dead)


@device
def birth_chances(fire_total, smoke_total, fire_dead, smoke_dead, fire_params, smoke_params):
    """(fire, smoke) birth_chance of a step from the blocks' total emitting weights (block_prefix
    of emission_weights) and each pool's dead slots: density · burning area flames over a
    lifetime, smolder_rate · cooling area puffs a second."""
    fire_area = fire_total * fire_params[AREA_UNIT]
    smoke_area = smoke_total * smoke_params[AREA_UNIT]
    return (birth_chance(fire_params[DENSITY] * fire_area / fire_params[LIFETIME],
                         fire_params[DT], fire_dead),
            birth_chance(smoke_params[SMOLDER_RATE] * smoke_area, smoke_params[DT], smoke_dead))


@device
def nth_emitter(b, j, n1, member_ptr, members, heat_step, L, L0, delay, cooldown, smoke,
                weight):
    """The emitting member of block b (in CSR order) whose span of the running sum of the
    emitters' weights holds j, or −1 if their weights sum to j or less (the sums and the vertex
    arrays disagree: then nothing spawns)."""
    seen = 0
    for m in range(member_ptr[b], member_ptr[b + 1]):
        v = members[m]
        if emits(n1, heat_step[v], delay, L[v], L0[v], cooldown, smoke):
            seen += weight[v]
            if j < seen:
                return v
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
                   lookup, dims, to_grid, mats, seed, up, smoke, weight, site):
    """Respawn dead slot i at step n over an emitting vertex (MODEL §8): its block drawn from
    prefix (B+1,) int64 of the blocks' emitting weights (total > 0), the vertex among the
    block's emitters ∝ its weight; it starts max(offset, margin) along the unit normal from
    the deformed world position, moving at speed along it; site (N,) int32 ← the vertex (−1
    for smoke). A flame never starts on a surface facing down (FACING_DOWN). Returns whether
    it spawned. Not inlined: only slots that respawn get here."""
    u = uniform(seed, stream, i, n * DRAWS + DRAW_SITE)
    b, j = pick_block(prefix, u)
    v = nth_emitter(b, j, n + 1, member_ptr, members, heat_step, L, L0, int(params[DELAY]),
                    int(params[COOLDOWN]), smoke, weight)
    if v < 0:
        return False
    # members are sorted by block, so v's own block is b
    x, y, z, nx, ny, nz = surface_point(v, b, rest, vpos, fan_ptr, fan_a, fan_c, lookup, dims,
                                        to_grid, mats, params[RIGID] > 0.0, up)
    if not smoke:
        facing = nx if up == 0 else (ny if up == 1 else nz)
        if facing < FACING_DOWN:
            return False
    # no nearer the surface than the interior test keeps particles (it would push it at once)
    offset = max(params[OFFSET], params[MARGIN])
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
    site[i] = -1 if smoke else v
    return True



@device(inline=True)
def move_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
              to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup, dims,
              to_grid, rest, vpos, voxel_vertex, clear):
    """Age a live slot i by dt and move it through step n (MODEL §8):

        v' = v + (buoyancy·up + turbulence·curl_noise(x·frequency + drift·up) − drag·(v − wind))·dt
        x += ½(v + v')·dt

    with the noise field drifting up by noise_speed·t lattice cells at t = n·dt. x moves by the
    mean of the old and new velocity, so the stored velocity is the motion's rate at the step's
    end (what motion blur reads), not half a step behind it. A flame whose site no longer burns
    (after step n) has its life cut to at most FLAME_FADE·lifetime more. The slot dies when its
    age reaches its life (death_step = n), keeping its last position and velocity (a dying
    flame hands them to smoke); otherwise keep_outside keeps it out of the object and above
    the floor, or, where the slot moved less than the clearance its last test left (clear (N,)
    float32; not on its first move after a spawn, age 0), the clearance shrinks by the move
    and only the floor is kept (MODEL §8). A dead slot is left as it is.

    pos, vel (N, 3) float32 (world units, units/s); age, life (N,) float32 s; alive (N,) uint8;
    death_step (N,) int32; params (PARAM_COUNT,) float64; seed; up (axis index); the interior
    and the blocks as keep_outside takes them; site (N,) int32 each slot's vertex (−1: none);
    L, heat_step, L0 (V,) int32 the vertices after step n; lookup, dims, to_grid the block
    grid's (physics.blocks.skin_point); rest, vpos (V, 3) float32 the rest and internally
    deformed positions after step n and voxel_vertex (X·Y·Z,) int32, for keep_outside.
    """
    if not alive[i]:
        return
    dt = params[DT]
    fresh = age[i] == 0.0  # spawned since its last move: its clearance is its last life's
    a = np.float32(age[i] + dt)
    age[i] = a
    v = site[i]
    if v >= 0 and not emits(n + 1, heat_step[v], int(params[DELAY]), L[v], L0[v], 0, False):
        life[i] = min(life[i], np.float32(a + FLAME_FADE * params[LIFETIME]))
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
    mx = 0.5 * (vx + wx) * dt
    my = 0.5 * (vy + wy) * dt
    mz = 0.5 * (vz + wz) * dt
    pos[i, 0] = pos[i, 0] + mx
    pos[i, 1] = pos[i, 1] + my
    pos[i, 2] = pos[i, 2] + mz
    if a >= life[i]:
        alive[i] = 0
        death_step[i] = n
        return
    left = clear[i] - math.sqrt(mx * mx + my * my + mz * mz)
    if left > 0.0 and not fresh:
        clear[i] = left
        keep_above_floor(i, pos, vel, params, up, pos[i, 0], pos[i, 1], pos[i, 2])
        return
    keep_outside(i, n, pos, vel, alive, death_step, params, up, sdf, sdims, to_voxel,
                 voxel_block, removed_step, mats, lookup, dims, to_grid, rest, vpos,
                 voxel_vertex, v, clear)


@device
def dead_before(n, alive, died):
    """Whether a slot (alive flag, death step) was dead at the start of step n: not alive, and
    not killed by this step's move pass. Only such slots respawn."""
    return alive == 0 and died != n


@device(inline=True)
def fire_slot(i, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
              member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c, lookup,
              dims, to_grid, mats, site, weight, chance):
    """After move_slot (of the same slot: a launcher may run both in one pass, as nothing else
    is read): fire slot i, dead since before step n, respawns at a BURNING vertex (∝ area)
    with probability `chance` (birth_chance of the step's births).

    The pool's arguments, then ids (F,) int64 and prefix (B+1,) int64 from
    block_prefix(fire weights). The scene, read only: member_ptr (B+1,), members (V,) int32
    (the block CSR); rest, vpos (V, 3) float32 rest and internally deformed positions after
    step n; L, heat_step, L0 (V,) int32 (L after step n); fan_ptr (V+1,), fan_a, fan_c (3T,)
    int32; lookup, dims, to_grid, mats as physics.blocks.skin_point takes them; site (F,)
    int32; weight (V,) int32 area weights.
    """
    if prefix[prefix.shape[0] - 1] == 0 or not dead_before(n, alive[i], death_step[i]):
        return
    if uniform(seed, STREAM_FIRE, i, n * DRAWS + DRAW_RESPAWN) >= chance:
        return
    spawn_particle(i, n, STREAM_FIRE, pos, vel, age, life, ids, alive, death_step, params,
                   prefix, member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a,
                   fan_c, lookup, dims, to_grid, mats, seed, up, False, weight, site)


@device(inline=True)
def handoff_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, sdf, sdims,
                 to_voxel, voxel_block, removed_step, mats, site, L, heat_step, L0, lookup, dims,
                 to_grid, ids, fire_pos, fire_vel, fire_death, fire_params):
    """After the fire pool's passes and smoke slot q's move_slot: smoke slot q, dead since
    before step n, takes over from the first fire slot f ∈ {q, q+S, q+2S, …} that died in step
    n and whose hand-off draw is below smoke_handoff (each flame maps to one smoke slot, so no
    two claim it), at the flame's last position and velocity. move_slot's arguments (S
    slots), then ids (S,) int64; fire_pos, fire_vel (F, 3) float32, fire_death (F,) int32 and
    fire_params from the fire pool.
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
        site[q] = -1
        return


@device(inline=True)
def smolder_slot(q, n, pos, vel, age, life, alive, death_step, params, seed, up, ids, prefix,
                 member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a, fan_c,
                 lookup, dims, to_grid, mats, site, weight, chance):
    """After handoff_slot: smoke slot q, still dead since before step n, respawns with
    probability `chance` over a cooling BURNT vertex (∝ area), drawn from prefix (B+1,) int64
    of the blocks' smoke weights as fire is from the burning ones. Arguments as fire_slot's.
    """
    if prefix[prefix.shape[0] - 1] == 0 or not dead_before(n, alive[q], death_step[q]):
        return
    if uniform(seed, STREAM_SMOKE, q, n * DRAWS + DRAW_GATE) < chance:
        spawn_particle(q, n, STREAM_SMOKE, pos, vel, age, life, ids, alive, death_step, params,
                       prefix, member_ptr, members, rest, vpos, L, heat_step, L0, fan_ptr, fan_a,
                       fan_c, lookup, dims, to_grid, mats, seed, up, True, weight, site)


@device
def life_fraction(age, life):
    """x = age / life clamped to [0, 1] (1 for a slot with no life)."""
    if life <= 0.0:
        return 1.0
    return min(max(age / life, 0.0), 1.0)


@device
def axis_quaternion(ax, ay, az):
    """The unit quaternion (i, j, k, real) of the shortest turn taking +Y onto the unit vector
    a (half-way: (Y×a, 1 + Y·a) normalised); a half turn about +X when a is −Y."""
    w = 1.0 + ay
    if w < 1e-6:
        return 1.0, 0.0, 0.0, 0.0
    qx = az
    qz = -ax
    norm = math.sqrt(qx * qx + qz * qz + w * w)
    return qx / norm, 0.0, qz / norm, w / norm


@device(inline=True)
def fire_look(i, vel, age, life, alive, params, ramp, up, velocities, scales, orientations,
              temperature, colors, emission):
    """Fire slot i's per-frame outputs, x = age/life: velocities (F, 3) float32 (units/s);
    temperature (F,) float32 1 − x; emission (F, 3) float32 the flame ramp (RAMP, 3) at it
    (linear HDR) and colors (F, 3) float32 its hue, brightest channel 1; the shape: a flame
    (the prototype stands along +Y) turned onto its velocity (orientations (F, 4) float32,
    i, j, k, real; along up when still) and scaled (scales (F, 3) float32) to width
    w = size·BUMP·x(1 − x)² across and w·aspect along, aspect = FLAME_ASPECT + FLAME_STRETCH
    per terminal rise speed it moves at (≤ FLAME_ASPECT_MAX). A dead slot: zero velocity,
    scale, temperature and emission, identity orientation (finite)."""
    vx = 0.0
    vy = 0.0
    vz = 0.0
    width = 0.0
    temp = 0.0
    if alive[i]:
        x = life_fraction(age[i], life[i])
        temp = 1.0 - x
        width = params[SIZE] * BUMP * x * (1.0 - x) * (1.0 - x)
        vx = vel[i, 0]
        vy = vel[i, 1]
        vz = vel[i, 2]
    velocities[i, 0] = vx
    velocities[i, 1] = vy
    velocities[i, 2] = vz
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    rise = params[BUOYANCY] / max(params[DRAG], 1e-9)
    aspect = min(FLAME_ASPECT + FLAME_STRETCH * speed / max(rise, 1e-9), FLAME_ASPECT_MAX)
    if speed > 0.0:
        ax = vx / speed
        ay = vy / speed
        az = vz / speed
    else:
        ax = 1.0 if up == 0 else 0.0
        ay = 1.0 if up == 1 else 0.0
        az = 1.0 if up == 2 else 0.0
    qx, qy, qz, qw = axis_quaternion(ax, ay, az)
    orientations[i, 0] = qx
    orientations[i, 1] = qy
    orientations[i, 2] = qz
    orientations[i, 3] = qw
    scales[i, 0] = width
    scales[i, 1] = width * aspect
    scales[i, 2] = width
    temperature[i] = temp
    r, g, b = glow_color(ramp, temp)
    emission[i, 0] = r
    emission[i, 1] = g
    emission[i, 2] = b
    top = max(r, max(g, b))
    if top > 0.0:
        colors[i, 0] = r / top
        colors[i, 1] = g / top
        colors[i, 2] = b / top
    else:  # a dead or cold flame: the ramp's hottest hue, finite
        colors[i, 0] = 1.0
        colors[i, 1] = 0.0
        colors[i, 2] = 0.0


@device(inline=True)
def smoke_look(i, vel, age, life, alive, params, velocities, scales, opacity, colors):
    """Smoke slot i's per-frame outputs: velocities (S, 3) float32, scales (S,) float32
    diameters size·(1 + growth·x), opacity (S,) float32 opacity·(1 − x), colors (S, 3) float32
    the pool's colour (params[COLOR_R:COLOR_R + 3]). A dead slot: zero velocity, scale and opacity."""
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
        colors[i, c] = params[COLOR_R + c]
