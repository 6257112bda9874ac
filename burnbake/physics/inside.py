"""Keeping particles out of the object (MODEL §8): the interior grid's voxels and signed
distance read in the rest frame of a particle's block, and the push out (keep_outside).

The test need not run on every particle at every step: it leaves each slot a clearance, how
far it may move before it could come within the margin, and move_slot skips it while the slot
has moved less (physics.particles; MODEL §8 says what the shortcut is)."""

import math

from burnbake.physics.jit import device
from burnbake.physics.blocks import skin_point
from burnbake.physics.pool import MARGIN, FLOOR, USE_FLOOR, DEEP, RIGID

# The interior grid's exact-distance band, in voxels each side of the surface (beyond it the
# distance is clamped), and how far the grid reaches past the mesh's bounds on every side
# (model.interior builds it so): a point off the grid is at least that far from the surface.
GRID_BAND = 2
GRID_REACH = GRID_BAND + 0.5
# The clearance a test leaves is (d − margin) times this. The trilinear distance changes by at
# most √3 per unit moved (each partial derivative is a difference of neighbouring voxels'
# distances, which differ by at most a voxel), so a slot that moved less than its clearance is
# still at least the margin off the rest surface as the grid reads it.
CLEAR_SHARE = 0.5773502691896258


@device
def voxel_index(x, y, z, sdims, to_voxel):
    """The flat index of the voxel holding rest point (x, y, z) (burnbake.model.interior's layout),
    or −1 outside the grid."""
    gx = to_voxel[0, 0] * x + to_voxel[0, 1] * y + to_voxel[0, 2] * z + to_voxel[0, 3]
    gy = to_voxel[1, 0] * x + to_voxel[1, 1] * y + to_voxel[1, 2] * z + to_voxel[1, 3]
    gz = to_voxel[2, 0] * x + to_voxel[2, 1] * y + to_voxel[2, 2] * z + to_voxel[2, 3]
    if gx < 0.0 or gy < 0.0 or gz < 0.0 or gx >= sdims[0] or gy >= sdims[1] or gz >= sdims[2]:
        return -1
    return (int(gx) * sdims[1] + int(gy)) * sdims[2] + int(gz)


@device
def interior_distance(x, y, z, sdf, sdims, to_voxel):
    """The interior's signed distance at rest point (x, y, z), trilinear over the voxel
    centres (clamped at the grid's edges), and its gradient in voxel units: (d, gx, gy, gz)."""
    nx = sdims[0]
    ny = sdims[1]
    nz = sdims[2]
    ux = to_voxel[0, 0] * x + to_voxel[0, 1] * y + to_voxel[0, 2] * z + to_voxel[0, 3] - 0.5
    uy = to_voxel[1, 0] * x + to_voxel[1, 1] * y + to_voxel[1, 2] * z + to_voxel[1, 3] - 0.5
    uz = to_voxel[2, 0] * x + to_voxel[2, 1] * y + to_voxel[2, 2] * z + to_voxel[2, 3] - 0.5
    i = min(max(int(math.floor(ux)), 0), nx - 2)
    j = min(max(int(math.floor(uy)), 0), ny - 2)
    k = min(max(int(math.floor(uz)), 0), nz - 2)
    tx = min(max(ux - i, 0.0), 1.0)
    ty = min(max(uy - j, 0.0), 1.0)
    tz = min(max(uz - k, 0.0), 1.0)
    base = (i * ny + j) * nz + k
    sy = nz
    sx = ny * nz
    c000 = sdf[base]
    c001 = sdf[base + 1]
    c010 = sdf[base + sy]
    c011 = sdf[base + sy + 1]
    c100 = sdf[base + sx]
    c101 = sdf[base + sx + 1]
    c110 = sdf[base + sx + sy]
    c111 = sdf[base + sx + sy + 1]
    # along z, then y, then x; each partial derivative from the differences along its axis
    z00 = c000 + tz * (c001 - c000)
    z01 = c010 + tz * (c011 - c010)
    z10 = c100 + tz * (c101 - c100)
    z11 = c110 + tz * (c111 - c110)
    y0 = z00 + ty * (z01 - z00)
    y1 = z10 + ty * (z11 - z10)
    d = y0 + tx * (y1 - y0)
    gx = y1 - y0
    gy = (1.0 - tx) * (z01 - z00) + tx * (z11 - z10)
    e00 = c001 - c000
    e01 = c011 - c010
    e10 = c101 - c100
    e11 = c111 - c110
    gz = (1.0 - tx) * (e00 + ty * (e01 - e00)) + tx * (e10 + ty * (e11 - e10))
    return d, gx, gy, gz


@device
def site_block(v, rest, lookup, dims, to_grid):
    """The block whose cell holds vertex v's rest position (rest (V, 3) float32), from the
    (live) cell lookup: −1 for an empty cell, a removed block or a point off the grid."""
    i = math.floor(to_grid[0, 0] * rest[v, 0] + to_grid[0, 1] * rest[v, 1]
                   + to_grid[0, 2] * rest[v, 2] + to_grid[0, 3])
    j = math.floor(to_grid[1, 0] * rest[v, 0] + to_grid[1, 1] * rest[v, 1]
                   + to_grid[1, 2] * rest[v, 2] + to_grid[1, 3])
    k = math.floor(to_grid[2, 0] * rest[v, 0] + to_grid[2, 1] * rest[v, 1]
                   + to_grid[2, 2] * rest[v, 2] + to_grid[2, 3])
    if i < 0 or j < 0 or k < 0 or i >= dims[0] or j >= dims[1] or k >= dims[2]:
        return -1
    return lookup[(int(i) * dims[1] + int(j)) * dims[2] + int(k)]


@device
def inverse_linear(mats, b, x, y, z):
    """The 3×3 part of block b's transform (mats (B, 3, 4) float64) inverted, applied to the
    vector (x, y, z) (by cofactors; the vector itself where the part is singular)."""
    a00 = mats[b, 0, 0]
    a01 = mats[b, 0, 1]
    a02 = mats[b, 0, 2]
    a10 = mats[b, 1, 0]
    a11 = mats[b, 1, 1]
    a12 = mats[b, 1, 2]
    a20 = mats[b, 2, 0]
    a21 = mats[b, 2, 1]
    a22 = mats[b, 2, 2]
    c00 = a11 * a22 - a12 * a21
    c01 = a02 * a21 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c10 = a12 * a20 - a10 * a22
    c11 = a00 * a22 - a02 * a20
    c12 = a02 * a10 - a00 * a12
    c20 = a10 * a21 - a11 * a20
    c21 = a01 * a20 - a00 * a21
    c22 = a00 * a11 - a01 * a10
    det = a00 * c00 + a01 * c10 + a02 * c20
    if det == 0.0:
        return x, y, z
    inv = 1.0 / det
    return ((c00 * x + c01 * y + c02 * z) * inv, (c10 * x + c11 * y + c12 * z) * inv,
            (c20 * x + c21 * y + c22 * z) * inv)


@device
def keep_outside(i, n, pos, vel, alive, death_step, params, up, sdf, sdims, to_voxel,
                 voxel_block, removed_step, mats, lookup, dims, to_grid, rest, vpos,
                 voxel_vertex, site, clear):
    """Keep live slot i (after its move through step n) out of the object. Its point p is taken
    back to the rest frame, r with T(r) ≈ p, T the blend of block transforms the surface itself
    moves by (physics.blocks.skin_point: lookup, dims, to_grid, mats; rigid skinning as
    params[RIGID] says): from the exact inverse of its site's block (site: the slot's vertex,
    −1 for none), one Newton step on the blend, so a piece that has fallen or tipped far from
    its rest place still finds its flames (looking p up in the rest grid would miss it); a
    slot without a live site block uses p's own voxel's block and the skinning's first-order
    inverse, r = p − (T(p) − p). r is also taken back by the internal displacement (the melt,
    the contraction: vpos − rest, (V, 3) float32) of the vertex nearest it (voxel_vertex
    (X·Y·Z,) int32), so the test follows a surface that sagged over the flame. Where r's
    voxel's block is still there and r's signed distance d to the rest surface is under
    MARGIN, it is pushed out along the distance's gradient to MARGIN and its velocity's inward
    part removed; deeper than DEEP it is culled, dying "the step before" (so no smoke takes
    over). Then it is kept above the floor. clear (N,) float32 ← the slot's clearance (0 where
    it was pushed): CLEAR_SHARE·(d − MARGIN) from r's distance d (GRID_REACH voxels off the grid).
    sdf (X·Y·Z,) float32, sdims (3,) int32, to_voxel (3, 4) float64, voxel_block (X·Y·Z,)
    int32 from burnbake.model.interior; removed_step (B,) int32; mats (B, 3, 4) float64."""
    x = pos[i, 0]
    y = pos[i, 1]
    z = pos[i, 2]
    rigid = params[RIGID] > 0.0
    b = site_block(site, rest, lookup, dims, to_grid) if site >= 0 else -1
    if b >= 0:
        rx, ry, rz = inverse_linear(mats, b, x - mats[b, 0, 3], y - mats[b, 1, 3],
                                    z - mats[b, 2, 3])
        sx, sy, sz, _, _, _ = skin_point(b, rigid, rx, ry, rz, rx, ry, rz, 0.0, 0.0, 0.0,
                                         lookup, dims, to_grid, mats)
        ex, ey, ez = inverse_linear(mats, b, sx - x, sy - y, sz - z)
        rx -= ex
        ry -= ey
        rz -= ez
        cell = voxel_index(rx, ry, rz, sdims, to_voxel)
    else:
        cell = voxel_index(x, y, z, sdims, to_voxel)
        b = voxel_block[cell] if cell >= 0 else -1
        rx = x
        ry = y
        rz = z
        if b >= 0:
            sx, sy, sz, _, _, _ = skin_point(b, rigid, x, y, z, x, y, z, 0.0, 0.0, 0.0,
                                             lookup, dims, to_grid, mats)
            rx = 2.0 * x - sx
            ry = 2.0 * y - sy
            rz = 2.0 * z - sz
            cell = voxel_index(rx, ry, rz, sdims, to_voxel)
            b = voxel_block[cell] if cell >= 0 else -1
    d = 1.0e30  # r's distance where read (not yet: then clearance() reads it)
    if b >= 0:
        w = voxel_vertex[cell] if cell >= 0 else -1
        if w >= 0:
            rx -= vpos[w, 0] - rest[w, 0]
            ry -= vpos[w, 1] - rest[w, 1]
            rz -= vpos[w, 2] - rest[w, 2]
            cell = voxel_index(rx, ry, rz, sdims, to_voxel)
        near = voxel_block[cell] if cell >= 0 else -1
        if near >= 0 and removed_step[near] > n:
            d, gx, gy, gz = interior_distance(rx, ry, rz, sdf, sdims, to_voxel)
            margin = params[MARGIN]
            if d < margin:
                if d < -params[DEEP]:
                    alive[i] = 0
                    death_step[i] = n - 1
                    return
                # the gradient (voxel units, rest frame) turned into the world by the block
                # r was taken back through
                wx = mats[b, 0, 0] * gx + mats[b, 0, 1] * gy + mats[b, 0, 2] * gz
                wy = mats[b, 1, 0] * gx + mats[b, 1, 1] * gy + mats[b, 1, 2] * gz
                wz = mats[b, 2, 0] * gx + mats[b, 2, 1] * gy + mats[b, 2, 2] * gz
                length = math.sqrt(wx * wx + wy * wy + wz * wz)
                if length > 0.0:
                    wx /= length
                    wy /= length
                    wz /= length
                    push = margin - d
                    x += push * wx
                    y += push * wy
                    z += push * wz
                    inward = vel[i, 0] * wx + vel[i, 1] * wy + vel[i, 2] * wz
                    if inward < 0.0:
                        vel[i, 0] = vel[i, 0] - inward * wx
                        vel[i, 1] = vel[i, 1] - inward * wy
                        vel[i, 2] = vel[i, 2] - inward * wz
    clear[i] = clearance(rx, ry, rz, cell, d, params[MARGIN], sdf, sdims, to_voxel)
    keep_above_floor(i, pos, vel, params, up, x, y, z)


@device
def clearance(rx, ry, rz, cell, d, margin, sdf, sdims, to_voxel):
    """How far a slot at rest point r (in voxel `cell`, −1 off the grid) may move before the
    test must look again: CLEAR_SHARE·(d − margin) for r's distance d (1e30: not read yet,
    read here; GRID_REACH voxels off the grid), 0 within the margin (or pushed to it)."""
    if cell < 0:
        d = GRID_REACH / to_voxel[0, 0]
    elif d >= 1.0e30:
        d, _, _, _ = interior_distance(rx, ry, rz, sdf, sdims, to_voxel)
    return CLEAR_SHARE * (d - margin) if d > margin else 0.0


@device
def keep_above_floor(i, pos, vel, params, up, x, y, z):
    """pos[i] ← (x, y, z) kept above the floor when the pool has one (MARGIN over it, its
    velocity's downward part removed there)."""
    if params[USE_FLOOR] > 0.0:
        lowest = params[FLOOR] + params[MARGIN]
        if up == 0 and x < lowest:
            x = lowest
            vel[i, 0] = max(vel[i, 0], 0.0)
        elif up == 1 and y < lowest:
            y = lowest
            vel[i, 1] = max(vel[i, 1], 0.0)
        elif up == 2 and z < lowest:
            z = lowest
            vel[i, 2] = max(vel[i, 2], 0.0)
    pos[i, 0] = x
    pos[i, 1] = y
    pos[i, 2] = z
