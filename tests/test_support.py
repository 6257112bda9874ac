"""Support (MODEL §5.6): pieces, removal that keeps one block of each, transforms, contacts and
the load path against the NumPy reference; then the physics: free fall, rest, a tower that loses
its base, a bar held at one end, tilts that stay bounded; and the melt's flow (MODEL §4)."""

import numpy as np
import pytest
import trimesh

from burnbake.backends.cpu import world_kernel
from burnbake.physics import NEVER
from burnbake.physics.blocks import remove_burnt
from burnbake.physics.support import (break_overloaded, depth_in_block, gather_contacts,
                                      label_pieces)
from burnbake.tools.oracles.support import (reference_breaks, reference_floor_depth,
                                        reference_pieces, reference_removal_burnt,
                                        reference_world)
from conftest import make_sim, rest_mesh
from test_blocks import _grid_graph, sphere_mesh

QUIET = ["particles.fire.count=0", "particles.smoke.count=0", "heat.spread=single"]


def _box(extents, at=(0.0, 0.0, 0.0)):
    b = trimesh.creation.box(extents=extents)
    b.apply_translation(np.asarray(at, float) + [0.0, extents[1] / 2.0, 0.0])
    return b


def _surface(model, data):
    """(points (Vo, 3) float64, faces with area (F', 3)) of a frame."""
    p = data.mesh.points.astype(np.float64)
    f = model.topology.faces
    area = np.linalg.norm(np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]), axis=1)
    return p, f[area > 1e-12 * model.diagonal ** 2]


def _stretch(rest, points, faces):
    e = np.unique(np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]),
                          axis=1), axis=0)
    l0 = np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1)
    ok = l0 > 0
    return np.linalg.norm(points[e[ok, 0]] - points[e[ok, 1]], axis=1) / l0[ok]


def _volume(points, faces):
    a, b, c = (points[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


# --- against the reference -------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(8))
def test_pieces_and_removal_match_the_reference(seed):
    rng = np.random.default_rng(seed)
    ptr, nbrs = _grid_graph(rng, (6, 5, 4), fill=rng.uniform(0.4, 0.9))
    nb = len(ptr) - 1
    link = np.ones(len(nbrs), np.uint8)
    rows = np.repeat(np.arange(nb), np.diff(ptr))
    for i in np.nonzero(rng.random(len(nbrs)) < 0.3)[0]:  # break links, both directions
        link[i] = 0
        link[(rows == nbrs[i]) & (nbrs == rows[i])] = 0
    removed_step = np.where(rng.random(nb) < 0.2, 3, NEVER).astype(np.int32)
    piece = np.zeros(nb, np.int32)
    order = np.zeros(nb, np.int32)
    start = np.zeros(nb + 1, np.int32)
    count = label_pieces(5, removed_step, ptr, nbrs, link, piece, order, start)
    expected = reference_pieces(removed_step <= 5, link, ptr, nbrs)
    np.testing.assert_array_equal(piece, expected)
    assert count == expected.max() + 1
    # order lists each piece's blocks together, from start[p]
    for p in range(count):
        assert set(order[start[p]:start[p + 1]]) == set(np.nonzero(piece == p)[0])
    # removal: every burnt-out block but the last of its piece
    weight = np.where(rng.random(nb) < 0.6, 0, 3).astype(np.int32)
    anchored = np.ones(nb, np.uint8)
    new = removed_step.copy()
    remove_burnt(7, weight, new, piece, ptr, nbrs, anchored, np.zeros(nb, np.int32))
    np.testing.assert_array_equal(new, reference_removal_burnt(7, weight, removed_step, piece))
    for p in range(count):
        assert (new[piece == p] > 7).any()  # nothing vanishes: each piece keeps a block
    gone = (new == 7)
    assert np.all(anchored[gone] == 0)


def test_world_transforms_match_the_reference():
    model, sim = make_sim(sphere_mesh(), ["refine.max_edge=null", "structure.blocks=[3,3,3]"])
    s, g = sim.state, model.blocks
    rng = np.random.default_rng(1)
    nb = g.count
    q = rng.normal(size=(nb, 4))
    orient = (q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32)
    body = np.zeros((nb, 13))
    q = rng.normal(size=(nb, 4))
    body[:, 0:4] = q / np.linalg.norm(q, axis=1, keepdims=True)
    body[:, 4:7] = rng.normal(size=(nb, 3))
    crush = rng.uniform(0.0, 0.8, nb).astype(np.float32)
    pos = (model.rest + rng.normal(scale=0.01, size=model.rest.shape)).astype(np.float32)
    world_kernel(orient, g.midpoint, body, crush, g.support_ptr, g.support, pos, model.up,
                 s.frames, s.mats, s.nmats, s.squash, s.centre)
    mats, nmats = reference_world(model, pos, orient, body, crush)
    np.testing.assert_allclose(s.mats, mats, atol=1e-6)
    np.testing.assert_allclose(s.nmats, nmats, atol=1e-5)
    np.testing.assert_allclose(s.centre, np.einsum("bij,bj->bi", mats[:, :, :3], g.midpoint)
                               + mats[:, :, 3], atol=1e-6)


def test_depth_in_block_is_the_rise_to_its_top():
    # one block: the unit cube [0, 1]³ in grid cells of size 1, at rest (frames = identity)
    to_grid = np.hstack([np.eye(3), np.zeros((3, 1))])
    box = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]])
    frames = np.zeros((1, 3, 4))
    frames[0, :, :3] = np.eye(3)
    squash = np.array([[0.0, 1.0]])
    assert depth_in_block(0.5, 0.3, 0.5, 0, frames, squash, to_grid, box, 1) == pytest.approx(0.7)
    assert depth_in_block(0.5, 1.2, 0.5, 0, frames, squash, to_grid, box, 1) < -1e29  # above
    assert depth_in_block(1.5, 0.3, 0.5, 0, frames, squash, to_grid, box, 1) < -1e29  # beside
    # compacted to 40% about its base: its top is at 0.4
    squash[0] = (0.0, 0.4)
    assert depth_in_block(0.5, 0.3, 0.5, 0, frames, squash, to_grid, box, 1) == pytest.approx(0.1)
    assert depth_in_block(0.5, 0.5, 0.5, 0, frames, squash, to_grid, box, 1) < -1e29
    # turned a quarter about x and lifted by 2 (rest z points down now): up is rest −z... the
    # block spans y ∈ [1, 2]; from y = 1.25 the rise to its top is 0.75
    squash[0] = (0.0, 1.0)
    frames[0, :, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]
    frames[0, :, 3] = [0.0, 1.0, 1.0]
    assert depth_in_block(0.5, 1.25, 0.5, 0, frames, squash, to_grid, box, 1) == pytest.approx(
        0.75)


def _mid_burn(steps=70, extra=()):
    model, sim = make_sim(sphere_mesh(), ["refine.max_edge=null", "burn.burn_time=0.4",
                                          "heat.spread_speed=0.5", "structure.blocks=[4,4,4]",
                                          *QUIET, *extra])
    sim.advance(steps)
    return model, sim


def test_floor_contacts_and_the_load_path_match_the_reference():
    model, sim = _mid_burn()
    s, g = sim.state, model.blocks
    params = model.support_params
    count = int(s.piece.max()) + 1
    contacts = np.zeros_like(s.contacts)
    anchored = s.anchored.copy()
    gather_contacts(count, s.start, s.order, s.piece, s.centre, g.radius, g.support_ptr,
                    g.support, s.pos, s.frames, s.mats, s.squash, g.to_grid, g.box, s.body,
                    anchored, model.up, model.floor, model.use_floor, model.dt, params, contacts)
    floor = reference_floor_depth(model, s.mats, s.pos)
    alive = s.piece[np.repeat(np.arange(g.count), np.diff(g.support_ptr))] >= 0
    # another piece's block may hold a point higher than the floor does, never lower
    assert np.all(contacts[alive, 3] >= floor[alive] - 1e-9)
    if count == 1:
        np.testing.assert_allclose(contacts[alive, 3], floor[alive], atol=1e-9)
    owner = np.repeat(np.arange(g.count), np.diff(g.support_ptr))
    grounded = np.zeros(g.count, bool)
    grounded[owner[contacts[:, 3] > -params[6]]] = True
    broke = []
    for strength in (0.5, 2.0, 20.0):  # weak to strong: the weakest breaks links
        weak = tuple(strength if i == 3 else v for i, v in enumerate(params))
        link = s.link.copy()
        break_overloaded(count, s.start, s.order, s.piece, s.weight, g.member_ptr, g.neighbor_ptr,
                         g.neighbors, link, g.support_ptr, contacts, anchored.copy(),
                         np.zeros(g.count, np.int32), np.zeros(g.count, np.int32),
                         np.zeros(g.count), weak)
        expected = reference_breaks(model, s.weight, s.piece, s.link, grounded, strength,
                                    params[9])
        np.testing.assert_array_equal(link, expected)
        broke.append(int((link == 0).sum() - (s.link == 0).sum()))
    assert broke[0] > 0 and broke[0] >= broke[1] >= broke[2]


# --- the physics of pieces --------------------------------------------------------------------


def _cube(extra=(), size=0.5, lift=0.0):
    mesh = _box((size, size, size), at=(0.0, lift, 0.0))
    return make_sim(rest_mesh(mesh.vertices, mesh.faces),
                    ["refine.max_edge=0.2", "structure.blocks=[2,2,2]", *QUIET, *extra])


def _release(sim):
    """Nothing burns; the pieces no longer stay as modelled."""
    sim.state.heat_step[:] = NEVER
    sim.state.anchored[:] = 0


def _centre(model, sim):
    return sim.state.centre.mean(axis=0)


def test_a_piece_with_nothing_under_it_falls_freely():
    model, sim = _cube(["deform.floor=none", "structure.damping=0", "structure.gravity=3"])
    _release(sim)
    start = _centre(model, sim)
    k = 30
    sim.advance(k)
    drop = start[1] - _centre(model, sim)[1]
    g, dt = model.support_params[0], model.dt
    # the velocity takes gravity before the position moves: k(k+1)/2 · g dt²
    assert drop == pytest.approx(g * dt * dt * k * (k + 1) / 2, rel=1e-6)
    np.testing.assert_allclose(_centre(model, sim)[[0, 2]], start[[0, 2]], atol=1e-9)


def test_a_piece_on_the_floor_stays_where_it_is():
    model, sim = _cube()
    _release(sim)
    before = sim.outputs().mesh.points.copy()
    sim.advance(200)
    after = sim.outputs().mesh.points
    assert np.abs(after - before).max() < 1e-3 * model.diagonal
    assert np.abs(sim.state.body[:, 7:13]).max() < 0.01 * model.diagonal


def test_a_dropped_piece_lands_on_the_floor_and_rests():
    model, sim = _cube()
    _release(sim)
    sim.state.body[:, 5] = 0.4  # lifted 0.4 above where it rests (the floor: its rest bottom)
    sim.backend.block_matrices(model, sim.state)
    for _ in range(8):
        sim.advance(24)
    p, faces = _surface(model, sim.outputs())
    low = p[np.unique(faces), 1].min()
    assert low == pytest.approx(model.floor, abs=0.01 * model.diagonal)
    assert np.abs(sim.state.body[:, 7:13]).max() < 0.02 * model.diagonal


def _tower(extra=()):
    mesh = _box((0.6, 3.0, 0.6))
    return make_sim(rest_mesh(mesh.vertices, mesh.faces), [
        "refine.max_edge=0.08", "burn.burn_time=0", "heat.spread_speed=0.3",
        "structure.block_size=0.1", *QUIET,
        "regions=[{box: {min: [0, 0, 0], max: [1, 0.16, 1]}, set: {burn_time: 0.5}}]", *extra])


def test_a_tower_that_loses_its_base_falls_and_rests_on_the_floor():
    model, sim = _tower()
    D, floor = model.diagonal, model.floor
    top0 = model.rest[:, 1].max()
    lowest = []
    for _ in range(150):
        sim.advance(2)
        p, faces = _surface(model, sim.outputs())
        used = np.unique(faces)
        assert np.isfinite(p).all()
        assert p[used, 1].min() >= floor - 1e-4 * D  # never through the floor
        lowest.append(p[used, 1].min() - floor)
    s = sim.state
    assert s.removed().any()  # the base burnt away ...
    assert (s.link == 0).any()  # ... and broke
    # ... and what stood on it came down by most of the height that burnt away (the base was
    # 16% of it; a little ash is left), to rest on the floor, touching it all along
    assert p[used, 1].max() < top0 - 0.6 * 0.16 * top0
    assert max(lowest) < 0.02 * D
    main = np.bincount(s.piece[s.piece >= 0]).argmax()
    blocks = np.nonzero(s.piece == main)[0]
    assert np.abs(s.body[blocks, 7:13]).max() < 0.02 * D


def test_support_is_deterministic():
    runs = []
    for _ in range(2):
        model, sim = _tower()
        sim.advance(140)
        s = sim.state
        runs.append((s.body.copy(), s.piece.copy(), s.link.copy(), s.crush.copy(),
                     sim.outputs().mesh.points))
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)


def test_a_bar_held_at_one_end_tips_over_the_other():
    # a bar on two posts; the right post burns away, the rest never burns
    posts = [_box((0.2, 0.8, 0.2), at=(x, 0.0, 0.0)) for x in (-1.0, 1.0)]
    bar = _box((2.4, 0.2, 0.2), at=(0.0, 0.8, 0.0))
    mesh = trimesh.util.concatenate(posts + [bar])
    model, sim = make_sim(rest_mesh(mesh.vertices, mesh.faces), [
        "refine.max_edge=0.06", "burn.burn_time=0", "heat.spread_speed=0.4",
        "structure.block_size=0.07", *QUIET,
        "regions=[{box: {min: [0.86, 0, 0], max: [1, 0.78, 1]}, set: {burn_time: 0.4}}]"],
        ignite=[(1.0, 0.0, 0.0)])
    bar_end = np.nonzero((model.rest[:, 0] > 1.15) & (model.rest[:, 1] > 0.85))[0]
    start = model.rest[bar_end, 1].mean()
    sim.advance(400)
    data = sim.outputs()
    src = model.topology.src
    end = data.mesh.points[np.isin(src, bar_end), 1].mean()
    # the free end came down most of the way to the floor (the bar turned about the left post)
    assert end < model.floor + 0.35 * (start - model.floor)
    left_post = np.nonzero((model.rest[:, 0] < -0.95) & (model.rest[:, 1] < 0.6))[0]
    p = data.mesh.points[np.isin(src, left_post)]
    assert p[:, 1].min() >= model.floor - 1e-4 * model.diagonal


def test_tilts_stay_within_the_limit_between_neighbours():
    model, sim = _mid_burn(160, ["structure.rotation_scale=40", "structure.propagation=1",
                                 "structure.max_tilt=24"])
    s, g = sim.state, model.blocks
    half = np.degrees(2 * np.arccos(np.clip(np.abs(s.orient[:, 3]), 0, 1)))
    assert half.max() <= 12.0 + 1e-3  # each block within half the limit of its piece
    assert half.max() > 10.0  # and the limit was reached
    rows = np.repeat(np.arange(g.count), np.diff(g.neighbor_ptr))
    a, b = s.orient[rows].astype(float), s.orient[g.neighbors].astype(float)
    rel = np.degrees(2 * np.arccos(np.clip(np.abs((a * b).sum(axis=1)), 0, 1)))
    assert rel.max() <= 24.0 + 1e-3


def test_a_piece_takes_its_surface_with_it_and_stays_whole():
    model, sim = _tower()
    sim.advance(300)
    s, topo = sim.state, model.topology
    pts = sim.outputs().mesh.points.astype(np.float64)
    piece = s.piece[topo.block]
    live = piece >= 0
    # copies of one welded vertex in one piece land together (trilinear within a piece) ...
    key = topo.src.astype(np.int64) * (s.piece.max() + 2) + piece
    order = np.lexsort((key,))
    k, p = key[order][live[order]], pts[order][live[order]]
    starts = np.r_[0, np.nonzero(np.diff(k))[0] + 1]
    spread = np.maximum.reduceat(p, starts, axis=0) - np.minimum.reduceat(p, starts, axis=0)
    assert np.abs(spread).max() < 1e-6 * model.diagonal
    # ... while copies in pieces that parted are apart
    order = np.argsort(topo.src, kind="stable")
    s_, p_ = topo.src[order], pts[order]
    starts = np.r_[0, np.nonzero(np.diff(s_))[0] + 1]
    apart = np.linalg.norm(np.maximum.reduceat(p_, starts, axis=0)
                           - np.minimum.reduceat(p_, starts, axis=0), axis=1)
    assert apart.max() > 0.05 * model.diagonal


# --- the melt (MODEL §4) ----------------------------------------------------------------------


def _slab(extra=(), preset="plastic"):
    # a slab held up at its middle by a narrower foot, so its rim overhangs and can sag; nothing
    # in it burns (so nothing burns away): it only heats, melts and cools
    top = _box((1.0, 0.2, 1.0), at=(0.0, 0.15, 0.0))
    foot = _box((0.5, 0.16, 0.5))
    mesh = trimesh.util.concatenate([top, foot])
    return make_sim(rest_mesh(mesh.vertices, mesh.faces), [
        "refine.max_edge=0.04", "burn.burn_time=0", "heat.spread_speed=0.3",
        "burn.ignition_delay=0.5", *QUIET, *extra], preset=preset)


def test_a_heated_slab_flows_without_stretching_past_the_limit():
    model, sim = _slab()
    rest = None
    worst, sank, centre0 = 0.0, 0.0, None
    for frame in range(120):
        if frame:
            sim.advance(2)
        p, faces = _surface(model, sim.outputs())
        if rest is None:
            rest = p.copy()
            centre0 = p[:, 1].mean()
        worst = max(worst, np.percentile(_stretch(rest, p, faces), 99.5))
        sank = max(sank, (rest[:, 1] - p[:, 1]).max())
        assert p[:, 1].mean() <= centre0 + 1e-6 * model.diagonal  # it never rises
    assert sank > 0.04 * model.diagonal  # it did flow
    assert worst <= 1.0 + model.stretch + 0.1  # each edge at most (1 + stretch)× from the melt
    assert worst <= 3.0


def test_the_melted_volume_stays_within_15_percent():
    model, sim = _slab(["deform.meltability=0.2"])
    p, faces = _surface(model, sim.outputs())
    v0 = _volume(p, model.topology.faces)
    ratios = []
    for _ in range(120):
        sim.advance(2)
        p = sim.outputs().mesh.points.astype(np.float64)
        ratios.append(_volume(p, model.topology.faces) / v0)
    assert (sim.state.drop > 0.05 * model.diagonal).any()  # a real melt
    assert min(ratios) >= 0.85 and max(ratios) <= 1.15


def test_wood_barely_sags_where_plastic_flows():
    drops = {}
    for preset in ("wood", "plastic"):
        model, sim = _slab(preset=preset)
        sim.advance(200)
        drops[preset] = sim.state.drop.max() / model.diagonal
    assert drops["plastic"] > 0.04
    assert drops["wood"] < 0.2 * drops["plastic"]
