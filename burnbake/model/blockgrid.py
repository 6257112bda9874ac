"""The block grid of MODEL §5: the rest mesh's oriented bounding box cut into cells.

Host-side construction only (numpy; the OBB as trimesh fits it, model/obb.py); the per-block
arrays it returns are what kernels index. Block physics (rotation, removal) builds on these arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from burnbake.base import config


@dataclass(frozen=True)
class BlockGrid:
    """Nonempty blocks of an OBB grid. B = number of nonempty blocks.

    dims: (3,) int, cells along the OBB axes. to_world: (4, 4) float64, OBB frame → rest frame.
    cell: (3,) float64 cell size along the OBB axes (rest units).
    grid_index: (B, 3) int32 cell coordinates. midpoint: (B, 3) float64 cell centres, rest frame.
    vertex_block: (V,) int32 block of each vertex (by rest position).
    member_ptr: (B+1,) int32, members: (V,) int32: CSR of each block's vertices (ascending).
    neighbor_ptr: (B+1,) int32, neighbors: (K,) int32: CSR of nonempty 26-neighbours.
    to_grid: (3, 4) float64, rest frame → grid coordinates in cells (cell (i, j, k) spans
    [i, i+1) × [j, j+1) × [k, k+1)). lookup: (nx·ny·nz,) int32 dense cell → block, −1 if empty.
    axes: (4,) float64 unit quaternion (i, j, k, real) turning the OBB axes into the rest frame.
    flat_cell: (B,) int32 each block's index into lookup.
    support_ptr: (B+1,) int32, support: (S,) int32: CSR of each block's support points, the
    members farthest along each of the 26 directions of the grid (what a block rests and is
    stood on with, however it turns: MODEL §5.6).
    box: (B, 6) float64 the members' extent in grid cells (lo, hi along each axis).
    radius: (B,) float64 half a cell's diagonal: a sphere about the midpoint holding the block.
    centroid: (B, 3) float64 the members' mean rest position; spread: (B,) float64 their RMS
    distance from it (where a block's weight sits, and how it is spread: MODEL §5.6).
    """

    dims: np.ndarray
    to_world: np.ndarray
    cell: np.ndarray
    grid_index: np.ndarray
    midpoint: np.ndarray
    vertex_block: np.ndarray
    member_ptr: np.ndarray
    members: np.ndarray
    neighbor_ptr: np.ndarray
    neighbors: np.ndarray
    to_grid: np.ndarray
    lookup: np.ndarray
    axes: np.ndarray
    flat_cell: np.ndarray
    support_ptr: np.ndarray
    support: np.ndarray
    box: np.ndarray
    radius: np.ndarray
    centroid: np.ndarray
    spread: np.ndarray

    @property
    def count(self) -> int:
        return len(self.midpoint)


def _obb_frame(rest: np.ndarray) -> np.ndarray:
    """A (4, 4) rest → OBB transform as trimesh fits it, fitted to at most OBB_SAMPLE hull
    vertices.

    trimesh's exact fit tests every hull face and takes minutes on a dense sphere whose points
    are all on the hull; a fixed, evenly strided sample of the points and then of their hull gives the same box to within
    a sliver, and the extents are then measured on every point.
    """
    # imported here: qhull costs a bake without structure nothing
    import scipy.spatial

    from burnbake.model.obb import oriented_frame

    pts = rest[:: int(np.ceil(len(rest) / (10 * config.OBB_SAMPLE)))]
    try:
        pts = pts[scipy.spatial.ConvexHull(pts).vertices]
    except Exception:  # flat or degenerate input (qhull refuses it): fit the points themselves
        pass
    if len(pts) > config.OBB_SAMPLE:
        pts = pts[:: int(np.ceil(len(pts) / config.OBB_SAMPLE))]
    to_origin = oriented_frame(pts)  # trimesh's box, without importing trimesh (model/obb.py)
    if to_origin is None:  # a flat or degenerate hull: trimesh's repairs and plane fit
        import trimesh

        to_origin, _ = trimesh.bounds.oriented_bounds(pts)
    return to_origin


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    """(i, j, k, real) of a proper 3×3 rotation matrix (Shepperd's method, the stable branch)."""
    m = rotation
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] >= m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    q = np.asarray(q, np.float64)
    return q / np.linalg.norm(q)


# the 26 directions of a cube's faces, edges and corners, in grid axes
_DIRECTIONS = np.array([d for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)], np.float64) - 1.0


def support_points(grid: np.ndarray, member_ptr: np.ndarray, members: np.ndarray):
    """(support_ptr (B+1,) int32, support (S,) int32, box (B, 6) float64) from the members'
    grid coordinates grid (V, 3): per block the members extreme along the 26 directions (each
    once, ascending), and their extent."""
    ptr = [0]
    chosen = []
    box = np.zeros((len(member_ptr) - 1, 6))
    for b in range(len(member_ptr) - 1):
        mine = members[member_ptr[b]:member_ptr[b + 1]]
        g = grid[mine]
        box[b, :3] = g.min(axis=0)
        box[b, 3:] = g.max(axis=0)
        picks = np.unique(mine[np.argmax(g @ _DIRECTIONS.T, axis=0)])
        chosen.append(picks)
        ptr.append(ptr[-1] + len(picks))
    support = np.concatenate(chosen) if chosen else np.zeros(0, np.int64)
    return np.asarray(ptr, np.int32), support.astype(np.int32), box


def grid_dims(extents, dims=None, size=None) -> np.ndarray:
    """Cells per OBB axis: ``dims`` as given, or ceil(extent / size), capped at MAX_BLOCK_CELLS."""
    extents = np.asarray(extents, np.float64)
    if size is not None:
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # tiny size: capped
            cells = np.ceil(extents / float(size) - 1e-9)  # 1.0000001 cells is one cell
        return np.clip(np.nan_to_num(cells, nan=1.0), 1, config.MAX_BLOCK_CELLS).astype(np.int64)
    return np.asarray(dims, dtype=np.int64).copy()


def build_block_grid(rest: np.ndarray, dims=config.DEFAULT_BLOCKS,
                     size: float | None = None) -> BlockGrid:
    """Cut the OBB of ``rest`` (V, 3) into ``dims`` cells (or cells of edge ``size``, rest
    units) and keep the nonempty ones."""
    from burnbake.model.obb import transform_points

    rest = np.asarray(rest, dtype=np.float64)
    to_origin = _obb_frame(rest)
    local = transform_points(rest, to_origin)
    # extents from every point, in the frame chosen from the hull sample
    lo, hi = local.min(axis=0), local.max(axis=0)
    extents = hi - lo
    shift = np.eye(4)
    shift[:3, 3] = -(lo + hi) / 2.0
    to_origin = shift @ to_origin
    local = local - lo
    dims = grid_dims(extents, dims, size)
    dims[np.asarray(extents) <= 0.0] = 1  # a flat object has one layer along its flat axis
    cell = np.where(extents > 0, np.asarray(extents) / dims, 1.0)
    ijk = np.clip(np.floor(local / cell).astype(np.int64), 0, dims - 1)
    flat = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    used, vertex_block = np.unique(flat, return_inverse=True)
    grid_index = np.stack(
        [used // (dims[1] * dims[2]), (used // dims[2]) % dims[1], used % dims[2]], axis=1
    )
    to_world = np.linalg.inv(to_origin)
    centre_local = (grid_index + 0.5) * cell - np.asarray(extents) / 2.0
    midpoint = transform_points(centre_local, to_world)
    order = np.argsort(vertex_block, kind="stable")
    counts = np.bincount(vertex_block, minlength=len(used))
    member_ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    # nonempty 26-neighbours, found by looking up each offset's flat index among the used ones
    nb_rows, nb_cols = [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            for dk in (-1, 0, 1):
                if di == dj == dk == 0:
                    continue
                other = grid_index + np.array([di, dj, dk])
                inside = np.all((other >= 0) & (other < dims), axis=1)
                oflat = (other[:, 0] * dims[1] + other[:, 1]) * dims[2] + other[:, 2]
                pos = np.searchsorted(used, oflat)
                pos = np.minimum(pos, len(used) - 1)
                hit = inside & (used[pos] == oflat)
                nb_rows.append(np.nonzero(hit)[0])
                nb_cols.append(pos[hit])
    rows = np.concatenate(nb_rows)
    cols = np.concatenate(nb_cols)
    nb_order = np.lexsort((cols, rows))
    rows, cols = rows[nb_order], cols[nb_order]
    nb_counts = np.bincount(rows, minlength=len(used))
    # rest → grid cells: the OBB frame shifted to the grid's corner, in cell units
    to_grid = (to_origin[:3] + np.concatenate([np.zeros((3, 3)), (extents / 2.0)[:, None]], 1))
    to_grid = to_grid / cell[:, None]
    lookup = np.full(int(np.prod(dims)), -1, dtype=np.int32)
    lookup[used] = np.arange(len(used), dtype=np.int32)
    rotation = to_world[:3, :3].copy()
    if np.linalg.det(rotation) < 0:  # a mirrored fit: flip one axis (the cells are symmetric)
        rotation[:, 2] *= -1.0
    order32 = order.astype(np.int32)
    support_ptr, support, box = support_points(local / cell, member_ptr, order32)
    sizes = np.maximum(counts, 1)[:, None]
    centroid = np.stack([np.bincount(vertex_block, rest[:, j], len(used)) for j in range(3)],
                        axis=1) / sizes
    spread2 = np.bincount(vertex_block, ((rest - centroid[vertex_block]) ** 2).sum(axis=1),
                          len(used)) / sizes[:, 0]
    return BlockGrid(
        dims=dims.astype(np.int32),
        to_world=to_world,
        cell=cell,
        grid_index=grid_index.astype(np.int32),
        midpoint=np.ascontiguousarray(midpoint, np.float64),
        vertex_block=vertex_block.astype(np.int32),
        member_ptr=member_ptr,
        members=order32,
        neighbor_ptr=np.concatenate([[0], np.cumsum(nb_counts)]).astype(np.int32),
        neighbors=cols.astype(np.int32),
        to_grid=np.ascontiguousarray(to_grid),
        lookup=lookup,
        axes=_quaternion(rotation),
        flat_cell=used.astype(np.int32),
        support_ptr=support_ptr,
        support=support,
        box=box,
        radius=np.full(len(used), 0.5 * float(np.linalg.norm(cell))),
        centroid=centroid,
        spread=np.sqrt(np.maximum(spread2, 0.0)),
    )
