"""The output mesh's topology (MODEL §6, §10): which output vertex copies which welded vertex,
which block each output vertex and face belongs to, and which faces share its normal. Host-side
numpy, built once per bake.

``constant`` (the default, what engines and vertex-animation textures need) splits a welded
vertex wherever triangles of different blocks meet, so every output vertex belongs to one block
and a removed block's vertices can collapse onto its midpoint. ``varying`` writes the welded
mesh and drops removed faces frame by frame.

Every mode also splits a vertex along creases (smoothing_groups): the corners of a welded vertex
fall into groups of faces joined across smooth edges, and each group is an output vertex with a
normal of its own. So hard edges stay hard with per-vertex normals and a fixed vertex count, and
a smooth mesh keeps one output vertex per welded vertex (and block).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from burnbake.base.vectors import face_cross

# Two source normals at a welded vertex "agree" (the file shades the edge smooth) within this
# angle; refinement interpolates them, so exact equality would split smooth edges.
SOURCE_NORMAL_AGREE_DEG = 2.0
# A source normal further than this from its face's normal is taken as wrong (flipped or
# garbage); its corner falls back on the crease angle.
SOURCE_NORMAL_TRUST_DEG = 75.0
# The faces either side of a crease bend across their other edges by at most this share of
# the crease angle (a box's sides are flat; a scan's bumps are not)
CREASE_SIDE_FLATNESS = 0.5


@dataclass(frozen=True)
class OutputTopology:
    """src (Vo,) int32: the welded vertex each output vertex copies. block (Vo,) int32: the
    block it follows (rigid skinning, collapse). faces (F, 3) int32: triangles over the output
    vertices, in the welded mesh's face order. face_block (F,) int32. mode: constant | varying
    | welded (no blocks).
    Normals (smoothing_groups): group (Vo,) int32 each output vertex's smoothing group;
    group_ptr (G+1,) int32 CSR into group_corner (3F,) int32, the corners (3·face + k) of each
    group's faces: an output vertex's normal sums those faces over the output points.
    """

    src: np.ndarray
    block: np.ndarray
    faces: np.ndarray
    face_block: np.ndarray
    mode: str
    group: np.ndarray | None = None
    group_ptr: np.ndarray | None = None
    group_corner: np.ndarray | None = None

    @property
    def vertex_count(self) -> int:
        return len(self.src)


def face_blocks(rest: np.ndarray, faces: np.ndarray, grid) -> np.ndarray:
    """(F,) int32: the block holding each triangle's rest centroid (MODEL §6).

    A centroid can fall in a cell no vertex landed in (a long triangle across a corner); such a
    face takes the block of its first corner, which is one of the blocks it touches.
    """
    tri = rest[faces].astype(np.float64)
    centroid = (tri[:, 0] + tri[:, 1] + tri[:, 2]) / 3.0  # the mean over the corners, bit for bit
    g = centroid @ grid.to_grid[:, :3].T + grid.to_grid[:, 3]
    dims = grid.dims.astype(np.int64)
    ijk = np.clip(np.floor(g).astype(np.int64), 0, dims - 1)
    flat = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    block = grid.lookup[flat]
    empty = block < 0
    block[empty] = grid.vertex_block[faces[empty, 0]]
    return block.astype(np.int32)


def smoothing_groups(rest: np.ndarray, faces: np.ndarray, crease_angle: float,
                     corner_normal: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(corner_group (F, 3) int32, group_vertex (G,) int32): the smoothing group of each face
    corner and the welded vertex of each group, groups numbered in vertex order (a vertex's
    groups by their first corner), so a mesh without creases has group = vertex.

    Two faces sharing an edge, wound consistently, join their corners at each end of it when
    the edge is smooth there: where the source gave trusted normals at both corners
    (corner_normal (F, 3, 3), zeros where none; trusted within SOURCE_NORMAL_TRUST_DEG of the
    face) when those agree within SOURCE_NORMAL_AGREE_DEG, elsewhere unless the faces' rest
    normals differ by more than crease_angle degrees with both faces flat across their other
    edges (CREASE_SIDE_FLATNESS) and other such edges at both ends (a crease is a line between
    flat sides; a noisy scan's bumps and lone spikes stay smooth). Edges of three or more
    faces are creases.
    """
    faces = np.asarray(faces, np.int64)
    F = len(faces)
    V = int(faces.max()) + 1 if F else 0
    p = np.asarray(rest, np.float64)
    n = face_cross(p, faces)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    # half-edge (f, k) runs from corner k to corner k + 1
    a = faces.reshape(-1)
    b = np.roll(faces, -1, axis=1).reshape(-1)
    key = np.minimum(a, b) * max(V, 1) + np.maximum(a, b)
    order = np.argsort(key)
    ks = key[order]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]]) if F else np.zeros(0, np.int64)
    counts = np.diff(np.r_[starts, len(ks)])
    two = starts[counts == 2]
    h1, h2 = order[two], order[two + 1]
    consistent = a[h1] == b[h2]  # opposite directions
    h1, h2 = h1[consistent], h2[consistent]
    f1, f2 = h1 // 3, h2 // 3
    cos = np.einsum("ij,ij->i", n[f1], n[f2])
    smooth_faces = cos >= math.cos(math.radians(crease_angle))
    # A crease parts two fairly flat sides: an edge sharper than the angle stays hard only
    # where each of its faces bends by at most CREASE_SIDE_FLATNESS of the angle across its
    # other (smooth) edges, and each of its ends has another such edge (a crease is a line).
    # So a scan's noise, bumpy on every side and making lone spikes, stays smooth.
    rough = np.zeros(F)
    bend = np.where(smooth_faces, np.arccos(np.clip(cos, -1.0, 1.0)), 0.0)
    np.maximum.at(rough, f1, bend)
    np.maximum.at(rough, f2, bend)
    flat = math.radians(CREASE_SIDE_FLATNESS * crease_angle)
    sharp = ~smooth_faces & (rough[f1] <= flat) & (rough[f2] <= flat)
    ends = np.bincount(np.r_[a[h1][sharp], b[h1][sharp]], minlength=V)
    sharp &= (ends[a[h1]] >= 2) & (ends[b[h1]] >= 2)
    smooth_faces = ~sharp
    # h1 runs u → w in f1 (corners k1, k1 + 1); h2 runs w → u in f2 (corners k2, k2 + 1)
    k1, k2 = h1 % 3, h2 % 3
    ends = [(3 * f1 + k1, 3 * f2 + (k2 + 1) % 3),  # at u
            (3 * f1 + (k1 + 1) % 3, 3 * f2 + k2)]  # at w
    rows, cols = [], []
    cn = None
    if corner_normal is not None:
        cn = np.asarray(corner_normal, np.float64).reshape(-1, 3)
        cl = np.linalg.norm(cn, axis=1)
        cn = np.divide(cn, cl[:, None], out=np.zeros_like(cn), where=cl[:, None] > 0)
        face_of = np.repeat(np.arange(F), 3)
        trusted = np.einsum("ij,ij->i", cn, n[face_of]) >= math.cos(
            math.radians(SOURCE_NORMAL_TRUST_DEG))
    for c1, c2 in ends:
        join = smooth_faces
        if cn is not None:
            known = trusted[c1] & trusted[c2]
            agree = np.einsum("ij,ij->i", cn[c1], cn[c2]) >= math.cos(
                math.radians(SOURCE_NORMAL_AGREE_DEG))
            join = np.where(known, agree, smooth_faces)
        rows.append(c1[join])
        cols.append(c2[join])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(3 * F, 3 * F))
    _, label = connected_components(graph, directed=False)
    # number groups by (vertex, first corner): vertex order kept, one group per vertex if smooth
    first = np.full(label.max() + 1 if F else 0, 3 * F, np.int64)
    np.minimum.at(first, label, np.arange(3 * F))
    group_vertex = a[first]
    rank = np.empty(len(first), np.int64)
    rank[np.lexsort((first, group_vertex))] = np.arange(len(first))
    corner_group = rank[label].reshape(-1, 3).astype(np.int32)
    return corner_group, np.sort(group_vertex).astype(np.int32)


def build_output_topology(faces: np.ndarray, face_block: np.ndarray, vertex_block: np.ndarray,
                          vertex_count: int, mode: str, corner_group: np.ndarray | None = None,
                          group_vertex: np.ndarray | None = None) -> OutputTopology:
    """The output vertices and faces for ``mode`` ("constant", "varying" or "welded": no
    blocks). corner_group (F, 3), group_vertex (G,) from smoothing_groups (default: no
    creases, a group per vertex)."""
    faces = np.ascontiguousarray(faces, np.int32)
    if corner_group is None:
        corner_group = faces
        group_vertex = np.arange(vertex_count, dtype=np.int32)
    corner_group = np.asarray(corner_group, np.int64)
    G = len(group_vertex)
    if mode != "constant":
        # one output vertex per smoothing group
        group = np.arange(G, dtype=np.int32)
        out_faces = corner_group.astype(np.int32)
        src = np.asarray(group_vertex, np.int32)
        block = np.asarray(vertex_block, np.int32)[src]
    else:
        nb = int(face_block.max()) + 1 if len(face_block) else 1
        # one output vertex per (smoothing group, block of a face using it), ordered by group
        # (so by welded vertex: an unsplit mesh keeps its order)
        key = corner_group.reshape(-1) * nb + np.repeat(face_block.astype(np.int64), 3)
        uniq, inverse = np.unique(key, return_inverse=True)
        group = (uniq // nb).astype(np.int32)
        src = np.asarray(group_vertex, np.int32)[group]
        block = (uniq % nb).astype(np.int32)
        out_faces = inverse.reshape(-1, 3).astype(np.int32)
    flat = corner_group.reshape(-1)
    order = np.argsort(flat, kind="stable").astype(np.int32)
    ptr = np.concatenate([[0], np.cumsum(np.bincount(flat, minlength=G))]).astype(np.int32)
    return OutputTopology(
        src=src, block=block, faces=out_faces, face_block=np.asarray(face_block, np.int32),
        mode=mode, group=group, group_ptr=ptr, group_corner=order,
    )
