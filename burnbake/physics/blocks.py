"""Structural deformation and surface removal: blocks that tilt and disappear (MODEL §5, §6).

Per-block functions, run once per block each step after the vertex pass, and the skinning that
maps blocks onto points. Quaternions are stored (i, j, k, real), the order USD's Quath takes.
Block transforms are T_b(x) = m_b + R_b (x − m_b): a block turns about its rest midpoint.
"""

import math

from burnbake.physics.jit import device
from burnbake.physics import BURNING, BURNT
from burnbake.physics.burn import vertex_state
from burnbake.physics.rng import STREAM_ROTATE, uniform

ROTATION_WEIGHTED = 0
ROTATION_RANDOM = 1


@device
def consumed(n, heat_step, delay, L, L0):
    """Whether a vertex burnt out during step n: its L went from 1 to 0 in that step.

    L falls by one every step from ignition (heat_step + delay), so the last burning step is
    heat_step + delay + L0 − 1; that keeps the test free of a per-vertex "previous L" array.
    """
    return L0 > 0 and L == 0 and heat_step + delay + L0 - 1 == n


@device
def quat_rotate(qx, qy, qz, qw, vx, vy, vz):
    """The vector v rotated by the unit quaternion q = (qx, qy, qz, qw)."""
    # v' = v + 2 w (u × v) + 2 u × (u × v), u = (qx, qy, qz)
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (vx + qw * tx + (qy * tz - qz * ty),
            vy + qw * ty + (qz * tx - qx * tz),
            vz + qw * tz + (qx * ty - qy * tx))


@device
def quat_exp_mul(wx, wy, wz, qx, qy, qz, qw):
    """exp(ω) ⊗ q, renormalised: q turned by the rotation vector ω (angle |ω| about ω/|ω|)."""
    angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    if angle <= 0.0:
        return qx, qy, qz, qw
    s = math.sin(0.5 * angle) / angle
    px = wx * s
    py = wy * s
    pz = wz * s
    pw = math.cos(0.5 * angle)
    rx = pw * qx + px * qw + py * qz - pz * qy
    ry = pw * qy - px * qz + py * qw + pz * qx
    rz = pw * qz + px * qy - py * qx + pz * qw
    rw = pw * qw - px * qx - py * qy - pz * qz
    norm = math.sqrt(rx * rx + ry * ry + rz * rz + rw * rw)
    return rx / norm, ry / norm, rz / norm, rw / norm


@device
def random_axis(seed, b, n):
    """A unit vector uniform on the sphere, drawn for block b at step n (`rotation: random`)."""
    z = 2.0 * uniform(seed, STREAM_ROTATE, b, 2 * n) - 1.0
    a = 2.0 * math.pi * uniform(seed, STREAM_ROTATE, b, 2 * n + 1)
    r = math.sqrt(max(0.0, 1.0 - z * z))
    return r * math.cos(a), r * math.sin(a), z


@device
def rotation_axis(mode, seed, b, n, rx, ry, rz, up):
    """The block's turning axis (MODEL §5.3).

    weighted: normalise(r × g) with r = c − m_b in world space and g pointing down `up`, so the
    side where vertices were consumed drops; random (or r parallel to g): a random unit axis.
    """
    if mode == ROTATION_WEIGHTED:
        # r × g with g = −e_up
        if up == 0:
            ax, ay, az = 0.0, -rz, ry
        elif up == 1:
            ax, ay, az = rz, 0.0, -rx
        else:
            ax, ay, az = -ry, rx, 0.0
        length = math.sqrt(ax * ax + ay * ay + az * az)
        reach = math.sqrt(rx * rx + ry * ry + rz * rz)
        if length > 1e-9 * reach and length > 0.0:
            return ax / length, ay / length, az / length
    return random_axis(seed, b, n)


@device(inline=True)
def tally_block(b, n, member_ptr, members, rest, L, heat_step, L0, delay, cooldown,
                midpoint, orient, removed_step, neighbor_ptr, neighbors, gamma, rho, mode,
                seed, up, weight, burning, smolder, lost, alive, own):
    """Block b's counts after step n and the rotation it earns from the vertices it lost.

    member_ptr (B+1,) int32 CSR into members (V,) int32, sorted by block: a gather, no atomics.
    rest (V, 3) float32; L, heat_step, L0 (V,) int32; midpoint (B, 3) float64 (rest frame);
    orient (B, 4) float32 (i, j, k, real); removed_step (B,) int32 (step a block was removed
    at the end of, NEVER if not); gamma, rho (B,) float32.
    Writes weight (B,) int32 N_b (members not BURNT), burning and smolder (B,) int32 (BURNING
    members; BURNT ones still hot), lost (B,) int32 (members consumed in step n), alive (B,)
    int32 M_b (neighbours not removed) and own (B, 3) float32, the block's own rotation
    vector k·γρπ / (N_b·M_b) · axis (MODEL §5.3), N_b being the weight before the step.
    """
    n_weight = 0
    n_burning = 0
    n_smolder = 0
    k = 0
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for i in range(member_ptr[b], member_ptr[b + 1]):
        v = members[i]
        hs = heat_step[v]
        lv = L[v]
        l0 = L0[v]
        # the state the next step starts from: L is already decremented by step n
        state = vertex_state(n + 1, hs, delay, lv, l0)
        if state != BURNT:
            n_weight += 1
            if state == BURNING:
                n_burning += 1
        else:
            if n + 1 - (hs + delay + l0) < cooldown:
                n_smolder += 1
            if consumed(n, hs, delay, lv, l0):
                k += 1
                cx += rest[v, 0]
                cy += rest[v, 1]
                cz += rest[v, 2]
    m_alive = 0
    for i in range(neighbor_ptr[b], neighbor_ptr[b + 1]):
        if removed_step[neighbors[i]] > n:
            m_alive += 1
    before = weight[b]
    weight[b] = n_weight
    burning[b] = n_burning
    smolder[b] = n_smolder
    lost[b] = k
    alive[b] = m_alive
    own[b, 0] = 0.0
    own[b, 1] = 0.0
    own[b, 2] = 0.0
    if k == 0 or removed_step[b] <= n:
        return
    angle = k * gamma[b] * rho[b] * math.pi / (max(before, 1) * max(m_alive, 1))
    # r = c − m_b, turned into world space by the block's current orientation
    rx, ry, rz = quat_rotate(orient[b, 0], orient[b, 1], orient[b, 2], orient[b, 3],
                             cx / k - midpoint[b, 0], cy / k - midpoint[b, 1],
                             cz / k - midpoint[b, 2])
    ax, ay, az = rotation_axis(mode, seed, b, n, rx, ry, rz, up)
    own[b, 0] = angle * ax
    own[b, 1] = angle * ay
    own[b, 2] = angle * az


@device
def limit_turn(qx, qy, qz, qw, half):
    """q with its angle capped at 2·half (radians), about the same axis, real part ≥ 0."""
    if qw < 0.0:
        qx, qy, qz, qw = -qx, -qy, -qz, -qw
    if qw >= math.cos(half):
        return qx, qy, qz, qw
    s = math.sqrt(qx * qx + qy * qy + qz * qz)
    k = math.sin(half) / s
    return qx * k, qy * k, qz * k, math.cos(half)


@device(inline=True)
def turn_block(b, n, own, own_prev, neighbor_ptr, neighbors, alive, propagation, removed_step,
               orient, max_tilt, link):
    """q_b ← exp(ω_b) ⊗ q_b with ω_b = own_b + propagation · Σ_n own_n / M_n (MODEL §5.4).

    The neighbours' share comes from the previous step's own (B, 3) float32 values, so the
    result does not depend on the order blocks are visited in, and only over links that hold
    (link (K,) uint8 along the neighbour CSR): a piece that broke away turns on its own. A
    removed block stays as it was. The turn is capped at max_tilt / 2 (radians) from rest, so no
    two blocks differ by more than max_tilt: blocks tilt, they never turn over.
    """
    if removed_step[b] <= n:
        return
    wx = 0.0
    wy = 0.0
    wz = 0.0
    for i in range(neighbor_ptr[b], neighbor_ptr[b + 1]):
        if link[i] == 0:
            continue
        nb = neighbors[i]
        share = 1.0 / max(alive[nb], 1)
        wx += own_prev[nb, 0] * share
        wy += own_prev[nb, 1] * share
        wz += own_prev[nb, 2] * share
    wx = own[b, 0] + propagation * wx
    wy = own[b, 1] + propagation * wy
    wz = own[b, 2] + propagation * wz
    qx, qy, qz, qw = quat_exp_mul(wx, wy, wz, orient[b, 0], orient[b, 1], orient[b, 2],
                                  orient[b, 3])
    qx, qy, qz, qw = limit_turn(qx, qy, qz, qw, 0.25 * max_tilt)  # half of half the limit
    orient[b, 0] = qx
    orient[b, 1] = qy
    orient[b, 2] = qz
    orient[b, 3] = qw


@device
def remove_blocks(n, weight, lost, removed_step, neighbor_ptr, neighbors, stamp, target, queue,
                  flags):
    """Surface removal after step n (MODEL §6), one block at a time in ascending index.

    A block with N_b = 0 is removed unless that would change the number of connected
    components of the remaining blocks (26-adjacency): its remaining neighbours must still
    reach each other without it, and the last block of a component stays. Sequential (a
    single thread on a GPU): B is small and removals are rare.
    stamp, target (B,) int64 and queue (B,) int32 are scratch; flags (2,) int64 hold whether a
    block was removed last time (so refused candidates are worth testing again) and the stamp
    counter. A candidate is tested when it is new (it lost its last vertex in step n) or when
    the remaining blocks changed since it was last refused. Returns the number removed.
    """
    changed = flags[0] != 0
    removed = 0
    for b in range(removed_step.shape[0]):
        if weight[b] != 0 or removed_step[b] <= n:
            continue
        if not changed and lost[b] == 0:
            continue  # refused before, and nothing has been removed since
        flags[1] += 1
        mark = flags[1]
        first = -1
        wanted = 0
        for i in range(neighbor_ptr[b], neighbor_ptr[b + 1]):
            nb = neighbors[i]
            if removed_step[nb] > n:
                if first < 0:
                    first = nb
                target[nb] = mark
                wanted += 1
        if wanted == 0:
            continue  # the last block of its component
        # breadth-first search from one remaining neighbour, without b, until all are found
        stamp[b] = mark
        stamp[first] = mark
        queue[0] = first
        head = 0
        tail = 1
        found = 1
        while head < tail and found < wanted:
            x = queue[head]
            head += 1
            for i in range(neighbor_ptr[x], neighbor_ptr[x + 1]):
                y = neighbors[i]
                if stamp[y] != mark and removed_step[y] > n:
                    stamp[y] = mark
                    queue[tail] = y
                    tail += 1
                    if target[y] == mark:
                        found += 1
        if found == wanted:
            removed_step[b] = n
            removed += 1
            changed = True
    flags[0] = 1 if removed > 0 else 0
    return removed


@device
def remove_burnt(n, weight, removed_step, piece, neighbor_ptr, neighbors, anchored, left):
    """Surface removal after step n with support on (MODEL §6 as revised in §5.6): every
    block with N_b = 0 goes, in ascending index, except the last block of its piece (piece
    (B,) int32 from the last labelling): a piece that splits off falls and settles instead of
    hanging, and burnt-out remains stay as ash. The removed block's neighbours lose their
    anchor (anchored (B,) uint8: what held them changed). left (B,) int32 is scratch.
    Returns the number removed."""
    nb = weight.shape[0]
    for b in range(nb):
        left[b] = 0
    for b in range(nb):
        if removed_step[b] > n and piece[b] >= 0:
            left[piece[b]] += 1
    removed = 0
    for b in range(nb):
        if weight[b] != 0 or removed_step[b] <= n or piece[b] < 0:
            continue
        if left[piece[b]] <= 1:
            continue  # the last of its piece
        left[piece[b]] -= 1
        removed_step[b] = n
        removed += 1
        anchored[b] = 0
        for i in range(neighbor_ptr[b], neighbor_ptr[b + 1]):
            anchored[neighbors[i]] = 0
    return removed


@device
def forget_removed(n, removed_step, flat_cell, live):
    """live (nx·ny·nz,) int32, the dense cell → block lookup with the blocks removed by step n
    marked empty (−1), for the skinning of what is emitted from the surface."""
    for b in range(removed_step.shape[0]):
        if removed_step[b] <= n:
            live[flat_cell[b]] = -1


@device
def block_matrix(b, orient, midpoint, mats):
    """mats[b] (3, 4) float64 = [R_b | m_b − R_b m_b]: T_b(x) = R_b x + t_b."""
    x = orient[b, 0]
    y = orient[b, 1]
    z = orient[b, 2]
    w = orient[b, 3]
    r00 = 1.0 - 2.0 * (y * y + z * z)
    r01 = 2.0 * (x * y - z * w)
    r02 = 2.0 * (x * z + y * w)
    r10 = 2.0 * (x * y + z * w)
    r11 = 1.0 - 2.0 * (x * x + z * z)
    r12 = 2.0 * (y * z - x * w)
    r20 = 2.0 * (x * z - y * w)
    r21 = 2.0 * (y * z + x * w)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    mx = midpoint[b, 0]
    my = midpoint[b, 1]
    mz = midpoint[b, 2]
    mats[b, 0, 0] = r00
    mats[b, 0, 1] = r01
    mats[b, 0, 2] = r02
    mats[b, 1, 0] = r10
    mats[b, 1, 1] = r11
    mats[b, 1, 2] = r12
    mats[b, 2, 0] = r20
    mats[b, 2, 1] = r21
    mats[b, 2, 2] = r22
    mats[b, 0, 3] = mx - (r00 * mx + r01 * my + r02 * mz)
    mats[b, 1, 3] = my - (r10 * mx + r11 * my + r12 * mz)
    mats[b, 2, 3] = mz - (r20 * mx + r21 * my + r22 * mz)


@device
def skin_point(b_own, rigid, rx, ry, rz, px, py, pz, nx, ny, nz, lookup, dims, to_grid, mats):
    """World position and normal of a point moved by the block transforms (MODEL §5.5).

    r: its rest position (picks the blocks); p: its internally deformed position and n its
    normal, both in the rest frame. rigid: follow block b_own alone (the paper); otherwise
    blend the transforms of the 8 blocks whose midpoints surround r with trilinear weights,
    renormalised over the nonempty ones (linear-blend skinning: points at one rest position
    land on one world position, so split vertices never crack apart).
    lookup (nx·ny·nz,) int32: dense cell → block, −1 for an empty cell. dims (3,) int32.
    to_grid (3, 4) float64: rest → grid coordinates in cells (cell (i, j, k) spans [i, i+1)).
    mats (B, 3, 4) float64 world transforms (their 3×3 parts also turn the normal).
    Returns (x, y, z, nx, ny, nz), n unnormalised.
    """
    return blend_blocks(b_own, rigid, rx, ry, rz, px, py, pz, nx, ny, nz, lookup, dims,
                        to_grid, mats, mats, lookup, -1)


@device(inline=True)
def blend_blocks(b_own, rigid, rx, ry, rz, px, py, pz, nx, ny, nz, lookup, dims, to_grid, mats,
                 nmats, piece, own_piece):
    """skin_point's blend, with the normal turned by nmats (B, 3, 3) float64 and, when
    own_piece ≥ 0, only over the blocks of that piece (piece (B,) int32; unread otherwise): a
    piece that broke away takes its surface with it, and split vertices of one piece still land
    together."""
    ox = 0.0
    oy = 0.0
    oz = 0.0
    qx = 0.0
    qy = 0.0
    qz = 0.0
    wsum = 0.0
    if not rigid:
        nxc = dims[0]
        nyc = dims[1]
        nzc = dims[2]
        # continuous index relative to the cell centres
        gx = to_grid[0, 0] * rx + to_grid[0, 1] * ry + to_grid[0, 2] * rz + to_grid[0, 3] - 0.5
        gy = to_grid[1, 0] * rx + to_grid[1, 1] * ry + to_grid[1, 2] * rz + to_grid[1, 3] - 0.5
        gz = to_grid[2, 0] * rx + to_grid[2, 1] * ry + to_grid[2, 2] * rz + to_grid[2, 3] - 0.5
        fi = math.floor(gx)
        fj = math.floor(gy)
        fk = math.floor(gz)
        tx = gx - fi
        ty = gy - fj
        tz = gz - fk
        i0 = min(max(int(fi), 0), nxc - 1)
        i1 = min(max(int(fi) + 1, 0), nxc - 1)
        j0 = min(max(int(fj), 0), nyc - 1)
        j1 = min(max(int(fj) + 1, 0), nyc - 1)
        k0 = min(max(int(fk), 0), nzc - 1)
        k1 = min(max(int(fk) + 1, 0), nzc - 1)
        for corner in range(8):
            if corner & 1:
                ci = i1
                w = tx
            else:
                ci = i0
                w = 1.0 - tx
            if corner & 2:
                cj = j1
                w *= ty
            else:
                cj = j0
                w *= 1.0 - ty
            if corner & 4:
                ck = k1
                w *= tz
            else:
                ck = k0
                w *= 1.0 - tz
            blk = lookup[(ci * nyc + cj) * nzc + ck]
            if blk < 0 or w <= 0.0:
                continue
            if own_piece >= 0 and piece[blk] != own_piece:
                continue
            wsum += w
            ox += w * (mats[blk, 0, 0] * px + mats[blk, 0, 1] * py + mats[blk, 0, 2] * pz
                       + mats[blk, 0, 3])
            oy += w * (mats[blk, 1, 0] * px + mats[blk, 1, 1] * py + mats[blk, 1, 2] * pz
                       + mats[blk, 1, 3])
            oz += w * (mats[blk, 2, 0] * px + mats[blk, 2, 1] * py + mats[blk, 2, 2] * pz
                       + mats[blk, 2, 3])
            qx += w * (nmats[blk, 0, 0] * nx + nmats[blk, 0, 1] * ny + nmats[blk, 0, 2] * nz)
            qy += w * (nmats[blk, 1, 0] * nx + nmats[blk, 1, 1] * ny + nmats[blk, 1, 2] * nz)
            qz += w * (nmats[blk, 2, 0] * nx + nmats[blk, 2, 1] * ny + nmats[blk, 2, 2] * nz)
    if wsum > 0.0:
        inv = 1.0 / wsum
        return ox * inv, oy * inv, oz * inv, qx * inv, qy * inv, qz * inv
    # rigid, or a point whose surrounding cells are all empty: its own block alone
    b = b_own
    return (mats[b, 0, 0] * px + mats[b, 0, 1] * py + mats[b, 0, 2] * pz + mats[b, 0, 3],
            mats[b, 1, 0] * px + mats[b, 1, 1] * py + mats[b, 1, 2] * pz + mats[b, 1, 3],
            mats[b, 2, 0] * px + mats[b, 2, 1] * py + mats[b, 2, 2] * pz + mats[b, 2, 3],
            nmats[b, 0, 0] * nx + nmats[b, 0, 1] * ny + nmats[b, 0, 2] * nz,
            nmats[b, 1, 0] * nx + nmats[b, 1, 1] * ny + nmats[b, 1, 2] * nz,
            nmats[b, 2, 0] * nx + nmats[b, 2, 1] * ny + nmats[b, 2, 2] * nz)


@device(inline=True)
def skin_vertex(o, n, src, block, collapse, rigid, rest, pos, normals_in, colors_in, temp_in,
                char_in, state_in, piece, midpoint, lookup, dims, to_grid, mats, up, floor,
                use_floor, points, normals, colors, temp, char, state, nmats):
    """Output vertex o at step n: the welded vertex src[o] (Vo,) int32 skinned to world space.

    block (Vo,) int32: the block o follows (rigid) or collapses onto once removed (collapse:
    constant topology). rest, pos, normals_in (V, 3) float32: rest, internal positions and
    rest-frame unit normals; colors_in (V, 3), temp_in, char_in (V,) float32, state_in (V,)
    int32 are copied across. piece (B,) int32: each block's piece, −1 once removed; a vertex
    blends only the blocks of its own block's piece. mats (B, 3, 4), nmats (B, 3, 3) float64:
    the world transforms and what they do to normals (support.world_block). Writes points,
    normals, colors (Vo, 3) float32, temp, char (Vo,) float32, state (Vo,) int32. The world
    position never goes below the floor (a tilting block would otherwise push its low side
    through it).
    """
    v = src[o]
    b = block[o]
    if collapse and piece[b] < 0:
        # a removed block's faces shrink to its midpoint, where it was: zero area, fixed topology
        mx = midpoint[b, 0]
        my = midpoint[b, 1]
        mz = midpoint[b, 2]
        x = mats[b, 0, 0] * mx + mats[b, 0, 1] * my + mats[b, 0, 2] * mz + mats[b, 0, 3]
        y = mats[b, 1, 0] * mx + mats[b, 1, 1] * my + mats[b, 1, 2] * mz + mats[b, 1, 3]
        z = mats[b, 2, 0] * mx + mats[b, 2, 1] * my + mats[b, 2, 2] * mz + mats[b, 2, 3]
        nx = normals_in[v, 0]
        ny = normals_in[v, 1]
        nz = normals_in[v, 2]
    else:
        x, y, z, nx, ny, nz = blend_blocks(
            b, rigid, rest[v, 0], rest[v, 1], rest[v, 2], pos[v, 0], pos[v, 1], pos[v, 2],
            normals_in[v, 0], normals_in[v, 1], normals_in[v, 2], lookup, dims, to_grid, mats,
            nmats, piece, piece[b])
        if use_floor:
            if up == 0:
                x = max(x, floor)
            elif up == 1:
                y = max(y, floor)
            else:
                z = max(z, floor)
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if length > 0.0:
        nx /= length
        ny /= length
        nz /= length
    points[o, 0] = x
    points[o, 1] = y
    points[o, 2] = z
    normals[o, 0] = nx
    normals[o, 1] = ny
    normals[o, 2] = nz
    colors[o, 0] = colors_in[v, 0]
    colors[o, 1] = colors_in[v, 1]
    colors[o, 2] = colors_in[v, 2]
    temp[o] = temp_in[v]
    char[o] = char_in[v]
    state[o] = state_in[v]
