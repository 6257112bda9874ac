"""The object's inside, as particles test it (MODEL §8): a voxel grid of signed distance to the
rest surface and the block that carries each voxel. Host-side numpy/scipy, built once per bake.

A particle's world position is taken back to the rest frame by the inverse of its voxel's
block transform (so the test follows blocks as they tilt), a voxel whose block was removed is
empty (the test follows blocks as they go), and the distance there says whether the particle is
inside and which way is out (physics.inside.keep_outside).

The distance is the nearest surface sample's within a band of BAND voxels of the surface and
clamped to ±BAND·h beyond it; the side is the majority of three ray-parity votes (crossings
counted along x, y and z from the voxel centre), so a scan with holes, like the bunny's base,
still has an inside (a voxel is misjudged only where two of its three rays leave through
holes), and parts that overlap, like a crate's planks, are inside where any of them is (the
nearest sample's side would not say so, nor at a box's edges and corners).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from burnbake.base.vectors import cross_rows, face_cross
from burnbake.model.nearest import PointGrid
from burnbake.physics.inside import GRID_BAND, GRID_REACH

# voxels along the rest bounding box's longest side
RESOLUTION = 48
# the exact-distance band, in voxels each side of the surface (the particles' clearance,
# physics.inside, reads the band and how far the grid reaches past the mesh)
BAND = GRID_BAND
# surface samples per voxel edge (samples closer than this never leave a distance error
# above about h / (2·SAMPLES))
SAMPLES = 1
# at most this many surface samples (a dense mesh's vertices and centroids are enough)
MAX_SAMPLES = 4_000_000


@dataclass(frozen=True)
class Interior:
    """sdf (X·Y·Z,) float32: signed distance (rest units, < 0 inside) at voxel centres, cell
    (i, j, k) at index (i·Y + j)·Z + k; dims (3,) int32 = (X, Y, Z); to_voxel (3, 4) float64:
    rest → voxel coordinates (voxel (i, j, k) spans [i, i+1) …, its centre at + ½);
    voxel_block (X·Y·Z,) int32: the block whose transform carries the voxel, −1 where no
    material is near (more than BAND voxels outside); voxel_vertex (X·Y·Z,) int32: the rest
    vertex nearest the voxel's centre within the band (−1 farther off), whose internal
    displacement stands for the surface's there (the melt moves it off its rest place); h: the
    voxel size."""

    sdf: np.ndarray
    dims: np.ndarray
    to_voxel: np.ndarray
    voxel_block: np.ndarray
    voxel_vertex: np.ndarray
    h: float


def _min3(a):
    """Row minima of an (N, 3) array (numpy's min along a short axis is several times slower)."""
    return np.minimum(np.minimum(a[:, 0], a[:, 1]), a[:, 2])


def _max3(a):
    """Row maxima of an (N, 3) array."""
    return np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])


def surface_samples(vertices, faces, spacing: float):
    """(points (N, 3), unit normals (N, 3), face (N,)) on the triangles, no two neighbours on a
    triangle further apart than about `spacing`: barycentric lattices of k = ⌈longest edge /
    spacing⌉ subdivisions per face (its corners and centroid at least); a corner's normal and
    face are its first face's."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    tri = v[f]
    n = cross_rows(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    # each side's length (the sides of np.roll(tri, 1, axis=1): corner k minus corner k − 1),
    # summed x, y, z as np.linalg.norm sums them (the same numbers)
    side = np.stack([tri[:, 0] - tri[:, 2], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1]], axis=1)
    edge = _max3(np.sqrt(side[..., 0] * side[..., 0] + side[..., 1] * side[..., 1]
                         + side[..., 2] * side[..., 2]))
    k = np.clip(np.ceil(edge / spacing), 1, 64).astype(np.int64)
    # cap the total: coarser lattices on every face if the mesh is dense and large
    while ((k + 1) * (k + 2) // 2).sum() > MAX_SAMPLES and k.max() > 1:
        k = np.maximum(1, k // 2)
    pts, nrm, owner = [v, ], [], []
    # corners are the vertices themselves; their normal: any face using them (first)
    first = np.full(len(v), -1, np.int64)
    first[f[::-1].reshape(-1)] = np.repeat(np.arange(len(f))[::-1], 3)
    nrm.append(n[np.maximum(first, 0)])
    owner.append(np.maximum(first, 0))
    pts.append((tri[:, 0] + tri[:, 1] + tri[:, 2]) / 3.0)  # tri.mean(axis=1), bit for bit
    nrm.append(n)
    owner.append(np.arange(len(f)))
    for kk in np.unique(k[k > 1]):
        sel = np.flatnonzero(k == kk)
        i, j = np.meshgrid(np.arange(kk + 1), np.arange(kk + 1), indexing="ij")
        keep = (i + j <= kk) & ~((i == 0) & (j == 0)) & ~((i == kk) | (j == kk))
        a, b = i[keep] / kk, j[keep] / kk
        if not len(a):
            continue
        t = tri[sel]
        p = (t[:, None, 0] + a[None, :, None] * (t[:, None, 1] - t[:, None, 0])
             + b[None, :, None] * (t[:, None, 2] - t[:, None, 0]))
        pts.append(p.reshape(-1, 3))
        nrm.append(np.repeat(n[sel], len(a), axis=0))
        owner.append(np.repeat(sel, len(a)))
    return np.concatenate(pts), np.concatenate(nrm), np.concatenate(owner)


def parity_inside(rest, faces, origin, h, dims, axis: int, tri=None) -> np.ndarray:
    """(X, Y, Z) bool: voxel centres with an odd number of surface crossings on the ray from
    them along +axis (inside a closed surface). Each triangle is rasterised onto the columns
    of voxel centres along `axis` whose other two coordinates fall in it (half-open edges, so
    a column through a shared edge counts once). tri: rest[faces] (F, 3, 3) when the caller
    has it."""
    u, w = [a for a in range(3) if a != axis]
    if tri is None:
        tri = np.asarray(rest, np.float64)[np.asarray(faces, np.int64)]
    # column coordinates: centre c_i = origin + (i + ½) h
    gu = (tri[:, :, u] - origin[u]) / h - 0.5
    gw = (tri[:, :, w] - origin[w]) / h - 0.5
    i0 = np.clip(np.ceil(_min3(gu)), 0, dims[u]).astype(np.int64)
    i1 = np.clip(np.floor(_max3(gu)), -1, dims[u] - 1).astype(np.int64)
    j0 = np.clip(np.ceil(_min3(gw)), 0, dims[w]).astype(np.int64)
    j1 = np.clip(np.floor(_max3(gw)), -1, dims[w] - 1).astype(np.int64)
    nu, nw = np.maximum(i1 - i0 + 1, 0), np.maximum(j1 - j0 + 1, 0)
    count = nu * nw
    face = np.repeat(np.arange(len(tri)), count)
    local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    ci = i0[face] + local // np.maximum(nw[face], 1)
    cj = j0[face] + local % np.maximum(nw[face], 1)
    pu, pw = gu[face], gw[face]  # (H, 3) corners in column units
    # barycentric coordinates of the column point in the projected triangle
    d = ((pu[:, 1] - pu[:, 0]) * (pw[:, 2] - pw[:, 0])
         - (pu[:, 2] - pu[:, 0]) * (pw[:, 1] - pw[:, 0]))
    ok = d != 0
    l1 = ((ci - pu[:, 0]) * (pw[:, 2] - pw[:, 0]) - (pu[:, 2] - pu[:, 0]) * (cj - pw[:, 0]))
    l2 = ((pu[:, 1] - pu[:, 0]) * (cj - pw[:, 0]) - (ci - pu[:, 0]) * (pw[:, 1] - pw[:, 0]))
    with np.errstate(divide="ignore", invalid="ignore"):
        b1, b2 = l1 / d, l2 / d
        b0 = 1.0 - b1 - b2
    hit = ok & (b0 >= 0) & (b1 >= 0) & (b2 > 0) | ok & (b0 > 0) & (b1 > 0) & (b2 == 0)
    pa = (tri[face, :, axis] - origin[axis]) / h - 0.5  # along the ray, in centre units
    t = (b0 * pa[:, 0] + b1 * pa[:, 1] + b2 * pa[:, 2])[hit]
    column = (ci * dims[w] + cj)[hit]
    # crossings beyond each centre k of its column: the column's count minus those at or below k
    order = np.lexsort((t, column))
    column, t = column[order], t[order]
    ncol = dims[u] * dims[w]
    start = np.searchsorted(column, np.arange(ncol))
    total = np.diff(np.r_[start, len(column)])
    k = np.arange(dims[axis])
    key = column.astype(np.float64) * (dims[axis] + 2) + np.clip(t, -1, dims[axis])
    grid_key = (np.arange(ncol)[:, None] * (dims[axis] + 2) + k[None, :]).astype(np.float64)
    below = np.searchsorted(key, grid_key.reshape(-1), side="right").reshape(ncol, -1)
    above = total[:, None] - (below - start[:, None])
    inside = (above % 2 == 1).reshape(dims[u], dims[w], dims[axis])
    # back to (X, Y, Z) order
    order_axes = [u, w, axis]
    return np.transpose(inside, np.argsort(order_axes))


def distance_at(interior: Interior, points) -> np.ndarray:
    """(N,) float64 signed distance of the interior at rest points (N, 3): trilinear over the
    voxel centres, clamped into the grid (physics.inside.interior_distance's reading)."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    dims = interior.dims.astype(np.int64)
    grid = interior.sdf.reshape(tuple(dims)).astype(np.float64)
    u = p @ interior.to_voxel[:, :3].T + interior.to_voxel[:, 3] - 0.5
    base = np.clip(np.floor(u).astype(np.int64), 0, dims - 2)
    t = np.clip(u - base, 0.0, 1.0)
    out = np.zeros(len(p))
    # each corner's weight the product of its three axes' (x, then y, then z), gathered from
    # the flat grid: the same numbers as np.prod along the rows, without the short-axis reduce
    flat = grid.reshape(-1)
    tx, ty, tz = t[:, 0], t[:, 1], t[:, 2]
    index = (base[:, 0] * dims[1] + base[:, 1]) * dims[2] + base[:, 2]
    for corner in range(8):
        bx, by, bz = corner & 1, (corner >> 1) & 1, (corner >> 2) & 1
        w = (tx if bx else 1.0 - tx) * (ty if by else 1.0 - ty) * (tz if bz else 1.0 - tz)
        out += w * flat[index + (bx * dims[1] + by) * dims[2] + bz]
    return out


def buried_vertices(interior: Interior, vertices, faces, offset: float) -> np.ndarray:
    """(V,) bool: vertices whose point `offset` out along their (area-weighted) normal is still
    inside the object: surface inside another part (planks that overlap, a mesh inside a
    mesh), where no flame or smoke can start."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    fn = face_cross(v, f)
    # summed as np.add.at sums, corner 0 of every face, then 1, then 2 (bincount adds in the
    # order it is given): the same numbers, faster
    corners = f.T.reshape(-1)
    n = np.stack([np.bincount(corners, np.tile(fn[:, d], 3), len(v)) for d in range(3)], axis=1)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return distance_at(interior, v + offset * n) < 0.0


def build_interior(rest, faces, face_block, grid, resolution: int = RESOLUTION) -> Interior:
    """The Interior of the rest mesh (rest (V, 3), faces (F, 3) outward), its voxels carried
    by the blocks of face_block (F,) int32 (near the surface: the nearest sample's face's
    block) or of the block grid (grid, a BlockGrid: deeper inside, the nearest nonempty block's
    midpoint)."""
    from scipy import ndimage

    rest = np.asarray(rest, np.float64)
    lo, hi = rest.min(axis=0), rest.max(axis=0)
    h = float((hi - lo).max()) / resolution
    if h <= 0:
        h = 1.0
    origin = lo - GRID_REACH * h  # GRID_REACH = BAND + ½
    dims = np.ceil((hi - origin) / h).astype(np.int64) + BAND + 1
    to_voxel = np.zeros((3, 4))
    to_voxel[:, :3] = np.eye(3) / h
    to_voxel[:, 3] = -origin / h
    axes = [origin[a] + (np.arange(dims[a]) + 0.5) * h for a in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)

    pts, nrm, owner = surface_samples(rest, faces, h / SAMPLES)
    band = BAND * h
    # only voxels near a sampled one can be within the band: query those (a sample within
    # BAND·h of a voxel's centre, at (i + ½)·h, lies less than BAND + ½ voxels from it along
    # each axis, so in a voxel at most BAND away)
    cell = np.clip(np.floor((pts - origin) / h).astype(np.int64), 0, dims - 1)
    shell = np.zeros(tuple(dims), bool)
    shell[cell[:, 0], cell[:, 1], cell[:, 2]] = True
    near_shell = np.flatnonzero(ndimage.binary_dilation(shell, np.ones((3, 3, 3), bool),
                                                        iterations=BAND))
    dist = np.full(len(centres), np.inf)
    near = np.zeros(len(centres), np.int64)
    dist[near_shell], near[near_shell] = PointGrid(pts, h).query(centres[near_shell], band)
    close = np.isfinite(dist)
    tri = rest[np.asarray(faces, np.int64)]
    votes = sum(parity_inside(rest, faces, origin, h, dims, axis, tri) for axis in range(3))
    solid = (votes >= 2).reshape(-1)

    sdf = np.where(solid, -band, band)
    sdf[close] = np.where(solid[close], -dist[close], dist[close])

    voxel_block = np.full(len(centres), -1, np.int64)
    voxel_block[close] = np.asarray(face_block, np.int64)[owner[near[close]]]
    voxel_vertex = np.full(len(centres), -1, np.int64)
    if close.any():
        _, voxel_vertex[close] = PointGrid(rest, h).query(centres[close])
    deep = solid & ~close
    if deep.any() and grid.count:
        _, nb = PointGrid(grid.midpoint, float(grid.cell.min())).query(centres[deep])
        voxel_block[deep] = nb
    return Interior(sdf=np.ascontiguousarray(sdf, np.float32),
                    dims=np.asarray(dims, np.int32), to_voxel=to_voxel,
                    voxel_block=voxel_block.astype(np.int32),
                    voxel_vertex=voxel_vertex.astype(np.int32), h=h)
