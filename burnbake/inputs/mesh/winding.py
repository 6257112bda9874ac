"""Consistent, outward winding (MODEL §1): every face's normal points out of the object.

Meshes arrive with faces wound either way: a mirrored part, a sheet exported double-sided and
de-duplicated, a scan patched by hand. The normals that emission, smoke and shading use come
from the winding, so preparation orients it: faces that share an edge traverse it in opposite
directions, and each piece then encloses a positive volume.

Plain numpy and scipy, run once per bake; vectorised (a 1 M-vertex mesh takes about a second).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components


def _manifold_pairs(faces: np.ndarray):
    """Face pairs across edges used by exactly two faces: (f1, f2, same) with same True where
    both traverse the edge in the same direction (so one of them is wound the other way)."""
    F = len(faces)
    a = faces.reshape(-1).astype(np.int64)
    b = np.roll(faces, -1, axis=1).reshape(-1).astype(np.int64)
    n = int(faces.max()) + 1
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * n + hi
    order = np.argsort(key)
    key_sorted = key[order]
    # runs of equal keys: an edge and the half-edges on it
    starts = np.flatnonzero(np.r_[True, key_sorted[1:] != key_sorted[:-1]])
    counts = np.diff(np.r_[starts, len(key_sorted)])
    two = starts[counts == 2]
    h1, h2 = order[two], order[two + 1]
    face = np.repeat(np.arange(F), 3)
    same = a[h1] == a[h2]  # both start at the same end: both run the same way
    return face[h1], face[h2], same


def orient_faces(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Faces wound consistently and outward, and which of them were flipped.

    Across every edge shared by exactly two faces the two are made to traverse it in opposite
    directions (a breadth-first spanning forest of the faces, each face's flip the parity of
    the mismatches on its path to its piece's root); then each piece (faces joined by such
    edges) whose signed volume about its centroid is negative is turned inside out. A
    non-orientable piece keeps the forest's choice; an open one the sign its volume about its
    centroid gives. vertices (V, 3) float; faces (F, 3) int. Returns (faces (F, 3) int32 with
    corners 1 and 2 swapped where flipped, flipped (F,) bool).
    """
    faces = np.ascontiguousarray(faces, np.int64)
    F = len(faces)
    flipped = np.zeros(F, bool)
    if F == 0:
        return faces.astype(np.int32), flipped
    f1, f2, same = _manifold_pairs(faces)
    # the forest: one virtual root (node F) joined to the first face of each piece
    graph = coo_matrix((np.ones(len(f1), np.int8), (f1, f2)), shape=(F, F))
    pieces, label = connected_components(graph, directed=False)
    if same.any():
        first = np.full(pieces, F, np.int64)
        np.minimum.at(first, label, np.arange(F))
        rows = np.r_[f1, np.full(pieces, F)]
        cols = np.r_[f2, first]
        tree_graph = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)),
                                shape=(F + 1, F + 1)).tocsr()
        _, pred = breadth_first_order(tree_graph, F, directed=False, return_predecessors=True)
        parent = pred[:F].astype(np.int64)
        # each tree edge's mismatch, looked up by its (low, high) face pair
        pair = np.minimum(f1, f2) * (F + 1) + np.maximum(f1, f2)
        order = np.argsort(pair)
        pair, mismatch = pair[order], same[order]
        is_root = parent == F
        tree = np.minimum(np.arange(F), parent) * (F + 1) + np.maximum(np.arange(F), parent)
        at = np.clip(np.searchsorted(pair, tree), 0, max(len(pair) - 1, 0))
        parity = np.where(is_root, False, mismatch[at] if len(pair) else False)
        # pointer jumping: parity ends as the XOR of the mismatches up to the root
        anc = np.where(is_root, np.arange(F), parent)
        while True:
            done = anc == anc[anc]
            parity = parity ^ np.where(done, False, parity[anc])
            if done.all():
                break
            anc = anc[anc]
        flipped = parity
    oriented = faces.copy()
    oriented[flipped, 1], oriented[flipped, 2] = faces[flipped, 2], faces[flipped, 1]

    # outward: a piece's signed volume about its centroid, positive for outward faces
    v = np.asarray(vertices, np.float64)
    corners = v[oriented]  # (F, 3, 3)
    counts = np.bincount(label, minlength=pieces).astype(np.float64)
    centroid = np.stack([np.bincount(label, corners[:, :, c].mean(axis=1), pieces)
                         for c in range(3)], axis=1) / counts[:, None]
    rel = corners - centroid[label][:, None, :]
    six_vol = np.einsum("fi,fi->f", rel[:, 0], np.cross(rel[:, 1], rel[:, 2]))
    # a flat or balanced piece (|volume| at rounding level) keeps its winding
    scale = np.bincount(label, np.abs(six_vol), pieces)
    inward = np.bincount(label, six_vol, pieces) < -1e-9 * scale
    turn = inward[label]
    oriented[turn, 1], oriented[turn, 2] = oriented[turn, 2].copy(), oriented[turn, 1].copy()
    return oriented.astype(np.int32), flipped ^ turn
