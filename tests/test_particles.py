"""Fire and smoke pools (MODEL §8): curl noise, emission, motion, ids, looks; kernel vs oracle.

The scene is built here (an icosphere, a 3×3×3 block grid, slightly turned blocks, hand-set
vertex states), so these tests need nothing of the bake pipeline.
"""

from dataclasses import dataclass

import numpy as np
import pytest
import scipy.spatial
import scipy.stats
import trimesh

from burnbake.model.blockgrid import build_block_grid
from burnbake.model.glow import glow_ramp
from burnbake.model.interior import build_interior
from burnbake.model.build import vertex_fans
from burnbake.model.params import particle_tables
from burnbake.backends.cpu_pools import particle_frame, step_particles
from burnbake.model.particles import (FIRE_KEYS, SMOKE_KEYS, ParticleParams, ParticlePools,
                                      area_weights)
from burnbake.physics import NEVER
from burnbake.physics import particles as P
from burnbake.physics.blocks import block_matrix
from burnbake.physics.noise import curl_noise, lattice3, potential_grad
from burnbake.inputs.preset import load_preset
from burnbake.tools.oracles.particles import (reference_curl, reference_emitters, reference_looks,
                                          reference_particles_step, reference_surface,
                                          reference_weights)
from burnbake.model.topology import face_blocks

DT = 1.0 / 48.0
RAMP = glow_ramp((1100.0, 1900.0), 6.0)  # wood's flames


@dataclass
class Scene:
    """A small burning object: the arrays particles_step reads, and the states we set."""

    rest: np.ndarray
    faces: np.ndarray
    grid: object
    mats: np.ndarray
    fans: tuple
    L0: np.ndarray
    L: np.ndarray
    heat_step: np.ndarray
    weight: np.ndarray
    area_unit: float
    interior: object
    removed_step: np.ndarray
    delay: int = 2
    cooldown: int = 10**6
    rigid: bool = False
    seed: int = 7
    up: int = 1

    def set_states(self, burning=None, burnt=None, inert=None, cold=None, ready_at=None):
        """Set the vertices of each mask (V,) bool: BURNING from step `delay` on; BURNT, out
        at step 0 (so cooling while n + 1 < cooldown); INERT; COLD; READY at step n1 for
        ready_at = (mask, n1)."""
        for mask, hs, L, L0 in ((cold, NEVER, 40, 40), (burning, 0, 10, 40),
                                (burnt, -self.delay - 40, 0, 40), (inert, 0, 0, 0)):
            if mask is not None:
                self.heat_step[mask] = hs
                self.L[mask] = L
                self.L0[mask] = L0
        if ready_at is not None:
            mask, n1 = ready_at
            self.heat_step[mask] = n1
            self.L[mask] = 40
            self.L0[mask] = 40

    def weights(self, n):
        """(fire, smoke) (B,) area weights emitting in step n's particle pass."""
        return reference_weights(n, self.grid.vertex_block, self.grid.count, self.weight,
                                 self.heat_step, self.L, self.L0, self.delay, self.cooldown)

    def kernel_args(self, n):
        g = self.grid
        return dict(member_ptr=g.member_ptr, members=g.members,
                    rest=self.rest, pos=self.rest, L=self.L, heat_step=self.heat_step, L0=self.L0,
                    fan_ptr=self.fans[0], fan_a=self.fans[1], fan_c=self.fans[2],
                    lookup=g.lookup, dims=g.dims, to_grid=g.to_grid, mats=self.mats,
                    delay=self.delay, cooldown=self.cooldown, seed=self.seed,
                    up=self.up, weight=self.weight, interior=self.interior,
                    removed_step=self.removed_step)

    def reference_args(self, n):
        a = self.kernel_args(n)
        for k in ("fan_ptr", "fan_a", "fan_c"):
            del a[k]
        return dict(a, faces=self.faces, vertex_block=self.grid.vertex_block)

    def surface(self):
        g = self.grid
        return reference_surface(self.rest, self.rest, self.faces, g.vertex_block, g.lookup,
                                 g.dims.astype(np.int64), g.to_grid, self.mats, self.rigid,
                                 self.up)


def make_scene(subdiv=2, turn=0.15, interior=True, **kw) -> Scene:
    s = trimesh.creation.icosphere(subdiv)
    rest = np.ascontiguousarray(s.vertices, np.float32)
    faces = np.ascontiguousarray(s.faces, np.int32)
    g = build_block_grid(rest, (3, 3, 3))
    weight, unit = area_weights(rest, faces)
    inside = (build_interior(rest, faces, face_blocks(rest, faces, g), g, resolution=24)
              if interior else None)
    rng = np.random.default_rng(3)
    axis = rng.normal(size=(g.count, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(0, turn, g.count)  # blocks already tilted a little
    orient = np.concatenate([axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)[:, None]],
                            axis=1).astype(np.float32)
    mats = np.zeros((g.count, 3, 4))
    for b in range(g.count):
        block_matrix(b, orient, g.midpoint, mats)
    V = len(rest)
    return Scene(rest=rest, faces=faces, grid=g, mats=mats, fans=vertex_fans(faces, V),
                 L0=np.full(V, 40, np.int32), L=np.full(V, 40, np.int32),
                 heat_step=np.full(V, NEVER, np.int32), weight=weight, area_unit=unit,
                 interior=inside, removed_step=np.full(g.count, NEVER, np.int32), **kw)


def _for_preset(preset, diagonal, **scene) -> ParticleParams:
    """A preset's pools resolved as a bake resolves them (model.params), at DT."""
    fire, smoke = particle_tables(preset, diagonal, DT)
    return ParticleParams.for_scene(fire, smoke, preset.particles.fire.count,
                                    preset.particles.smoke.count, DT, **scene)


def make_params(fire=64, smoke=48, fire_set=(), smoke_set=(), overrides=(), scene=None
                ) -> ParticleParams:
    """Wood's particles at fps 24 × 2 substeps on the unit icosphere (D = 2√3), with
    fire_set / smoke_set pairs (index, value) written over the resolved arrays; the scene's
    area unit and interior margins (a default scene's when none is given)."""
    preset = load_preset("wood", [f"particles.fire.count={fire}",
                                  f"particles.smoke.count={smoke}", *overrides])
    sc = scene or _DEFAULT_SCENE
    h = sc.interior.h if sc.interior is not None else 0.0
    p = _for_preset(preset, 2.0 * np.sqrt(3.0), area_unit=sc.area_unit, margin=0.75 * h,
                    deep=1.5 * h, delay=sc.delay, cooldown=min(sc.cooldown, 2**30),
                    rigid=sc.rigid)
    p.fire[P.DENSITY] = 1e12  # every dead flame respawns at once (the rate has its own test)
    for i, v in fire_set:
        p.fire[i] = v
    for i, v in smoke_set:
        p.smoke[i] = v
    return p


_DEFAULT_SCENE = make_scene()


def run(scene, params, steps, start=1, pools=None, record=None):
    pools = pools or ParticlePools.empty(params.fire_count, params.smoke_count)
    for n in range(start, start + steps):
        step_particles(pools, params, n, **scene.kernel_args(n))
        if record is not None:
            record.append((n, pools.copy()))
    return pools


# --- curl noise ---------------------------------------------------------------------------


def _points(count, seed=0):
    return np.random.default_rng(seed).uniform(-20.0, 20.0, (count, 3))


def test_potential_gradient_is_the_derivative():
    h = 1e-5
    for p in _points(200):
        out = np.array(potential_grad(11, *p)).reshape(3, 4)  # per component: value, gradient
        assert np.all((out[:, 0] >= 0) & (out[:, 0] < 1))
        fd = np.array([(np.array(potential_grad(11, *(p + h * e)))[0::4]
                        - np.array(potential_grad(11, *(p - h * e)))[0::4]) / (2 * h)
                       for e in np.eye(3)]).T  # fd[c, a] = ∂ψ_c / ∂x_a
        assert np.allclose(out[:, 1:], fd, atol=1e-6)


def test_potential_is_its_lattice_at_lattice_points_and_its_fields_differ():
    rng = np.random.default_rng(3)
    for i, j, k in rng.integers(-1000, 1000, (50, 3)):
        fields = np.array(lattice3(4, i, j, k))
        assert np.all((fields >= 0) & (fields < 2 ** 21) & (fields == np.floor(fields)))
        assert np.array_equal(np.array(potential_grad(4, float(i), float(j), float(k)))[0::4],
                              fields / 2 ** 21)
    # the three components are three different fields (decorrelated, not one field thrice)
    vals = np.array([potential_grad(4, *p)[0::4] for p in _points(2000, seed=5)])
    corr = np.corrcoef(vals.T)
    assert np.abs(corr[np.triu_indices(3, 1)]).max() < 0.1


def test_curl_noise_is_divergence_free():
    h = 1e-4
    div, jac = [], []

    def curl(p):
        return np.array(curl_noise(3, *p))

    for p in _points(400, seed=1):
        # d[a, c] = ∂curl_c / ∂x_a by central differences
        d = np.array([(curl(p + h * e) - curl(p - h * e)) / (2 * h) for e in np.eye(3)])
        div.append(np.trace(d))
        jac.append(d)
    jac = np.array(jac)
    assert np.abs(div).max() < 1e-6
    assert np.sqrt((jac ** 2).mean()) > 0.5  # the field itself varies strongly
    # a gradient field of the same noise (∇ψx) is not divergence-free: the test can tell
    grad_div = [sum((potential_grad(3, *(p + h * e))[1 + a]
                     - potential_grad(3, *(p - h * e))[1 + a]) / (2 * h)
                    for a, e in enumerate(np.eye(3))) for p in _points(50, seed=2)]
    assert np.abs(grad_div).max() > 0.1


def test_curl_noise_is_normalised_and_matches_the_reference():
    pts = _points(3000, seed=4)
    c = np.array([curl_noise(9, *p) for p in pts])
    assert np.all(np.abs(np.sqrt((c ** 2).mean(axis=0)) - 1.0) < 0.1)
    assert np.all(np.abs(c.mean(axis=0)) < 0.1)
    assert np.allclose(c[:100], reference_curl(9, pts[:100]), atol=1e-7)


# --- emission -----------------------------------------------------------------------------


def test_emission_follows_the_burning_area():
    sc = make_scene(subdiv=3)
    g = sc.grid
    rng = np.random.default_rng(0)
    share = (np.arange(g.count) % 4) / 3.0  # blocks burn 0, 1/3, 2/3 or all of their members
    # only surfaces facing up enough to hold a flame (FACING_DOWN), whatever the blocks' turns
    up_facing = sc.rest[:, 1] > -0.3
    sc.set_states(burning=(rng.random(len(sc.rest)) < share[g.vertex_block]) & up_facing)
    fire_w, _ = sc.weights(1)
    assert (fire_w == 0).any() and len(set(fire_w[fire_w > 0])) > 5
    F = 20000
    params = make_params(F, 0, fire_set=[(P.OFFSET, 0.0)], scene=sc)
    pools = run(sc, params, 1)
    assert pools.fire.alive.all()  # every dead slot respawns when the births outnumber them
    world, normal = sc.surface()
    sites = world + params.fire[P.MARGIN] * normal  # a flame starts no nearer than the margin
    dist, v = scipy.spatial.cKDTree(sites).query(pools.fire.pos.astype(np.float64))
    assert dist.max() < 1e-5
    per_block = np.bincount(g.vertex_block[v], minlength=g.count)
    assert np.all(per_block[fire_w == 0] == 0)
    hot = fire_w > 0
    expected = F * fire_w[hot] / fire_w.sum()
    assert scipy.stats.chisquare(per_block[hot], expected).pvalue > 1e-3
    # each burning vertex as likely as its share of the surface
    burn, _ = reference_emitters(2, sc.heat_step, sc.L, sc.L0, sc.delay, sc.cooldown)
    per_vertex = np.bincount(v, minlength=len(sc.rest))
    assert np.all(per_vertex[~burn] == 0)
    w = sc.weight[burn].astype(np.float64)
    assert w.std() > 0.05 * w.mean()  # the icosphere's areas differ enough to tell
    assert scipy.stats.chisquare(per_vertex[burn], F * w / w.sum()).pvalue > 1e-3


def test_area_weights_share_the_surface():
    s = trimesh.creation.icosphere(2)
    weight, unit = area_weights(s.vertices, s.faces)
    assert weight.dtype == np.int32 and weight.min() >= 1
    assert weight.sum() * unit == pytest.approx(s.area, rel=1e-5)
    tri = s.area_faces
    share = np.bincount(s.faces.reshape(-1), np.repeat(tri / 3, 3), len(s.vertices))
    assert np.allclose(weight * unit, share, rtol=1e-4)


def test_no_flame_starts_on_a_surface_facing_down():
    sc = make_scene()
    sc.set_states(burning=np.ones(len(sc.rest), bool))
    params = make_params(4000, 0, fire_set=[(P.OFFSET, 0.0)])
    pools = run(sc, params, 1)
    world, normal = sc.surface()
    sites = world + params.fire[P.MARGIN] * normal
    _, v = scipy.spatial.cKDTree(sites).query(pools.fire.pos[pools.fire.alive == 1])
    assert normal[v, 1].min() >= P.FACING_DOWN
    assert (normal[:, 1] < P.FACING_DOWN).sum() > 10  # there were such sites to refuse
    assert 0 < pools.fire.alive.mean() < 1


def test_spawns_sit_off_emitting_vertices_along_their_normals():
    sc = make_scene()
    y = sc.rest[:, 1]
    n = 1
    sc.set_states(burning=y > 0.3, burnt=y < -0.6, inert=np.abs(y) < 0.05,
                  ready_at=((y > 0.1) & (y < 0.3), n + 1))
    burn, smol = reference_emitters(n + 1, sc.heat_step, sc.L, sc.L0, sc.delay, sc.cooldown)
    assert burn.sum() > 10 and smol.sum() > 10
    params = make_params(2000, 1000, smoke_set=[(P.SMOLDER_RATE, 1e12)])
    pools = run(sc, params, 1, start=n)
    world, normal = sc.surface()
    for pool, p, emitter in ((pools.fire, params.fire, burn), (pools.smoke, params.smoke, smol)):
        assert pool.alive.all()
        sites = world + max(p[P.OFFSET], p[P.MARGIN]) * normal
        dist, v = scipy.spatial.cKDTree(sites).query(pool.pos.astype(np.float64))
        assert dist.max() < 1e-5
        assert emitter[v].all()
        assert np.allclose(pool.vel, p[P.SPEED] * normal[v], atol=1e-6)
        assert np.all(pool.age == 0) and np.all(pool.ids == n * pool.count + np.arange(pool.count))
        lo, hi = p[P.LIFETIME] * (1 - p[P.JITTER]), p[P.LIFETIME] * (1 + p[P.JITTER])
        assert pool.life.min() >= lo * (1 - 1e-6) and pool.life.max() <= hi * (1 + 1e-6)
        assert pool.life.std() > 0.1 * (hi - lo)


def test_nothing_spawns_where_nothing_burns_and_the_pools_drain():
    sc = make_scene()
    params = make_params(200, 120, fire_set=[(P.LIFETIME, 8 * DT)],
                         smoke_set=[(P.LIFETIME, 12 * DT), (P.SMOLDER_RATE, 100.0)])
    sc.set_states(cold=np.ones(len(sc.rest), bool))
    pools = run(sc, params, 10)
    assert not pools.fire.alive.any() and not pools.smoke.alive.any()
    assert np.array_equal(pools.fire.ids, np.arange(200))  # nothing ever spawned
    sc.set_states(burning=sc.rest[:, 1] > 0)
    pools = run(sc, params, 10, start=11, pools=pools)
    # a dead flame respawns the next step: the only dead slots are the ones that just died
    assert np.all(pools.fire.death_step[pools.fire.alive == 0] == 20)
    assert pools.smoke.alive.any()  # flames hand off to smoke
    # everything burns out, long ago enough that nothing smoulders either
    sc.cooldown = 5
    sc.set_states(burnt=np.ones(len(sc.rest), bool))
    assert sc.weights(21)[0].sum() == 0 and sc.weights(21)[1].sum() == 0
    fire_ids = pools.fire.ids.copy()
    history = []
    run(sc, params, 40, start=21, pools=pools, record=history)
    for n, state in history:
        assert np.array_equal(state.fire.ids, fire_ids)  # no new flames
        if n > 21 + 8 * 1.3:
            assert not state.fire.alive.any()
    assert not history[-1][1].smoke.alive.any()
    # smoke spawned after the burn-out only from flames dying then
    births = [n for n, state in history if np.any(state.smoke.ids // 120 == n)]
    assert births and max(births) <= 21 + 8 * 1.3 + 1


def test_a_flame_goes_out_soon_after_its_site_stops_burning():
    sc = make_scene()
    top = sc.rest[:, 1] > 0
    sc.set_states(burning=top)
    life = 96 * DT  # far longer than the test
    params = make_params(300, 0, fire_set=[(P.LIFETIME, life), (P.JITTER, 0.0)])
    pools = run(sc, params, 10)
    assert pools.fire.alive.all() and np.all(top[pools.fire.site])
    half = sc.rest[:, 1] > 0.5
    sc.set_states(burnt=top & ~half)  # the fuel runs out under some flames
    pools = run(sc, params, int(P.FLAME_FADE * life / DT) + 2, start=11, pools=pools)
    alive = pools.fire.alive == 1
    assert alive.any() and np.all(half[pools.fire.site[alive]])
    # the ones that went out did so early, not at the end of their lives
    assert np.all(pools.fire.age[alive] < life)


def test_live_flames_settle_on_density_times_burning_area():
    # births of density·area·dt/lifetime a step: the live count settles on density·area
    # (capped by the pool), starting small rather than flaring the whole pool
    sc = make_scene()
    for top in (0.5, -0.2):
        sc.set_states(cold=np.ones(len(sc.rest), bool))
        sc.set_states(burning=sc.rest[:, 1] > top)
        fire_w, _ = sc.weights(1)
        area = fire_w.sum() * sc.area_unit
        F = 3000
        density = 0.5 * F / area  # half the pool
        # a life of 12.5 steps: each flame is seen alive after 13 steps' passes
        params = make_params(F, 0, fire_set=[(P.DENSITY, density), (P.LIFETIME, 12.5 * DT),
                                             (P.JITTER, 0.0)])
        history = []
        run(sc, params, 150, record=history)
        born = int((history[0][1].fire.ids >= F).sum())
        assert born <= 1.3 * density * area * DT / (12.5 * DT) + 10  # no flare
        live = np.mean([state.fire.alive.sum() for _, state in history[100:]])
        assert live == pytest.approx(density * area * 13 / 12.5, rel=0.06), top
        # a pool too small for the area is full, but for the slots that died this step
        params = make_params(200, 0, fire_set=[(P.DENSITY, density), (P.LIFETIME, 12 * DT)])
        full = run(sc, params, 80)
        assert full.fire.alive.mean() >= 1 - 1.5 / 12


def test_particles_are_kept_outside_the_object():
    # flames started on the sphere's lower side rise straight into it; the interior test
    # pushes them back out (to the margin) and culls those too deep, blocks turned or removed
    from burnbake.tools.lookstats import winding_numbers

    def inside_share(sc, pool):
        world, _ = sc.surface()
        live = pool.alive == 1
        return (winding_numbers(world, sc.faces, pool.pos[live]) > 0.5).mean()

    still = [(P.LIFETIME, 60 * DT), (P.TURBULENCE, 0.0), (P.SPEED, 0.0), (P.OFFSET, 0.0)]
    shares = {}
    for interior in (True, False):
        sc = make_scene(interior=interior)
        y = sc.rest[:, 1]
        sc.set_states(burning=(y < -0.25) & (y > -0.45), burnt=(y < -0.5))
        params = make_params(600, 300, fire_set=still, smoke_set=[(P.SMOLDER_RATE, 200.0)],
                             scene=sc)
        pools = run(sc, params, 40)
        shares[interior] = inside_share(sc, pools.fire)
        if interior:
            assert inside_share(sc, pools.smoke) <= 0.1  # smoke never goes through the body
            margin = params.fire[P.MARGIN]
            assert margin > 0
    assert shares[False] > 0.5  # without the test they rise through the body
    assert shares[True] <= 0.1
    # a removed block's material is gone: nothing is pushed out of it any more
    sc = make_scene()
    sc.removed_step[:] = 0
    sc.set_states(burning=(sc.rest[:, 1] < -0.25) & (sc.rest[:, 1] > -0.45))
    pools = run(sc, make_params(600, 0, fire_set=still, scene=sc), 40)
    assert inside_share(sc, pools.fire) > 0.3  # (they start a margin out, so rise in later)


def test_the_inside_test_is_skipped_while_a_slot_moves_less_than_its_clearance():
    # MODEL §8's shortcut: each test leaves a clearance, (d − margin)/√3 (GRID_REACH voxels
    # off the grid); a slot that moved less keeps it, less the move, and is not tested
    from burnbake.model.interior import distance_at
    from burnbake.physics.inside import CLEAR_SHARE, GRID_REACH

    sc = make_scene(turn=0.0)
    params = make_params(2, 0, fire_set=[(P.TURBULENCE, 0.0), (P.BUOYANCY, 0.0),
                                         (P.DRAG, 0.0), (P.LIFETIME, 100 * DT)], scene=sc)
    p, h = params.fire, sc.interior.h
    margin = p[P.MARGIN]
    pools = ParticlePools.empty(2, 0)
    fire = pools.fire
    # slot 0 drifts at 0.1 h a step, 2.5 h off the unit sphere (inside the grid); slot 1 far
    # off the grid, still
    fire.pos[:] = [[0.0, 1.0 + 2.5 * h, 0.0], [0.0, 5.0, 0.0]]
    fire.vel[:] = [[0.1 * h / DT, 0.0, 0.0], [0.0, 0.0, 0.0]]
    fire.alive[:] = 1
    fire.age[:] = DT  # not fresh: they moved before
    fire.life[:] = 100 * DT
    run(sc, params, 1, pools=pools)  # clearance 0: both tested, each left its clearance
    d = distance_at(sc.interior, fire.pos[:1])[0]
    assert d > margin
    assert np.isclose(fire.clear[0], CLEAR_SHARE * (d - margin), rtol=1e-4)
    assert np.isclose(fire.clear[1], CLEAR_SHARE * (GRID_REACH * h - margin), rtol=1e-4)
    before = fire.clear.copy()
    run(sc, params, 3, start=2, pools=pools)
    assert np.allclose(fire.clear, before - [0.3 * h, 0.0], atol=1e-6)  # less the moves
    # while it has clearance left a slot is not tested, even where the test would push it:
    # put it inside the sphere
    fire.pos[1] = [0.0, 0.9, 0.0]
    fire.clear[1] = 1.0
    run(sc, params, 1, start=5, pools=pools)
    assert np.allclose(fire.pos[1], [0.0, 0.9, 0.0]) and fire.alive[1] == 1
    # a slot fresh from a spawn (age 0) is tested whatever clearance its last life left
    fire.age[1] = 0.0
    run(sc, params, 1, start=6, pools=pools)
    assert fire.alive[1] == 1 and fire.pos[1, 1] > 0.91  # pushed out, up the pole
    assert distance_at(sc.interior, fire.pos[1:])[0] > 0.5 * margin  # out, about the margin
    assert fire.clear[1] == 0.0  # pushed: tested again next step


# --- motion -------------------------------------------------------------------------------


def test_velocity_agrees_with_motion_between_frames():
    # (without the interior test: a push out of the body moves a particle by more than its
    # velocity says, as a collision does)
    sc = make_scene(interior=False)
    sc.set_states(burning=sc.rest[:, 1] > 0)
    params = make_params(300, 200, scene=sc)
    history = []
    run(sc, params, 48, record=history)
    K = 2  # a frame of the default bake (24 fps, 2 substeps)
    frames = [state for n, state in history if n % K == 0]
    checked = 0
    for a, b in zip(frames, frames[1:]):
        for pa, pb in ((a.fire, b.fire), (a.smoke, b.smoke)):
            same = (pa.alive == 1) & (pb.alive == 1) & (pa.ids == pb.ids)
            moved = (pb.pos[same] - pa.pos[same]) / (K * DT)
            mean_v = 0.5 * (pa.vel[same] + pb.vel[same])
            scale = np.linalg.norm(mean_v, axis=1, keepdims=True) + 1e-3
            assert np.all(np.abs(moved - mean_v) <= 0.05 * scale)
            checked += same.sum()
    assert checked > 1000


def test_terminal_velocity_is_wind_plus_buoyancy_over_drag():
    sc = make_scene()
    sc.set_states(burning=sc.rest[:, 1] < 0)
    wind = np.array([0.3, 0.0, -0.1])
    sets = [(P.TURBULENCE, 0.0), (P.LIFETIME, 100.0), (P.WIND_X, wind[0]),
            (P.WIND_X + 1, wind[1]), (P.WIND_X + 2, wind[2])]
    params = make_params(50, 0, fire_set=sets)
    pools = run(sc, params, 400)
    expected = wind + np.array([0.0, params.fire[P.BUOYANCY] / params.fire[P.DRAG], 0.0])
    assert np.allclose(pools.fire.vel, expected, atol=1e-4)


# --- the kernel against the oracle --------------------------------------------------------


@pytest.mark.parametrize("rigid", [False, True])
def test_kernel_matches_the_numpy_reference(rigid):
    sc = make_scene(rigid=rigid)
    rng = np.random.default_rng(1)
    pick = rng.random(len(sc.rest))
    sc.set_states(burning=pick < 0.3, burnt=pick > 0.8)
    F, S = 48, 32
    params = make_params(F, S, fire_set=[(P.LIFETIME, 4 * DT), (P.HANDOFF, 0.7),
                                         (P.TURBULENCE, 3.0), (P.WIND_X, 0.2),
                                         (P.DENSITY, 16.0)],
                         smoke_set=[(P.LIFETIME, 5 * DT), (P.SMOLDER_RATE, 150.0)], scene=sc)
    pools = ParticlePools.empty(F, S)
    handoffs = smolders = 0
    for n in range(1, 15):
        if n == 8:  # the fire moves on: some flames out, new ones lit
            sc.set_states(burning=(pick > 0.5) & (pick < 0.7), burnt=pick < 0.1)
        if n == 11:  # a block goes: its voxels are empty
            sc.removed_step[sc.grid.vertex_block[np.argmin(sc.rest[:, 1])]] = 10
        expected = reference_particles_step(n, pools, params, **sc.reference_args(n))
        before = pools.copy()
        step_particles(pools, params, n, **sc.kernel_args(n))
        for got, want in ((pools.fire, expected.fire), (pools.smoke, expected.smoke)):
            for name in ("alive", "ids", "death_step"):
                assert np.array_equal(getattr(got, name), getattr(want, name)), (n, name)
            for name in ("pos", "vel", "age", "life"):
                assert np.allclose(getattr(got, name), getattr(want, name), atol=2e-6), (n, name)
            # the same clearances: the same shortcut (MODEL §8), by the oracle's own arithmetic
            assert np.allclose(got.clear, want.clear, atol=1e-5), n
        new = np.flatnonzero(pools.smoke.ids != before.smoke.ids)
        from_fire = [q for q in new if any(pools.fire.death_step[f] == n
                                           and np.array_equal(pools.smoke.pos[q], pools.fire.pos[f])
                                           for f in range(q, F, S))]
        handoffs += len(from_fire)
        smolders += len(new) - len(from_fire)
        pools = expected  # keep the oracle's rounding from piling up on the kernel's
    assert handoffs > 5 and smolders > 5


# --- ids, determinism, empty pools --------------------------------------------------------


def test_ids_are_unique_per_spawn():
    sc = make_scene()
    sc.set_states(burning=sc.rest[:, 1] < 0.2, burnt=sc.rest[:, 1] > 0.7)
    F, S = 100, 60
    params = make_params(F, S, fire_set=[(P.LIFETIME, 5 * DT)],
                         smoke_set=[(P.LIFETIME, 7 * DT), (P.SMOLDER_RATE, 150.0)])
    history = []
    run(sc, params, 40, record=history)
    for pool_of, N in ((lambda s: s.fire, F), (lambda s: s.smoke, S)):
        spawned = []
        last = np.arange(N)
        for n, state in history:
            ids = pool_of(state).ids
            assert len(np.unique(ids)) == N  # unique within a frame
            assert np.array_equal(ids % N, np.arange(N))
            changed = ids != last
            assert np.all(ids[changed] // N == n)  # a new id names its spawn step
            spawned.extend(ids[changed])
            last = ids
        assert len(spawned) > 2 * N and len(np.unique(spawned)) == len(spawned)
        assert min(spawned) >= N  # never the id of a slot that never spawned


def test_a_fixed_seed_gives_identical_pools():
    def bake(seed):
        sc = make_scene(seed=seed)
        sc.set_states(burning=sc.rest[:, 1] < 0, burnt=sc.rest[:, 1] > 0.6)
        params = make_params(120, 80, fire_set=[(P.LIFETIME, 6 * DT)],
                             smoke_set=[(P.SMOLDER_RATE, 100.0)])
        pools = run(sc, params, 20)
        return pools.arrays()

    a, b, c = bake(7), bake(7), bake(8)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0]) and not np.array_equal(a[7], c[7])


@pytest.mark.parametrize("fire, smoke", [(0, 0), (0, 40), (40, 0)])
def test_pools_may_be_empty(fire, smoke):
    sc = make_scene(subdiv=1)
    sc.set_states(burning=sc.rest[:, 1] > 0, burnt=sc.rest[:, 1] < -0.5)
    params = make_params(fire, smoke, smoke_set=[(P.SMOLDER_RATE, 1e12)])
    assert (params.fire_count, params.smoke_count) == (fire, smoke)
    pools = run(sc, params, 5)
    f, s = particle_frame(pools, params, 5, RAMP)
    assert (f is None) == (fire == 0) and (s is None) == (smoke == 0)
    if fire:
        assert pools.fire.alive.all()
    if smoke:
        assert pools.smoke.alive.any()  # smoulder needs no flames


# --- looks and the writer's dicts ---------------------------------------------------------


def test_frame_outputs_are_what_the_writer_takes():
    sc = make_scene()
    sc.set_states(burning=sc.rest[:, 1] < 0, burnt=sc.rest[:, 1] > 0.6)
    F, S = 150, 90
    params = make_params(F, S, fire_set=[(P.LIFETIME, 10 * DT)],
                         smoke_set=[(P.SMOLDER_RATE, 20.0)])
    pools = run(sc, params, 17)
    assert 0 < pools.smoke.alive.sum() < S  # some dead slots to hide
    fire, smoke = particle_frame(pools, params, 17, RAMP)
    want = reference_looks(pools, params, RAMP)
    for got, ref, keys, N, pool in ((fire, want[0], FIRE_KEYS, F, pools.fire),
                                    (smoke, want[1], SMOKE_KEYS, S, pools.smoke)):
        assert set(got) == set(keys)
        for k in keys:
            assert got[k].dtype == (np.int64 if "ids" in k else np.float32), k
            assert np.all(np.isfinite(got[k])), k
            assert np.allclose(got[k], ref[k], atol=1e-6), k
        assert got["positions"].shape == got["velocities"].shape == got["colors"].shape == (N, 3)
        assert got["scales"].shape == ((N, 3) if "orientations" in keys else (N,))
        assert np.array_equal(np.sort(got["invisible_ids"]), np.sort(pool.ids[pool.alive == 0]))
        assert np.all(got["scales"][pool.alive == 0] == 0)
    # fire: hot and small at birth, peaking at a third of its life, cooling to deep red
    x = np.linspace(0, 1, 301)
    bump = P.BUMP * x * (1 - x) ** 2
    assert bump[0] == 0 and abs(bump.max() - 1) < 1e-4 and abs(x[bump.argmax()] - 1 / 3) < 0.01
    live = pools.fire.alive == 1
    assert np.allclose(fire["temperature"][live], 1 - pools.fire.age[live] / pools.fire.life[live],
                       atol=1e-6)
    assert np.all(smoke["opacity"] <= np.float32(params.smoke[P.OPACITY]))
    # flames are shaped like flames: taller than wide, turned onto their velocity, glowing
    # with the ramp at their temperature
    width, height = fire["scales"][live, 0], fire["scales"][live, 1]
    assert np.all(height >= P.FLAME_ASPECT * width * (1 - 1e-6))
    assert np.all(height <= P.FLAME_ASPECT_MAX * width * (1 + 1e-6))
    q = fire["orientations"][live].astype(np.float64)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
    x, y, z, w = q.T  # +Y turned by q
    turned = np.stack([2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)], 1)
    v = pools.fire.vel[live] / np.linalg.norm(pools.fire.vel[live], axis=1, keepdims=True)
    assert np.allclose(turned, v, atol=1e-5)
    assert np.all(fire["emission"][~live] == 0) and (fire["emission"][live] > 0).any()
    assert np.allclose(fire["colors"].max(axis=1), 1.0)


def test_params_resolve_relative_and_absolute_units():
    D = 3.0
    rel = _for_preset(load_preset("wood"), D)
    ab = _for_preset(load_preset("wood", ["units=absolute", "heat.heat_index=40"]), D)
    for k in (P.SIZE, P.OFFSET, P.SPEED, P.BUOYANCY, P.TURBULENCE):
        assert rel.fire[k] == pytest.approx(D * ab.fire[k])
        assert rel.smoke[k] == pytest.approx(D * ab.smoke[k])
    assert rel.fire[P.FREQUENCY] == pytest.approx(ab.fire[P.FREQUENCY] / D)
    for k in (P.LIFETIME, P.JITTER, P.DRAG, P.NOISE_SPEED, P.HANDOFF, P.DT):
        assert rel.fire[k] == ab.fire[k]
    assert (rel.fire_count, rel.smoke_count) == (3000, 1800)
    assert rel.fire[P.LIFETIME] == 0.8 and rel.fire[P.HANDOFF] == 0.3
    assert rel.smoke[P.GROWTH] == 2.0 and rel.smoke[P.OPACITY] == 0.6
    # per D² of surface → per unit²
    assert ab.smoke[P.SMOLDER_RATE] == 300.0 and ab.fire[P.DENSITY] == 5000.0
    assert rel.smoke[P.SMOLDER_RATE] == pytest.approx(300.0 / D**2)
    assert rel.fire[P.DENSITY] == pytest.approx(5000.0 / D**2) and rel.fire[P.DT] == DT
