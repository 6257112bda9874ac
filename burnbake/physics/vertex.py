"""One vertex's whole step and its per-frame outputs: the composition every backend launches.

The CPU launcher calls these in a ``prange`` loop, the CUDA launcher in a grid-stride loop; they
read the previous step's positions and write only the vertex's own slots (a gather: no atomics,
no order dependence).
"""

import math

import numpy as np

from burnbake.physics.jit import device
from burnbake.physics import BURNING, COLD
from burnbake.physics.burn import char_level, temperature, vertex_state
from burnbake.physics.deform import cevian_fraction, cevian_weights, flow_share, melt_drop
from burnbake.physics.heat import arrival_step, boundary_value, theta
from burnbake.physics.look import (NOISE_CRACK, NOISE_PHASE, NOISE_SPOT, char_progress, surface_albedo,
                   surface_emission)


@device(inline=True)
def step_vertex(v, n, pos_in, pos_out, L, heat_step, L0, meltability, vertex_block,
                beta, rho, phi, fan_ptr, fan_a, fan_c, delay, relative, k_scale, t_max,
                min_edge, up, floor, use_floor, drop_in, drop_out, rest, outward, below, melt):
    """Advance vertex v through step n (MODEL §3–4).

    One chain of the model's formulas (the state, the temperature, §4's displacement, the melt
    and the floor, each a call into burn, deform and heat), kept whole: it is the vertex pass's
    body, inlined into its launcher on both targets.

    pos_in, pos_out (V, 3) float32: positions before / after the step (rest frame).
    L (V,) int32: flammability left, decremented here while BURNING. heat_step, L0 (V,) int32.
    meltability (V,) float32 ε per vertex. vertex_block (V,) int32 → beta, rho, phi (B,) float32.
    fan_ptr (V+1,) int32 CSR into fan_a, fan_c (3F,) int32: for each incident triangle the
    corners before (A) and after (C) v in winding order.
    relative: L enters as (L / L0) · k_scale (k_scale = h̄² dt: β is then the fraction of a mean
    edge contracted per second at full fuel); otherwise as L · k_scale (the paper: k_scale = 1).
    The melt (deform.melt_drop): drop_in, drop_out (V,) float32 how far each vertex has sunk
    along gravity before / after the step; rest (V, 3) float32; outward (V, 4) float32 (see
    model.Model: the rest normal's horizontal part, the shortest rest edge); below (V,) int32
    the vertex holding up each top (−1: none); melt = (cooldown (steps), ember: the
    temperature's; viscosity, stretch: as melt_drop takes them; spread: how far, for each unit
    its ring has sunk more than it, a vertex the floor stops flows out along `outward`, so
    molten material pools, each edge at most (1 + stretch) times its rest length; gravity
    (units/s²), dt (s)), floats in a tuple (an inlined call takes at most 30 arguments).
    """
    cooldown, ember, viscosity, stretch, spread, gravity, dt = melt
    u = np.uint32(v)  # unsigned: numba adds no negative-index wrap-around to its loads
    hs = heat_step[u]
    x = pos_in[u, 0]
    y = pos_in[u, 1]
    z = pos_in[u, 2]
    lv = L[u]
    state = vertex_state(n, hs, delay, lv, L0[u])
    if state == COLD:
        pos_out[u, 0] = x
        pos_out[u, 1] = y
        pos_out[u, 2] = z
        drop_out[u] = drop_in[u]
        return
    heat = temperature(state, n, hs, delay, lv, L0[u], cooldown, ember)
    burning = state == BURNING
    if not burning and heat == 0.0:
        # cooled (BURNT or INERT past its cooldown): it stays where it is, as a COLD vertex
        # does. The melt sinks it by ε·g·T = 0 and draws it toward its ring by viscosity·T = 0,
        # so melt_drop returns its drop as it was; the floor then leaves it where it is and
        # nothing flows. The ring pass below would be read for nothing: late in a bake most
        # vertices are cooled, and this was the vertex pass's whole cost there
        pos_out[u, 0] = x
        pos_out[u, 1] = y
        pos_out[u, 2] = z
        drop_out[u] = drop_in[u]
        return
    k = np.float32(0.0)
    k_in = np.float32(0.0)
    if burning:
        b = vertex_block[u]
        if relative:
            fuel = (lv / L0[u]) * k_scale
        else:
            fuel = lv * k_scale
        # βρL, and φβρL for a neighbour inside the boundary (a weaker bond); float32 like the
        # positions (the offsets they give are summed before they are added to B)
        k = np.float32(beta[b] * rho[b] * fuel)
        k_in = np.float32(k * phi[b])
    # the fan's cevian offsets (when BURNING) and its ring's drops, in one pass over it
    sx, sy, sz, count, total, low, corners = ring_pass(
        u, n, x, y, z, burning, k, k_in, np.float32(t_max), min_edge * min_edge, pos_in,
        heat_step, fan_ptr, fan_a, fan_c, drop_in)
    if burning:
        if count > 0:  # the mean of B' over the fan
            x = x + sx / np.float32(count)
            y = y + sy / np.float32(count)
            z = z + sz / np.float32(count)
        L[u] = lv - 1
    # every heated vertex sinks along gravity (READY, BURNING, BURNT, INERT), sharing the sag
    # of its ring: the mean and the lowest bound over the fan's corners (each ring vertex twice)
    drop = drop_in[u]
    if corners == 0:
        low = drop
        total = drop
        corners = 1
    hold = 3.0e38 if below[u] < 0 else drop_in[below[u]]
    sunk = melt_drop(drop, total / corners, low, hold, heat, meltability[u], gravity, dt,
                     viscosity, outward[u, 3], stretch)
    if up == 0:
        h = x
    elif up == 1:
        h = y
    else:
        h = z
    want = h - (sunk - drop)
    lowered = want
    if use_floor and want < floor:
        lowered = min(h, floor)  # never below the floor (nor lifted onto it)
    blocked = lowered - want
    drop_out[u] = drop + (h - lowered)
    if up == 0:
        x = lowered
    elif up == 1:
        y = lowered
    else:
        z = lowered
    ox = outward[u, 0]
    oy = outward[u, 1]
    oz = outward[u, 2]
    side = math.sqrt(ox * ox + oy * oy + oz * oz)
    if blocked > 0.0 and spread > 0.0 and side > 1e-6:
        # what the floor stops flows outward (none under a flat bottom, all of it off a wall):
        # as far as the ring above it has come down (spread × side × its extra drop, side the
        # horizontal part of its rest normal), no faster than the sink the floor stops, and as
        # far as its edges to the ring (where they were last step) stay within the bound
        ox /= side
        oy /= side
        oz /= side
        gone = ((pos_in[u, 0] - rest[u, 0]) * ox + (pos_in[u, 1] - rest[u, 1]) * oy
                + (pos_in[u, 2] - rest[u, 2]) * oz)
        flow = min(blocked, max(0.0, spread * side * (total / corners - drop) - gone))
        fx = flow * ox
        fy = flow * oy
        fz = flow * oz
        share = 1.0
        for i in range(fan_ptr[u], fan_ptr[v + 1]):
            for a in (fan_a[i], fan_c[i]):
                rx = rest[u, 0] - rest[a, 0]
                ry = rest[u, 1] - rest[a, 1]
                rz = rest[u, 2] - rest[a, 2]
                limit = (1.0 + stretch) * math.sqrt(rx * rx + ry * ry + rz * rz)
                share = min(share, flow_share(x, y, z, fx, fy, fz, pos_in[a, 0], pos_in[a, 1],
                                              pos_in[a, 2], limit))
        x += share * fx
        y += share * fy
        z += share * fz
    pos_out[u, 0] = x
    pos_out[u, 1] = y
    pos_out[u, 2] = z


@device(inline=True)
def ring_corner(a, n, x, y, z, k, k_in, t_max, short_sq, pos_in, heat_step):
    """Ring vertex a seen from B at (x, y, z): its edge a − B, whether the edge² is under
    short_sq, and its cevian fraction (deform.cevian_fraction with k_in when a is inside the
    boundary at step n, else k)."""
    ex = pos_in[a, 0] - x
    ey = pos_in[a, 1] - y
    ez = pos_in[a, 2] - z
    d_sq = ex * ex + ey * ey + ez * ez
    return ex, ey, ez, d_sq < short_sq, cevian_fraction(k_in if heat_step[a] <= n else k,
                                                         d_sq, t_max)


@device(inline=True)
def ring_pass(v, n, x, y, z, burning, k, k_in, t_max, short_sq, pos_in, heat_step, fan_ptr,
              fan_a, fan_c, drop_in):
    """One pass over vertex v's fan (at x, y, z): (sx, sy, sz, count) the sum of its
    triangles' cevian offsets B' − B when `burning` (deform.cevian_weights, each ring vertex's
    edge and fraction computed once and shared by its two triangles when the fan is in ring
    order, model.fans) and how many triangles gave one (none with an edge² under short_sq);
    (total, low, corners) the sum, least and count of the drops at its triangles' corners.

    k, k_in, t_max float32: the cevian's k toward a neighbour outside / inside the boundary.
    """
    zero = np.float32(0.0)
    sx = zero
    sy = zero
    sz = zero
    count = 0
    total = 0.0
    low = 3.0e38
    corners = 0
    prev = -1
    # corner A: when it is the previous triangle's C, carried over from it (its drop, edge
    # from B, fraction and whether that edge is too short); else loaded
    drop_a = zero
    ax = zero
    ay = zero
    az = zero
    t_a = zero
    short_a = False
    for i in range(fan_ptr[v], fan_ptr[v + 1]):
        if fan_a[i] != prev:
            a = np.uint32(fan_a[i])
            drop_a = drop_in[a]
            if burning:
                ax, ay, az, short_a, t_a = ring_corner(a, n, x, y, z, k, k_in, t_max, short_sq,
                                                       pos_in, heat_step)
        prev = fan_c[i]
        c = np.uint32(prev)
        drop_c = drop_in[c]
        total += drop_a + drop_c
        low = min(low, min(drop_a, drop_c))
        corners += 2
        drop_a = drop_c
        if burning:
            cx, cy, cz, short_c, t_c = ring_corner(c, n, x, y, z, k, k_in, t_max, short_sq,
                                                   pos_in, heat_step)
            if not (short_a or short_c):
                wa, wc = cevian_weights(t_a, t_c)
                sx += wa * ax + wc * cx
                sy += wa * ay + wc * cy
                sz += wa * az + wc * cz
                count += 1
            ax = cx
            ay = cy
            az = cz
            t_a = t_c
            short_a = short_c
    return sx, sy, sz, count, total, low, corners


@device(inline=True)
def fan_normal(v, pos, fan_ptr, fan_a, fan_c):
    """Vertex v's fan normal, unnormalised: the sum of its incident triangles' normals times
    twice their areas, from positions pos (V, 3)."""
    bx = pos[v, 0]
    by = pos[v, 1]
    bz = pos[v, 2]
    nx = 0.0
    ny = 0.0
    nz = 0.0
    for i in range(fan_ptr[v], fan_ptr[v + 1]):
        a = fan_a[i]
        c = fan_c[i]
        # (C − B) × (A − B) is the fan triangle's normal times twice its area, in winding order
        ux = pos[c, 0] - bx
        uy = pos[c, 1] - by
        uz = pos[c, 2] - bz
        wx = pos[a, 0] - bx
        wy = pos[a, 1] - by
        wz = pos[a, 2] - bz
        nx += uy * wz - uz * wy
        ny += uz * wx - ux * wz
        nz += ux * wy - uy * wx
    return nx, ny, nz


@device(inline=True)
def frame_vertex(v, n, pos, noise, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a,
                 fan_c, base_color, palette, ramp, look, up, normals, colors, emission,
                 temp_out, char_out, state_out):
    """Vertex v's per-frame outputs at step n (rest frame; physics.look says what they mean).

    normals (V, 3) float32: area-weighted unit normal of the deformed fan (the smooth normal;
    the output's creased ones are output_vertex's). colors (V, 3) float32: albedo.
    emission (V, 3) float32: linear HDR glow, 0 when COLD. temp_out, char_out (V,) float32,
    state_out (V,) int32. noise (V, NOISE_FIELDS) float32 (physics.look.look_noise_vertex);
    base_color (V, 3) float32; palette (3, 3) float32 scorch, char, ash; ramp (R, 3) float32
    the glow table; look (LOOK_COUNT,) float64.
    """
    lv = L[v]
    l0 = L0[v]
    hs = heat_step[v]
    state = vertex_state(n, hs, delay, lv, l0)
    t = temperature(state, n, hs, delay, lv, l0, cooldown, ember)
    ch = char_level(lv, l0)
    state_out[v] = state
    temp_out[v] = t
    char_out[v] = ch
    c = char_progress(noise[v, NOISE_SPOT], ch, look)
    r, g, b = surface_albedo(state, n, hs, delay, l0, c, base_color[v, 0],
                             base_color[v, 1], base_color[v, 2], palette, look)
    colors[v, 0] = r
    colors[v, 1] = g
    colors[v, 2] = b
    r, g, b = surface_emission(state, n, hs, delay, t, noise[v, NOISE_CRACK],
                               noise[v, NOISE_PHASE], ramp, look)
    emission[v, 0] = r
    emission[v, 1] = g
    emission[v, 2] = b
    nx, ny, nz = fan_normal(v, pos, fan_ptr, fan_a, fan_c)
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if length > 0.0:
        normals[v, 0] = nx / length
        normals[v, 1] = ny / length
        normals[v, 2] = nz / length
    else:  # a collapsed fan: point up rather than write NaN
        normals[v, 0] = 0.0
        normals[v, 1] = 0.0
        normals[v, 2] = 0.0
        normals[v, up] = 1.0


@device(inline=True)
def face_normal(f, faces, points, face_normals):
    """Face f's normal times twice its area, (B − A) × (C − A) over its corners A, B, C in
    winding order (faces (F, 3) int32 over points (Vo, 3) float32, the surface as it is:
    deformed, skinned), into face_normals (F, 3) float64. Once per face: the creased normals
    sum these rather than take a cross product at every corner."""
    a = faces[f, 0]
    b = faces[f, 1]
    c = faces[f, 2]
    # in float64 from A's coordinates: the edges of a float32 triangle are then exact, and a
    # sliver's normal keeps its digits
    ax = np.float64(points[a, 0])
    ay = np.float64(points[a, 1])
    az = np.float64(points[a, 2])
    ux = points[b, 0] - ax
    uy = points[b, 1] - ay
    uz = points[b, 2] - az
    wx = points[c, 0] - ax
    wy = points[c, 1] - ay
    wz = points[c, 2] - az
    face_normals[f, 0] = uy * wz - uz * wy
    face_normals[f, 1] = uz * wx - ux * wz
    face_normals[f, 2] = ux * wy - uy * wx


@device(inline=True)
def group_normal(g, face_normals, group_ptr, group_corner):
    """Smoothing group g's normal, unnormalised: the sum of face_normals (F, 3) float64
    (face_normal's) over its faces' corners (3·face + k, group_corner from group_ptr (G+1,))."""
    nx = 0.0
    ny = 0.0
    nz = 0.0
    for i in range(group_ptr[g], group_ptr[g + 1]):
        f = group_corner[i] // 3
        nx += face_normals[f, 0]
        ny += face_normals[f, 1]
        nz += face_normals[f, 2]
    return nx, ny, nz


@device(inline=True)
def output_vertex(o, src, group, group_ptr, group_corner, face_normals, emission_in, fallback,
                  normals, emission):
    """Output vertex o's creased normal and emission, after its faces' normals are final
    (face_normal over the skinned points).

    src, group (Vo,) int32: its welded vertex and smoothing group (topology.OutputTopology);
    face_normals (F, 3) float64; emission_in (V, 3) float32 per welded vertex; fallback (Vo, 3)
    float32, the normal to keep where o's faces have no area left (a collapsed block: then the
    skinned smooth normal). Writes normals, emission (Vo, 3) float32.
    """
    nx, ny, nz = group_normal(group[o], face_normals, group_ptr, group_corner)
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if length > 0.0:
        normals[o, 0] = nx / length
        normals[o, 1] = ny / length
        normals[o, 2] = nz / length
    else:
        normals[o, 0] = fallback[o, 0]
        normals[o, 1] = fallback[o, 1]
        normals[o, 2] = fallback[o, 2]
    v = src[o]
    emission[o, 0] = emission_in[v, 0]
    emission[o, 1] = emission_in[v, 1]
    emission[o, 2] = emission_in[v, 2]


@device(inline=True)
def arrival_vertex(v, heat_step, rest, theta_v, src, amplitude, delta_r, psi, start_step,
                   surface_dist, use_surface):
    """Lower vertex v's heating step to its arrival step from a source at rest vertex src.

    rest (V, 3) float32 rest positions; theta_v (V,) float32 Θ; surface_dist (V,) float64 path
    lengths along edges from the source, used instead of the Euclidean distance when use_surface.
    """
    if v == src:  # the fire starts at the source, whatever its noise term says
        n = start_step
    else:
        if use_surface:
            d = surface_dist[v]
            dist2 = d * d
        else:
            dx = rest[v, 0] - rest[src, 0]
            dy = rest[v, 1] - rest[src, 1]
            dz = rest[v, 2] - rest[src, 2]
            dist2 = dx * dx + dy * dy + dz * dz
        f = boundary_value(theta_v[v], amplitude, delta_r, psi, dist2)
        n = arrival_step(f, delta_r, start_step)
    if n < heat_step[v]:
        heat_step[v] = n


@device(inline=True)
def theta_vertex(v, out, rest, seed, frequency):
    """Θ_v for vertex v (rest (V, 3) float32 positions, frequency in lattice cells per unit)."""
    out[v] = theta(seed, v, rest[v, 0], rest[v, 1], rest[v, 2], frequency)
