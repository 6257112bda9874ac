"""The welded triangle mesh every later stage burns (MODEL §1), its size, and the one-line refusal
every mesh reader raises."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from burnbake.base.errors import InputError

@dataclass(frozen=True, eq=False)
class RestMesh:
    """A welded triangle mesh ready to burn.

    Attributes:
        vertices: (V, 3) float64, C-contiguous, rest positions in the file's units.
        faces: (F, 3) int32, C-contiguous, counter-clockwise corner indices into ``vertices``.
            Every vertex is used by at least one face.
        face_uv: (F, 3, 2) float32 face-varying UVs (one per face corner) or None when the source
            had none. Seams survive welding because UVs live on corners, not vertices.
        face_group: (F,) int32 index into ``group_names``: the scene part a face came from.
        group_names: one unique name per group: the geometry name, or ``"geometry@node"`` when one
            geometry is instanced by several nodes (the truck's two wheel nodes).
        group_aliases: per group, every name it answers to (its group name, geometry name, material
            name, node names and their named ancestors). Select faces with :func:`faces_named`.
        vertex_color: (V, 4) float32 RGBA in [0, 1] when the source had per-vertex colours, else
            None.
        source: the file's base name.
        pieces: edge-connected components after welding (:func:`count_pieces`).
        pieces_before_weld: the same count as loaded, before welding (``chair_model.obj``: 2,216;
            trimesh.split's 6,766 also splits it along its double-sided, non-manifold edges).
            Both are -1 when the mesh was loaded with ``count=False``.
        corner_normal: (F, 3, 3) float32 the source's normal at each face corner (zeros where
            the source had none), or None when it had none anywhere: where the file's author
            wanted hard edges (topology.smoothing_groups reads it).
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_uv: np.ndarray | None
    face_group: np.ndarray
    group_names: tuple[str, ...]
    vertex_color: np.ndarray | None
    source: str
    pieces: int
    pieces_before_weld: int
    group_aliases: tuple[tuple[str, ...], ...] = ()
    corner_normal: np.ndarray | None = None

    def __post_init__(self):
        # Catch programming errors at construction, not deep inside a kernel.
        v, f = self.vertices, self.faces
        if v.dtype != np.float64 or v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"vertices must be (V, 3) float64, got {v.shape} {v.dtype}")
        if f.dtype != np.int32 or f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces must be (F, 3) int32, got {f.shape} {f.dtype}")
        if self.face_uv is not None and self.face_uv.shape != (len(f), 3, 2):
            raise ValueError(f"face_uv must be ({len(f)}, 3, 2), got {self.face_uv.shape}")
        if self.face_group.shape != (len(f),):
            raise ValueError(f"face_group must be ({len(f)},), got {self.face_group.shape}")
        if len(f) and (self.face_group.min() < 0 or self.face_group.max() >= len(self.group_names)):
            raise ValueError("face_group must index into group_names")
        if self.corner_normal is not None and self.corner_normal.shape != (len(f), 3, 3):
            raise ValueError(f"corner_normal must be ({len(f)}, 3, 3), got "
                             f"{self.corner_normal.shape}")
        if self.vertex_color is not None and self.vertex_color.shape != (len(v), 4):
            raise ValueError(f"vertex_color must be ({len(v)}, 4), got {self.vertex_color.shape}")
        if not self.group_aliases:
            object.__setattr__(self, "group_aliases", tuple((n,) for n in self.group_names))

    @property
    def diagonal(self) -> float:
        """D: the diagonal of the vertices' axis-aligned bounding box (float)."""
        return bbox_diagonal(self.vertices)


def bbox_diagonal(vertices: np.ndarray) -> float:
    """Length of the axis-aligned bounding-box diagonal of (V, 3) points; 0.0 for no points."""
    vertices = np.asarray(vertices, dtype=np.float64)
    if len(vertices) == 0:
        return 0.0
    return float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))


def faces_named(mesh: RestMesh, name: str) -> np.ndarray:
    """(F,) bool: faces whose group answers to ``name`` (group, geometry, material or node name)."""
    groups = [i for i, aliases in enumerate(mesh.group_aliases) if name in aliases]
    return np.isin(mesh.face_group, np.asarray(groups, dtype=np.int32))


def refuse(where, message: str) -> InputError:
    """An InputError whose message is guaranteed to be one line."""
    return InputError(str(where), " ".join(str(message).split()))
