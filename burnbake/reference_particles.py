"""A slow, obvious NumPy version of one particle step and of the particles' looks (MODEL §8).

The oracle for backends/cpu_particles. It draws the same hash numbers (rng.uniform and
rng.hash4, called from Python) but shares no other code with the kernels: the curl noise is
central differences of its own value noise over its own split of the lattice hashes, world
positions come from its own trilinear skinning, normals from the faces, and the block draws
from np.cumsum and np.searchsorted. Whole-array expressions for the motion,
a Python loop over slots for the spawns.
"""

from __future__ import annotations

import numpy as np

from .particles import ParticlePools, Pool
from .physics import BURNING, BURNT
from .physics import particles as P
from .physics.noise import CURL_RMS
from .physics.rng import STREAM_CURL, STREAM_FIRE, STREAM_SMOKE, hash4, uniform
from .reference import reference_states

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


def _move(pool: Pool, live, n, p, seed, up):
    """Age and move the slots in `live` through step n (in place); mark those that die."""
    if not live.any():
        return
    dt = p[P.DT]
    x = pool.pos[live].astype(np.float64)
    v = pool.vel[live].astype(np.float64)
    age = (pool.age[live].astype(np.float64) + dt).astype(np.float32)
    sample = x * p[P.FREQUENCY]
    sample[:, up] += n * dt * p[P.NOISE_SPEED]
    wind = p[P.WIND_X:P.WIND_X + 3]
    acc = p[P.TURBULENCE] * reference_curl(seed, sample) - p[P.DRAG] * (v - wind)
    acc[:, up] += p[P.BUOYANCY]
    v_new = v + acc * dt
    x = x + 0.5 * (v + v_new) * dt
    v = v_new
    pool.pos[live] = x
    pool.vel[live] = v
    pool.age[live] = age
    dies = np.flatnonzero(live)[age >= pool.life[live]]
    pool.alive[dies] = 0
    pool.death_step[dies] = n


def _life(p, seed, stream, slot, n):
    u = uniform(seed, stream, slot, n * P.DRAWS + P.DRAW_LIFE)
    return p[P.LIFETIME] * (1.0 + p[P.JITTER] * (2.0 * u - 1.0))


def _spawn(pool: Pool, i, n, p, counts, emitter, members, member_ptr, world, normal, seed,
           stream):
    """Respawn slot i over an emitter drawn block first (∝ counts), then within the block."""
    cum = np.concatenate([[0], np.cumsum(counts, dtype=np.int64)])
    total = int(cum[-1])
    u = uniform(seed, stream, i, n * P.DRAWS + P.DRAW_SITE)
    k = min(int(u * total), total - 1)
    b = int(np.searchsorted(cum, k, side="right") - 1)
    block = members[member_ptr[b]:member_ptr[b + 1]]
    candidates = block[emitter[block]]
    j = k - int(cum[b])
    if j >= len(candidates):
        return
    v = candidates[j]
    pool.pos[i] = world[v] + p[P.OFFSET] * normal[v]
    pool.vel[i] = p[P.SPEED] * normal[v]
    pool.age[i] = 0.0
    pool.life[i] = _life(p, seed, stream, i, n)
    pool.ids[i] = n * pool.count + i
    pool.alive[i] = 1
    pool.death_step[i] = -1


def reference_particles_step(n, pools: ParticlePools, params, *, burning, smolder, member_ptr,
                             members, vertex_block, rest, pos, faces, L, heat_step, L0, lookup,
                             dims, to_grid, mats, delay, cooldown, rigid, seed, up):
    """Step n of both pools: a new ParticlePools (the input is not changed). params: a
    ParticleParams. Scene arguments as step_particles', with faces (T, 3) and vertex_block
    (V,) in place of the fan CSR."""
    out = pools.copy()
    fire, smoke = out.fire, out.smoke
    fp, sp = params.fire, params.smoke
    burn, smol = reference_emitters(n + 1, heat_step, L, L0, delay, cooldown)
    world, normal = reference_surface(rest, pos, faces, vertex_block, lookup,
                                      np.asarray(dims, np.int64), to_grid, mats, rigid, up)

    # fire: live flames move; slots dead at the start respawn while anything burns
    fire_dead = fire.alive == 0
    _move(fire, ~fire_dead, n, fp, seed, up)
    if burning.sum() > 0:
        for i in np.flatnonzero(fire_dead):
            gate = uniform(seed, STREAM_FIRE, i, n * P.DRAWS + P.DRAW_RESPAWN)
            if gate >= fp[P.RESPAWN] * fp[P.DT] / fp[P.LIFETIME]:
                continue
            _spawn(fire, i, n, fp, burning, burn, members, member_ptr, world, normal, seed,
                   STREAM_FIRE)

    # smoke: live puffs move; a slot dead at the start takes a flame that died now, or smoulders
    smoke_dead = smoke.alive == 0
    _move(smoke, ~smoke_dead, n, sp, seed, up)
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
                break
        else:
            gate = uniform(seed, STREAM_SMOKE, q, n * P.DRAWS + P.DRAW_GATE)
            if smolder.sum() > 0 and burning.sum() > 0 and gate < sp[P.SMOLDER_RATE] * sp[P.DT]:
                _spawn(smoke, q, n, sp, smolder, smol, members, member_ptr, world, normal, seed,
                       STREAM_SMOKE)
    return out


def reference_looks(pools: ParticlePools, params):
    """(fire, smoke) dicts as particle_frame gives them (None for an empty pool)."""
    out = []
    for pool, p, kind in ((pools.fire, params.fire, "fire"), (pools.smoke, params.smoke, "smoke")):
        if pool.count == 0:
            out.append(None)
            continue
        live = pool.alive == 1
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(pool.life > 0, np.clip(pool.age / pool.life, 0.0, 1.0), 1.0)
        d = {"positions": pool.pos.copy(),
             "velocities": np.where(live[:, None], pool.vel, 0.0).astype(np.float32),
             "ids": pool.ids.copy(), "invisible_ids": pool.ids[~live]}
        if kind == "fire":
            temp = np.where(live, 1.0 - x, 0.0)
            d["scales"] = np.where(live, p[P.SIZE] * P.BUMP * x * (1 - x) ** 2, 0.0)
            d["temperature"] = temp
            knots = np.array([P.FIRE_COOL, P.FIRE_WARM, P.FIRE_HOT])
            d["colors"] = np.stack([np.interp(temp, [0.0, 0.5, 1.0], knots[:, c])
                                    for c in range(3)], axis=1)
        else:
            d["scales"] = np.where(live, p[P.SIZE] * (1 + p[P.GROWTH] * x), 0.0)
            d["opacity"] = np.where(live, p[P.OPACITY] * (1 - x), 0.0)
            d["colors"] = np.full((pool.count, 3), P.SMOKE_GREY)
        out.append({k: np.asarray(val, np.float32) if k not in ("ids", "invisible_ids") else val
                    for k, val in d.items()})
    return out[0], out[1]
