"""The block grid's frame (MODEL §5): trimesh.bounds.oriented_bounds of a point set, computed
the way trimesh 5.2 computes it, without importing trimesh.

trimesh's import (with networkx, PIL and scipy.optimize) is a third of a short bake's start
and the box is the only thing a bake asks of it. This follows its steps one numpy call for one
numpy call (the same arrays in the same order, so the same rounding): qhull's hull, the faces
turned outward, the face normals folded onto a hemisphere and grouped to a tenth of a radian,
and for each direction the silhouette's minimum-area rectangle (trimesh is MIT-licensed; the
steps are from its bounds, convex, util, grouping and transformations modules).

Wherever trimesh would repair something (degenerate hull faces, vertices it would merge, a
winding it would fix, a flat point set, qhull's refusal), :func:`oriented_frame` returns None
and the caller asks trimesh itself, so the box is trimesh's in every case. tests/test_obb.py
checks the two are equal to the last bit.
"""

from __future__ import annotations

import numpy as np

# trimesh.util.TOL_ZERO, TOL_MERGE and trimesh.tol.merge (8 digits)
_TOL_ZERO = 1e-13
_TOL_MERGE = 1e-8
_MERGE_DIGITS = 8
# trimesh.convex.QHULL_DEFAULT and bounds.oriented_bounds_2D's options
_QHULL_3D = "Qt QbB Pp"
_QHULL_2D = "QbB"


class _Repair(Exception):
    """trimesh would repair or special-case this input: let trimesh answer."""


def _planar_matrix(offset=(0.0, 0.0), theta=0.0) -> np.ndarray:
    """transformations.planar_matrix: a 2D homogeneous rotation by theta, then offset."""
    offset = np.asanyarray(offset, dtype=np.float64)
    theta = float(theta)
    if not np.isfinite(theta):
        raise _Repair
    matrix = np.eye(3, dtype=np.float64)
    s, c = np.sin(theta), np.cos(theta)
    matrix[0, :2] = [c, s]
    matrix[1, :2] = [-s, c]
    matrix[:2, 2] = offset
    return matrix


def _planar_to_3d(matrix_2d: np.ndarray) -> np.ndarray:
    """transformations.planar_matrix_to_3D: the 2D transform as one about z."""
    matrix = np.eye(4)
    matrix[:2, 3] = matrix_2d[:2, 2]
    matrix[:2, :2] = matrix_2d[:2, :2]
    return matrix


def _spherical_matrix(theta, phi) -> np.ndarray:
    """transformations.spherical_matrix: euler_matrix(0, phi, theta, 'sxyz')."""
    ai, aj, ak = 0.0, phi, theta
    si, sj, sk = np.sin(ai), np.sin(aj), np.sin(ak)
    ci, cj, ck = np.cos(ai), np.cos(aj), np.cos(ak)
    cc, cs = ci * ck, ci * sk
    sc, ss = si * ck, si * sk
    m = np.eye(4)
    m[0, 0] = cj * ck
    m[0, 1] = sj * sc - cs
    m[0, 2] = sj * cc + ss
    m[1, 0] = cj * sk
    m[1, 1] = sj * ss + cc
    m[1, 2] = sj * cs - sc
    m[2, 0] = -sj
    m[2, 1] = cj * si
    m[2, 2] = cj * ci
    return m


_FLIP = _planar_matrix(theta=np.pi / 2)


def transform_points(points, matrix) -> np.ndarray:
    """transformations.transform_points (with the translation) for (n, 3) points."""
    points = np.asanyarray(points, dtype=np.float64)
    if len(points) == 0:
        return points.copy()
    matrix = np.asanyarray(matrix, dtype=np.float64)
    count, dim = points.shape
    if np.abs(matrix - np.eye(dim + 1)).max() < 1e-8:
        return np.ascontiguousarray(points.copy())
    stack = np.column_stack((points, np.ones(count)))
    return np.dot(matrix, stack.T).T[:, :dim]


def _unitize(vectors: np.ndarray):
    """util.unitize(check_valid=True) of (n, d) rows: (unit rows of the valid ones, valid)."""
    norm = np.sqrt(np.dot(vectors * vectors, [1.0] * vectors.shape[1]))
    valid = norm > _TOL_ZERO
    norm[valid] **= -1
    return (vectors * norm.reshape((-1, 1)))[valid], valid


def _hashable_rows(data: np.ndarray) -> np.ndarray:
    """grouping.hashable_rows of an (n, m <= 4) int64 or float (digits=None) array."""
    if data.dtype.kind == "f":
        data = np.round((data * 10**_MERGE_DIGITS) - 1e-6).astype(np.int64)
    as_int = np.asanyarray(data).astype(np.int64)
    precision = int(np.floor(64 / as_int.shape[1]))
    threshold = (2 ** (precision - 1)) - 1
    if not (as_int.max() < threshold and as_int.min() > -threshold):
        raise _Repair  # trimesh hashes such rows as bytes instead
    hashable = np.zeros(len(as_int), dtype=np.uint64)
    bitbang = (as_int.T + (threshold + 1)).astype(np.uint64)
    for offset, column in enumerate(bitbang):
        np.bitwise_xor(hashable, column << (offset * precision), out=hashable)
    return hashable


def _group_pairs(data: np.ndarray) -> np.ndarray:
    """grouping.group_rows(data, require_count=2): (k, 2) indices of the rows that occur
    exactly twice."""
    hashable = _hashable_rows(data)
    order = hashable.argsort()
    hashable = hashable[order]
    dupe = hashable[1:] != hashable[:-1]
    dupe_idx = np.append(0, np.nonzero(dupe)[0] + 1)
    start_ok = np.diff(np.concatenate((dupe_idx, [len(hashable)]))) == 2
    groups = np.tile(dupe_idx[start_ok].reshape((-1, 1)), 2) + np.arange(2)
    return order[groups]


def _hull(points: np.ndarray):
    """convex.convex_hull(points, repair=True) as trimesh leaves it when it repairs nothing:
    (vertices, faces, face normals)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points, qhull_options=_QHULL_3D)
    except QhullError:
        raise _Repair from None  # trimesh retries with QJ, or fits the plane
    vid = np.sort(hull.vertices)
    mask = np.zeros(len(hull.points), dtype=np.int64)
    mask[vid] = np.arange(len(vid))
    faces = mask[hull.simplices].copy()
    vertices = hull.points[vid].copy()
    tri = vertices[faces]
    edges = tri[:, 1:, :] - tri[:, :2, :]
    crosses = np.cross(edges[:, 0], edges[:, 1])
    normals, valid = _unitize(crosses)
    if not valid.all():
        raise _Repair  # trimesh drops the degenerate faces
    areas = np.sqrt((crosses**2).sum(axis=1)) / 2.0
    centres = vertices[faces].mean(axis=1)
    centroid = np.average(centres, weights=areas, axis=0)
    backwards = np.dot(normals * (centres - centroid), [1.0] * 3) < 0.0
    faces[backwards] = np.fliplr(faces[backwards])
    normals[backwards] *= -1.0
    # Trimesh(process=True) merges vertices 1e-8 apart (none: the order stays), keeps these
    # normals when they match the faces, and fix_normals changes a consistent, outward hull
    # not at all: anything else is trimesh's to repair
    stacked = (vertices * 10**_MERGE_DIGITS).round().astype(np.int64)
    if len(np.unique(stacked, axis=0)) != len(stacked):
        raise _Repair
    if np.ptp(normals) < _TOL_MERGE:
        raise _Repair
    first = vertices[faces[:20]]
    check, ok = _unitize(np.cross(*(first[:, 1:, :] - first[:, :2, :]).transpose(1, 0, 2)))
    compare = np.zeros((len(ok), 3))
    compare[ok] = check
    if not np.allclose(compare, normals[:20]):
        raise _Repair
    edges = faces[:, [0, 1, 1, 2, 2, 0]].reshape((-1, 2))
    groups = _group_pairs(np.sort(edges, axis=1))
    if len(groups) * 2 != len(edges):
        raise _Repair  # not watertight
    opposing = edges[groups].reshape((-1, 4))[:, 1:3].T
    if not np.equal(*opposing).all():
        raise _Repair  # fix_winding would turn faces
    volume = np.einsum("ij,ij->i", vertices[faces[:, 0]],
                       np.cross(vertices[faces[:, 1]], vertices[faces[:, 2]])).sum()
    if not volume > 0.0:
        raise _Repair  # fix_inversion would turn it inside out
    return vertices, faces, normals, edges, groups


def _adjacency(faces: np.ndarray, edges: np.ndarray, groups: np.ndarray):
    """graph.face_adjacency(return_edges=True) from the hull's edges and their pairs."""
    edges_sorted = np.sort(edges, axis=1)
    edges_face = np.tile(np.arange(len(faces)), (3, 1)).T.reshape(-1)
    adjacency = edges_face[groups]
    nondegenerate = adjacency[:, 0] != adjacency[:, 1]
    adjacency = adjacency[nondegenerate]
    adjacency.sort(axis=1)
    return adjacency, edges_sorted[groups[:, 0][nondegenerate]]


def _spherical(normals: np.ndarray) -> np.ndarray:
    """util.vector_to_spherical(util.vector_hemisphere(normals))."""
    negative = normals < -_TOL_ZERO
    zero = np.logical_not(np.logical_or(negative, normals > _TOL_ZERO))
    signs = np.ones(len(normals), dtype=np.float64)
    signs[negative[:, 2]] = -1.0
    signs[np.logical_and(zero[:, 2], negative[:, 1])] = -1.0
    signs[np.logical_and(np.logical_and(zero[:, 2], zero[:, 1]), negative[:, 0])] = -1.0
    oriented = normals * signs.reshape((-1, 1))
    unit, valid = _unitize(oriented)
    unit[np.abs(unit) < _TOL_MERGE] = 0.0
    x, y, z = unit.T
    spherical = np.zeros((len(normals), 2), dtype=np.float64)
    spherical[valid] = np.column_stack((np.arctan2(y, x), np.arccos(z)))
    return spherical


def _unique_directions(spherical: np.ndarray) -> np.ndarray:
    """grouping.unique_rows(spherical, digits=1)[0]: the first row of each group, in hash
    order."""
    as_int = np.round((spherical * 10**1) - 1e-6).astype(np.int64)
    return np.unique(_hashable_rows(as_int), return_index=True)[1]


def _bounds_2d(points: np.ndarray):
    """bounds.oriented_bounds_2D: (3, 3) transform, (2,) rectangle."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        convex = ConvexHull(points, qhull_options=_QHULL_2D)
    except QhullError:
        raise _Repair from None
    hull_edges = convex.points[convex.simplices]
    hull_points = convex.points[convex.vertices]
    edge_vectors = hull_edges[:, 1] - hull_edges[:, 0]
    edge_norm = np.sqrt(np.dot(edge_vectors**2, [1, 1]))
    edge_nonzero = edge_norm > 1e-10
    edge_vectors = edge_vectors[edge_nonzero] / edge_norm[edge_nonzero].reshape((-1, 1))
    perp_vectors = np.fliplr(edge_vectors) * [-1.0, 1.0]
    x = np.dot(edge_vectors, hull_points.T)
    y = np.dot(perp_vectors, hull_points.T)
    bounds = np.column_stack((x.min(axis=1), y.min(axis=1), x.max(axis=1), y.max(axis=1)))
    extents = np.diff(bounds.reshape((-1, 2, 2)), axis=1).reshape((-1, 2))
    area = np.prod(extents, axis=1)
    area_min = area.argmin()
    rectangle = extents[area_min]
    offset = -bounds[area_min][:2] - (rectangle * 0.5)
    theta = np.arctan2(*edge_vectors[area_min][::-1])
    transform = _planar_matrix(offset, theta)
    if rectangle[1] > rectangle[0]:
        transform = np.dot(_FLIP, transform)
        rectangle = rectangle[::-1]
    return transform, rectangle


def _best_direction(vertices, normals, adjacency, hull_edge):
    """The hull direction whose silhouette's rectangle times the height is least."""
    spherical = _spherical(normals)
    unique = _unique_directions(spherical)
    matrices = [_spherical_matrix(*s).T for s in spherical[unique]]
    theta, phi = spherical[unique].T
    directions = np.column_stack((np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi),
                                  np.cos(phi)))
    hull_adj = adjacency.T
    best, min_volume = None, np.inf
    for direction, to_2d in zip(directions, matrices):
        side = np.dot(normals, direction) > -1e-10
        if not side.any():
            continue
        edges = hull_edge[np.bitwise_xor(*side[hull_adj])]
        projected = np.dot(to_2d[:3, :3], vertices.T).T[:, :3]
        edge_vert = projected[:, :2][edges]
        edge_vectors = edge_vert[:, 1, :] - edge_vert[:, 0, :]
        edge_norm = np.sqrt(np.dot(edge_vectors**2, [1, 1]))
        edge_nonzero = edge_norm > 1e-10
        edge_vectors = edge_vectors[edge_nonzero] / edge_norm[edge_nonzero].reshape((-1, 1))
        perp_vectors = np.fliplr(edge_vectors) * [-1.0, 1.0]
        x = np.dot(edge_vectors, edge_vert[:, 0, :2].T)
        y = np.dot(perp_vectors, edge_vert[:, 0, :2].T)
        area = ((x.max(axis=1) - x.min(axis=1)) * (y.max(axis=1) - y.min(axis=1))).min()
        volume = area * np.ptp(projected[:, 2])
        if volume < min_volume:
            min_volume, best = volume, to_2d
    if best is None:
        raise _Repair
    return best


def oriented_frame(points: np.ndarray) -> np.ndarray | None:
    """trimesh.bounds.oriented_bounds(points)[0] (ordered): the (4, 4) transform that puts the
    points' minimum-volume box at the origin, its extents ascending along x, y, z; None where
    trimesh would repair the hull or fit a plane (ask trimesh)."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        return None
    try:
        vertices, faces, normals, edges, groups = _hull(points)
        adjacency, hull_edge = _adjacency(faces, edges, groups)
        min_2d = _best_direction(vertices, normals, adjacency, hull_edge)
        vert_ones = np.column_stack((vertices, np.ones(len(vertices)))).T
        projected = np.dot(min_2d, vert_ones).T[:, :3]
        height = np.ptp(projected[:, 2])
        rotation_2d, box = _bounds_2d(projected[:, :2])
    except _Repair:
        return None
    min_extents = np.append(box, height)
    rotation_2d[:2, 2] = 0.0
    to_origin = np.dot(_planar_to_3d(rotation_2d), min_2d)
    transformed = transform_points(vertices, to_origin)
    box_center = transformed.min(axis=0) + np.ptp(transformed, axis=0) * 0.5
    to_origin[:3, 3] = -box_center
    order = min_extents.argsort()
    flip = np.eye(4)
    flip[:3, :3] = -np.eye(3)[order]
    if not np.isclose(np.linalg.det(flip[:3, :3]), 1.0):
        flip[:3, :3] = np.dot(flip[:3, :3], -np.eye(3))
    return np.dot(flip, to_origin)
