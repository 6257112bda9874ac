"""Refinement (MODEL §1.3): conforming midpoint splits until no edge is longer than max_edge."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from burnbake.base import config
from burnbake.inputs.mesh.graph import unique_edges
from burnbake.inputs.mesh.rest import RestMesh, refuse


def refine(mesh: RestMesh, max_edge: float) -> RestMesh:
    """Split edges at their midpoints until no edge is longer than ``max_edge`` (absolute length).

    Conforming: a split edge gets one midpoint vertex shared by both its faces, so there are no
    T-junctions and the surface cannot crack when deformed. Each face is re-triangulated by its
    pattern of split edges (1, 2 or 3; winding kept). Face UVs are interpolated per corner (seams
    survive), ``face_group`` follows each face, vertex colours are averaged at midpoints. The
    surface (positions, area) is exactly the same.

    Raises InputError("refine.max_edge", ...) when max_edge is not a positive number or the result
    would exceed ``config.MAX_REFINED_FACES`` triangles.
    """
    try:
        max_edge = float(max_edge)
    except (TypeError, ValueError):
        raise refuse("refine.max_edge", f"expected a positive length, got {max_edge!r}") from None
    if not np.isfinite(max_edge) or max_edge <= 0.0:
        raise refuse("refine.max_edge", f"expected a positive length, got {max_edge!r}")

    vertices = mesh.vertices
    faces = mesh.faces.astype(np.int64)
    face_uv, face_group, color = mesh.face_uv, mesh.face_group, mesh.vertex_color
    # corner normals ride along with the uvs (both are interpolated per corner, channel by
    # channel): channels [0, 2) uv, [2, 5) normal; a missing one is zeros and dropped after
    uv_k = 0 if face_uv is None else 2
    if mesh.corner_normal is not None:
        blank = np.zeros((len(faces), 3, uv_k), np.float32)
        face_uv = np.concatenate([blank if face_uv is None else face_uv, mesh.corner_normal],
                                 axis=2)
    too_many = refuse(
        "refine.max_edge",
        f"{max_edge:g} would refine {mesh.source} past {config.MAX_REFINED_FACES:,} "
        f"triangles; expected a larger max_edge (the mesh's diagonal is {mesh.diagonal:g})",
    )
    # a refined triangle's edges are all <= max_edge, so its area <= (√3/4)·max_edge²: the
    # surface's area says at once when no refinement can stay under the cap (1e-300 took
    # seconds of splitting to find out)
    v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
    area = 0.5 * float(np.linalg.norm(np.cross(v1 - v0, v2 - v0), axis=1).sum())
    if area > config.MAX_REFINED_FACES * (3.0 ** 0.5 / 4.0) * max_edge * max_edge:
        raise too_many
    while True:
        edges, face_edge = unique_edges(faces)
        lengths = np.linalg.norm(vertices[edges[:, 1]] - vertices[edges[:, 0]], axis=1)
        split = lengths > max_edge
        if not split.any():
            break
        new_count = len(faces) + int(split[face_edge].sum())
        if new_count > config.MAX_REFINED_FACES:
            raise too_many
        vertices, faces, face_uv, face_group, color = _split_once(
            vertices, faces, face_uv, face_group, color, edges, face_edge, split
        )
    corner_normal = None
    if mesh.corner_normal is not None:
        corner_normal = np.ascontiguousarray(face_uv[:, :, uv_k:], dtype=np.float32)
        face_uv = face_uv[:, :, :uv_k] if uv_k else None
    return replace(
        mesh,
        vertices=np.ascontiguousarray(vertices, dtype=np.float64),
        faces=np.ascontiguousarray(faces, dtype=np.int32),
        corner_normal=corner_normal,
        face_uv=None if face_uv is None else np.ascontiguousarray(face_uv, dtype=np.float32),
        face_group=np.ascontiguousarray(face_group, dtype=np.int32),
        vertex_color=None if color is None else np.ascontiguousarray(color, dtype=np.float32),
    )


# Rotation that makes a face's split pattern canonical, indexed by the 3-bit mask of split edges
# (bit k = edge k, from corner k to corner k+1): one split -> edge 0; two -> edges 0 and 1.
_ROTATION = np.array([0, 0, 1, 0, 2, 2, 1, 0], dtype=np.int64)


def _split_once(vertices, faces, face_uv, face_group, color, edges, face_edge, split):
    """One conforming pass: split every marked edge at its midpoint, re-triangulate the faces.

    Args: vertices (V, 3) float64; faces (F, 3) int64; face_uv (F, 3, 2) or None; face_group (F,);
    color (V, 4) or None; edges (E, 2) unique edges; face_edge (F, 3) edge id of edge k of each
    face; split (E,) bool. Returns the same five arrays for the refined mesh.
    """
    n_vertices = len(vertices)
    # One new vertex per split edge, shared by both faces of the edge: that's what conforms.
    split_edges = edges[split]
    midpoint_id = np.full(len(edges), -1, np.int64)
    midpoint_id[split] = n_vertices + np.arange(len(split_edges))
    vertices = np.concatenate(
        [vertices, 0.5 * (vertices[split_edges[:, 0]] + vertices[split_edges[:, 1]])]
    )
    if color is not None:
        color = np.concatenate(
            [color, 0.5 * (color[split_edges[:, 0]] + color[split_edges[:, 1]])]
        ).astype(np.float32)

    face_split = split[face_edge]  # (F, 3)
    mask = face_split[:, 0] * 1 + face_split[:, 1] * 2 + face_split[:, 2] * 4
    # Rotate every face so its pattern is canonical: corners (r, r+1, r+2), edges likewise.
    rot = (_ROTATION[mask][:, None] + np.arange(3)) % 3
    rows = np.arange(len(faces))[:, None]
    corners = faces[rows, rot]
    mids = midpoint_id[face_edge[rows, rot]]  # (F, 3): midpoint of edge k or -1
    count = face_split.sum(axis=1)
    uv = None if face_uv is None else face_uv[rows, rot].astype(np.float64)
    uv_mid = None if uv is None else 0.5 * (uv + np.roll(uv, -1, axis=1))  # per-face edge mids

    # Each output triangle is three "slots" into a per-face table of 6 points:
    # 0, 1, 2 = corners a, b, c; 3, 4, 5 = midpoints of ab, bc, ca.
    points = np.concatenate([corners, mids], axis=1)  # (F, 6)
    out_slots, out_face = [], []

    def emit(selector, triangles):
        idx = np.flatnonzero(selector)
        for tri in triangles:
            out_slots.append(np.broadcast_to(np.asarray(tri), (len(idx), 3)))
            out_face.append(idx)

    emit(count == 0, [(0, 1, 2)])
    emit(count == 1, [(0, 3, 2), (3, 1, 2)])
    two = count == 2
    if two.any():
        # The quad a, m_ab, m_bc, c is cut along its shorter diagonal for better triangles.
        p = vertices[points]
        diag_a = np.linalg.norm(p[:, 0] - p[:, 4], axis=1)  # a - m_bc
        diag_m = np.linalg.norm(p[:, 3] - p[:, 2], axis=1)  # m_ab - c
        use_a = diag_a <= diag_m
        emit(two, [(3, 1, 4)])
        emit(two & use_a, [(0, 3, 4), (0, 4, 2)])
        emit(two & ~use_a, [(0, 3, 2), (3, 4, 2)])
    emit(count == 3, [(0, 3, 5), (3, 1, 4), (5, 4, 2), (3, 4, 5)])

    slots = np.concatenate(out_slots)
    parent = np.concatenate(out_face)
    # Sort by parent face so children stay next to their parent (memory locality, stable output).
    order = np.argsort(parent, kind="stable")
    slots, parent = slots[order], parent[order]
    new_faces = np.take_along_axis(points[parent], slots, axis=1)
    new_uv = None
    if uv is not None:
        table = np.concatenate([uv, uv_mid], axis=1)  # (F, 6, 2)
        new_uv = table[parent[:, None], slots].astype(np.float32)
    return vertices, new_faces, new_uv, face_group[parent], color
