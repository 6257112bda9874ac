"""One rigid step of a piece (MODEL §5.6): its mass, centre and inertia from its blocks, the
sequential impulses against its contacts, and the move written to its blocks' bodies; and the
small geometry (quaternions, block transforms, world axes) support's passes share.

A piece's motion lives in `body` (B, 13) float64, per block (physics.support's docstring says
how); its columns and support's parameters are the constants below.
"""

import math

from burnbake.physics.jit import device
from burnbake.physics.blocks import quat_exp_mul, quat_rotate

# body columns
Q = 0
T = 4
V = 7
W = 10

# params: the tuple Model.support_params packs (lengths in scene units)
P_GRAVITY = 0  # pieces fall at this (units/s²)
P_FRICTION = 1  # Coulomb µ at contacts
P_DAMPING = 2  # 1/s, on a piece's linear and angular velocity
P_STRENGTH = 3  # how many times its own fresh weight a block holds up
P_COMPACTION = 4  # the share of its height a burnt-out block loses
P_CRUSH_RATE = 5  # how fast (share of its height per s) a block compacts
P_SLOP = 6  # a support point this close to what is below it touches it
P_LIFT = 7  # the fastest a piece is pushed out of what it sank into (units/s)
P_DEPTH = 8  # a point deeper than this inside another piece's block is not resting on it
P_ASH = 9  # the share of its fresh weight a burnt-out block keeps
P_ITERATIONS = 10  # contact solver passes per step
P_ROLLING = 11  # 1/s more damping of a touching piece's turning (charred lumps do not roll)


@device
def quat_matrix(x, y, z, w):
    """The rotation matrix of the unit quaternion (x, y, z, w), row by row (9 values)."""
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w),
            2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w),
            2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y))


@device
def quat_mul(ax, ay, az, aw, bx, by, bz, bw):
    """a ⊗ b for quaternions stored (i, j, k, real)."""
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)

@device
def transform(mats, b, x, y, z):
    """mats[b] (an affine [A | t], (B, 3, 4)) applied to the point (x, y, z)."""
    return (mats[b, 0, 0] * x + mats[b, 0, 1] * y + mats[b, 0, 2] * z + mats[b, 0, 3],
            mats[b, 1, 0] * x + mats[b, 1, 1] * y + mats[b, 1, 2] * z + mats[b, 1, 3],
            mats[b, 2, 0] * x + mats[b, 2, 1] * y + mats[b, 2, 2] * z + mats[b, 2, 3])


@device
def block_centre(b, midpoint, mats):
    """Block b's midpoint in the world (x, y, z)."""
    return transform(mats, b, midpoint[b, 0], midpoint[b, 1], midpoint[b, 2])


@device
def world_axis(axis, up):
    """Axis 0 is up; 1 and 2 the two horizontal world axes after it, in cyclic order."""
    a = (up + axis) % 3
    return (1.0 if a == 0 else 0.0), (1.0 if a == 1 else 0.0), (1.0 if a == 2 else 0.0)


@device
def block_mass(b, weight, member_ptr, ash):
    """A block's weight in vertices: its members not burnt, and `ash` of each burnt one."""
    members = member_ptr[b + 1] - member_ptr[b]
    return weight[b] + ash * (members - weight[b])


@device
def intact(b, weight, member_ptr):
    """The share of block b's members not burnt (1 for an empty block)."""
    members = member_ptr[b + 1] - member_ptr[b]
    if members <= 0:
        return 1.0
    return weight[b] / members


@device
def inverse3(a00, a01, a02, a11, a12, a22):
    """The inverse of a symmetric 3×3 matrix (its six upper entries), as six upper entries."""
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    if abs(det) < 1e-300:
        return 1.0 / a00, 0.0, 0.0, 1.0 / a11, 0.0, 1.0 / a22
    inv = 1.0 / det
    return (c00 * inv, c01 * inv, c02 * inv, (a00 * a22 - a02 * a02) * inv,
            (a01 * a02 - a00 * a12) * inv, (a00 * a11 - a01 * a01) * inv)


@device
def apply_inverse(i00, i01, i02, i11, i12, i22, x, y, z):
    """I⁻¹ (x, y, z) for the symmetric inverse given by its six upper entries."""
    return (i00 * x + i01 * y + i02 * z, i01 * x + i11 * y + i12 * z, i02 * x + i12 * y + i22 * z)


@device(inline=True)
def mark_contacts(p, start, order, support_ptr, contacts, cx, cy, cz, vx, vy, vz, wx, wy, wz, dt,
                  slop):
    """Mark (contacts[:, 4] = 1) the support points of piece p that can touch this step, given
    its centre (cx, cy, cz), the centre's velocity and the angular velocity."""
    # no point moves faster than the centre's speed plus the turn's at the farthest point
    far = 0.0
    for j in range(start[p], start[p + 1]):
        b = order[j]
        for i in range(support_ptr[b], support_ptr[b + 1]):
            ex = contacts[i, 0] - cx
            ey = contacts[i, 1] - cy
            ez = contacts[i, 2] - cz
            far = max(far, ex * ex + ey * ey + ez * ez)
    speed = (math.sqrt(vx * vx + vy * vy + vz * vz)
             + math.sqrt((wx * wx + wy * wy + wz * wz) * far))
    reach = -(2.0 * speed * dt + slop)
    for j in range(start[p], start[p + 1]):
        b = order[j]
        for i in range(support_ptr[b], support_ptr[b + 1]):
            contacts[i, 4] = 1.0 if contacts[i, 3] > reach else 0.0


@device(inline=True)
def solve_contacts(p, start, order, support_ptr, contacts, impulse, cx, cy, cz, inv_mass, j00,
                   j01, j02, j11, j12, j22, vx, vy, vz, wx, wy, wz, up, dt, params):
    """Sequential impulses over piece p's marked contacts (move_piece says what they hold):
    returns the centre's velocity and the angular velocity after them (vx, vy, vz, wx, wy, wz).
    impulse (S, 3) float64: the accumulated impulses, scratch."""
    mu = params[P_FRICTION]
    slop = params[P_SLOP]

    for it in range(int(params[P_ITERATIONS])):
        for j in range(start[p], start[p + 1]):
            b = order[j]
            for i in range(support_ptr[b], support_ptr[b + 1]):
                if contacts[i, 4] == 0.0:
                    continue
                depth = contacts[i, 3]
                rx = contacts[i, 0] - cx
                ry = contacts[i, 1] - cy
                rz = contacts[i, 2] - cz
                if it == 0:
                    impulse[i, 0] = 0.0
                    impulse[i, 1] = 0.0
                    impulse[i, 2] = 0.0
                for axis in range(3):
                    if axis > 0 and impulse[i, 0] == 0.0 and impulse[i, axis] == 0.0:
                        continue  # no friction without a normal impulse
                    # the point's velocity along this axis
                    ux = vx + wy * rz - wz * ry
                    uy = vy + wz * rx - wx * rz
                    uz = vz + wx * ry - wy * rx
                    ax, ay, az = world_axis(axis, up)
                    u = ux * ax + uy * ay + uz * az
                    target = 0.0
                    if axis == 0:
                        # down no faster than the gap closes; none at all once touching; out
                        # of what it sank into past the slop, gently (no position jumps: they
                        # would feed a rocking piece energy)
                        if depth < 0.0:
                            target = depth / dt
                        elif depth > slop:
                            target = min(params[P_LIFT], 0.5 * (depth - slop) / dt)
                        if impulse[i, 0] == 0.0 and u >= target:
                            continue  # not closing in, nothing to take back
                    # effective mass along the axis at r: 1/m + a · ((I⁻¹ (r × a)) × r)
                    tx = ry * az - rz * ay
                    ty = rz * ax - rx * az
                    tz = rx * ay - ry * ax
                    kx, ky, kz = apply_inverse(j00, j01, j02, j11, j12, j22, tx, ty, tz)
                    k = (inv_mass + ax * (ky * rz - kz * ry) + ay * (kz * rx - kx * rz)
                         + az * (kx * ry - ky * rx))
                    if axis == 0:
                        new = max(0.0, impulse[i, 0] + (target - u) / k)
                        d = new - impulse[i, 0]
                        impulse[i, 0] = new
                    else:
                        # friction, each axis held within µ times the normal impulse
                        cap = mu * impulse[i, 0]
                        new = min(cap, max(-cap, impulse[i, axis] - u / k))
                        d = new - impulse[i, axis]
                        impulse[i, axis] = new
                    if d == 0.0:
                        continue
                    vx += d * ax * inv_mass
                    vy += d * ay * inv_mass
                    vz += d * az * inv_mass
                    ex, ey, ez = apply_inverse(j00, j01, j02, j11, j12, j22, d * tx, d * ty,
                                               d * tz)
                    wx += ex
                    wy += ey
                    wz += ez
    return vx, vy, vz, wx, wy, wz


@device(inline=True)
def place_piece(p, start, order, support_ptr, contacts, body, cx, cy, cz, vx, vy, vz, wx, wy, wz,
                dt, params):
    """Move piece p by its velocities (the centre by v dt, the rest turned by exp(w dt) about
    it), damp them (its turning harder while it touches something) and write the result to every
    block's body."""
    slop = params[P_SLOP]
    nx = cx + vx * dt
    ny = cy + vy * dt
    nz = cz + vz * dt
    dqx, dqy, dqz, dqw = quat_exp_mul(wx * dt, wy * dt, wz * dt, 0.0, 0.0, 0.0, 1.0)
    damp = 1.0 / (1.0 + params[P_DAMPING] * dt)
    vx *= damp
    vy *= damp
    vz *= damp
    # a charred lump on the ground does not roll far: its turning is damped harder
    touching = False
    for j in range(start[p], start[p + 1]):
        b = order[j]
        for i in range(support_ptr[b], support_ptr[b + 1]):
            if contacts[i, 3] > -slop:
                touching = True
    if touching:
        damp = 1.0 / (1.0 + (params[P_DAMPING] + params[P_ROLLING]) * dt)
    wx *= damp
    wy *= damp
    wz *= damp
    # v of the world origin: v_c − w × c
    ox = vx - (wy * nz - wz * ny)
    oy = vy - (wz * nx - wx * nz)
    oz = vz - (wx * ny - wy * nx)
    for j in range(start[p], start[p + 1]):
        b = order[j]
        qx, qy, qz, qw = quat_mul(dqx, dqy, dqz, dqw, body[b, Q], body[b, Q + 1],
                                  body[b, Q + 2], body[b, Q + 3])
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        body[b, Q] = qx / norm
        body[b, Q + 1] = qy / norm
        body[b, Q + 2] = qz / norm
        body[b, Q + 3] = qw / norm
        tx, ty, tz = quat_rotate(dqx, dqy, dqz, dqw, body[b, T] - cx, body[b, T + 1] - cy,
                                 body[b, T + 2] - cz)
        body[b, T] = tx + nx
        body[b, T + 1] = ty + ny
        body[b, T + 2] = tz + nz
        body[b, V] = ox
        body[b, V + 1] = oy
        body[b, V + 2] = oz
        body[b, W] = wx
        body[b, W + 1] = wy
        body[b, W + 2] = wz


@device
def move_piece(p, start, order, weight, member_ptr, centroid, spread, support_ptr, contacts,
               mats, body, up, dt, params, impulse):
    """One rigid step of piece p under gravity against its contacts (MODEL §5.6).

    Its mass, centre of mass and inertia come from its blocks: each block's weight sits at its
    members' rest centroid (centroid (B, 3) float64, rest frame) spread evenly over a ball of
    their RMS distance from it (spread (B,) float64), not at its cell's midpoint (a block the
    surface only clips would otherwise hang like a pendulum below its own support points). The
    contacts are its support points whose depth (gather_contacts) is positive or whose gap
    closes this step at their current speed (speculative contacts: a falling piece stops where
    it lands, it does not sink in and bounce); sequential impulses over them keep them from
    moving down (and from moving down faster than closes their gap; one sunk in past the slop
    rises out at up to the lift speed), with Coulomb friction; then the piece moves and is
    damped. The result is written to every block's body. impulse (S, 3) float64 is scratch.
    """
    g = params[P_GRAVITY]
    ash = params[P_ASH]
    # mass, centre and inertia in one pass, about the first block (so no large sums cancel)
    first = order[start[p]]
    x0, y0, z0 = block_centre(first, centroid, mats)
    mass = 0.0
    sx = 0.0
    sy = 0.0
    sz = 0.0
    sxx = 0.0
    syy = 0.0
    szz = 0.0
    sxy = 0.0
    sxz = 0.0
    syz = 0.0
    ball = 0.0
    for j in range(start[p], start[p + 1]):
        b = order[j]
        m = block_mass(b, weight, member_ptr, ash)
        bx, by, bz = block_centre(b, centroid, mats)
        dx = bx - x0
        dy = by - y0
        dz = bz - z0
        mass += m
        sx += m * dx
        sy += m * dy
        sz += m * dz
        sxx += m * dx * dx
        syy += m * dy * dy
        szz += m * dz * dz
        sxy += m * dx * dy
        sxz += m * dx * dz
        syz += m * dy * dz
        ball += m * (2.0 / 3.0) * spread[b] * spread[b]  # about any axis, for an even spread
    if mass <= 0.0:
        return
    ox = sx / mass
    oy = sy / mass
    oz = sz / mass
    cx = x0 + ox
    cy = y0 + oy
    cz = z0 + oz
    # second moments about the centre: Σ m d dᵀ − M o oᵀ
    sxx -= mass * ox * ox
    syy -= mass * oy * oy
    szz -= mass * oz * oz
    sxy -= mass * ox * oy
    sxz -= mass * ox * oz
    syz -= mass * oy * oz
    i00 = syy + szz + ball
    i11 = sxx + szz + ball
    i22 = sxx + syy + ball
    i01 = -sxy
    i02 = -sxz
    i12 = -syz
    j00, j01, j02, j11, j12, j22 = inverse3(i00, i01, i02, i11, i12, i22)
    wx = body[first, W]
    wy = body[first, W + 1]
    wz = body[first, W + 2]
    # the centre's velocity, v + w × c, with this step's gravity
    vx = body[first, V] + wy * cz - wz * cy
    vy = body[first, V + 1] + wz * cx - wx * cz
    vz = body[first, V + 2] + wx * cy - wy * cx
    if up == 0:
        vx -= g * dt
    elif up == 1:
        vy -= g * dt
    else:
        vz -= g * dt
    inv_mass = 1.0 / mass
    mark_contacts(p, start, order, support_ptr, contacts, cx, cy, cz, vx, vy, vz, wx, wy, wz, dt,
                  params[P_SLOP])
    vx, vy, vz, wx, wy, wz = solve_contacts(p, start, order, support_ptr, contacts, impulse, cx,
                                            cy, cz, inv_mass, j00, j01, j02, j11, j12, j22, vx,
                                            vy, vz, wx, wy, wz, up, dt, params)
    place_piece(p, start, order, support_ptr, contacts, body, cx, cy, cz, vx, vy, vz, wx, wy, wz,
                dt, params)
