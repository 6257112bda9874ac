"""The cevian displacement on single triangles (MODEL §4), against hand-worked answers."""


import numpy as np
import pytest

from burnbake.model.build import vertex_fans
from burnbake.physics import NEVER
from burnbake.physics.deform import melt_drop
from burnbake.physics.vertex import ring_pass


def _ring(pos, v, fan_ptr, fan_a, fan_c, k_a, k_c, t_max=0.5, min_edge=1e-12, heat=None):
    """The vertex pass's sum of cevian offsets over v's fan (float32, as the kernels run it):
    (sx, sy, sz, count). heat: the heating steps (default: every neighbour outside the
    boundary, k_a; a neighbour with heat step 0 is inside at step 0, k_c)."""
    pos = np.asarray(pos, np.float32)
    heat = np.full(len(pos), NEVER, np.int32) if heat is None else heat
    out = ring_pass(v, 0, pos[v, 0], pos[v, 1], pos[v, 2], True, np.float32(k_a),
                    np.float32(k_c), np.float32(t_max), min_edge * min_edge, pos, heat,
                    fan_ptr, fan_a, fan_c, np.zeros(len(pos), np.float32))
    return out[:4]


def _cevian(B, A, C, k_a, k_c, t_max=0.5, min_edge=1e-12):
    """B' of one triangle A-B-C with k_a toward A (outside the boundary) and k_c toward C
    (inside), through the vertex pass's own code: a one-triangle fan."""
    pos = np.array([B, A, C], np.float32)
    heat = np.array([NEVER, NEVER, 0], np.int32)
    fan = np.array([0, 1, 1, 1], np.int32), np.array([1], np.int32), np.array([2], np.int32)
    sx, sy, sz, count = _ring(pos, 0, *fan, k_a, k_c, t_max, min_edge, heat)
    return count == 1, pos[0].astype(np.float64) + [sx, sy, sz]


def test_hand_worked_right_triangle():
    # B at the origin, A = (2, 0, 0) so d2 = 2, C = (0, 1, 0) so d1 = 1.
    # k_a = 0.4 → λ = 0.2, t2 = 0.1; k_c = 0.3 → µ = 0.3, t1 = 0.3.
    ok, p = _cevian((0, 0, 0), (2, 0, 0), (0, 1, 0), 0.4, 0.3)
    assert ok
    den = 1 - 0.1 * 0.3
    np.testing.assert_allclose(p, [0.1 * 0.7 * 2 / den, 0.3 * 0.9 / den, 0.0], rtol=1e-6)


def _line_intersection(p0, p1, q0, q1):
    """Closest point between lines p0–p1 and q0–q1 (they intersect for coplanar cevians)."""
    d1, d2 = p1 - p0, q1 - q0
    m = np.array([d1, -d2]).T
    s, r = np.linalg.lstsq(m, q0 - p0, rcond=None)[0]
    return p0 + s * d1, q0 + r * d2


@pytest.mark.parametrize("seed", range(20))
def test_is_the_intersection_of_the_cevians_in_3d(seed):
    rng = np.random.default_rng(seed)
    # float32 corners, as the kernels hold them; the rest of the reckoning in float64
    A, B, C = rng.normal(size=(3, 3)).astype(np.float32).astype(np.float64)
    d1, d2 = np.linalg.norm(C - B), np.linalg.norm(A - B)
    t1, t2 = rng.uniform(0.01, 0.49, size=2)
    # choose k so that t2 = k_a / d2², t1 = k_c / d1² (below t_max: no clamping)
    ok, p = _cevian(B, A, C, t2 * d2 * d2, t1 * d1 * d1)
    assert ok
    P1 = B + t1 * (C - B)  # on BC
    P2 = B + t2 * (A - B)  # on BA
    x, y = _line_intersection(A, P1, C, P2)
    np.testing.assert_allclose(x, y, atol=1e-9)  # the cevians do meet
    np.testing.assert_allclose(p, x, atol=1e-6)  # the kernels' float32 offsets
    # and B' lies inside the triangle: barycentric weights all positive
    w = np.linalg.lstsq(np.array([A - B, C - B]).T, p - B, rcond=None)[0]
    assert w.min() > 0 and w.sum() < 1


def test_clamped_at_t_max_and_stays_inside():
    ok, p = _cevian((0, 0, 0), (1, 0, 0), (0, 1, 0), 1e6, 1e6, t_max=0.5)
    # t1 = t2 = 0.5: B' = [0.25 A + 0.25 C] / 0.75, the centroid direction, inside
    np.testing.assert_allclose(p, [1 / 3, 1 / 3, 0], rtol=1e-6)


def test_no_fuel_no_motion_and_short_edges_skipped():
    ok, p = _cevian((0.3, 0.2, 0.1), (1, 0, 0), (0, 1, 0), 0.0, 0.0)
    assert ok and np.allclose(p, [0.3, 0.2, 0.1])
    ok, _ = _cevian((0, 0, 0), (1e-15, 0, 0), (0, 1, 0), 0.1, 0.1, min_edge=1e-9)
    assert not ok


def printed_xy(A, B, C, lam, mu, d1, d2):
    """The paper's printed X and Y with its P1, P2 divided by d (so they lie on BC and BA)."""
    xa, ya = A[0], A[1]
    xc, yc = C[0], C[1]
    x1, y1 = (mu * C + (d1 - mu) * B)[:2] / d1
    x2, y2 = (lam * A + (d2 - lam) * B)[:2] / d2
    X = (x1 * x2 * (ya - yc) + x1 * xa * (yc - y2) + xc * x2 * (y1 - ya) + xa * xc * (y2 - y1)) / (
        (xa - x2) * (yc - y1) - (xc - x1) * (ya - y2))
    Y = (y1 * y2 * (xa - xc) + y1 * ya * (xc - x2) + yc * y2 * (x1 - xa) + ya * yc * (x2 - x1)) / (
        (ya - y2) * (xc - x1) - (yc - y1) * (xa - x2))
    return X, Y


@pytest.mark.parametrize("seed", range(10))
def test_the_printed_formula_does_not_move_b(seed):
    # The erratum: A–P2 is line AB and C–P1 is line CB, so as printed they meet at B itself.
    rng = np.random.default_rng(100 + seed)
    A, B, C = rng.normal(size=(3, 3))
    d1, d2 = np.linalg.norm(C - B), np.linalg.norm(A - B)
    X, Y = printed_xy(A, B, C, 0.3 * d2, 0.2 * d1, d1, d2)
    np.testing.assert_allclose([X, Y], B[:2], atol=1e-8)
    # while the cevian reading does move B
    ok, p = _cevian(B, A, C, 0.3 * d2 * d2, 0.2 * d1 * d1)
    assert np.linalg.norm(p - B) > 1e-3


def _shuffled_fans(fan_ptr, fan_a, fan_c, rng):
    """The same fans, each in a random order (no triangle's C the next one's A, mostly)."""
    a, c = fan_a.copy(), fan_c.copy()
    for v in range(len(fan_ptr) - 1):
        s, e = fan_ptr[v], fan_ptr[v + 1]
        order = s + rng.permutation(e - s)
        a[s:e], c[s:e] = fan_a[order], fan_c[order]
    return a, c


def test_fans_are_rings_and_the_ring_shares_work_not_results():
    import trimesh

    mesh = trimesh.creation.icosphere(2)
    rng = np.random.default_rng(3)
    pos = (mesh.vertices * rng.uniform(0.9, 1.1, (len(mesh.vertices), 1))).astype(np.float32)
    faces = mesh.faces.astype(np.int32)
    fan_ptr, fan_a, fan_c = vertex_fans(faces, len(pos))
    # a closed surface: every fan is one ring, C of each triangle the next one's A
    for v in range(len(pos)):
        s, e = fan_ptr[v], fan_ptr[v + 1]
        assert np.array_equal(fan_c[s:e - 1], fan_a[s + 1:e]) and fan_c[e - 1] == fan_a[s]
    # the same (A, C) pairs as the faces give, each corner once
    corners = {(int(f[(k + 2) % 3]), int(f[k]), int(f[(k + 1) % 3])) for f in faces for k in range(3)}
    ring = {(int(fan_a[i]), v, int(fan_c[i])) for v in range(len(pos))
            for i in range(fan_ptr[v], fan_ptr[v + 1])}
    assert ring == corners and len(fan_a) == 3 * len(faces)
    heat = np.where(rng.random(len(pos)) < 0.5, 0, NEVER).astype(np.int32)  # k and k_in mixed
    shuffled = _shuffled_fans(fan_ptr, fan_a, fan_c, rng)
    for v in rng.choice(len(pos), 20, replace=False):
        got = _ring(pos, v, fan_ptr, fan_a, fan_c, 0.004, 0.002, heat=heat)
        again = _ring(pos, v, fan_ptr, *shuffled, 0.004, 0.002, heat=heat)
        one = np.zeros(3)
        for i in range(fan_ptr[v], fan_ptr[v + 1]):
            k_a = 0.002 if heat[fan_a[i]] == 0 else 0.004
            k_c = 0.002 if heat[fan_c[i]] == 0 else 0.004
            ok, p = _cevian(pos[v], pos[fan_a[i]], pos[fan_c[i]], k_a, k_c)
            assert ok
            one += p - pos[v]
        assert got[3] == again[3] == fan_ptr[v + 1] - fan_ptr[v]
        np.testing.assert_allclose(got[:3], again[:3], rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(got[:3], one, rtol=1e-5, atol=1e-9)
        assert np.abs(one).max() > 1e-4  # the fan did move


def test_an_open_fan_starts_at_its_boundary_and_runs_in_order():
    # a 3 x 3 grid of vertices; the middle of an edge (vertex 1) has an open fan of 3 triangles
    faces = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 7], [3, 7, 6],
                      [4, 5, 8], [4, 8, 7]], np.int32)
    fan_ptr, fan_a, fan_c = vertex_fans(faces, 9)
    s, e = fan_ptr[1], fan_ptr[2]
    assert np.array_equal(fan_c[s:e - 1], fan_a[s + 1:e])  # one chain
    assert fan_a[s] not in set(fan_c[s:e])  # starting where nothing leads into it
    s, e = fan_ptr[4], fan_ptr[5]  # the interior vertex: a closed ring of 6
    assert e - s == 6 and np.array_equal(fan_c[s:e - 1], fan_a[s + 1:e]) and fan_c[e - 1] == fan_a[s]


def _melt(drop=0.0, mean=0.0, low=0.0, below=3e38, heat=1.0, eps=0.5, g=2.0, dt=0.1,
          viscosity=0.0, reach=1.0, stretch=10.0):
    return melt_drop(drop, mean, low, below, heat, eps, g, dt, viscosity, reach, stretch)


def test_melt_sinks_at_eps_g_times_temperature():
    assert _melt() == pytest.approx(0.1)  # ε g dt, the paper's sag, at full heat
    assert _melt(heat=0.25) == pytest.approx(0.025)
    assert _melt(heat=0.0, drop=0.3, mean=0.3, low=0.3) == pytest.approx(0.3)  # set: no flow
    # a top sinks no further than what holds it up (below), and is drawn down with it
    assert _melt(below=0.0, mean=1.0, low=1.0, viscosity=0.5) == pytest.approx(0.0)
    assert _melt(below=0.04) == pytest.approx(0.04)
    assert _melt(eps=0.0, below=1.0, low=1.0, viscosity=0.5) == pytest.approx(0.5)


def test_melt_is_drawn_down_by_its_ring_never_up():
    # a viscosity share of the way to the ring's mean drop, scaled by heat
    assert _melt(eps=0.0, mean=1.0, viscosity=0.4, heat=0.5, low=1.0) == pytest.approx(0.2)
    # a ring that sank less does not lift it (nor does anything: it never rises)
    assert _melt(drop=0.5, eps=0.0, mean=0.0, low=0.5, viscosity=0.9) == pytest.approx(0.5)


def test_melt_never_sinks_more_than_stretch_below_its_least_sunk_neighbour():
    # alone among cold neighbours (low = 0) a hot vertex sinks at most stretch·reach
    assert _melt(eps=100.0, low=0.0, reach=0.02, stretch=0.5) == pytest.approx(0.01)
    # and when already past that bound it stays where it is
    assert _melt(drop=0.3, eps=100.0, low=0.0, reach=0.02, stretch=0.5) == pytest.approx(0.3)


def test_the_vertex_below_each_top_is_straight_under_it():
    import trimesh

    from burnbake.model.melt import vertex_below, vertex_normals

    # a box's top is held by its bottom, straight under it across the material
    box = trimesh.creation.box(extents=(1.0, 0.5, 1.0))
    box = box.subdivide().subdivide()
    rest, faces = box.vertices, box.faces.astype(np.int32)
    normal = vertex_normals(rest, faces)
    tops = np.nonzero(normal[:, 1] > 0.2)[0]
    below = vertex_below(rest, faces, 1, tops, 0.2)
    hit = below[tops]
    assert np.all(hit >= 0)
    # brute force: the corner of the bottom face under each top is the nearest bottom vertex
    bottom = np.nonzero(rest[:, 1] < -0.249)[0]
    for v, b in zip(tops, hit):
        assert rest[b, 1] < rest[v, 1] - 0.1
        d = np.linalg.norm(rest[bottom][:, [0, 2]] - rest[v, [0, 2]], axis=1)
        assert np.linalg.norm(rest[b, [0, 2]] - rest[v, [0, 2]]) <= d.min() + 0.26
    others = np.setdiff1d(np.arange(len(rest)), tops)
    assert np.all(below[others] == -1)
