"""The cevian displacement on single triangles (MODEL §4), against hand-worked answers."""


import numpy as np
import pytest

from burnbake.physics.deform import cevian_point, melt_drop


def _cevian(B, A, C, k_a, k_c, t_max=0.5, min_edge=1e-12):
    ok, x, y, z = cevian_point(*B, *A, *C, k_a, k_c, t_max, min_edge)
    return ok, np.array([x, y, z])


def test_hand_worked_right_triangle():
    # B at the origin, A = (2, 0, 0) so d2 = 2, C = (0, 1, 0) so d1 = 1.
    # k_a = 0.4 → λ = 0.2, t2 = 0.1; k_c = 0.3 → µ = 0.3, t1 = 0.3.
    ok, p = _cevian((0, 0, 0), (2, 0, 0), (0, 1, 0), 0.4, 0.3)
    assert ok
    den = 1 - 0.1 * 0.3
    np.testing.assert_allclose(p, [0.1 * 0.7 * 2 / den, 0.3 * 0.9 / den, 0.0], rtol=1e-12)


def _line_intersection(p0, p1, q0, q1):
    """Closest point between lines p0–p1 and q0–q1 (they intersect for coplanar cevians)."""
    d1, d2 = p1 - p0, q1 - q0
    m = np.array([d1, -d2]).T
    s, r = np.linalg.lstsq(m, q0 - p0, rcond=None)[0]
    return p0 + s * d1, q0 + r * d2


@pytest.mark.parametrize("seed", range(20))
def test_is_the_intersection_of_the_cevians_in_3d(seed):
    rng = np.random.default_rng(seed)
    A, B, C = rng.normal(size=(3, 3))
    d1, d2 = np.linalg.norm(C - B), np.linalg.norm(A - B)
    t1, t2 = rng.uniform(0.01, 0.49, size=2)
    # choose k so that t2 = k_a / d2², t1 = k_c / d1² (below t_max: no clamping)
    ok, p = _cevian(B, A, C, t2 * d2 * d2, t1 * d1 * d1)
    assert ok
    P1 = B + t1 * (C - B)  # on BC
    P2 = B + t2 * (A - B)  # on BA
    x, y = _line_intersection(A, P1, C, P2)
    np.testing.assert_allclose(x, y, atol=1e-9)  # the cevians do meet
    np.testing.assert_allclose(p, x, atol=1e-9)
    # and B' lies inside the triangle: barycentric weights all positive
    w = np.linalg.lstsq(np.array([A - B, C - B]).T, p - B, rcond=None)[0]
    assert w.min() > 0 and w.sum() < 1


def test_clamped_at_t_max_and_stays_inside():
    ok, p = _cevian((0, 0, 0), (1, 0, 0), (0, 1, 0), 1e6, 1e6, t_max=0.5)
    # t1 = t2 = 0.5: B' = [0.25 A + 0.25 C] / 0.75, the centroid direction, inside
    np.testing.assert_allclose(p, [1 / 3, 1 / 3, 0], rtol=1e-12)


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
