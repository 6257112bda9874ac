"""Nearest point queries for the interior grid (model.interior): points binned into a uniform
grid of cubic cells, each query searching the cells around its own in rings of growing
Chebyshev radius until no closer point can remain. Host code, built once per bake.

It answers what scipy's cKDTree(points).query(queries, distance_upper_bound=bound) answers, and
with the same numbers: the squared distance summed over x, y, z in that order (as cKDTree
sums it), compared strictly below bound² (a point at exactly the bound is not found), and its
square root returned. Where two points are exactly as near, the lower index wins (cKDTree picks
by its tree's order, which no caller should depend on). Each query is answered on its own, so
any thread count gives the same answers.
"""

from __future__ import annotations

import math

import numba
import numpy as np


class PointGrid:
    """points (N, 3) float64 binned into cells of edge `cell`: cell (i, j, k) of `dims` holds
    items[start[c]:start[c + 1]] for c = (i·Y + j)·Z + k, each cell's items in rising order."""

    def __init__(self, points, cell: float):
        self.points = np.ascontiguousarray(points, np.float64).reshape(-1, 3)
        self.cell = float(cell) if cell > 0 else 1.0
        if len(self.points):
            self.origin, top = _bounds(self.points)
            span = top - self.origin
        else:
            self.origin, span = np.zeros(3), np.zeros(3)
        # at most about 4 cells a point (and 256 a side): a cell size far below the points'
        # spacing would only make empty cells to walk through
        self.cell = max(self.cell, float(span.max()) / 256.0)
        while np.prod(np.floor(span / self.cell) + 1) > 4 * len(self.points) + 64:
            self.cell *= 1.25
        self.dims = (np.floor(span / self.cell).astype(np.int64) + 1)
        self.items, self.start = _bin(self.points, self.origin, self.cell, self.dims)

    def query(self, queries, bound: float = math.inf):
        """(distance (Q,) float64, index (Q,) int64) of each query's nearest point closer than
        `bound`: inf and len(points) where there is none (cKDTree's answer)."""
        q = np.ascontiguousarray(queries, np.float64).reshape(-1, 3)
        dist = np.full(len(q), np.inf)
        index = np.full(len(q), len(self.points), np.int64)
        if len(q) and len(self.points):
            _nearest(self.points, self.items, self.start, self.origin, self.cell,
                     self.dims, q, float(bound), dist, index)
        return dist, index


@numba.njit(cache=True, nogil=True)
def _bounds(points):
    """(lowest (3,), highest (3,)) of the points along each axis."""
    lo = points[0].copy()
    hi = points[0].copy()
    for i in range(1, points.shape[0]):
        for a in range(3):
            lo[a] = min(lo[a], points[i, a])
            hi[a] = max(hi[a], points[i, a])
    return lo, hi


@numba.njit(cache=True, nogil=True)
def _bin(points, origin, cell, dims):
    """(items, start): the points' indices by cell c = (i·Y + j)·Z + k, rising within a cell
    (a counting sort), and start[c] the first of cell c (start[cells] = len); a point's cell
    floor((p − origin) / cell) along each axis, at most dims − 1."""
    cells = dims[0] * dims[1] * dims[2]
    key = np.empty(points.shape[0], np.int64)
    for i in range(points.shape[0]):
        c = 0
        for a in range(3):
            c = c * dims[a] + min(int(math.floor((points[i, a] - origin[a]) / cell)), dims[a] - 1)
        key[i] = c
    start = np.zeros(cells + 1, np.int64)
    for i in range(key.shape[0]):
        start[key[i] + 1] += 1
    for c in range(cells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(key.shape[0], np.int64)
    for i in range(key.shape[0]):
        items[fill[key[i]]] = i
        fill[key[i]] += 1
    return items, start


@numba.njit(cache=True, nogil=True)
def _search_cell(points, items, start, cell_id, qx, qy, qz, best2, best):
    """best2, best after the points of one cell (squared distances summed x, y, z); best is
    len(points) while nothing is found (best2 the bound², which a point must be below)."""
    none = points.shape[0]
    for s in range(start[cell_id], start[cell_id + 1]):
        p = items[s]
        dx = qx - points[p, 0]
        dy = qy - points[p, 1]
        dz = qz - points[p, 2]
        d2 = dx * dx
        d2 += dy * dy
        d2 += dz * dz
        if d2 < best2 or (d2 == best2 and best < none and p < best):
            best2 = d2
            best = p
    return best2, best


@numba.njit(cache=True, nogil=True)
def _box_distance2(q, lo, cell):
    """Squared distance from q to the interval [lo, lo + cell] along one axis."""
    if q < lo:
        return (lo - q) * (lo - q)
    if q > lo + cell:
        return (q - lo - cell) * (q - lo - cell)
    return 0.0


@numba.njit(cache=True, nogil=True, parallel=True)
def _nearest(points, items, start, origin, cell, dims, queries, bound, dist, index):
    """Fill dist, index for each query: the rings of cells around the query's cell, each cell
    skipped when its box is no nearer than the best so far or the bound."""
    none = points.shape[0]
    bound2 = bound * bound
    rmax = max(dims[0], max(dims[1], dims[2]))
    for n in numba.prange(queries.shape[0]):
        qx, qy, qz = queries[n, 0], queries[n, 1], queries[n, 2]
        ci = int(math.floor((qx - origin[0]) / cell))
        cj = int(math.floor((qy - origin[1]) / cell))
        ck = int(math.floor((qz - origin[2]) / cell))
        # a query outside the grid starts from the ring that first reaches it
        r0 = max(max(-ci, ci - dims[0] + 1), max(max(-cj, cj - dims[1] + 1),
                                                 max(-ck, ck - dims[2] + 1)))
        r0 = max(r0, 0)
        best2 = bound2
        best = none
        for r in range(r0, r0 + rmax + 1):
            # every cell of ring r is at least (r - 1) cells off the query along some axis
            ring2 = ((r - 1) * cell) ** 2 if r > 1 else 0.0
            if ring2 > best2 or (best == none and ring2 >= bound2):
                break
            for i in range(max(ci - r, 0), min(ci + r, dims[0] - 1) + 1):
                di2 = _box_distance2(qx, origin[0] + i * cell, cell)
                for j in range(max(cj - r, 0), min(cj + r, dims[1] - 1) + 1):
                    dj2 = di2 + _box_distance2(qy, origin[1] + j * cell, cell)
                    edge = abs(i - ci) == r or abs(j - cj) == r
                    step = 1 if edge else 2 * r
                    for k in range(ck - r, ck + r + 1, max(step, 1)):
                        if k < 0 or k >= dims[2]:
                            continue
                        box2 = dj2 + _box_distance2(qz, origin[2] + k * cell, cell)
                        if box2 > best2 or box2 >= bound2:
                            continue
                        best2, best = _search_cell(points, items, start,
                                                   (i * dims[1] + j) * dims[2] + k,
                                                   qx, qy, qz, best2, best)
        if best != none:
            dist[n] = math.sqrt(best2)
            index[n] = best
