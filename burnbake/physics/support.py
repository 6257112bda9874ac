"""Support (MODEL §5.6): pieces of the remaining blocks that rest, break off, fall and tip.

Each step, after removal: the remaining blocks are labelled into pieces (connected over links
that have not broken); every piece finds where its support points meet the floor or another
piece; the weight its blocks pass down to those contacts breaks a charred link that cannot hold
its share; each piece then moves as one rigid body under gravity against its contacts, and a
charred block with nothing joined above it compacts. The pieces' rigid motions sit on top of
the blocks' own tilts in the block transforms the skinning uses.

All of it is sequential (one thread on a GPU): a few hundred blocks, a few thousand support
points, every loop in ascending index, so the result is the same on every run and backend.

Per block b, `body` (B, 13) float64 holds its piece's rigid motion (every block of a piece holds
the same): q = body[b, 0:4] (i, j, k, real) and t = body[b, 4:7] map the block's tilted rest
position x to the world, G(x) = q x + t; body[b, 7:10] is the velocity of the world origin
carried with the piece and body[b, 10:13] its angular velocity (a point x moves at v + w × x),
a form that a piece splitting in two passes to both halves unchanged.
"""

import math

from burnbake.physics.jit import device
from burnbake.physics.blocks import block_matrix, forget_removed, remove_blocks, remove_burnt
from burnbake.physics.rigid import (
    P_ASH, P_COMPACTION, P_CRUSH_RATE, P_DEPTH, P_SLOP, P_STRENGTH, Q, T, V, W, block_mass, intact,
    move_piece, quat_matrix, transform)


@device
def world_block(b, orient, midpoint, body, crush, support_ptr, support, pos, up, frames, mats,
                nmats, squash, centre):
    """Block b's transforms for the step: its compaction, then its tilt about its midpoint
    (orient (B, 4) float32, blocks.block_matrix), then its piece's rigid motion (body).

    The compaction S squashes the block along up in its rest frame by k = 1 − crush[b] about
    `base`, the lowest of its support points (support_ptr (B+1,) int32 CSR into support (S,)
    int32, positions pos (V, 3) float32 rest frame), so a piece that turns over takes its
    compacted blocks with it unchanged. Writes frames (B, 3, 4) float64, the rigid part
    [R | t] (F(x) = R S(x) + t); squash (B, 2) float64, (base, k); mats (B, 3, 4) float64, the
    whole of F, what the skinning uses; nmats (B, 3, 3) float64, what F does to a normal
    (R times the squash's inverse transpose); centre (B, 3) float64, where mats takes the
    midpoint.
    """
    block_matrix(b, orient, midpoint, frames)
    q00, q01, q02, q10, q11, q12, q20, q21, q22 = quat_matrix(
        body[b, Q], body[b, Q + 1], body[b, Q + 2], body[b, Q + 3])
    for j in range(4):
        a0 = frames[b, 0, j]
        a1 = frames[b, 1, j]
        a2 = frames[b, 2, j]
        frames[b, 0, j] = q00 * a0 + q01 * a1 + q02 * a2
        frames[b, 1, j] = q10 * a0 + q11 * a1 + q12 * a2
        frames[b, 2, j] = q20 * a0 + q21 * a1 + q22 * a2
    for i in range(3):
        frames[b, i, 3] += body[b, T + i]
    base = 3.0e38
    for i in range(support_ptr[b], support_ptr[b + 1]):
        base = min(base, pos[support[i], up])
    if support_ptr[b + 1] == support_ptr[b]:
        base = midpoint[b, up]
    k = 1.0 - crush[b]
    # S(x) = x − (1 − k)(x_up − base) e_up: F = R S + t has column up scaled by k and
    # t + (1 − k) base R e_up
    for i in range(3):
        for j in range(4):
            mats[b, i, j] = frames[b, i, j]
        for j in range(3):
            nmats[b, i, j] = frames[b, i, j]
        mats[b, i, up] = k * frames[b, i, up]
        nmats[b, i, up] = frames[b, i, up] / k
        mats[b, i, 3] = frames[b, i, 3] + (1.0 - k) * base * frames[b, i, up]
    squash[b, 0] = base
    squash[b, 1] = k
    cx, cy, cz = transform(mats, b, midpoint[b, 0], midpoint[b, 1], midpoint[b, 2])
    centre[b, 0] = cx
    centre[b, 1] = cy
    centre[b, 2] = cz


@device
def label_pieces(n, removed_step, neighbor_ptr, neighbors, link, piece, order, start):
    """Connected pieces of the blocks not removed by step n, over intact links (link (K,) uint8
    along the neighbour CSR). piece (B,) int32: the piece of each block, numbered by their
    lowest block, −1 for a removed block; order (B,) int32 the blocks piece after piece (each
    in breadth-first order from its lowest block); start (B+1,) int32 where each piece begins.
    Returns the number of pieces."""
    nb = piece.shape[0]
    for b in range(nb):
        piece[b] = -1
    count = 0
    tail = 0
    for b in range(nb):
        if removed_step[b] <= n or piece[b] >= 0:
            continue
        start[count] = tail
        piece[b] = count
        order[tail] = b
        tail += 1
        head = start[count]
        while head < tail:
            x = order[head]
            head += 1
            for i in range(neighbor_ptr[x], neighbor_ptr[x + 1]):
                y = neighbors[i]
                if link[i] != 0 and removed_step[y] > n and piece[y] < 0:
                    piece[y] = count
                    order[tail] = y
                    tail += 1
        count += 1
    start[count] = tail
    return count


@device
def depth_in_block(px, py, pz, q, frames, squash, to_grid, box, up):
    """How far the world point p is below the top of block q, measured along up (the depth
    it would have to rise to leave the block), or −1e30 if p is not inside q.

    q's volume is its members' box (box (B, 6) float64: lo, hi in grid cells, rest frame),
    compacted and moved: F(x) = R S(x) + t (frames, squash: world_block)."""
    base = squash[q, 0]
    k = squash[q, 1]
    # y = Rᵀ (p − t) (R is orthonormal), then x = S⁻¹(y): the rest position
    dx = px - frames[q, 0, 3]
    dy = py - frames[q, 1, 3]
    dz = pz - frames[q, 2, 3]
    x0 = frames[q, 0, 0] * dx + frames[q, 1, 0] * dy + frames[q, 2, 0] * dz
    x1 = frames[q, 0, 1] * dx + frames[q, 1, 1] * dy + frames[q, 2, 1] * dz
    x2 = frames[q, 0, 2] * dx + frames[q, 1, 2] * dy + frames[q, 2, 2] * dz
    # world up seen in the rest frame the same way: Rᵀ e_up, then S⁻¹
    u0 = frames[q, up, 0]
    u1 = frames[q, up, 1]
    u2 = frames[q, up, 2]
    if up == 0:
        x0 = base + (x0 - base) / k
        u0 /= k
    elif up == 1:
        x1 = base + (x1 - base) / k
        u1 /= k
    else:
        x2 = base + (x2 - base) / k
        u2 /= k
    rise = 3.0e38
    for a in range(3):
        g = to_grid[a, 0] * x0 + to_grid[a, 1] * x1 + to_grid[a, 2] * x2 + to_grid[a, 3]
        if g < box[q, a] or g > box[q, 3 + a]:
            return -1.0e30
        # grid cells per unit of rise along world up
        d = to_grid[a, 0] * u0 + to_grid[a, 1] * u1 + to_grid[a, 2] * u2
        if d > 1e-12:
            rise = min(rise, (box[q, 3 + a] - g) / d)
        elif d < -1e-12:
            rise = min(rise, (box[q, a] - g) / d)
    return rise


@device
def gather_contacts(count, start, order, piece, centre, radius, support_ptr, support, pos,
                    frames, mats, squash, to_grid, box, body, anchored, up, floor, use_floor,
                    dt, params, contacts):
    """Where each support point meets what is below it, for every piece.

    contacts (S, 8) float64, row i for support point i: its world position (0:3) and its depth
    (3): how far it is below the floor or the top of another piece's block it is in or about to
    fall into this step (negative: the gap still open), −1e30 when nothing is near. A piece
    touching one that is not anchored is no longer anchored itself (anchored (B,) uint8).
    radius (B,) float64: a sphere about each block's midpoint that holds it; centre (B, 3)
    float64: where the midpoints are (world_block).
    """
    slop = params[P_SLOP]
    deepest = params[P_DEPTH]
    for p in range(count):
        wake = False
        for j in range(start[p], start[p + 1]):
            b = order[j]
            cx = centre[b, 0]
            cy = centre[b, 1]
            cz = centre[b, 2]
            # how far the block may fall this step: its speed down (v + w × c) times dt
            vx = body[b, V] + body[b, W + 1] * cz - body[b, W + 2] * cy
            vy = body[b, V + 1] + body[b, W + 2] * cx - body[b, W] * cz
            vz = body[b, V + 2] + body[b, W] * cy - body[b, W + 1] * cx
            if up == 0:
                fall = -vx
            elif up == 1:
                fall = -vy
            else:
                fall = -vz
            ahead = slop + max(0.0, fall) * dt * 1.5
            for i in range(support_ptr[b], support_ptr[b + 1]):
                s = support[i]
                px, py, pz = transform(mats, b, pos[s, 0], pos[s, 1], pos[s, 2])
                contacts[i, 0] = px
                contacts[i, 1] = py
                contacts[i, 2] = pz
                if up == 0:
                    h = px
                elif up == 1:
                    h = py
                else:
                    h = pz
                contacts[i, 3] = (floor - h) if use_floor else -1.0e30
            # other pieces' blocks near this one (sphere against sphere), point by point
            if count == 1:
                continue  # no other piece to rest on
            for q in range(piece.shape[0]):
                if piece[q] < 0 or piece[q] == p:
                    continue
                ex = centre[q, 0] - cx
                ey = centre[q, 1] - cy
                ez = centre[q, 2] - cz
                # only what lies below this block holds it up: side by side, two blocks that
                # tilted into each other are not pushed up onto one another
                if (ex if up == 0 else (ey if up == 1 else ez)) > -0.2 * radius[q]:
                    continue
                reach = radius[b] + radius[q] + ahead
                if ex * ex + ey * ey + ez * ez > reach * reach:
                    continue
                for i in range(support_ptr[b], support_ptr[b + 1]):
                    px = contacts[i, 0]
                    py = contacts[i, 1]
                    pz = contacts[i, 2]
                    # test the point where it would be after falling `ahead`
                    if up == 0:
                        px -= ahead
                    elif up == 1:
                        py -= ahead
                    else:
                        pz -= ahead
                    fx = px - centre[q, 0]
                    fy = py - centre[q, 1]
                    fz = pz - centre[q, 2]
                    if fx * fx + fy * fy + fz * fz > radius[q] * radius[q]:
                        continue  # outside the sphere that holds the block
                    depth = depth_in_block(px, py, pz, q, frames, squash, to_grid, box, up)
                    if depth <= -1.0e29:
                        continue
                    depth -= ahead  # measured from where the point is now
                    if depth > deepest:
                        continue  # deep inside: overlapping pieces, not one resting on another
                    if depth > contacts[i, 3]:
                        contacts[i, 3] = depth
                    if depth > -slop and anchored[q] == 0:
                        wake = True
        if wake:
            for j in range(start[p], start[p + 1]):
                anchored[order[j]] = 0


@device
def break_link(x, i, neighbor_ptr, neighbors, link):
    """Break the link at neighbour entry i of block x, and its twin from the other side."""
    link[i] = 0
    y = neighbors[i]
    for j in range(neighbor_ptr[y], neighbor_ptr[y + 1]):
        if neighbors[j] == x:
            link[j] = 0


@device
def break_overloaded(count, start, order, piece, weight, member_ptr, neighbor_ptr, neighbors,
                     link, support_ptr, contacts, anchored, dist, queue, load, params):
    """Each piece's weight flows down its links to the blocks that touch what holds it up, by
    the shortest way (each block hands its load, its own weight plus what it was handed, in
    equal shares to its linked neighbours one link nearer the contacts). A link whose share is
    more than its weaker end can hold (strength × that block's members not burnt × the share of
    them not burnt) breaks, unless neither end has started to burn. Both sides of a broken link are no longer anchored.
    dist, queue (B,) int32 and load (B,) float64 are scratch. Returns the links broken."""
    slop = params[P_SLOP]
    strength = params[P_STRENGTH]
    ash = params[P_ASH]
    broken = 0
    for p in range(count):
        tail = 0
        for j in range(start[p], start[p + 1]):
            b = order[j]
            dist[b] = -1
            load[b] = block_mass(b, weight, member_ptr, ash)
            for i in range(support_ptr[b], support_ptr[b + 1]):
                if contacts[i, 3] > -slop:
                    dist[b] = 0
            if dist[b] == 0:
                queue[tail] = b
                tail += 1
        if tail == 0:
            continue  # nothing holds it up: it falls whole
        head = 0
        while head < tail:
            x = queue[head]
            head += 1
            for i in range(neighbor_ptr[x], neighbor_ptr[x + 1]):
                y = neighbors[i]
                if link[i] != 0 and piece[y] == p and dist[y] < 0:
                    dist[y] = dist[x] + 1
                    queue[tail] = y
                    tail += 1
        for h in range(tail - 1, -1, -1):
            x = queue[h]
            if dist[x] == 0:
                continue
            nearer = 0
            for i in range(neighbor_ptr[x], neighbor_ptr[x + 1]):
                y = neighbors[i]
                if link[i] != 0 and piece[y] == p and dist[y] == dist[x] - 1:
                    nearer += 1
            if nearer == 0:
                continue
            share = load[x] / nearer
            fresh_x = intact(x, weight, member_ptr)
            for i in range(neighbor_ptr[x], neighbor_ptr[x + 1]):
                y = neighbors[i]
                if link[i] == 0 or piece[y] != p or dist[y] != dist[x] - 1:
                    continue
                load[y] += share
                fresh_y = intact(y, weight, member_ptr)
                # charred is weak: what is left of it, and that weakened by how much is gone
                hold = strength * min(weight[x] * fresh_x, weight[y] * fresh_y)
                if min(fresh_x, fresh_y) < 1.0 and share > hold:
                    break_link(x, i, neighbor_ptr, neighbors, link)
                    anchored[x] = 0
                    anchored[y] = 0
                    broken += 1
    return broken


@device
def compact_blocks(count, start, order, weight, member_ptr, neighbor_ptr, neighbors, link,
                   centre, crush, up, dt, params):
    """A block with nothing joined above it compacts as it burns: crush (B,) float32 moves
    toward compaction × its burnt share at the crush rate, and never back."""
    rate = params[P_CRUSH_RATE] * dt
    for p in range(count):
        for j in range(start[p], start[p + 1]):
            b = order[j]
            target = params[P_COMPACTION] * (1.0 - intact(b, weight, member_ptr))
            if crush[b] >= target:
                continue
            held = False
            for i in range(neighbor_ptr[b], neighbor_ptr[b + 1]):
                if link[i] == 0:
                    continue
                y = neighbors[i]
                ex = centre[y, 0] - centre[b, 0]
                ey = centre[y, 1] - centre[b, 1]
                ez = centre[y, 2] - centre[b, 2]
                rise = ex if up == 0 else (ey if up == 1 else ez)
                if rise > 0.5 * math.sqrt(ex * ex + ey * ey + ez * ez):
                    held = True  # something joined above it rests on it: it holds its shape
                    break
            if not held:
                crush[b] = min(target, crush[b] + rate)


@device
def settle_anchors(count, start, order, anchored):
    """A piece is anchored (stays as modelled) only while every block in it is."""
    for p in range(count):
        still = True
        for j in range(start[p], start[p + 1]):
            if anchored[order[j]] == 0:
                still = False
        if not still:
            for j in range(start[p], start[p + 1]):
                anchored[order[j]] = 0


@device
def support_step(n, removed_step, weight, member_ptr, neighbor_ptr, neighbors, link, piece,
                 order, start, anchored, midpoint, radius, support_ptr, support, pos, frames,
                 mats, squash, to_grid, box, body, crush, contacts, dist, queue, load, up,
                 floor, use_floor, dt, params, centroid, spread, centre):
    """The support pass after step n's removal (see the module docstring). Labels the pieces,
    gathers contacts, breaks overloaded links (and labels again), moves every piece that is not
    anchored (the pieces as modelled stay put until something in them or under them changes)
    and compacts the blocks. contacts (S, 8) float64 holds the contacts, whether each takes
    part in the solve (column 4) and the solver's impulses (columns 5:8); centre (B, 3) float64:
    the blocks' midpoints in the world (world_block). Returns the number of pieces."""
    count = label_pieces(n, removed_step, neighbor_ptr, neighbors, link, piece, order, start)
    settle_anchors(count, start, order, anchored)
    gather_contacts(count, start, order, piece, centre, radius, support_ptr, support, pos,
                    frames, mats, squash, to_grid, box, body, anchored, up, floor, use_floor, dt,
                    params, contacts)
    if break_overloaded(count, start, order, piece, weight, member_ptr, neighbor_ptr, neighbors,
                        link, support_ptr, contacts, anchored, dist, queue, load, params) > 0:
        count = label_pieces(n, removed_step, neighbor_ptr, neighbors, link, piece, order,
                             start)
        settle_anchors(count, start, order, anchored)
    for p in range(count):
        if anchored[order[start[p]]] == 0:
            move_piece(p, start, order, weight, member_ptr, centroid, spread, support_ptr,
                       contacts, mats, body, up, dt, params, contacts[:, 5:8])
    compact_blocks(count, start, order, weight, member_ptr, neighbor_ptr, neighbors, link,
                   centre, crush, up, dt, params)
    return count


@device
def pieces_step(n, removal, support_on, weight, lost, removed_step, member_ptr, neighbor_ptr,
                neighbors, stamp, target, queue, flags, flat_cell, live, link, piece, order,
                start, anchored, midpoint, radius, support_ptr, support, pos, frames, mats,
                squash, to_grid, box, body, crush, contacts, dist, load, up, floor, use_floor,
                dt, support_params, centroid, spread, centre):
    """Step n's serial block work after the turns (the fused step, the stages and the CUDA
    kernel all run it): removal (MODEL §6; with support, §5.6's), the live lookup, then
    support (pieces rest, break, fall and tip; pos the positions after the step) or the piece
    labels alone. Sequential: the order of the blocks decides what is removed."""
    if removal:
        if support_on:
            remove_burnt(n, weight, removed_step, piece, neighbor_ptr, neighbors, anchored, dist)
        else:
            remove_blocks(n, weight, lost, removed_step, neighbor_ptr, neighbors, stamp, target,
                          queue, flags)
        forget_removed(n, removed_step, flat_cell, live)
    if support_on:
        support_step(n, removed_step, weight, member_ptr, neighbor_ptr, neighbors, link, piece,
                     order, start, anchored, midpoint, radius, support_ptr, support, pos, frames,
                     mats, squash, to_grid, box, body, crush, contacts, dist, queue, load, up,
                     floor, use_floor, dt, support_params, centroid, spread, centre)
    else:
        label_pieces(n, removed_step, neighbor_ptr, neighbors, link, piece, order, start)
