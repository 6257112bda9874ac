"""Cleaning (MODEL §1.2, §1.5): weld, drop degenerate and duplicate faces and unused vertices, wind
outward, and the checks every mesh passes, from a file or from arrays."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from burnbake.base import config
from burnbake.inputs.mesh.graph import count_pieces
from burnbake.inputs.mesh.rest import RestMesh, bbox_diagonal, refuse
from burnbake.inputs.mesh.winding import orient_faces


def _weld_map(vertices: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Clusters of points within ``tolerance`` (transitively).

    Returns ``keep`` (V',) int64, the first (lowest) original index of each cluster in ascending
    order, and ``inverse`` (V,) int64, the new index of every original vertex.
    """
    n = len(vertices)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = cKDTree(vertices).query_pairs(r=float(tolerance), output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n, dtype=np.int64), np.arange(n, dtype=np.int64)
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    n_comp, labels = connected_components(graph, directed=False)
    first = np.full(n_comp, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n, dtype=np.int64))
    # Order clusters by their first member so the welded mesh keeps the file's vertex order.
    order = np.argsort(first, kind="stable")
    rank = np.empty(n_comp, np.int64)
    rank[order] = np.arange(n_comp)
    return first[order], rank[labels]


def weld(
    vertices: np.ndarray, faces: np.ndarray, tolerance: float
) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices closer than ``tolerance`` (absolute distance; clusters merge transitively).

    Each cluster keeps the position of its lowest-index member. Args: vertices (V, 3) float,
    faces (F, 3) int. Returns (V', 3) float64 vertices and (F, 3) int32 remapped faces (faces may
    become degenerate: see :func:`drop_degenerate`).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    keep, inverse = _weld_map(vertices, tolerance)
    return (
        np.ascontiguousarray(vertices[keep]),
        np.ascontiguousarray(inverse[np.asarray(faces)], dtype=np.int32),
    )


def drop_degenerate(
    vertices: np.ndarray, faces: np.ndarray, diagonal: float | None = None
) -> np.ndarray:
    """Which faces to keep: (F,) bool, False for degenerate and duplicate faces.

    Degenerate: a repeated corner index or twice the area below ``config.DEGENERATE_AREA · D²`` (D is
    ``diagonal``, by default the vertices' bbox diagonal). Duplicate: the same vertex set as an
    earlier face, whatever the winding (the first one is kept).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) == 0:
        return np.zeros(0, bool)
    d = bbox_diagonal(vertices) if diagonal is None else float(diagonal)
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    keep = (a != b) & (b != c) & (c != a)
    double_area = np.linalg.norm(
        np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a]), axis=1
    )
    keep &= double_area >= config.DEGENERATE_AREA * d * d
    candidates = np.flatnonzero(keep)
    rows = np.sort(faces[candidates], axis=1)
    n = int(faces.max()) + 1
    if n < 2_097_152:  # n³ fits int64: one key per vertex set, a 1-D unique (~10x axis=0's)
        _, first = np.unique((rows[:, 0] * n + rows[:, 1]) * n + rows[:, 2], return_index=True)
    else:
        _, first = np.unique(rows, axis=0, return_index=True)
    keep[:] = False
    keep[candidates[first]] = True
    return keep


def from_arrays(
    vertices: np.ndarray,
    faces: np.ndarray,
    *,
    face_uv: np.ndarray | None = None,
    vertex_color: np.ndarray | None = None,
    face_group: np.ndarray | None = None,
    group_names: tuple[str, ...] = ("mesh",),
    source: str = "<arrays>",
) -> RestMesh:
    """A RestMesh from arrays, prepared exactly as :func:`load_mesh` prepares a file.

    Args: vertices (V, 3) float; faces (F, 3) int, counter-clockwise; face_uv (F, 3, 2) or None;
    vertex_color (V, 4) RGBA in [0, 1] or None; face_group (F,) int into ``group_names`` (default
    all 0). Welds, drops degenerate/duplicate faces and unused vertices. Raises InputError naming
    ``source`` for non-finite coordinates, no faces or zero extent.
    """
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise refuse(source, "expected a triangle mesh, found no faces")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise refuse(source, "face indices outside the vertices; expected 0 <= index < V")
    if face_group is None:
        face_group = np.zeros(len(faces), np.int32)
    face_uv = None if face_uv is None else np.asarray(face_uv, np.float32).reshape(-1, 3, 2)
    color = None if vertex_color is None else np.asarray(vertex_color, np.float32).reshape(-1, 4)
    return prepare(
        vertices, faces, face_uv, np.asarray(face_group, np.int32), color,
        tuple(group_names), (), source, source,
    )


def prepare(vertices, faces, face_uv, face_group, color, names, aliases, where, source,
             count=True, corner_normal=None):
    """Validate, weld, drop degenerate/duplicate faces and unused vertices, wind the faces
    consistently outward (burnbake.inputs.mesh.winding); build the RestMesh."""
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        raise refuse(
            where,
            f"{int(bad.sum())} of {len(vertices)} vertices have non-finite coordinates (NaN or "
            f"inf; the first is vertex {int(np.flatnonzero(bad)[0])}); expected finite numbers",
        )
    pieces_before = count_pieces(faces) if count else -1
    used = vertices[np.unique(faces)]
    with np.errstate(over="ignore", invalid="ignore"):  # 1e308 coordinates: refused below
        diagonal = bbox_diagonal(used)
    if diagonal == 0.0:
        raise refuse(
            where, "all vertices coincide (zero extent); expected a mesh with a nonzero size"
        )
    if not config.MIN_DIAGONAL <= diagonal <= config.MAX_DIAGONAL:
        raise refuse(
            where, f"bounding-box diagonal {diagonal:.3g}; expected {config.MIN_DIAGONAL:g} to "
                   f"{config.MAX_DIAGONAL:g} units (scale the file; --meters-per-unit names the unit)"
        )

    keep, inverse = _weld_map(vertices, config.WELD_TOLERANCE * diagonal)
    vertices = vertices[keep]
    color = None if color is None else color[keep]  # a cluster keeps its first vertex's colour
    faces = inverse[faces]

    good = drop_degenerate(vertices, faces, diagonal)
    if not good.any():
        raise refuse(where, "every face is degenerate (zero area); expected a triangle mesh")
    faces, face_group = faces[good], face_group[good]
    face_uv = None if face_uv is None else face_uv[good]
    corner_normal = None if corner_normal is None else corner_normal[good]
    vertices, faces, color = _compact(vertices, faces, color)
    faces, flipped = orient_faces(vertices, faces)
    if flipped.any():  # per-corner attributes follow their corners
        for corner in (face_uv, corner_normal):
            if corner is not None:
                corner[flipped] = corner[flipped][:, [0, 2, 1]]

    return RestMesh(
        vertices=np.ascontiguousarray(vertices, dtype=np.float64),
        faces=np.ascontiguousarray(faces, dtype=np.int32),
        face_uv=None if face_uv is None else np.ascontiguousarray(face_uv, dtype=np.float32),
        face_group=np.ascontiguousarray(face_group, dtype=np.int32),
        group_names=names,
        vertex_color=None if color is None else np.ascontiguousarray(color, dtype=np.float32),
        source=source,
        pieces=count_pieces(faces) if count else -1,
        pieces_before_weld=pieces_before,
        group_aliases=aliases,
        corner_normal=None if corner_normal is None else np.ascontiguousarray(corner_normal,
                                                                              np.float32),
    )


def _compact(vertices, faces, color):
    """Drop vertices no face uses; returns vertices, faces (int64), color (or None)."""
    used = np.zeros(len(vertices), bool)
    used[faces.ravel()] = True
    if used.all():
        return vertices, faces, color
    remap = np.cumsum(used) - 1
    return vertices[used], remap[faces], None if color is None else color[used]
