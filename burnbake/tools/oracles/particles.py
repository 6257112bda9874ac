"""A slow, obvious NumPy version of one particle step and of the particles' looks (MODEL §8).

The oracle for backends/cpu_particles. It draws the same hash numbers (rng.uniform and
rng.hash4, called from Python) but shares no other code with the kernels: the curl noise is
central differences of its own value noise over its own split of the lattice hashes, world
positions come from its own trilinear skinning, normals from the faces, the block and vertex
draws from np.cumsum and np.searchsorted over area weights, the interior's distance from its
own trilinear blend of the voxel cube (the gradient as differences across it). Whole-array
expressions for the motion, a Python loop over slots for the spawns.
"""

from __future__ import annotations

import numpy as np

from burnbake.model.interior import BAND
from burnbake.model.particles import ParticlePools, Pool
from burnbake.physics import BURNING, BURNT
from burnbake.physics import particles as P
from burnbake.physics.noise import CURL_RMS
from burnbake.physics.rng import STREAM_CURL, STREAM_FIRE, STREAM_SMOKE, hash4, uniform
from burnbake.tools.oracles.steps import reference_states

# step of the central differences, lattice units: truncation ~h², rounding ~1e-16 / h
_H = 1e-5


class _Lattice:
    """Lattice values of the curl potential, hashed once per point and remembered: one 64-bit
    hash of (i, (j, k)) per point, bits 63..43, 42..22 and 21..1 the three components' 21-bit
    values."""

    def __init__(self, seed: int):
        self.seed = int(seed)
        self.cache: dict = {}

    def value(self, component: int, i: int, j: int, k: int) -> float:
        key = (i, j, k)
        if key not in self.cache:
            off, span = 1 << 20, 1 << 21
            jk = ((j + off) % span) * span + (k + off) % span
            h = int(hash4(self.seed, STREAM_CURL, (i + off) % span, jk))
            self.cache[key] = tuple(((h >> shift) & 0x1FFFFF) / 2.0 ** 21
                                    for shift in (43, 22, 1))
        return self.cache[key][component]

    def noise(self, component: int, pts: np.ndarray) -> np.ndarray:
        """Value noise (N,) at pts (N, 3), lattice units: quintic-faded trilinear blend."""
        base = np.floor(pts)
        t = pts - base
        f = t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
        out = np.zeros(len(pts))
        for n, (i, j, k) in enumerate(base.astype(np.int64)):
            for di in (0, 1):
                for dj in (0, 1):
                    for dk in (0, 1):
                        w = ((f[n, 0] if di else 1 - f[n, 0]) * (f[n, 1] if dj else 1 - f[n, 1])
                             * (f[n, 2] if dk else 1 - f[n, 2]))
                        out[n] += w * self.value(component, i + di, j + dj, k + dk)
        return out


def reference_curl(seed: int, pts) -> np.ndarray:
    """(N, 3) curl of the three-field potential at pts (N, 3) (lattice units), by central
    differences, divided by CURL_RMS as the kernels do."""
    pts = np.asarray(pts, np.float64).reshape(-1, 3)
    lat = _Lattice(seed)
    # d[c][a] = ∂ψ_c / ∂x_a
    d = np.zeros((3, 3, len(pts)))
    for c in range(3):
        for a in range(3):
            e = np.zeros(3)
            e[a] = _H
            d[c, a] = (lat.noise(c, pts + e) - lat.noise(c, pts - e)) / (2 * _H)
    curl = np.stack([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]], axis=1)
    return curl / CURL_RMS


def reference_weights(n, vertex_block, block_count, weight, heat_step, L, L0, delay, cooldown):
    """(fire, smoke) (B,) int64: each block's area weight BURNING, and BURNT and cooling, in
    the state step n + 1 starts from."""
    burn, smol = reference_emitters(n + 1, heat_step, L, L0, delay, cooldown)
    w = np.asarray(weight, np.int64)
    return (np.bincount(vertex_block[burn], w[burn], block_count).astype(np.int64),
            np.bincount(vertex_block[smol], w[smol], block_count).astype(np.int64))


def _voxel_block(interior, x, table=None):
    """The block carrying the interior voxel that holds rest point x, −1 for none or outside."""
    g = interior.to_voxel[:, :3] @ x + interior.to_voxel[:, 3]
    dims = interior.dims.astype(np.int64)
    if not (np.all(g >= 0) and np.all(g < dims)):
        return -1
    table = interior.voxel_block if table is None else table
    return int(table[(int(g[0]) * dims[1] + int(g[1])) * dims[2] + int(g[2])])


def _site_block(rest, v, lookup, dims, to_grid):
    """The block in (live) lookup whose cell holds vertex v's rest position, −1 for none."""
    g = np.floor(to_grid[:, :3] @ rest[v].astype(np.float64) + to_grid[:, 3]).astype(np.int64)
    dims = np.asarray(dims, np.int64)
    if np.any(g < 0) or np.any(g >= dims):
        return -1
    return int(lookup[(g[0] * dims[1] + g[1]) * dims[2] + g[2]])


def reference_inside(pool: Pool, live, n, p, interior, removed_step, mats, up, grid, rest,
                     moved_by, moved=None, fresh=None):
    """Push the slots in `live` out of the object, or cull them, and keep them above the floor
    (in place): physics.inside.keep_outside's rule, by its own arithmetic (from the exact
    inverse of the site's block and one Newton step on reference_surface's blend, else the
    skinning's first-order inverse; grid the block grid's lookup, dims, to_grid; moved_by
    (V, 3) each vertex's internal displacement from rest: the voxel's nearest vertex's is
    taken off too). moved, fresh (N,): how far each slot moved this step and which had just
    spawned (_move's); where given, a slot not fresh that moved less than its clearance
    (pool.clear) skips the test, its clearance shrinking by the move, and every test leaves
    one: (d − margin)/√3 above the margin, (BAND + ½) voxels off the grid, else 0."""
    if interior is None and not p[P.USE_FLOOR]:
        return
    lookup, dims, to_grid = grid
    rigid = bool(p[P.RIGID])
    idx = np.flatnonzero(live)

    def blend(point, b):
        one = point[None, :]
        moved, _ = reference_surface(one, one, np.zeros((0, 3), np.int64), np.array([b]),
                                     lookup, np.asarray(dims, np.int64), to_grid, mats, rigid,
                                     up)
        return moved[0]

    for i in idx:
        x = pool.pos[i].astype(np.float64)
        if moved is not None:
            left = float(pool.clear[i]) - moved[i]
            if left > 0 and not fresh[i]:
                pool.clear[i] = left
                _floor(pool, i, x, p, up)
                continue
        site = int(pool.site[i])
        b = -1
        if interior is not None and site >= 0:
            b = _site_block(rest, site, lookup, dims, to_grid)
        if b >= 0:
            m = mats[b][:, :3]
            r = np.linalg.solve(m, x - mats[b][:, 3])
            r = r - np.linalg.solve(m, blend(r, b) - x)
        else:
            b = -1 if interior is None else _voxel_block(interior, x)
            r = x
            if b >= 0:
                r = 2.0 * x - blend(x, b)
                b = _voxel_block(interior, r)
        d = 1e30
        cell_r = r  # where the clearance is read
        if b >= 0:
            w = _voxel_block(interior, r, interior.voxel_vertex)
            if w >= 0:
                r = r - moved_by[w]
            cell_r = r
            near = _voxel_block(interior, r)
            if near >= 0 and removed_step[near] > n:
                d, grad = _distance(interior, r)
        if interior is not None:
            pool.clear[i] = _clearance(interior, cell_r, d, p[P.MARGIN])
        if d < p[P.MARGIN]:
            if d < -p[P.DEEP]:
                pool.alive[i] = 0
                pool.death_step[i] = n - 1
                continue
            w = mats[b][:, :3] @ grad
            if np.linalg.norm(w) > 0:
                w /= np.linalg.norm(w)
                x = x + (p[P.MARGIN] - d) * w
                v = pool.vel[i].astype(np.float64)
                inward = v @ w
                if inward < 0:
                    pool.vel[i] = v - inward * w
        _floor(pool, i, x, p, up)


def _floor(pool, i, x, p, up):
    """pos[i] ← x kept MARGIN above the floor (its velocity's downward part removed there)."""
    if p[P.USE_FLOOR] and x[up] < p[P.FLOOR] + p[P.MARGIN]:
        x[up] = p[P.FLOOR] + p[P.MARGIN]
        pool.vel[i, up] = max(pool.vel[i, up], 0.0)
    pool.pos[i] = x


def _clearance(interior, r, d, margin):
    """The clearance a test leaves a slot at rest point r: (d − margin)/√3 for its distance d
    (read here when the test did not: 1e30), (BAND + ½)·h off the grid; 0 within the margin."""
    u = interior.to_voxel[:, :3] @ r + interior.to_voxel[:, 3]
    if np.any(u < 0) or np.any(u >= interior.dims):
        d = (BAND + 0.5) * interior.h
    elif d >= 1e30:
        d, _ = _distance(interior, r)
    return (d - margin) / np.sqrt(3.0) if d > margin else 0.0


def _distance(interior, r):
    """(signed distance, gradient (3,) voxel units) of the interior at rest point r: trilinear
    over the voxel centres, clamped into the grid, the gradient by central differences of the
    same interpolant within the cell."""
    dims = interior.dims.astype(np.int64)
    grid = interior.sdf.reshape(tuple(dims)).astype(np.float64)
    u = interior.to_voxel[:, :3] @ r + interior.to_voxel[:, 3] - 0.5
    base = np.clip(np.floor(u).astype(np.int64), 0, dims - 2)
    t = np.clip(u - base, 0.0, 1.0)
    cube = grid[base[0]:base[0] + 2, base[1]:base[1] + 2, base[2]:base[2] + 2]

    def at(tt):
        w = [np.array([1 - tt[a], tt[a]]) for a in range(3)]
        return np.einsum("i,j,k,ijk->", w[0], w[1], w[2], cube)

    grad = np.zeros(3)
    for a in range(3):  # exact for a trilinear function: its differences along a, across [0, 1]
        lo, hi = t.copy(), t.copy()
        lo[a], hi[a] = 0.0, 1.0
        grad[a] = at(hi) - at(lo)
    return at(t), grad


def reference_emitters(n1, heat_step, L, L0, delay, cooldown):
    """(burning, smoldering) (V,) bool masks in the state step n1 starts from."""
    state = reference_states(n1, heat_step, L, L0, delay)
    since = n1 - (heat_step.astype(np.int64) + delay + L0)
    return state == BURNING, (state == BURNT) & (since < cooldown)


def reference_counts(n, vertex_block, block_count, heat_step, L, L0, delay, cooldown):
    """(burning, smolder) (B,) int32 per block for the particle pass of step n (states at
    n + 1), as the blocks' tally gives them."""
    burn, smol = reference_emitters(n + 1, heat_step, L, L0, delay, cooldown)
    return (np.bincount(vertex_block[burn], minlength=block_count).astype(np.int32),
            np.bincount(vertex_block[smol], minlength=block_count).astype(np.int32))


def reference_surface(rest, pos, faces, vertex_block, lookup, dims, to_grid, mats, rigid, up):
    """(world positions (V, 3), unit normals (V, 3)) float64 of the deformed surface: area-
    weighted face normals of pos, both moved by trilinear (or rigid) block skinning."""
    p = np.asarray(pos, np.float64)
    tri = p[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal = np.zeros_like(p)
    for c in range(3):
        np.add.at(normal, faces[:, c], fn)
    own = mats[vertex_block]  # (V, 3, 4)
    world = np.einsum("vij,vj->vi", own[:, :, :3], p) + own[:, :, 3]
    nworld = np.einsum("vij,vj->vi", own[:, :, :3], normal)
    if not rigid:
        g = np.asarray(rest, np.float64) @ to_grid[:, :3].T + to_grid[:, 3] - 0.5
        base = np.floor(g)
        t = g - base
        lo = np.clip(base.astype(np.int64), 0, dims - 1)
        hi = np.clip(base.astype(np.int64) + 1, 0, dims - 1)
        acc = np.zeros_like(p)
        nacc = np.zeros_like(p)
        wsum = np.zeros(len(p))
        for corner in range(8):
            bits = [(corner >> a) & 1 for a in range(3)]
            idx = [np.where(bits[a], hi[:, a], lo[:, a]) for a in range(3)]
            w = np.prod([np.where(bits[a], t[:, a], 1 - t[:, a]) for a in range(3)], axis=0)
            blk = lookup[(idx[0] * dims[1] + idx[1]) * dims[2] + idx[2]]
            ok = (blk >= 0) & (w > 0)
            m = mats[np.where(ok, blk, 0)]
            w = np.where(ok, w, 0.0)
            acc += w[:, None] * (np.einsum("vij,vj->vi", m[:, :, :3], p) + m[:, :, 3])
            nacc += w[:, None] * np.einsum("vij,vj->vi", m[:, :, :3], normal)
            wsum += w
        blend = wsum > 0
        world[blend] = acc[blend] / wsum[blend, None]
        nworld[blend] = nacc[blend] / wsum[blend, None]
    length = np.linalg.norm(nworld, axis=1)
    unit = np.zeros_like(nworld)
    unit[:, up] = 1.0
    good = length > 0
    unit[good] = nworld[good] / length[good, None]
    return world, unit


def _move(pool: Pool, live, n, p, seed, up, burning):
    """Age and move the slots in `live` through step n (in place); mark those that die. A
    flame whose site is not `burning` (V,) bool has its life cut to FLAME_FADE of a lifetime.
    Returns (N,) float64 how far each slot moved and (N,) bool which were fresh (age 0: not
    moved since they spawned), for the inside test's clearance."""
    moved = np.zeros(pool.count)
    fresh = pool.age == 0.0
    if not live.any():
        return moved, fresh
    dt = p[P.DT]
    x = pool.pos[live].astype(np.float64)
    v = pool.vel[live].astype(np.float64)
    age = (pool.age[live].astype(np.float64) + dt).astype(np.float32)
    idx = np.flatnonzero(live)
    site = pool.site[idx]
    out = (site >= 0) & ~burning[np.maximum(site, 0)]
    cut = (age[out] + np.float32(P.FLAME_FADE * p[P.LIFETIME])).astype(np.float32)
    pool.life[idx[out]] = np.minimum(pool.life[idx[out]], cut)
    sample = x * p[P.FREQUENCY]
    sample[:, up] += n * dt * p[P.NOISE_SPEED]
    wind = p[P.WIND_X:P.WIND_X + 3]
    acc = p[P.TURBULENCE] * reference_curl(seed, sample) - p[P.DRAG] * (v - wind)
    acc[:, up] += p[P.BUOYANCY]
    v_new = v + acc * dt
    step = 0.5 * (v + v_new) * dt
    x = x + step
    moved[live] = np.sqrt((step * step).sum(axis=1))
    v = v_new
    pool.pos[live] = x
    pool.vel[live] = v
    pool.age[live] = age
    dies = np.flatnonzero(live)[age >= pool.life[live]]
    pool.alive[dies] = 0
    pool.death_step[dies] = n
    return moved, fresh


def _life(p, seed, stream, slot, n):
    u = uniform(seed, stream, slot, n * P.DRAWS + P.DRAW_LIFE)
    return p[P.LIFETIME] * (1.0 + p[P.JITTER] * (2.0 * u - 1.0))


def _spawn(pool: Pool, i, n, p, weights, emitter, members, member_ptr, world, normal, seed,
           stream, weight, up, smoke):
    """Respawn slot i over an emitter drawn block first (∝ its emitting weight), then within
    the block (∝ each emitter's weight); no flame on a surface facing down."""
    cum = np.concatenate([[0], np.cumsum(weights, dtype=np.int64)])
    total = int(cum[-1])
    u = uniform(seed, stream, i, n * P.DRAWS + P.DRAW_SITE)
    k = min(int(u * total), total - 1)
    b = int(np.searchsorted(cum, k, side="right") - 1)
    block = members[member_ptr[b]:member_ptr[b + 1]]
    candidates = block[emitter[block]]
    running = np.cumsum(np.asarray(weight, np.int64)[candidates])
    j = k - int(cum[b])
    if not len(running) or j >= running[-1]:
        return
    v = candidates[int(np.searchsorted(running, j, side="right"))]
    if not smoke and normal[v, up] < P.FACING_DOWN:
        return
    pool.pos[i] = world[v] + max(p[P.OFFSET], p[P.MARGIN]) * normal[v]
    pool.vel[i] = p[P.SPEED] * normal[v]
    pool.age[i] = 0.0
    pool.life[i] = _life(p, seed, stream, i, n)
    pool.ids[i] = n * pool.count + i
    pool.alive[i] = 1
    pool.death_step[i] = -1
    pool.site[i] = -1 if smoke else v


def reference_particles_step(n, pools: ParticlePools, params, *, member_ptr, members,
                             vertex_block, rest, pos, faces, L, heat_step, L0, lookup, dims,
                             to_grid, mats, delay, cooldown, seed, up, weight, interior,
                             removed_step):
    """Step n of both pools: a new ParticlePools (the input is not changed). params: a
    ParticleParams. Scene arguments as step_particles', with faces (T, 3) and vertex_block
    (V,) in place of the fan CSR."""
    out = pools.copy()
    fire, smoke = out.fire, out.smoke
    fp, sp = params.fire, params.smoke
    burn, smol = reference_emitters(n + 1, heat_step, L, L0, delay, cooldown)
    world, normal = reference_surface(rest, pos, faces, vertex_block, lookup,
                                      np.asarray(dims, np.int64), to_grid, mats,
                                      bool(fp[P.RIGID]), up)
    B = len(member_ptr) - 1
    fire_w, smoke_w = reference_weights(n, vertex_block, B, weight, heat_step, L, L0, delay,
                                        cooldown)

    def chance(rate, dead):
        return 0.0 if dead == 0 else min(1.0, rate * fp[P.DT] / dead)

    # fire: live flames move and keep out; dead slots respawn at the birth rate
    fire_dead = fire.alive == 0
    fire_chance = chance(fp[P.DENSITY] * fire_w.sum() * fp[P.AREA_UNIT] / fp[P.LIFETIME],
                         fire_dead.sum())
    smoke_chance = chance(sp[P.SMOLDER_RATE] * smoke_w.sum() * sp[P.AREA_UNIT],
                          (smoke.alive == 0).sum())
    fire_moved, fire_fresh = _move(fire, ~fire_dead, n, fp, seed, up, burn)
    grid = (lookup, dims, to_grid)
    moved_by = pos.astype(np.float64) - rest.astype(np.float64)
    reference_inside(fire, (fire.alive == 1) & ~fire_dead, n, fp, interior, removed_step, mats, up,
                     grid, rest, moved_by, fire_moved, fire_fresh)
    # a culled slot is dead since "the step before", so it may respawn now
    fire_dead |= (fire.alive == 0) & (fire.death_step == n - 1)
    if fire_w.sum() > 0:
        for i in np.flatnonzero(fire_dead):
            gate = uniform(seed, STREAM_FIRE, i, n * P.DRAWS + P.DRAW_RESPAWN)
            if gate >= fire_chance:
                continue
            _spawn(fire, i, n, fp, fire_w, burn, members, member_ptr, world, normal, seed,
                   STREAM_FIRE, weight, up, False)

    # smoke: live puffs move; a slot dead at the start takes a flame that died now, or smoulders
    smoke_dead = smoke.alive == 0
    smoke_moved, smoke_fresh = _move(smoke, ~smoke_dead, n, sp, seed, up, burn)
    reference_inside(smoke, (smoke.alive == 1) & ~smoke_dead, n, sp, interior, removed_step, mats,
                     up, grid, rest, moved_by, smoke_moved, smoke_fresh)
    smoke_dead |= (smoke.alive == 0) & (smoke.death_step == n - 1)
    S, F = smoke.count, fire.count
    for q in np.flatnonzero(smoke_dead):
        for f in range(q, F, S):
            if fire.death_step[f] == n and (
                    uniform(seed, STREAM_FIRE, f, n * P.DRAWS + P.DRAW_GATE) < fp[P.HANDOFF]):
                smoke.pos[q] = fire.pos[f]
                smoke.vel[q] = fire.vel[f]
                smoke.age[q] = 0.0
                smoke.life[q] = _life(sp, seed, STREAM_SMOKE, q, n)
                smoke.ids[q] = n * S + q
                smoke.alive[q] = 1
                smoke.death_step[q] = -1
                smoke.site[q] = -1
                break
        else:
            gate = uniform(seed, STREAM_SMOKE, q, n * P.DRAWS + P.DRAW_GATE)
            if smoke_w.sum() > 0 and gate < smoke_chance:
                _spawn(smoke, q, n, sp, smoke_w, smol, members, member_ptr, world, normal, seed,
                       STREAM_SMOKE, weight, up, True)
    return out


def reference_looks(pools: ParticlePools, params, ramp, up=1):
    """(fire, smoke) dicts as particle_frame gives them (None for an empty pool); ramp (R, 3)
    the flame ramp."""
    out = []
    for pool, p, kind in ((pools.fire, params.fire, "fire"), (pools.smoke, params.smoke, "smoke")):
        if pool.count == 0:
            out.append(None)
            continue
        live = pool.alive == 1
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(pool.life > 0, np.clip(pool.age / pool.life, 0.0, 1.0), 1.0)
        vel = np.where(live[:, None], pool.vel, 0.0).astype(np.float64)
        d = {"positions": pool.pos.copy(), "velocities": vel.astype(np.float32),
             "ids": pool.ids.copy(), "invisible_ids": pool.ids[~live]}
        if kind == "fire":
            temp = np.where(live, 1.0 - x, 0.0)
            width = np.where(live, p[P.SIZE] * P.BUMP * x * (1 - x) ** 2, 0.0)
            speed = np.linalg.norm(vel, axis=1)
            rise = p[P.BUOYANCY] / p[P.DRAG]
            aspect = np.minimum(P.FLAME_ASPECT + P.FLAME_STRETCH * speed / rise,
                                P.FLAME_ASPECT_MAX)
            d["scales"] = np.stack([width, width * aspect, width], axis=1)
            axis = np.where(speed[:, None] > 0, vel / np.where(speed > 0, speed, 1)[:, None],
                            np.eye(3)[up])
            # the turn of +Y onto the axis: about Y × axis by the angle between them
            q = np.zeros((pool.count, 4))
            half = np.arccos(np.clip(axis[:, 1], -1, 1)) / 2
            cross = np.stack([axis[:, 2], np.zeros(pool.count), -axis[:, 0]], axis=1)
            cl = np.linalg.norm(cross, axis=1, keepdims=True)
            unit = np.where(cl > 1e-12, cross / np.where(cl > 1e-12, cl, 1), [1.0, 0.0, 0.0])
            q[:, :3] = unit * np.sin(half)[:, None]
            q[:, 3] = np.cos(half)
            d["orientations"] = q
            d["temperature"] = temp
            xs = np.linspace(0, 1, len(ramp))
            emission = np.stack([np.interp(temp, xs, ramp[:, c]) for c in range(3)], axis=1)
            d["emission"] = emission
            top = emission.max(axis=1, keepdims=True)
            d["colors"] = np.where(top > 0, emission / np.where(top > 0, top, 1), [1.0, 0.0, 0.0])
        else:
            d["scales"] = np.where(live, p[P.SIZE] * (1 + p[P.GROWTH] * x), 0.0)
            d["opacity"] = np.where(live, p[P.OPACITY] * (1 - x), 0.0)
            d["colors"] = np.tile(p[P.COLOR_R:P.COLOR_R + 3], (pool.count, 1))
        out.append({k: np.asarray(val, np.float32) if k not in ("ids", "invisible_ids") else val
                    for k, val in d.items()})
    return out[0], out[1]
