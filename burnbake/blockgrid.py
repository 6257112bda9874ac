"""The block grid of MODEL §5: the rest mesh's oriented bounding box cut into cells.

Host-side construction only (numpy, trimesh for the OBB); the per-block arrays it returns are
what kernels index. Block physics (rotation, removal) builds on these arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.spatial
import trimesh

from . import config


@dataclass(frozen=True)
class BlockGrid:
    """Nonempty blocks of an OBB grid. B = number of nonempty blocks.

    dims: (3,) int, cells along the OBB axes. to_world: (4, 4) float64, OBB frame → rest frame.
    cell: (3,) float64 cell size along the OBB axes (rest units).
    grid_index: (B, 3) int32 cell coordinates. midpoint: (B, 3) float64 cell centres, rest frame.
    vertex_block: (V,) int32 block of each vertex (by rest position).
    member_ptr: (B+1,) int32, members: (V,) int32: CSR of each block's vertices (ascending).
    neighbor_ptr: (B+1,) int32, neighbors: (K,) int32: CSR of nonempty 26-neighbours.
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

    @property
    def count(self) -> int:
        return len(self.midpoint)


def _obb_frame(rest: np.ndarray) -> np.ndarray:
    """A (4, 4) rest → OBB transform from trimesh, fitted to at most OBB_SAMPLE hull vertices.

    trimesh's exact fit tests every hull face and takes minutes on a dense sphere whose points
    are all on the hull; a fixed, evenly strided sample of the points and then of their hull gives the same box to within
    a sliver, and the extents are then measured on every point.
    """
    pts = rest[:: int(np.ceil(len(rest) / (10 * config.OBB_SAMPLE)))]
    try:
        pts = pts[scipy.spatial.ConvexHull(pts).vertices]
    except Exception:  # flat or degenerate input (qhull refuses it): fit the points themselves
        pass
    if len(pts) > config.OBB_SAMPLE:
        pts = pts[:: int(np.ceil(len(pts) / config.OBB_SAMPLE))]
    to_origin, _ = trimesh.bounds.oriented_bounds(pts)
    return to_origin


def build_block_grid(rest: np.ndarray, dims=(6, 6, 6)) -> BlockGrid:
    """Cut the OBB of ``rest`` (V, 3) into ``dims`` cells and keep the nonempty ones."""
    rest = np.asarray(rest, dtype=np.float64)
    to_origin = _obb_frame(rest)
    local = trimesh.transform_points(rest, to_origin)
    # extents from every point, in the frame chosen from the hull sample
    lo, hi = local.min(axis=0), local.max(axis=0)
    extents = hi - lo
    shift = np.eye(4)
    shift[:3, 3] = -(lo + hi) / 2.0
    to_origin = shift @ to_origin
    local = local - lo
    dims = np.asarray(dims, dtype=np.int64).copy()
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
    midpoint = trimesh.transform_points(centre_local, to_world)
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
    return BlockGrid(
        dims=dims.astype(np.int32),
        to_world=to_world,
        cell=cell,
        grid_index=grid_index.astype(np.int32),
        midpoint=midpoint,
        vertex_block=vertex_block.astype(np.int32),
        member_ptr=member_ptr,
        members=order.astype(np.int32),
        neighbor_ptr=np.concatenate([[0], np.cumsum(nb_counts)]).astype(np.int32),
        neighbors=cols.astype(np.int32),
    )
