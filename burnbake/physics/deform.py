"""Internal deformation (paper §3.2, MODEL §4): the cevian contraction and the gravity melt."""

from ..jit import device


@device
def cevian_point(bx, by, bz, ax, ay, az, cx, cy, cz, k_a, k_c, t_max, min_edge):
    """Where the burning corner B of triangle A-B-C moves (MODEL §4 with its erratum).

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
    # t2 = λ / d2 with λ = k_a / d2, i.e. k_a / d2²: no square root needed (likewise t1)
    t2 = min(max(k_a / d2_sq, 0.0), t_max)
    t1 = min(max(k_c / d1_sq, 0.0), t_max)
    inv = 1.0 / (1.0 - t1 * t2)
    wa = t2 * (1.0 - t1) * inv
    wc = t1 * (1.0 - t2) * inv
    return True, bx + wa * bax + wc * bcx, by + wa * bay + wc * bcy, bz + wa * baz + wc * bcz


@device
def sag(height, meltability, gravity, dt, floor, use_floor):
    """Gravity melt (paper: Y = Y − εg): a heated vertex drops ε g dt along up, never below the
    floor unless there is none."""
    h = height - meltability * gravity * dt
    if use_floor and h < floor:
        return floor
    return h
