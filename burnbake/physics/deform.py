"""Internal deformation (paper §3.2, MODEL §4): the cevian contraction and the gravity melt."""

import math

import numpy as np

from burnbake.physics.jit import device


@device
def cevian_fraction(k, d_sq, t_max):
    """t = λ / d with λ = k / d, i.e. k / d²: the fraction of B's edge (of squared length d_sq)
    to a corner at which the cevian's foot sits (MODEL §4), clamped to [0, t_max]. No square
    root; computed in d_sq's precision (the vertex pass's float32)."""
    return min(max(k / d_sq, np.float32(0.0)), t_max)


@device
def cevian_weights(t2, t1):
    """(w_a, w_c) with B' = B + w_a (A − B) + w_c (C − B), where the cevians A–P1 and C–P2
    meet: t2 the fraction along BA (of corner A), t1 along BC (of C)."""
    one = np.float32(1.0)
    inv = one / (one - t1 * t2)
    return t2 * (one - t1) * inv, t1 * (one - t2) * inv


@device
def cevian_point(bx, by, bz, ax, ay, az, cx, cy, cz, k_a, k_c, t_max, min_edge):
    """Where the burning corner B of triangle A-B-C moves (MODEL §4 with its erratum): one
    triangle's share of the vertex pass, which computes the same with each ring vertex's
    fraction shared by its two triangles (vertex.step_vertex).

    k_a = βρL (times φ when A is inside the heat boundary) and k_c likewise for C, so that
    λ = k_a / d2 and µ = k_c / d1, with d1 = |BC| and d2 = |BA|. Then t2 = λ / d2 and t1 = µ / d1
    are the fractions of BA and BC at which P2 and P1 sit, and B' is where the cevians A–P1 and
    C–P2 meet: B' = B + [t2 (1 − t1)(A − B) + t1 (1 − t2)(C − B)] / (1 − t1 t2).

    Returns (ok, x, y, z); ok is False for a triangle with an edge shorter than `min_edge`,
    which the caller skips.
    """
    bax = ax - bx
    bay = ay - by
    baz = az - bz
    bcx = cx - bx
    bcy = cy - by
    bcz = cz - bz
    d2_sq = bax * bax + bay * bay + baz * baz  # d2² = |BA|²
    d1_sq = bcx * bcx + bcy * bcy + bcz * bcz  # d1² = |BC|²
    if d1_sq < min_edge * min_edge or d2_sq < min_edge * min_edge:
        return False, bx, by, bz
    wa, wc = cevian_weights(cevian_fraction(k_a, d2_sq, t_max), cevian_fraction(k_c, d1_sq, t_max))
    return True, bx + wa * bax + wc * bcx, by + wa * bay + wc * bcy, bz + wa * baz + wc * bcz


@device
def melt_drop(drop, ring_mean, ring_low, below, heat, meltability, gravity, dt, viscosity,
              reach, stretch):
    """How far a heated vertex has sunk along gravity after this step (MODEL §4, the melt).

    The paper's sag Y = Y − εg, made a viscous flow: the vertex sinks at ε·g·T (T its
    temperature, so molten material flows and cooled material sets), and its neighbours share
    their sag with it: it is drawn a `viscosity`·T share of the way down to the mean drop of its
    ring (ring_mean, from the previous step: a gather, order-free). A top sinks no further than
    what holds it up (below: the drop of the vertex straight under it across the material, or
    3e38 for none) and is drawn down with it, so a column on the floor keeps its height and an
    overhang droops whole. It never sinks more than `stretch`·reach below its least-sunk
    neighbour (ring_low; reach = its shortest rest edge), so no edge grows by more than that
    fraction from the melt: no stalactites. It never rises.
    """
    share = viscosity * heat
    sunk = drop + meltability * gravity * heat * dt
    pull = ring_mean - drop
    if pull > 0.0:
        sunk += share * pull
    if below < 1e38:
        sunk = min(max(sunk, drop + share * (below - drop)), below)
    return max(drop, min(sunk, ring_low + stretch * reach))


@device
def flow_share(px, py, pz, dx, dy, dz, ax, ay, az, limit):
    """The share t ∈ [0, 1] of the move d a vertex at p may take before its edge to a grows
    past `limit` (an edge already longer may only shorten): the floor's outward flow keeps to
    the melt's stretch bound."""
    ex = px - ax
    ey = py - ay
    ez = pz - az
    dd = dx * dx + dy * dy + dz * dz
    if dd <= 0.0:
        return 1.0
    ed = ex * dx + ey * dy + ez * dz
    ee = ex * ex + ey * ey + ez * ez
    room = limit * limit - ee
    if room < 0.0:  # already past it: only as far as the edge does not lengthen
        return min(1.0, max(0.0, -2.0 * ed / dd))
    # |e + t d|² = limit² at the positive root
    t = (-ed + math.sqrt(ed * ed + dd * room)) / dd
    return min(1.0, t)
