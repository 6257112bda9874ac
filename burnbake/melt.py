"""The melt's rest geometry (MODEL §4), built once per bake on the host (numpy).

Per vertex: the horizontal part of its rest normal (where what the floor stops flows), its
shortest rest edge (the unit of the melt's stretch bound) and, for a vertex on a top (its
normal pointing up), the vertex below it across the material: the nearest surface straight
down from it, which holds it up. A top sinks no further than what is below it has, so a column
standing on the floor keeps its height and an overhang droops as a whole: the melted volume
stays near its rest value.
"""

from __future__ import annotations

import numpy as np

# a top is a vertex whose rest normal points at least this much up
TOP = 0.2
# queries per chunk of the vertical ray cast (bounds its memory on big meshes)
CHUNK = 50_000


def vertex_normals(rest: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) float64 area-weighted unit normals (0 where a vertex is on no face)."""
    p = np.asarray(rest, np.float64)
    fn = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    normal = np.zeros_like(p)
    for j in range(3):
        np.add.at(normal, faces[:, j], fn)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    return np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)


def vertex_below(rest: np.ndarray, faces: np.ndarray, up: int, queries: np.ndarray,
                 cell: float) -> np.ndarray:
    """(V,) int32: for each vertex in ``queries`` the corner nearest to where a ray straight
    down from it first meets the surface (−1: nothing below it, and for every other vertex).

    A uniform grid over the horizontal plane (cells of ``cell``) bins the triangles by their
    horizontal bounds; each query tests the triangles of its cell.
    """
    p = np.asarray(rest, np.float64)
    V = len(p)
    out = np.full(V, -1, np.int32)
    if len(queries) == 0 or len(faces) == 0:
        return out
    a, b = [k for k in range(3) if k != up]
    flat = p[:, [a, b]]
    origin = flat.min(axis=0)
    dims = np.maximum(1, np.ceil((flat.max(axis=0) - origin) / cell).astype(np.int64) + 1)
    tri = flat[faces]  # (F, 3, 2)
    lo = np.floor((tri.min(axis=1) - origin) / cell).astype(np.int64)
    hi = np.floor((tri.max(axis=1) - origin) / cell).astype(np.int64)
    # every (cell, triangle) a triangle's bounds cover
    span = hi - lo + 1
    count = span[:, 0] * span[:, 1]
    owner = np.repeat(np.arange(len(faces)), count)
    step = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    ci = lo[owner, 0] + step // span[owner, 1]
    cj = lo[owner, 1] + step % span[owner, 1]
    key = ci * dims[1] + cj
    order = np.argsort(key, kind="stable")
    key, owner = key[order], owner[order]
    qcell = np.floor((flat[queries] - origin) / cell).astype(np.int64)
    qkey = qcell[:, 0] * dims[1] + qcell[:, 1]
    first = np.searchsorted(key, qkey, side="left")
    last = np.searchsorted(key, qkey, side="right")
    eps = 1e-7 * float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    for s in range(0, len(queries), CHUNK):
        q = queries[s:s + CHUNK]
        f0, f1 = first[s:s + CHUNK], last[s:s + CHUNK]
        n = f1 - f0
        which = np.repeat(np.arange(len(q)), n)
        idx = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) + np.repeat(f0, n)
        t = owner[idx]
        v = q[which]
        # barycentric coordinates of the query in the triangle's horizontal shadow
        t0, t1, t2 = tri[t, 0], tri[t, 1], tri[t, 2]
        e1, e2, d = t1 - t0, t2 - t0, flat[v] - t0
        den = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        # a triangle seen edge-on (den 0) casts no shadow: its weights are NaN and it is no hit
        with np.errstate(divide="ignore", invalid="ignore"):
            w1 = (d[:, 0] * e2[:, 1] - d[:, 1] * e2[:, 0]) / den
            w2 = (e1[:, 0] * d[:, 1] - e1[:, 1] * d[:, 0]) / den
            w0 = 1.0 - w1 - w2
            height = w0 * p[faces[t, 0], up] + w1 * p[faces[t, 1], up] + w2 * p[faces[t, 2], up]
            inside = (np.abs(den) > 0) & (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9)
            hit = inside & (height < p[v, up] - eps)
        if not hit.any():
            continue
        which, t, height = which[hit], t[hit], height[hit]
        weights = np.stack([w0[hit], w1[hit], w2[hit]], axis=1)
        # the highest hit below each query, ties to the lowest triangle index
        pick = np.lexsort((t, -height, which))
        keep = np.r_[True, which[pick][1:] != which[pick][:-1]]
        chosen = pick[keep]
        corner = faces[t[chosen], np.argmax(weights[chosen], axis=1)]
        out[q[which[chosen]]] = corner
    return out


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
    reach = np.full(V, np.inf)
    np.minimum.at(reach, edges[:, 0], edge_len)
    np.minimum.at(reach, edges[:, 1], edge_len)
    reach = np.where(np.isfinite(reach), reach, 0.0)
    outward = np.ascontiguousarray(np.concatenate([normal, reach[:, None]], axis=1),
                                   dtype=np.float32)
    return outward, below
