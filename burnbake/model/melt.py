"""The melt's rest geometry (MODEL §4), built once per bake on the host (numpy).

Per vertex: the horizontal part of its rest normal (where what the floor stops flows), its
shortest rest edge (the unit of the melt's stretch bound) and, for a vertex on a top (its
normal pointing up), the vertex below it across the material: the nearest surface straight
down from it, which holds it up. A top sinks no further than what is below it has, so a column
standing on the floor keeps its height and an overhang droops as a whole: the melted volume
stays near its rest value.
"""

from __future__ import annotations

import numba
import numpy as np

from burnbake.base.vectors import face_cross

# a top is a vertex whose rest normal points at least this much up
TOP = 0.2


def vertex_normals(rest: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) float64 area-weighted unit normals (0 where a vertex is on no face)."""
    p = np.asarray(rest, np.float64)
    fn = face_cross(p, faces)
    corner = faces.reshape(-1)
    normal = np.stack([np.bincount(corner, np.repeat(fn[:, k], 3), len(p)) for k in range(3)],
                      axis=1)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    return np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)


def vertex_below(rest: np.ndarray, faces: np.ndarray, up: int, queries: np.ndarray,
                 cell: float) -> np.ndarray:
    """(V,) int32: for each vertex in ``queries`` the corner nearest to where a ray straight
    down from it first meets the surface (−1: nothing below it, and for every other vertex).

    A uniform grid over the horizontal plane (cells of ``cell``) bins the triangles by their
    horizontal bounds (a CSR of triangles per cell); each query tests the triangles of its cell.
    """
    p = np.ascontiguousarray(rest, np.float64)
    V = len(p)
    out = np.full(V, -1, np.int32)
    if len(queries) == 0 or len(faces) == 0:
        return out
    a, b = [k for k in range(3) if k != up]
    flat = np.ascontiguousarray(p[:, [a, b]])
    origin = flat.min(axis=0)
    dims = np.maximum(1, np.ceil((flat.max(axis=0) - origin) / cell).astype(np.int64) + 1)
    t0, t1, t2 = flat[faces[:, 0]], flat[faces[:, 1]], flat[faces[:, 2]]
    lo = np.floor((np.minimum(np.minimum(t0, t1), t2) - origin) / cell).astype(np.int64)
    hi = np.floor((np.maximum(np.maximum(t0, t1), t2) - origin) / cell).astype(np.int64)
    # every (cell, triangle) a triangle's bounds cover, as a CSR of triangles by cell
    span = hi - lo + 1
    count = span[:, 0] * span[:, 1]
    owner = np.repeat(np.arange(len(faces)), count)
    step = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    key = (lo[owner, 0] + step // span[owner, 1]) * dims[1] + lo[owner, 1] + step % span[owner, 1]
    order = np.argsort(key, kind="stable")
    cell_ptr = np.concatenate([[0], np.cumsum(np.bincount(key, minlength=int(dims[0] * dims[1])))])
    eps = 1e-7 * float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    _cast_down(np.ascontiguousarray(queries, np.int64), p, flat, np.ascontiguousarray(faces, np.int64),
               owner[order].astype(np.int64), cell_ptr.astype(np.int64), origin, float(cell),
               int(dims[1]), int(up), eps, out)
    return out


@numba.njit(cache=True, nogil=True)
def _cast_down(queries, p, flat, faces, tris, cell_ptr, origin, cell, ny, up, eps, out):
    # for each query: the highest triangle whose shadow holds it, below it (ties: lowest index)
    for qi in range(queries.shape[0]):
        v = queries[qi]
        x = flat[v, 0]
        y = flat[v, 1]
        c = int(np.floor((x - origin[0]) / cell)) * ny + int(np.floor((y - origin[1]) / cell))
        best = -1.0e300
        best_t = -1
        best_corner = -1
        for k in range(cell_ptr[c], cell_ptr[c + 1]):
            t = tris[k]
            i0 = faces[t, 0]
            i1 = faces[t, 1]
            i2 = faces[t, 2]
            e1x = flat[i1, 0] - flat[i0, 0]
            e1y = flat[i1, 1] - flat[i0, 1]
            e2x = flat[i2, 0] - flat[i0, 0]
            e2y = flat[i2, 1] - flat[i0, 1]
            den = e1x * e2y - e1y * e2x
            if den == 0.0:
                continue  # seen edge-on: no shadow
            dx = x - flat[i0, 0]
            dy = y - flat[i0, 1]
            w1 = (dx * e2y - dy * e2x) / den
            w2 = (e1x * dy - e1y * dx) / den
            w0 = 1.0 - w1 - w2
            if w0 < -1e-9 or w1 < -1e-9 or w2 < -1e-9:
                continue
            h = w0 * p[i0, up] + w1 * p[i1, up] + w2 * p[i2, up]
            if h >= p[v, up] - eps:
                continue
            if h > best or (h == best and t < best_t):
                best = h
                best_t = t
                if w0 >= w1 and w0 >= w2:
                    best_corner = i0
                elif w1 >= w2:
                    best_corner = i1
                else:
                    best_corner = i2
        out[v] = best_corner


def melt_geometry(rest: np.ndarray, faces: np.ndarray, edges: np.ndarray, edge_len: np.ndarray,
                  up: int, mean_edge: float):
    """(outward (V, 4) float32, below (V,) int32) for Model: outward holds each vertex's rest
    unit normal with its up part removed (0:3) and its shortest incident rest edge (3; 0 on no
    edge); below the vertex holding up each top (vertex_below), −1 elsewhere."""
    p = np.asarray(rest, np.float64)
    V = len(p)
    normal = vertex_normals(p, faces)
    tops = np.nonzero(normal[:, up] > TOP)[0]
    below = vertex_below(p, faces, up, tops, 2.0 * mean_edge if mean_edge > 0 else 1.0)
    normal[:, up] = 0.0
    # each vertex's shortest edge (a minimum: the same whatever order the edges come in), 0 on
    # no edge
    ends = np.concatenate([edges[:, 0], edges[:, 1]]).astype(np.int64)
    lengths = np.concatenate([edge_len, edge_len]).astype(np.float64)
    reach = np.full(V, np.inf)
    np.minimum.at(reach, ends, lengths)
    reach[np.bincount(ends, minlength=V)[:V] == 0] = 0.0
    outward = np.ascontiguousarray(np.concatenate([normal, reach[:, None]], axis=1),
                                   dtype=np.float32)
    return outward, below
