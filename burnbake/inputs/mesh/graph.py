"""Edges and connected pieces of a face list (plain numpy and scipy)."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


def mesh_edges(faces: np.ndarray) -> np.ndarray:
    """Unique undirected edges of (F, 3) faces: (E, 2) int32, each row sorted (low, high)."""
    edges, _ = unique_edges(faces)
    return edges


def unique_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique edges and where each face uses them.

    Returns (E, 2) int32 unique sorted edges and (F, 3) int64 edge id of each face's edge k, the
    edge from corner k to corner k + 1.
    """
    faces = np.asarray(faces)
    if len(faces) == 0:
        return np.zeros((0, 2), np.int32), np.zeros((0, 3), np.int64)
    directed = np.stack([faces, np.roll(faces, -1, axis=1)], axis=-1).reshape(-1, 2)
    directed = np.sort(directed, axis=1).astype(np.int64)
    # Encode each pair as one int64 key so np.unique runs on a 1-D array (much faster than axis=0).
    n = int(directed.max()) + 1
    keys = directed[:, 0] * n + directed[:, 1]
    unique_keys, inverse = np.unique(keys, return_inverse=True)
    edges = np.stack([unique_keys // n, unique_keys % n], axis=1).astype(np.int32)
    return edges, inverse.reshape(-1, 3)


def count_pieces(faces: np.ndarray, *, manifold_only: bool = False) -> int:
    """Connected components of (F, 3) faces, two faces joining when they share an edge.

    By default an edge joins every face that uses it, however many: two parts touching at a single
    vertex stay two pieces, a fin on a non-manifold edge belongs to its body. ``manifold_only``
    joins faces only across edges used by exactly two faces, which is what ``trimesh.split``
    counts (``chair_model.obj`` as loaded: 6,766, inflated by its double-sided faces).
    """
    return int(face_components(faces, manifold_only=manifold_only).max(initial=-1)) + 1


def face_components(faces: np.ndarray, *, manifold_only: bool = False) -> np.ndarray:
    """(F,) int64 piece label of each face from 0, in order of first face (see count_pieces)."""
    faces = np.asarray(faces)
    n_faces = len(faces)
    if n_faces == 0:
        return np.zeros(0, np.int64)
    edges, face_edge = unique_edges(faces)
    # Bipartite graph faces <-> edges: faces are connected exactly when they share an edge.
    rows = np.repeat(np.arange(n_faces), 3)
    cols = face_edge.ravel()
    if manifold_only:
        linked = (np.bincount(cols, minlength=len(edges)) == 2)[cols]
        rows, cols = rows[linked], cols[linked]
    size = n_faces + len(edges)
    graph = coo_matrix(
        (np.ones(len(rows), np.int8), (rows, n_faces + cols)), shape=(size, size)
    )
    labels = connected_components(graph, directed=False)[1][:n_faces]
    # Relabel 0..k-1 in order of first face so labels are dense and stable.
    _, first, dense = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[dense]
