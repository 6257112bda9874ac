"""A slow, obvious NumPy (and scipy) reading of support (MODEL §5.6): the block transforms, the
pieces, removal that keeps a block of each piece, the floor contacts and the load path that
breaks charred links. It shares no code with physics/support.py; the tests hold the kernels to
it. The rigid motion itself is tested against its physics (free fall, rest, tipping) instead.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph


def rotations(q):
    """(N, 3, 3) rotation matrices of (N, 4) unit quaternions (i, j, k, real)."""
    x, y, z, w = np.asarray(q, np.float64).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def reference_world(model, pos, orient, body, crush):
    """(mats (B, 3, 4), nmats (B, 3, 3)): each block compacted along up in its rest frame about
    its lowest support point by k = 1 − crush, tilted about its midpoint, then moved by its
    piece (body[:, 0:4] the turn, body[:, 4:7] the shift); nmats = the linear part's inverse
    transpose (what it does to normals)."""
    g = model.blocks
    up = model.up
    nb = g.count
    m = g.midpoint
    r = rotations(orient)
    q = rotations(body[:, 0:4])
    k = 1.0 - crush.astype(np.float64)
    base = np.array([pos[g.support[g.support_ptr[b]:g.support_ptr[b + 1]], up].min()
                     if g.support_ptr[b + 1] > g.support_ptr[b] else m[b, up] for b in range(nb)])
    S = np.tile(np.eye(3), (nb, 1, 1))
    S[:, up, up] = k
    s_shift = np.zeros((nb, 3))
    s_shift[:, up] = (1 - k) * base
    A = q @ r @ S
    # x ↦ q (r (S x + s − m) + m) + t
    t = np.einsum("bij,bj->bi", q, np.einsum("bij,bj->bi", r, s_shift - m) + m) + body[:, 4:7]
    mats = np.concatenate([A, t[:, :, None]], axis=2)
    nmats = np.linalg.inv(A).transpose(0, 2, 1)
    return mats, nmats


def _graph(neighbor_ptr, neighbors, keep):
    nb = len(neighbor_ptr) - 1
    rows = np.repeat(np.arange(nb), np.diff(neighbor_ptr))
    return scipy.sparse.coo_matrix((np.ones(int(keep.sum())), (rows[keep], neighbors[keep])),
                                   shape=(nb, nb)).tocsr(), rows


def reference_pieces(removed, link, neighbor_ptr, neighbors):
    """(B,) pieces of the blocks not removed ((B,) bool), joined by the links link (K,) that
    hold, numbered in order of their lowest block; −1 for a removed block."""
    nb = len(removed)
    rows = np.repeat(np.arange(nb), np.diff(neighbor_ptr))
    keep = (link != 0) & ~removed[rows] & ~removed[neighbors]
    graph, _ = _graph(neighbor_ptr, neighbors, keep)
    _, labels = scipy.sparse.csgraph.connected_components(graph, directed=False)
    out = np.full(nb, -1, np.int64)
    next_label = 0
    for b in range(nb):
        if removed[b] or out[b] >= 0:
            continue
        out[(labels == labels[b]) & ~removed] = next_label
        next_label += 1
    return out


def reference_removal_burnt(n, weight, removed_step, piece):
    """Removal after step n with support: every burnt-out block (weight 0), ascending, unless
    it is the last of its piece (piece: the labels before the step). A new removed_step."""
    removed_step = removed_step.copy()
    for p in np.unique(piece[piece >= 0]):
        mine = np.nonzero((piece == p) & (removed_step > n))[0]
        burnt = mine[weight[mine] == 0]
        keep_one = len(burnt) == len(mine)
        removed_step[burnt[:-1] if keep_one else burnt] = n
    return removed_step


def reference_floor_depth(model, mats, pos):
    """(S,) how far each support point (moved by its block's transform) is below the floor."""
    g = model.blocks
    owner = np.repeat(np.arange(g.count), np.diff(g.support_ptr))
    p = pos[g.support].astype(np.float64)
    world = np.einsum("sij,sj->si", mats[owner, :, :3], p) + mats[owner, :, 3]
    return model.floor - world[:, model.up]


def reference_breaks(model, weight, piece, link, grounded, strength, ash):
    """The load path of MODEL §5.6 by levels: in each piece with grounded blocks ((B,) bool),
    the blocks' distance in links from the nearest grounded one; from the farthest level in,
    each block hands its load (its weight, n_b·ash + (1 − ash)·N_b, plus what it was handed)
    in equal shares to its linked neighbours one level nearer, and a link whose share is more
    than strength × the smaller N_b²/n_b of its ends breaks, unless neither end has burnt at all.
    Returns the new link (K,)."""
    g = model.blocks
    link = link.copy()
    members = np.diff(g.member_ptr).astype(np.float64)
    load = weight + ash * (members - weight)
    fresh = np.where(members > 0, weight / np.maximum(members, 1), 1.0)
    nb = g.count
    rows = np.repeat(np.arange(nb), np.diff(g.neighbor_ptr))
    keep = (link != 0) & (piece[rows] >= 0) & (piece[rows] == piece[g.neighbors])
    graph, _ = _graph(g.neighbor_ptr, g.neighbors, keep)
    for p in np.unique(piece[piece >= 0]):
        mine = piece == p
        sources = np.nonzero(mine & grounded)[0]
        if len(sources) == 0:
            continue
        dist = scipy.sparse.csgraph.shortest_path(graph, unweighted=True, indices=sources).min(0)
        for level in range(int(dist[mine].max()), 0, -1):
            for x in np.nonzero(mine & (dist == level))[0]:
                entries = np.nonzero((rows == x) & (link != 0) & (piece[g.neighbors] == p))[0]
                nearer = entries[dist[g.neighbors[entries]] == level - 1]
                if len(nearer) == 0:
                    continue
                share = load[x] / len(nearer)
                for i in nearer:
                    y = g.neighbors[i]
                    load[y] += share
                    hold = strength * min(weight[x] * fresh[x], weight[y] * fresh[y])
                    if min(fresh[x], fresh[y]) < 1 and share > hold:
                        link[i] = 0
                        link[(rows == y) & (g.neighbors == x)] = 0
    return link
