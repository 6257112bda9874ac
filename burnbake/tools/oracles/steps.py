"""A slow, obvious NumPy implementation of one step and of a frame's outputs (MODEL §2–4).

It shares no code with the kernels: it is the oracle the backends are tested against and the
baseline ``burnbake bench`` compares them with. Written for clarity: whole-array expressions
over every triangle corner, then a per-vertex mean.
"""

from __future__ import annotations

import numpy as np

from burnbake.physics import BURNING, BURNT, COLD, INERT, NEVER, READY


def reference_states(n, heat_step, L, L0, delay):
    """(V,) int32 states at step n (MODEL §3)."""
    state = np.full(len(L), BURNT, dtype=np.int32)
    state[(L > 0)] = BURNING
    state[n < heat_step.astype(np.int64) + delay] = READY
    state[L0 == 0] = INERT
    state[heat_step > n] = COLD
    return state


def reference_arrival(model, heat_step, src, start_step, surface_dist=None):
    """heat_step lowered by a source at vertex src starting at start_step (a new array)."""
    rest = model.rest.astype(np.float64)
    if surface_dist is None:
        dist2 = np.sum((rest - rest[src]) ** 2, axis=1)
    else:
        dist2 = np.asarray(surface_dist, np.float64) ** 2
    th = model.theta.astype(np.float64)
    f = np.abs(model.amplitude * (np.sin(np.pi * th / model.delta_r) + np.sin(np.pi * th))
               + model.psi * dist2)
    with np.errstate(invalid="ignore", over="ignore"):
        steps = start_step + np.ceil(np.sqrt(f) / model.delta_r)
    steps = np.where(np.isfinite(steps) & (steps < NEVER), steps, NEVER).astype(np.int64)
    steps[src] = start_step
    return np.minimum(heat_step, steps).astype(np.int32)


def reference_temperature(model, L, heat_step, n, state):
    """(V,) float64 temperatures at step n for the given states (MODEL §3)."""
    L0 = model.L0
    hs = heat_step.astype(np.float64)
    delay, cool, ember = model.delay, float(model.cooldown), model.ember
    temp = np.zeros(len(L))
    with np.errstate(divide="ignore", invalid="ignore"):
        r = state == READY
        temp[r] = (n - hs[r] + 1.0) / (delay + 1.0)
        bu = state == BURNING
        temp[bu] = ember + (1 - ember) * L[bu] / L0[bu]
        bt = state == BURNT
        temp[bt] = np.maximum(0.0, ember * (1 - (n - (hs[bt] + delay + L0[bt])) / cool))
        it = state == INERT
        since = n - hs[it]
        temp[it] = np.where(since < delay, (since + 1.0) / (delay + 1.0),
                            np.maximum(0.0, 1 - (since - delay) / cool))
    return temp


def _vertex_normals(points, faces):
    """(V, 3) float64 sums of the incident faces' normals times twice their areas."""
    p = points.astype(np.float64)
    fn = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    normals = np.zeros_like(p)
    for j in range(3):
        np.add.at(normals, faces[:, j], fn)
    return normals


def reference_melt(model, p, before, drop, state, temp):
    """The melt of MODEL §4 on positions p (V, 3) float64 after the contraction (``before``: the
    step's input positions): returns (new positions, new drops). Each heated vertex sinks at ε·g·T, is drawn `viscosity`·T of the way
    down to its ring's mean drop, at most `stretch`·reach below its least-sunk neighbour, never
    rises nor goes below the floor; what the floor stops flows out along the rest normal, as
    far as its ring has come down. A top sinks with, and no further than, the vertex below it
    across the material (model.below)."""
    faces = model.faces
    V = len(p)
    B = faces.reshape(-1)
    A = np.roll(faces, 1, axis=1).reshape(-1)
    C = np.roll(faces, -1, axis=1).reshape(-1)
    d = drop.astype(np.float64)
    # the ring over the fan's corners: each neighbour once as A and once as C (closed meshes)
    total = np.bincount(B, d[A] + d[C], V)
    corners = 2 * np.bincount(B, minlength=V)
    low = np.full(V, np.inf)
    np.minimum.at(low, B, np.minimum(d[A], d[C]))
    lonely = corners == 0
    mean = np.where(lonely, d, total / np.maximum(corners, 1))
    low = np.where(lonely, d, low)
    share = model.viscosity * temp
    sunk = d + model.meltability * model.gravity * temp * model.dt
    sunk += share * np.maximum(mean - d, 0.0)
    # a top: drawn down with what holds it up (model.below), never further than it
    top = model.below >= 0
    hold = d[np.maximum(model.below, 0)]
    sunk = np.where(top, np.minimum(np.maximum(sunk, d + share * (hold - d)), hold), sunk)
    normal = _vertex_normals(model.rest, faces)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    unit = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    reach = np.full(V, np.inf)
    for a in (A, C):
        np.minimum.at(reach, B, np.linalg.norm(model.rest[B].astype(np.float64)
                                               - model.rest[a], axis=1))
    sunk = np.maximum(d, np.minimum(sunk, low + model.stretch * reach))
    heated = state != COLD
    up = model.up
    h = p[:, up]
    want = h - (sunk - d)
    lowered = want.copy()
    if model.use_floor:
        under = want < model.floor
        lowered[under] = np.minimum(h[under], model.floor)
    blocked = lowered - want
    new = p.copy()
    new[heated, up] = lowered[heated]
    new_drop = np.where(heated, d + h - lowered, d)
    outward = unit.copy()
    outward[:, up] = 0.0
    side = np.linalg.norm(outward, axis=1)
    flow = heated & (blocked > 0) & (model.spread > 0) & (side > 1e-6)
    direction = np.divide(outward, side[:, None], out=np.zeros_like(outward),
                          where=side[:, None] > 1e-6)
    # as far as the ring above has come down, no faster than the sink the floor stops
    gone = np.einsum("ij,ij->i", before.astype(np.float64) - model.rest, direction)
    amount = np.minimum(blocked, np.maximum(0.0, model.spread * side * (mean - d) - gone))
    move = amount[:, None] * direction
    # the largest share of the move keeping every edge to the ring (last step's positions)
    # within (1 + stretch)·rest length, or not lengthening one already past it
    share = np.ones(V)
    old = before.astype(np.float64)
    for a in (A, C):
        rows = flow[B]
        b_, a_ = B[rows], a[rows]
        e = new[b_] - old[a_]
        dvec = move[b_]
        dd = np.einsum("ij,ij->i", dvec, dvec)
        ed = np.einsum("ij,ij->i", e, dvec)
        ee = np.einsum("ij,ij->i", e, e)
        limit = (1 + model.stretch) * np.linalg.norm(model.rest[b_].astype(np.float64)
                                                      - model.rest[a_], axis=1)
        room = limit ** 2 - ee
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(room < 0, np.clip(-2 * ed / dd, 0, 1),
                         np.minimum(1, (-ed + np.sqrt(np.maximum(ed * ed + dd * room, 0))) / dd))
        t = np.where(dd > 0, t, 1.0)
        np.minimum.at(share, b_, t)
    new[flow] += share[flow, None] * move[flow]
    return new, new_drop


def reference_step(model, pos, L, heat_step, n, drop):
    """One step n from positions ``pos`` (V, 3) and melt drops ``drop`` (V,): returns (new
    positions float32, new L int32, new drops float32)."""
    V = len(pos)
    p = pos.astype(np.float64)
    state = reference_states(n, heat_step, L, model.L0, model.delay)
    new = p.copy()

    # --- internal deformation of BURNING vertices: every corner B of every triangle ---------
    faces = model.faces
    B = faces.reshape(-1)
    A = np.roll(faces, 1, axis=1).reshape(-1)  # the corner before B in winding order
    C = np.roll(faces, -1, axis=1).reshape(-1)  # the corner after B
    burning_corner = state[B] == BURNING
    b, a, c = B[burning_corner], A[burning_corner], C[burning_corner]
    pb, pa, pc = p[b], p[a], p[c]
    d2 = np.linalg.norm(pa - pb, axis=1)  # |BA|
    d1 = np.linalg.norm(pc - pb, axis=1)  # |BC|
    blk = model.blocks.vertex_block[b]
    beta, rho, phi = model.beta[blk], model.rho[blk], model.phi[blk]
    if model.relative:
        fuel = L[b] / model.L0[b] * model.k_scale
    else:
        fuel = L[b] * model.k_scale
    k = beta.astype(np.float64) * rho * fuel
    a_inside = heat_step[a] <= n
    c_inside = heat_step[c] <= n
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(a_inside, phi * k, k) / d2
        mu = np.where(c_inside, phi * k, k) / d1
        t2 = np.clip(lam / d2, 0.0, model.t_max)
        t1 = np.clip(mu / d1, 0.0, model.t_max)
    ok = (d1 >= model.min_edge) & (d2 >= model.min_edge)
    t1, t2 = np.where(ok, t1, 0.0), np.where(ok, t2, 0.0)
    b_new = pb + (
        (t2 * (1 - t1))[:, None] * (pa - pb) + (t1 * (1 - t2))[:, None] * (pc - pb)
    ) / (1 - t1 * t2)[:, None]
    sums = np.zeros((V, 3))
    counts = np.zeros(V)
    np.add.at(sums, b[ok], b_new[ok])
    np.add.at(counts, b[ok], 1)
    moved = counts > 0
    new[moved] = sums[moved] / counts[moved, None]
    L_new = L.copy()
    L_new[state == BURNING] -= 1

    # --- the gravity melt of every heated vertex, never below the floor ---------------------
    temp = reference_temperature(model, L, heat_step, n, state)
    new, new_drop = reference_melt(model, new, pos, drop, state, temp)
    return new.astype(np.float32), L_new.astype(np.int32), new_drop.astype(np.float32)


def reference_frame(model, pos, L, heat_step, n):
    """(normals, colors, temperature, char, state, emission) at step n, as the frame kernel
    computes them (colors: the albedo; emission: the glow, physics.look)."""
    L0 = model.L0
    state = reference_states(n, heat_step, L, L0, model.delay)
    temp = reference_temperature(model, L, heat_step, n, state)
    with np.errstate(divide="ignore", invalid="ignore"):
        char = np.where(L0 > 0, 1.0 - L / np.maximum(L0, 1), 0.0)
    colors, emission = reference_look(model, n, heat_step, L, state, temp, char)
    normals = _vertex_normals(pos, model.faces)
    length = np.linalg.norm(normals, axis=1)
    flat = length == 0
    normals[~flat] /= length[~flat, None]
    normals[flat] = 0.0
    normals[flat, model.up] = 1.0
    return (normals.astype(np.float32), colors.astype(np.float32), temp.astype(np.float32),
            char.astype(np.float32), state, emission.astype(np.float32))


# --- the look (physics.look) ----------------------------------------------------------------


def reference_noise(seed, pts) -> np.ndarray:
    """(N,) value noise at pts (N, 3), lattice units: the hash draws of rng.uniform on the
    noise stream at the eight surrounding lattice points, quintic-faded trilinear blend."""
    from burnbake.physics.rng import STREAM_NOISE, uniform

    pts = np.asarray(pts, np.float64).reshape(-1, 3)
    base = np.floor(pts)
    t = pts - base
    f = t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
    off, span = 1 << 20, 1 << 21
    out = np.zeros(len(pts))
    cache = {}
    for n, (i, j, k) in enumerate(base.astype(np.int64)):
        for di in (0, 1):
            for dj in (0, 1):
                for dk in (0, 1):
                    key = (i + di, j + dj, k + dk)
                    if key not in cache:
                        a, b, c = ((x + off) % span for x in key)
                        cache[key] = uniform(seed, STREAM_NOISE, (a * span + b) * span + c, 0)
                    w = ((f[n, 0] if di else 1 - f[n, 0]) * (f[n, 1] if dj else 1 - f[n, 1])
                         * (f[n, 2] if dk else 1 - f[n, 2]))
                    out[n] += w * cache[key]
    return out


def _smoothstep(a, b, x):
    s = np.clip((x - a) / (b - a), 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def reference_look_noise(model) -> np.ndarray:
    """(V, 3) float64: the look's noise fields per vertex (physics.look.look_noise_vertex) from
    reference_noise at the rest positions: spots, cracks, phase."""
    from burnbake.physics import look as LK

    look, seed = model.look, model.seed
    rest = model.rest.astype(np.float64)
    q = rest * look[LK.EMBER_FREQUENCY]
    phase = reference_noise(seed + LK.EMBER_SEED + 1, q * LK.PHASE_SCALE)
    s = LK.WARP_SCALE
    q = q.copy()
    q[:, 0] += LK.CRACK_WARP * (reference_noise(seed + LK.EMBER_SEED + 2, q * s) - 0.5)
    q[:, 1] += LK.CRACK_WARP * (reference_noise(seed + LK.EMBER_SEED + 3,
                                                q * s + [0.0, 17.3, 0.0]) - 0.5)
    q[:, 2] += LK.CRACK_WARP * (phase - 0.5)
    crack = (0.7 * reference_noise(seed + LK.EMBER_SEED, q)
             + 0.3 * reference_noise(seed + LK.EMBER_SEED + 4, 2.1 * q))
    return np.stack([reference_noise(seed + LK.SPOT_SEED, rest * look[LK.SPOT_FREQUENCY]),
                     crack, phase], axis=1)


def reference_look(model, n, heat_step, L, state, temp, char):
    """(albedo (V, 3), emission (V, 3)) float64 at step n (physics.look, MODEL §3), from the
    states, temperatures and char levels."""
    from burnbake.physics import look as LK

    look, pal = model.look, model.palette.astype(np.float64)
    noise = reference_look_noise(model)
    L0 = model.L0.astype(np.float64)
    hs = heat_step.astype(np.float64)
    delay = model.delay
    base = model.base_color.astype(np.float64)
    # char progress: (ch / char_by)^(2^(spots·(4u − 2))) strictly between 0 and 1
    c = np.clip(char.astype(np.float64) / look[LK.CHAR_BY], 0.0, 1.0)
    mid = (c > 0) & (c < 1)
    c[mid] = c[mid] ** (2.0 ** (look[LK.SPOTS] * (4.0 * noise[mid, 0] - 2.0)))
    ready = state == READY
    c[ready] = 0.5 * LK.READY_SCORCH * np.clip((n - hs[ready] + 1.0) / (delay + 1.0), 0.0, 1.0)
    lo = c[:, None] < 0.5
    s1 = 2.0 * c[:, None]
    s2 = 2.0 * c[:, None] - 1.0
    albedo = np.where(lo, base + s1 * (pal[LK.SCORCH] - base),
                      pal[LK.SCORCH] + s2 * (pal[LK.CHAR] - pal[LK.SCORCH]))
    if look[LK.ASH_STEPS] > 0:
        bt = state == BURNT
        a = _smoothstep(0.0, look[LK.ASH_STEPS], n - (hs[bt] + delay + L0[bt]))[:, None]
        albedo[bt] += a * (pal[LK.ASH] - albedo[bt])
    it = state == INERT
    s = np.clip((n - hs[it] + 1.0) / (delay + 1.0), 0.0, 1.0)[:, None]
    albedo[it] = base[it] + s * (pal[LK.SCORCH] - base[it])

    ramp = model.glow_ramp.astype(np.float64)
    x = np.linspace(0.0, 1.0, len(ramp))
    glow = np.stack([np.interp(np.clip(temp, 0, 1), x, ramp[:, k]) for k in range(3)], axis=1)
    k = np.zeros(len(L))
    k[state == READY] = LK.READY_GLOW * temp[state == READY] ** 4
    k[it] = 1.0
    cov = look[LK.EMBER_COVERAGE]
    cut = 1.0 - LK.EMBER_CUT_A * cov - LK.EMBER_CUT_B * cov * cov
    lit = _smoothstep(cut - LK.EMBER_SOFT, cut + LK.EMBER_SOFT, 1 - np.abs(2 * noise[:, 1] - 1))
    pulse = 0.5 + 0.5 * np.sin(2 * np.pi * (n * look[LK.EMBER_RATE] + LK.PHASE_TURNS * noise[:, 2]))
    floor = look[LK.EMBER_FLOOR]
    ember = floor + (1 - floor) * lit * (LK.EMBER_STEADY + (1 - LK.EMBER_STEADY) * pulse)
    bu = state == BURNING
    with np.errstate(over="ignore"):
        band = np.exp(-(n - (hs[bu] + delay)) / look[LK.FRONT_STEPS])
    k[bu] = look[LK.FRONT_GAIN] * band + ember[bu] + band * (1.0 - ember[bu])
    k[state == BURNT] = ember[state == BURNT]
    k[temp <= 0] = 0.0
    return albedo, glow * k[:, None]


def reference_output_normals(model, points, fallback) -> np.ndarray:
    """(Vo, 3) float32 unit normals of the output vertices (physics.vertex.output_vertex): the
    sum over each one's smoothing group of its faces' area-weighted normals from the output
    points (Vo, 3); fallback (Vo, 3) where that sum is 0."""
    topo = model.topology
    p = np.asarray(points, np.float64)
    f = topo.faces
    fn = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    group_sum = np.zeros((len(topo.group_ptr) - 1, 3))
    corner = topo.group_corner
    owner = np.repeat(np.arange(len(group_sum)), np.diff(topo.group_ptr))
    np.add.at(group_sum, owner, fn[corner // 3])
    n = group_sum[topo.group]
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0),
                    np.asarray(fallback, np.float64)).astype(np.float32)


# --- blocks (MODEL §5–6) -------------------------------------------------------------------


def _quat_rotate(q, v):
    """Rotate vectors v (N, 3) by unit quaternions q (N, 4), stored (i, j, k, real)."""
    u, w = q[:, :3], q[:, 3:4]
    return v + 2.0 * w * np.cross(u, v) + 2.0 * np.cross(u, np.cross(u, v))


def _quat_exp_mul(omega, q):
    """exp(ω) ⊗ q, renormalised, for (N, 3) rotation vectors and (N, 4) quaternions."""
    angle = np.linalg.norm(omega, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = np.where(angle[:, None] > 0, omega / angle[:, None], 0.0)
    p = np.concatenate([axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)[:, None]], axis=1)
    px, py, pz, pw = p.T
    qx, qy, qz, qw = q.T
    r = np.stack([pw * qx + px * qw + py * qz - pz * qy,
                  pw * qy - px * qz + py * qw + pz * qx,
                  pw * qz + px * qy - py * qx + pz * qw,
                  pw * qw - px * qx - py * qy - pz * qz], axis=1)
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    return np.where(angle[:, None] > 0, r, q)


def reference_components(alive_mask, neighbor_ptr, neighbors) -> int:
    """Connected components among the blocks where alive_mask (B,) is True (26-adjacency)."""
    import scipy.sparse
    import scipy.sparse.csgraph

    nb = len(alive_mask)
    rows = np.repeat(np.arange(nb), np.diff(neighbor_ptr))
    keep = alive_mask[rows] & alive_mask[neighbors]
    graph = scipy.sparse.coo_matrix(
        (np.ones(int(keep.sum())), (rows[keep], neighbors[keep])), shape=(nb, nb)).tocsr()
    _, labels = scipy.sparse.csgraph.connected_components(graph, directed=False)
    return len(np.unique(labels[alive_mask]))


def reference_removal(n, weight, removed_step, neighbor_ptr, neighbors):
    """Removal after step n by brute force: every candidate, ascending, counts the components
    of the remaining blocks with and without it (scipy). Returns a new removed_step."""
    removed_step = removed_step.copy()
    for b in range(len(weight)):
        if weight[b] != 0 or removed_step[b] <= n:
            continue
        alive = removed_step > n
        before = reference_components(alive, neighbor_ptr, neighbors)
        alive[b] = False
        if reference_components(alive, neighbor_ptr, neighbors) == before:
            removed_step[b] = n
    return removed_step


def reference_blocks(model, L, heat_step, n, orient, own_prev, weight, removed_step, piece,
                     link):
    """The blocks' pass after step n (L, heat_step after the vertex pass), by whole arrays;
    piece (B,): the pieces before it (what removal with support keeps one block of); link (K,):
    the links that held (the turns pass only over them).

    Returns dict(weight, burning, smolder, lost, alive, own, orient, removed_step), new arrays.
    """
    from burnbake.physics.blocks import ROTATION_RANDOM
    from burnbake.physics.rng import STREAM_ROTATE, uniform

    g = model.blocks
    nb = g.count
    vb = g.vertex_block
    L0 = model.L0.astype(np.int64)
    hs = heat_step.astype(np.int64)
    state = reference_states(n + 1, heat_step, L, model.L0, model.delay)
    new_weight = np.bincount(vb[state != BURNT], minlength=nb)
    burning = np.bincount(vb[state == BURNING], minlength=nb)
    hot = (state == BURNT) & (n + 1 - (hs + model.delay + L0) < model.cooldown)
    smolder = np.bincount(vb[hot], minlength=nb)
    gone = (L0 > 0) & (L == 0) & (hs + model.delay + L0 - 1 == n)
    lost = np.bincount(vb[gone], minlength=nb)
    rest = model.rest.astype(np.float64)
    centroid = np.stack([np.bincount(vb[gone], rest[gone, j], nb) for j in range(3)], axis=1)
    centroid = centroid / np.maximum(lost, 1)[:, None]

    rows = np.repeat(np.arange(nb), np.diff(g.neighbor_ptr))
    alive = np.bincount(rows[removed_step[g.neighbors] > n], minlength=nb)
    angle = (lost * model.gamma.astype(np.float64) * model.rho * np.pi
             / (np.maximum(weight, 1) * np.maximum(alive, 1)))
    r = _quat_rotate(orient.astype(np.float64), centroid - g.midpoint)
    down = np.zeros(3)
    down[model.up] = -1.0
    axis = np.cross(r, down)
    length = np.linalg.norm(axis, axis=1)
    use_random = (model.rotation_mode == ROTATION_RANDOM) | ~(
        (length > 1e-9 * np.linalg.norm(r, axis=1)) & (length > 0))
    axis = np.divide(axis, length[:, None], out=np.zeros_like(axis), where=length[:, None] > 0)
    for b in np.nonzero(use_random & (lost > 0))[0]:
        z = 2.0 * uniform(model.seed, STREAM_ROTATE, b, 2 * n) - 1.0
        a = 2.0 * np.pi * uniform(model.seed, STREAM_ROTATE, b, 2 * n + 1)
        s = np.sqrt(max(0.0, 1.0 - z * z))
        axis[b] = (s * np.cos(a), s * np.sin(a), z)
    active = (lost > 0) & (removed_step > n)
    own = np.where(active[:, None], angle[:, None] * axis, 0.0)

    share = own_prev.astype(np.float64)[g.neighbors] / np.maximum(alive[g.neighbors], 1)[:, None]
    share[link == 0] = 0.0  # only over links that hold
    gathered = np.stack([np.bincount(rows, share[:, j], nb) for j in range(3)], axis=1)
    omega = own.astype(np.float32).astype(np.float64) + model.propagation * gathered
    turned = _quat_exp_mul(omega, orient.astype(np.float64))
    # capped at max_tilt / 2 from rest (a quaternion's half angle: max_tilt / 4), same axis
    turned = np.where(turned[:, 3:4] < 0, -turned, turned)
    half = 0.25 * model.max_tilt
    over = turned[:, 3] < np.cos(half)
    axis = turned[over, :3] / np.linalg.norm(turned[over, :3], axis=1, keepdims=True)
    turned[over] = np.concatenate([axis * np.sin(half), np.full((over.sum(), 1), np.cos(half))], 1)
    still = removed_step > n
    new_orient = np.where(still[:, None], turned, orient)
    new_removed = removed_step
    if model.removal and model.support:
        from burnbake.tools.oracles.support import reference_removal_burnt

        new_removed = reference_removal_burnt(n, new_weight, removed_step, piece)
    elif model.removal:
        new_removed = reference_removal(n, new_weight, removed_step, g.neighbor_ptr, g.neighbors)
    return dict(weight=new_weight, burning=burning, smolder=smolder, lost=lost, alive=alive,
                own=own, orient=new_orient, removed_step=new_removed)


def reference_skin(model, pos, normals, mats, nmats, piece):
    """(points, normals) per output vertex (MODEL §5.5), from welded pos and unit normals, the
    blocks' world transforms mats (B, 3, 4) and normal transforms nmats (B, 3, 3), and their
    pieces (B,) (−1: removed): a vertex blends only the blocks of its own block's piece."""
    g, topo = model.blocks, model.topology
    A = mats[:, :, :3].astype(np.float64)
    t = mats[:, :, 3].astype(np.float64)
    N = nmats.astype(np.float64)
    src = topo.src
    p = pos[src].astype(np.float64)
    nrm = normals[src].astype(np.float64)
    own = topo.block
    if model.rigid:
        blocks = own[:, None]
        weights = np.ones((len(src), 1))
    else:
        gc = model.rest[src].astype(np.float64) @ g.to_grid[:, :3].T + g.to_grid[:, 3] - 0.5
        base = np.floor(gc)
        frac = gc - base
        dims = g.dims.astype(np.int64)
        blocks, weights = [], []
        for corner in range(8):
            bits = np.array([(corner >> a) & 1 for a in range(3)])
            cell = np.clip(base.astype(np.int64) + bits, 0, dims - 1)
            wgt = np.prod(np.where(bits == 1, frac, 1 - frac), axis=1)
            blk = g.lookup[(cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]]
            same = (piece[own] < 0) | (piece[np.maximum(blk, 0)] == piece[own])
            weights.append(np.where((blk >= 0) & same, wgt, 0.0))
            blocks.append(np.maximum(blk, 0))
        blocks, weights = np.stack(blocks, 1), np.stack(weights, 1)
        none = weights.sum(axis=1) <= 0
        blocks[none, 0] = own[none]
        weights[none, 0] = 1.0
    weights = weights / weights.sum(axis=1, keepdims=True)
    moved = np.einsum("okij,okj->oki", A[blocks], np.broadcast_to(p[:, None, :], blocks.shape + (3,)))
    points = np.einsum("ok,oki->oi", weights, moved + t[blocks])
    turned = np.einsum("ok,okij,oj->oi", weights, N[blocks], nrm)
    if model.use_floor:
        points[:, model.up] = np.maximum(points[:, model.up], model.floor)
    if topo.mode == "constant":
        gone = piece[own] < 0
        m = g.midpoint[own[gone]]
        points[gone] = np.einsum("vij,vj->vi", A[own[gone]], m) + t[own[gone]]
        turned[gone] = nrm[gone]
    length = np.linalg.norm(turned, axis=1, keepdims=True)
    turned = np.divide(turned, length, out=turned.copy(), where=length > 0)
    return points.astype(np.float32), turned.astype(np.float32)
