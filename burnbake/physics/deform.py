"""Internal deformation (paper §3.2, MODEL §4): the cevian contraction and the gravity melt."""

import math

import numpy as np

from burnbake.physics.jit import device


@device
def cevian_fraction(k, d_sq, t_max):
    """Where the burning corner B's cevian foot sits on its edge to a corner (MODEL §4 with its
    erratum): k = βρL (times φ when that corner is inside the heat boundary) gives λ = k / d
    and t = λ / d = k / d² (d_sq = d², no square root), the fraction of the edge, clamped to
    [0, t_max]. In d_sq's precision (the vertex pass's float32)."""
    return min(max(k / d_sq, np.float32(0.0)), t_max)


@device
def cevian_weights(t2, t1):
    """(w_a, w_c) with B' = B + w_a (A − B) + w_c (C − B), where the cevians A–P1 and C–P2 of
    triangle A-B-C meet: t2 the fraction along BA at which P2 sits, t1 along BC (P1), so
    B' = B + [t2 (1 − t1)(A − B) + t1 (1 − t2)(C − B)] / (1 − t1 t2). A triangle with an edge
    shorter than min_edge gives no B' (vertex.ring_pass skips it)."""
    one = np.float32(1.0)
    inv = one / (one - t1 * t2)
    return t2 * (one - t1) * inv, t1 * (one - t2) * inv


@device(inline=True)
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
