"""The CPU kernels against the NumPy oracle, and the physics' invariants (MODEL §2–4)."""

import numpy as np
import pytest
import trimesh

from burnbake.model.build import FrameOutputs
from burnbake.physics import BURNT, COLD, NEVER
from burnbake.tools.oracles.steps import (reference_arrival, reference_frame, reference_look_noise,
                                reference_step)
from conftest import make_sim, rest_mesh


def _random_mesh(seed):
    rng = np.random.default_rng(seed)
    base = [trimesh.creation.icosphere(2), trimesh.creation.box(),
            trimesh.creation.cylinder(0.5, 2.0, sections=12),
            trimesh.creation.torus(1.0, 0.3, major_sections=16, minor_sections=8)][seed % 4]
    v = base.vertices * rng.uniform(0.2, 5.0) + rng.normal(scale=0.02, size=base.vertices.shape)
    return rest_mesh(v, base.faces)


@pytest.mark.parametrize("seed", range(8))
def test_kernel_matches_the_numpy_oracle(seed):
    rng = np.random.default_rng(seed)
    overrides = [
        "refine.max_edge=0.2",
        f"burn.burn_time={rng.uniform(0.2, 1.0):.3f}",
        f"burn.ignition_delay={rng.uniform(0.0, 0.2):.3f}",
        f"deform.displacement_scale={rng.uniform(0.1, 0.9):.3f}",
        f"deform.bond_strength={rng.uniform(0.1, 0.9):.3f}",
        f"deform.meltability={rng.uniform(0.001, 0.2):.3f}",
        f"heat.spread_speed={rng.uniform(0.2, 1.0):.3f}",
        f"heat.irregularity.frequency={[0.0, 3.0][seed % 2]}",
        f"units={['relative', 'absolute'][seed % 3 == 2]}",
        "heat.spread=single",
    ]
    if seed % 3 == 2:  # the paper's literal units: L in steps, lengths in scene units
        overrides += ["heat.heat_index=40", "deform.gravity=0.5", "refine.max_edge=0.5",
                      "heat.spread_speed=1.0"]
    model, sim = make_sim(_random_mesh(seed), overrides, seed=seed)
    V = model.vertex_count
    heat = np.full(V, NEVER, np.int32)
    for v, start in sim.state.sources:
        heat = reference_arrival(model, heat, v, start)
    assert np.array_equal(heat, sim.state.heat_step)
    pos, L, drop = model.rest.copy(), model.L0.copy(), np.zeros(V, np.float32)
    out = FrameOutputs.empty(V)
    for _ in range(60):
        sim.step()
        pos, L, drop = reference_step(model, pos, L, heat, sim.state.step, drop)
    assert np.array_equal(L, sim.state.L)
    tol = 1e-5 * model.diagonal
    np.testing.assert_allclose(sim.state.pos, pos, atol=tol, rtol=0)
    np.testing.assert_allclose(sim.state.drop, drop, atol=tol, rtol=0)
    sim.frame(out)
    normals, colors, temp, char, state, emission = reference_frame(
        model, sim.state.pos, sim.state.L, sim.state.heat_step, sim.state.step)
    assert np.array_equal(out.state, state)
    np.testing.assert_allclose(out.temperature, temp, atol=1e-6)
    np.testing.assert_allclose(out.char, char, atol=1e-6)
    np.testing.assert_allclose(out.colors, colors, atol=1e-5)
    np.testing.assert_allclose(out.emission, emission, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(model.noise, reference_look_noise(model), atol=1e-6)
    assert (emission > 0).any() and np.ptp(model.noise[:, 1]) > 0.3
    np.testing.assert_allclose(out.normals, normals, atol=1e-4)
    # the test must have exercised burning and moving vertices
    assert (L < model.L0).any() and np.abs(pos - model.rest).max() > 0


def test_a_cold_mesh_stays_still():
    model, sim = make_sim(_random_mesh(0))
    sim.state.heat_step[:] = NEVER  # no source reaches anything
    for _ in range(50):
        sim.step()
    assert np.array_equal(sim.state.pos, model.rest)
    assert np.array_equal(sim.state.L, model.L0)
    out = sim.frame(FrameOutputs.empty(model.vertex_count))
    assert (out.state == COLD).all() and (out.temperature == 0).all()


def test_burnt_never_unburns_and_fuel_only_falls():
    model, sim = make_sim(rest_mesh(*_sphere(3)), ["burn.burn_time=0.3", "heat.spread_speed=0.5"])
    out = FrameOutputs.empty(model.vertex_count)
    was_burnt = np.zeros(model.vertex_count, bool)
    L_prev = sim.state.L.copy()
    heat_prev = sim.state.heat_step.copy()
    for _ in range(120):
        for _ in range(2):
            sim.step()
        sim.frame(out)
        burnt = out.state == BURNT
        assert burnt[was_burnt].all()
        assert (sim.state.L <= L_prev).all()
        assert (sim.state.heat_step <= heat_prev).all()
        assert np.isfinite(sim.state.pos).all()
        was_burnt |= burnt
        L_prev, heat_prev = sim.state.L.copy(), sim.state.heat_step.copy()
    assert was_burnt.mean() > 0.5


def _sphere(subdivisions):
    s = trimesh.creation.icosphere(subdivisions)
    return s.vertices, s.faces


def test_spreading_order_follows_distance():
    v, f = _sphere(4)
    source = int(np.argmin(v[:, 1]))
    for amplitude, strict in ((0.0, True), (1.0, False)):
        model, sim = make_sim(rest_mesh(v, f), [f"heat.irregularity.amplitude={amplitude}",
                                                "heat.heat_index=100", "heat.spread=single",
                                                "heat.irregularity.frequency=0"],
                              ignite=[v[source]])
        d = np.linalg.norm(model.rest - model.rest[source], axis=1)
        hs = sim.state.heat_step.astype(np.float64)
        order = np.argsort(d, kind="stable")
        if strict:  # a perfect sphere: arrival never decreases with distance
            assert (np.diff(hs[order]) >= 0).all()
        rank = lambda a: np.argsort(np.argsort(a))
        rho = np.corrcoef(rank(d), rank(hs))[0, 1]
        assert rho > 0.98


def test_symmetric_setup_stays_symmetric():
    # an icosphere is symmetric under x -> -x; ignite on the mirror plane, no noise
    v, f = _sphere(3)
    mirror = v * np.array([-1.0, 1.0, 1.0])
    partner = np.array([np.argmin(np.linalg.norm(v - m, axis=1)) for m in mirror])
    assert np.allclose(v[partner], mirror, atol=1e-9)
    on_plane = np.nonzero(np.abs(v[:, 0]) < 1e-9)[0]
    source = on_plane[np.argmin(v[on_plane, 1])]
    model, sim = make_sim(rest_mesh(v, f), ["heat.irregularity.amplitude=0", "heat.spread=single",
                                            "refine.max_edge=null", "burn.burn_time=1.0"],
                          ignite=[v[source]])
    for _ in range(150):
        sim.step()
    p = sim.state.pos.astype(np.float64)
    assert np.abs(p - model.rest).max() > 1e-3  # it did move
    np.testing.assert_allclose(p[partner] * np.array([-1.0, 1.0, 1.0]), p, atol=2e-5)
    assert np.array_equal(sim.state.L[partner], sim.state.L)


def test_steps_are_deterministic():
    a_model, a = make_sim(_random_mesh(1), seed=3)
    b_model, b = make_sim(_random_mesh(1), seed=3)
    for _ in range(80):
        a.step()
        b.step()
    assert np.array_equal(a.state.pos, b.state.pos)
    assert np.array_equal(a.model.theta, b.model.theta)
    _, c = make_sim(_random_mesh(1), seed=4)
    assert not np.array_equal(a.model.theta, c.model.theta)


def test_multi_source_spawning_adds_spaced_sources():
    model, sim = make_sim(rest_mesh(*_sphere(4)), ["heat.spread=multi", "heat.spawn.interval=0.2",
                                                   "heat.spawn.max_sources=5",
                                                   "heat.spawn.min_spacing=0.1",
                                                   "burn.burn_time=2.0"])
    for _ in range(400):
        sim.step()
    srcs = sim.state.sources
    assert 2 <= len(srcs) <= 5
    pts = model.rest[[v for v, _ in srcs]].astype(np.float64)
    gaps = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(pts)) * 1e9
    assert gaps.min() >= 0.1 * model.diagonal - 1e-6
    # every later source starts at a vertex that was burning then: its start is past its heating
    single_model, single = make_sim(rest_mesh(*_sphere(4)), ["heat.spread=single"])
    assert len(single.state.sources) == 1


def test_surface_metric_does_not_jump_across_air():
    # two separate spheres: surface heat never reaches the second, Euclidean heat does
    a = trimesh.creation.icosphere(2)
    b = trimesh.creation.icosphere(2)
    v = np.concatenate([a.vertices, b.vertices + [3.0, 0, 0]])
    f = np.concatenate([a.faces, b.faces + len(a.vertices)])
    n = len(a.vertices)
    _, surf = make_sim(rest_mesh(v, f), ["heat.metric=surface", "heat.spread=single",
                                         "refine.max_edge=null"], ignite=[v[0]])
    _, eucl = make_sim(rest_mesh(v, f), ["heat.metric=euclidean", "heat.spread=single",
                                         "refine.max_edge=null"], ignite=[v[0]])
    assert (surf.state.heat_step[n:] == NEVER).all()
    assert (surf.state.heat_step[:n] < NEVER).all()
    assert (eucl.state.heat_step[n:] < NEVER).all()


def test_stages_on_their_own_are_the_fused_step():
    """vertex_stage, blocks_stage, particles_stage (what `burnbake bench` times one by one)
    take exactly the fused step: same positions, fuel, blocks and pools, array for array."""
    mesh = rest_mesh(trimesh.creation.icosphere(3).vertices, trimesh.creation.icosphere(3).faces)
    model, fused = make_sim(mesh, ["heat.spread_speed=1.0", "burn.burn_time=0.3"])
    _, staged = make_sim(mesh, ["heat.spread_speed=1.0", "burn.burn_time=0.3"])
    fused.advance(40)
    staged.advance(40)  # burning, blocks turning, flames alive
    for _ in range(12):
        fused.advance(1)
        s = staged.state
        staged.backend.vertex_stage(model, s)
        staged.backend.blocks_stage(model, s)
        staged.backend.particles_stage(model, s)
        s.swap()
        s.step += 1
    a, b = fused.state, staged.state
    assert a.step == b.step
    for name in ("pos", "L", "orient", "own", "weight", "removed_step", "burning"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for x, y in zip(a.pools.arrays(), b.pools.arrays()):
        np.testing.assert_array_equal(x, y)
    assert a.pools.fire.alive.any() and np.abs(a.orient[:, :3]).max() > 0  # all stages did work


def test_cooled_vertices_stay_put_and_the_step_matches_the_oracle():
    """A vertex BURNT and cooled (temperature 0) skips the ring pass (the melt moves it by
    nothing): over a bake where most of the mesh burns out and cools while its neighbours
    still sag and burn, the kernel's positions, drops and fuel still follow the NumPy oracle,
    and a cooled vertex keeps its position and drop bit for bit from step to step."""
    overrides = ["refine.max_edge=null", "heat.spread=single", "burn.burn_time=0.15",
                 "burn.ignition_delay=0.02", "burn.cooldown=0.1", "heat.spread_speed=0.6",
                 "deform.meltability=0.2", "structure.enabled=false"]
    model, sim = make_sim(rest_mesh(*_sphere(3)), overrides)
    V = model.vertex_count
    pos, L, drop = model.rest.copy(), model.L0.copy(), np.zeros(V, np.float32)
    out = FrameOutputs.empty(V)
    cooled_seen = mixed = 0
    for _ in range(90):
        sim.frame(out)
        cooled = (out.state == BURNT) & (out.temperature == 0.0)
        before_pos, before_drop = sim.state.pos.copy(), sim.state.drop.copy()
        sim.step()
        pos, L, drop = reference_step(model, pos, L, sim.state.heat_step, sim.state.step, drop)
        # a vertex cooled before the step is still cooled (its state is a function of the
        # step), so the step left it as it was
        assert np.array_equal(sim.state.pos[cooled], before_pos[cooled])
        assert np.array_equal(sim.state.drop[cooled], before_drop[cooled])
        cooled_seen = max(cooled_seen, int(cooled.sum()))
        mixed += bool(cooled.any() and (out.temperature > 0).any())
    assert np.array_equal(L, sim.state.L)
    tol = 1e-5 * model.diagonal
    np.testing.assert_allclose(sim.state.pos, pos, atol=tol, rtol=0)
    np.testing.assert_allclose(sim.state.drop, drop, atol=tol, rtol=0)
    # the case exercised what it is about: many cooled vertices, sunk by the melt before they
    # cooled, for many steps beside others still heated
    sim.frame(out)
    assert cooled_seen > V // 4 and mixed > 10
    assert (sim.state.drop[out.temperature == 0.0] > 0).any()
