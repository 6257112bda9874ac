"""Blocks (MODEL §5–6): rotation, propagation, skinning, removal and the output topology."""

import numpy as np
import pytest
import trimesh

from burnbake.backends.cpu import tally_kernel, turn_kernel
from burnbake.physics import NEVER
from burnbake.physics.blocks import ROTATION_WEIGHTED, remove_blocks
from burnbake.tools.oracles.steps import (reference_blocks, reference_components,
                                reference_output_normals, reference_removal, reference_skin)
from burnbake.tools.oracles.support import reference_world
from conftest import make_sim, rest_mesh

FAST = ["refine.max_edge=null", "burn.burn_time=0.25", "heat.spread_speed=0.6",
        "burn.ignition_delay=0.05", "heat.spread=single"]


def sphere_mesh(subdivisions=3):
    s = trimesh.creation.icosphere(subdivisions)
    return rest_mesh(s.vertices, s.faces)


def two_spheres():
    a = trimesh.creation.icosphere(2)
    b = trimesh.creation.icosphere(2)
    b.apply_translation([6.0, 0.0, 0.0])  # two empty cells between them
    m = trimesh.util.concatenate([a, b])
    return rest_mesh(m.vertices, m.faces)


# --- the two-block case, by hand -------------------------------------------------------------


def _tally(n, members_of, rest, L, heat_step, L0, midpoint, neighbors_of, gamma, rho, *,
           delay=0, cooldown=10, weight=None, orient=None, removed=None, mode=ROTATION_WEIGHTED,
           up=1):
    nb = len(members_of)
    member_ptr = np.concatenate([[0], np.cumsum([len(m) for m in members_of])]).astype(np.int32)
    members = np.concatenate(members_of).astype(np.int32)
    neighbor_ptr = np.concatenate([[0], np.cumsum([len(m) for m in neighbors_of])]).astype(np.int32)
    neighbors = np.concatenate([np.asarray(m, np.int32) for m in neighbors_of]).astype(np.int32)
    if orient is None:
        orient = np.tile(np.array([0, 0, 0, 1], np.float32), (nb, 1))
    weight = np.asarray(weight if weight is not None else np.diff(member_ptr), np.int32).copy()
    out = dict(weight=weight, burning=np.zeros(nb, np.int32), smolder=np.zeros(nb, np.int32),
               lost=np.zeros(nb, np.int32), alive=np.zeros(nb, np.int32),
               own=np.zeros((nb, 3), np.float32))
    removed = np.full(nb, NEVER, np.int32) if removed is None else removed
    tally_kernel(n, member_ptr, members, rest.astype(np.float32), L.astype(np.int32),
                 heat_step.astype(np.int32), L0.astype(np.int32), delay, cooldown,
                 np.asarray(midpoint, np.float64), orient, removed, neighbor_ptr, neighbors,
                 np.asarray(gamma, np.float32), np.asarray(rho, np.float32), mode, 7, up,
                 out["weight"], out["burning"], out["smolder"], out["lost"], out["alive"],
                 out["own"])
    return out, (neighbor_ptr, neighbors)


def test_two_blocks_rotation_angle_and_axis():
    # block 0: four vertices at x = +1 (right of its midpoint at the origin), two burn out in
    # step 10; block 1 stays cold. Weighted: the right side drops along gravity (-y).
    rest = np.array([[1, 0, 0], [1, 0.5, 0], [1, -0.5, 0], [-1, 0, 0], [5, 0, 0], [6, 0, 0]], float)
    L0 = np.full(6, 4)
    L = np.array([0, 0, 2, 4, 4, 4])
    # burnt out in step 10: heat_step + delay + L0 - 1 == 10 with delay 0, L0 4 → heat_step 7
    heat_step = np.array([7, 7, 8, 9, NEVER, NEVER])
    out, _ = _tally(10, [[0, 1, 2, 3], [4, 5]], rest, L, heat_step, L0,
                    [[0, 0, 0], [5.5, 0, 0]], [[1], [0]], [0.4, 0.4], [0.5, 0.5])
    assert out["lost"].tolist() == [2, 0]
    assert out["weight"].tolist() == [2, 2]
    assert out["burning"].tolist() == [2, 0]  # L 2 and 4, heated: burning next step
    assert out["alive"].tolist() == [1, 1]
    angle = 2 * 0.4 * 0.5 * np.pi / (4 * 1)  # k γ ρ π / (N_b M_b), N_b before the step
    own = out["own"][0]
    assert np.linalg.norm(own) == pytest.approx(angle, rel=1e-6)
    # centroid of the consumed (x = 1, y = 0.25): r × g with g = -y is -z (right side drops)
    np.testing.assert_allclose(own / np.linalg.norm(own), [0, 0, -1], atol=1e-6)
    assert np.all(out["own"][1] == 0)
    # turning by it moves a point right of the midpoint down
    orient = np.tile(np.array([0, 0, 0, 1], np.float32), (2, 1))
    turn_kernel(10, out["own"], np.zeros((2, 3), np.float32), np.array([0, 1, 2], np.int32),
                np.array([1, 0], np.int32), out["alive"], 0.0, np.full(2, NEVER, np.int32), orient,
                2 * np.pi, np.ones(2, np.uint8))
    from burnbake.physics.blocks import quat_rotate
    x, y, z = quat_rotate(*orient[0], 1.0, 0.0, 0.0)
    assert y < 0 and x < 1
    assert np.arccos(x) == pytest.approx(angle, rel=1e-3)
    assert np.all(orient[1] == [0, 0, 0, 1])


def test_random_rotation_is_a_unit_axis_and_seeded():
    rest = np.array([[1, 0, 0], [1, 1, 0]], float)
    out, _ = _tally(3, [[0, 1]], rest, np.array([0, 3]), np.array([0, 0]), np.array([4, 4]),
                    [[0, 0, 0]], [[]], [1.0], [1.0], mode=1)
    again, _ = _tally(3, [[0, 1]], rest, np.array([0, 3]), np.array([0, 0]), np.array([4, 4]),
                      [[0, 0, 0]], [[]], [1.0], [1.0], mode=1)
    assert np.linalg.norm(out["own"][0]) == pytest.approx(np.pi / 2, rel=1e-6)  # 1·1·1·π/(2·1)
    np.testing.assert_array_equal(out["own"], again["own"])


def test_removed_block_does_not_turn():
    rest = np.array([[1, 0, 0], [2, 0, 0]], float)
    removed = np.array([5, NEVER], np.int32)
    out, _ = _tally(10, [[0], [1]], rest, np.array([0, 0]), np.array([7, 7]), np.array([4, 4]),
                    [[0, 0, 0], [2, 0, 0]], [[1], [0]], [1, 1], [1, 1], removed=removed)
    assert np.all(out["own"][0] == 0) and np.any(out["own"][1] != 0)
    assert out["alive"].tolist() == [1, 0]


# --- propagation -----------------------------------------------------------------------------


def _grid_graph(rng, shape=(5, 5, 5), fill=0.7):
    cells = np.argwhere(rng.random(shape) < fill)
    index = {tuple(c): i for i, c in enumerate(cells)}
    nbrs = []
    for c in cells:
        row = []
        for d in np.ndindex(3, 3, 3):
            o = tuple(c + np.array(d) - 1)
            if o != tuple(c) and o in index:
                row.append(index[o])
        nbrs.append(sorted(row))
    ptr = np.concatenate([[0], np.cumsum([len(r) for r in nbrs])]).astype(np.int32)
    flat = np.concatenate([np.asarray(r, np.int32) for r in nbrs]).astype(np.int32)
    return ptr, flat


def _turn(own, own_prev, ptr, nbrs, alive, orient, propagation=0.4, max_tilt=2 * np.pi):
    orient = orient.copy()
    turn_kernel(3, own, own_prev, ptr, nbrs, alive, propagation, np.full(len(own), NEVER, np.int32),
                orient, max_tilt, np.ones(len(nbrs), np.uint8))
    return orient


def test_propagation_does_not_depend_on_block_order():
    rng = np.random.default_rng(3)
    ptr, nbrs = _grid_graph(rng)
    nb = len(ptr) - 1
    own = (rng.normal(size=(nb, 3)) * 0.1).astype(np.float32)
    own_prev = (rng.normal(size=(nb, 3)) * 0.1).astype(np.float32)
    alive = np.diff(ptr).astype(np.int32)
    q = rng.normal(size=(nb, 4))
    orient = (q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32)
    base = _turn(own, own_prev, ptr, nbrs, alive, orient)

    perm = rng.permutation(nb)  # new index i holds old block perm[i]
    inv = np.argsort(perm)
    rows = [np.sort(inv[nbrs[ptr[b]:ptr[b + 1]]]) for b in perm]
    ptr2 = np.concatenate([[0], np.cumsum([len(r) for r in rows])]).astype(np.int32)
    nbrs2 = np.concatenate(rows).astype(np.int32)
    shuffled = _turn(own[perm], own_prev[perm], ptr2, nbrs2, alive[perm], orient[perm])
    np.testing.assert_allclose(shuffled[inv], base, rtol=0, atol=1e-6)
    # and the neighbours' share matters: without it the result differs
    alone = _turn(own, own_prev, ptr, nbrs, alive, orient, propagation=0.0)
    assert np.abs(alone - base).max() > 1e-3


# --- removal ---------------------------------------------------------------------------------


def _remove(n, weight, lost, removed, ptr, nbrs, flags):
    nb = len(weight)
    return remove_blocks(n, weight, lost, removed, ptr, nbrs, np.zeros(nb, np.int64),
                         np.zeros(nb, np.int64), np.zeros(nb, np.int32), flags)


@pytest.mark.parametrize("seed", range(12))
def test_removal_never_changes_the_component_count(seed):
    # random block graphs burning out in random order; each step compared with brute force
    rng = np.random.default_rng(seed)
    ptr, nbrs = _grid_graph(rng, (6, 5, 4), fill=rng.uniform(0.3, 0.9))
    nb = len(ptr) - 1
    everyone = np.ones(nb, bool)
    components = reference_components(everyone, ptr, nbrs)
    weight = rng.integers(1, 5, nb).astype(np.int32)
    removed = np.full(nb, NEVER, np.int32)
    flags = np.zeros(2, np.int64)
    for n in range(1, 200):
        if n > 150 and np.all(weight == 0):
            break  # a few steps past the last burn-out, for the cascades to finish
        lost = np.zeros(nb, np.int32)
        hit = (rng.random(nb) < 0.1) & (weight > 0)
        weight[hit] -= 1
        lost[hit] = 1
        expected = reference_removal(n, weight, removed, ptr, nbrs)
        _remove(n, weight, lost, removed, ptr, nbrs, flags)
        np.testing.assert_array_equal(removed, expected)
        assert reference_components(removed > n, ptr, nbrs) == components
    assert np.all(weight == 0)
    # everything burnt: at least one block per original component is left
    assert (removed == NEVER).sum() >= components


# --- whole steps against the NumPy oracle ----------------------------------------------------


@pytest.mark.parametrize("extra", [
    [], ["structure.rotation=random"], ["structure.blocks=[3,5,4]", "structure.propagation=0.9"],
])
def test_block_pass_matches_the_reference(extra):
    model, sim = make_sim(sphere_mesh(), FAST + extra)
    s = sim.state
    checked = 0
    for _ in range(120):
        before = dict(orient=s.orient.copy(), own_prev=s.own.copy(), weight=s.weight.copy(),
                      removed_step=s.removed_step.copy(), piece=s.piece.copy(),
                      link=s.link.copy())
        sim.step()
        ref = reference_blocks(model, s.L, s.heat_step, s.step, **before)
        for key in ("weight", "burning", "smolder", "lost", "alive", "removed_step"):
            np.testing.assert_array_equal(getattr(s, key), ref[key], err_msg=key)
        np.testing.assert_allclose(s.own, ref["own"], rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(s.orient, ref["orient"], rtol=0, atol=2e-6)
        checked += int(ref["lost"].sum())
    assert checked > 0 and s.removed().any()


@pytest.mark.parametrize("extra", [[], ["structure.skinning=rigid"], ["structure.topology=varying"]])
def test_skinning_matches_the_reference(extra):
    model, sim = make_sim(sphere_mesh(), FAST + ["structure.rotation_scale=3"] + extra)
    for _ in range(6):
        sim.advance(12)
        data = sim.outputs()
        s = sim.state
        mats, nmats = reference_world(model, s.pos, s.orient, s.body, s.crush)
        np.testing.assert_allclose(s.mats, mats, rtol=0, atol=1e-6)
        np.testing.assert_allclose(s.nmats, nmats, rtol=0, atol=1e-6)
        pts, nrm = reference_skin(model, s.pos, sim.backend._welded.normals, s.mats, s.nmats,
                                  s.piece)
        np.testing.assert_allclose(data.mesh.points, pts, rtol=0, atol=2e-6)
        # the output's normals come from the skinned surface itself (creases kept), the
        # skinned smooth ones only where a block collapsed
        nrm = reference_output_normals(model, pts, nrm)
        np.testing.assert_allclose(data.mesh.normals, nrm, rtol=0, atol=2e-4)
    assert np.abs(sim.state.orient[:, :3]).max() > 0.05  # the blocks did turn


def _spread_of_copies(points, src):
    """The largest distance between output vertices that copy the same welded vertex."""
    order = np.argsort(src, kind="stable")
    s, p = src[order], points[order].astype(np.float64)
    starts = np.r_[0, np.nonzero(np.diff(s))[0] + 1]
    lo = np.minimum.reduceat(p, starts, axis=0)
    hi = np.maximum.reduceat(p, starts, axis=0)
    return float(np.linalg.norm(hi - lo, axis=1).max())


def test_trilinear_keeps_split_vertices_together_and_rigid_cracks():
    spreads = {}
    for mode in ("trilinear", "rigid"):
        # removal off: collapsed copies are apart on purpose
        model, sim = make_sim(sphere_mesh(), FAST + ["structure.rotation_scale=3",
                                                     "structure.removal=false",
                                                     "structure.support=false",
                                                     f"structure.skinning={mode}"])
        topo = model.topology
        assert topo.vertex_count > model.vertex_count  # the grid does split vertices
        sim.advance(60)
        spreads[mode] = _spread_of_copies(sim.outputs().mesh.points, topo.src)
    assert spreads["trilinear"] == 0.0
    assert spreads["rigid"] > 1e-3 * 2.0  # D = 2·√3 for the unit sphere; cracks open


def _areas(points, faces):
    p = points.astype(np.float64)
    return 0.5 * np.linalg.norm(np.cross(p[faces[:, 1]] - p[faces[:, 0]],
                                         p[faces[:, 2]] - p[faces[:, 0]]), axis=1)


def test_removed_faces_collapse_with_constant_topology():
    model, sim = make_sim(sphere_mesh(), FAST)
    sim.advance(100)
    data = sim.outputs()
    removed = sim.state.removed()
    assert removed.any() and not removed.all()
    gone = removed[model.topology.face_block]
    areas = _areas(data.mesh.points, model.topology.faces)
    assert np.all(areas[gone] == 0.0)
    assert np.all(areas[~gone] > 0.0)
    assert data.faces is None  # fixed topology: written once
    assert len(data.blocks["invisible_ids"]) == removed.sum()


def test_removed_faces_are_absent_with_varying_topology():
    model, sim = make_sim(sphere_mesh(), FAST + ["structure.topology=varying"])
    assert model.topology.vertex_count == model.vertex_count  # the welded mesh
    sim.advance(100)
    data = sim.outputs()
    removed = sim.state.removed()
    assert removed.any()
    kept = ~removed[model.topology.face_block]
    np.testing.assert_array_equal(data.face_ids, np.nonzero(kept)[0])
    np.testing.assert_array_equal(data.faces, model.faces[kept])
    assert np.all(_areas(data.mesh.points, data.faces) > 0)


def test_everything_burnt_leaves_a_block_per_component():
    # the paper's rule (support off): removal never splits the remaining blocks
    mesh = two_spheres()
    model, sim = make_sim(mesh, FAST + ["heat.spread_speed=2.0", "structure.support=false"])
    g = model.blocks
    before = reference_components(np.ones(g.count, bool), g.neighbor_ptr, g.neighbors)
    assert before == 2
    sim.advance(400)
    assert np.all(sim.state.weight == 0)  # everything burnt
    left = ~sim.state.removed()
    assert reference_components(left, g.neighbor_ptr, g.neighbors) == 2
    assert left.sum() >= 2


def test_blocks_off_writes_the_welded_mesh_unmoved_by_blocks():
    model, sim = make_sim(sphere_mesh(), FAST + ["structure.enabled=false"])
    sim.advance(50)
    data = sim.outputs()
    assert data.blocks is None and data.faces is None
    np.testing.assert_array_equal(data.mesh.points, sim.state.pos)
    assert np.all(sim.state.orient == [0, 0, 0, 1])
    assert not sim.state.removed().any()


def test_block_steps_are_deterministic():
    runs = []
    for _ in range(2):
        model, sim = make_sim(sphere_mesh(), FAST + ["structure.rotation=random"], seed=5)
        sim.advance(80)
        runs.append((sim.state.orient.copy(), sim.state.removed_step.copy(),
                     sim.outputs().mesh.points))
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)
