"""The output mesh's topology (MODEL §6, §10): which output vertex copies which welded vertex,
and which block each output vertex and face belongs to. Host-side numpy, built once per bake.

``constant`` (the default, what engines and vertex-animation textures need) splits a welded
vertex wherever triangles of different blocks meet, so every output vertex belongs to one block
and a removed block's vertices can collapse onto its midpoint. ``varying`` writes the welded
mesh and drops removed faces frame by frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OutputTopology:
    """src (Vo,) int32: the welded vertex each output vertex copies. block (Vo,) int32: the
    block it follows (rigid skinning, collapse). faces (F, 3) int32: triangles over the output
    vertices, in the welded mesh's face order. face_block (F,) int32. mode: constant | varying.
    """

    src: np.ndarray
    block: np.ndarray
    faces: np.ndarray
    face_block: np.ndarray
    mode: str

    @property
    def vertex_count(self) -> int:
        return len(self.src)


def face_blocks(rest: np.ndarray, faces: np.ndarray, grid) -> np.ndarray:
    """(F,) int32: the block holding each triangle's rest centroid (MODEL §6).

    A centroid can fall in a cell no vertex landed in (a long triangle across a corner); such a
    face takes the block of its first corner, which is one of the blocks it touches.
    """
    centroid = rest[faces].astype(np.float64).mean(axis=1)
    g = centroid @ grid.to_grid[:, :3].T + grid.to_grid[:, 3]
    dims = grid.dims.astype(np.int64)
    ijk = np.clip(np.floor(g).astype(np.int64), 0, dims - 1)
    flat = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    block = grid.lookup[flat]
    empty = block < 0
    block[empty] = grid.vertex_block[faces[empty, 0]]
    return block.astype(np.int32)


def build_output_topology(faces: np.ndarray, face_block: np.ndarray, vertex_block: np.ndarray,
                          vertex_count: int, mode: str) -> OutputTopology:
    """The output vertices and faces for ``mode`` ("constant", "varying" or "welded": no blocks)."""
    faces = np.ascontiguousarray(faces, np.int32)
    if mode != "constant":
        return OutputTopology(
            src=np.arange(vertex_count, dtype=np.int32), block=np.asarray(vertex_block, np.int32),
            faces=faces, face_block=np.asarray(face_block, np.int32), mode=mode,
        )
    nb = int(face_block.max()) + 1 if len(face_block) else 1
    # one output vertex per (welded vertex, block of a face using it), ordered by welded vertex
    # so an unsplit mesh keeps its order
    key = faces.astype(np.int64).reshape(-1) * nb + np.repeat(face_block.astype(np.int64), 3)
    uniq, inverse = np.unique(key, return_inverse=True)
    return OutputTopology(
        src=(uniq // nb).astype(np.int32), block=(uniq % nb).astype(np.int32),
        faces=inverse.reshape(-1, 3).astype(np.int32), face_block=np.asarray(face_block, np.int32),
        mode="constant",
    )
