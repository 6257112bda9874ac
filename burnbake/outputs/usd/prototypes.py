"""The particle prototypes: low-poly Mesh prims a PointInstancer copies (MODEL §8).

Meshes rather than implicit spheres, so importers that bind materials only to Mesh prototypes
(Blender's) shade them, and a flame can be shaped like one: taller than wide, its instances
scaled and turned onto their velocity by the instancer (particles.particle_frame).
"""

from __future__ import annotations

import math

import numpy as np
from pxr import Sdf, Usd, UsdGeom, Vt

# The flame stands along +Y from FLAME_BASE to FLAME_BASE + 1, widest (diameter 1) low down:
# the particle sits at its hot lower part and the tongue licks up above it.
FLAME_BASE = -0.3
FLAME_RINGS = (0.06, 0.16, 0.28, 0.42, 0.56, 0.70, 0.83, 0.93)
FLAME_SEGMENTS = 8
# the puff: a sphere of diameter 1, an icosahedron split once (42 points, 80 triangles)
PUFF_SPLITS = 1


def _radius(s: float) -> float:
    """The flame's profile at height fraction s ∈ [0, 1]: a teardrop, radius 0.5 at its widest."""
    return math.sqrt(s) * (1.0 - s) ** 1.3


def _smooth_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    p = points[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    out = np.zeros_like(points)
    for c in range(3):
        np.add.at(out, faces[:, c], n)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)


def flame_geometry() -> tuple[np.ndarray, np.ndarray]:
    """(points (P, 3) float64, faces (T, 3) int32) of the flame: a lathe of the teardrop
    profile, FLAME_SEGMENTS around, poles at the base and the tip, outward winding."""
    peak = max(_radius(s) for s in np.linspace(0, 1, 201))
    angles = 2 * math.pi * np.arange(FLAME_SEGMENTS) / FLAME_SEGMENTS
    pts = [(0.0, FLAME_BASE, 0.0)]
    for s in FLAME_RINGS:
        r = 0.5 * _radius(s) / peak
        pts += [(r * math.cos(a), FLAME_BASE + s, -r * math.sin(a)) for a in angles]
    pts.append((0.0, FLAME_BASE + 1.0, 0.0))
    k, rings = FLAME_SEGMENTS, len(FLAME_RINGS)
    tip = 1 + rings * k
    faces = []
    for i in range(k):
        j = (i + 1) % k
        faces.append((0, 1 + j, 1 + i))  # the base cap, looking down
        for r in range(rings - 1):
            a, b = 1 + r * k + i, 1 + r * k + j
            faces += [(a, b, b + k), (a, b + k, a + k)]
        faces.append((1 + (rings - 1) * k + i, 1 + (rings - 1) * k + j, tip))
    return np.asarray(pts, np.float64), np.asarray(faces, np.int32)


# trimesh.creation.icosahedron's corners and faces, as trimesh ships them (its resources)
_ICO_A, _ICO_B = 0.5257311121191336, 0.85065080835204
_ICOSAHEDRON = np.array(
    [[-_ICO_A, _ICO_B, 0.0], [_ICO_A, _ICO_B, 0.0], [-_ICO_A, -_ICO_B, 0.0],
     [_ICO_A, -_ICO_B, 0.0],
     [0.0, -_ICO_A, _ICO_B], [0.0, _ICO_A, _ICO_B], [0.0, -_ICO_A, -_ICO_B], [0.0, _ICO_A, -_ICO_B],
     [_ICO_B, 0.0, -_ICO_A], [_ICO_B, 0.0, _ICO_A], [-_ICO_B, 0.0, -_ICO_A], [-_ICO_B, 0.0, _ICO_A]])
_ICOSAHEDRON_FACES = np.array(
    [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
     [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
     [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], np.int64)


def _split(vertices: np.ndarray, faces: np.ndarray):
    """Each triangle into four at its edges' midpoints, numbered as trimesh.remesh.subdivide
    numbers them (its edges in the order of grouping.unique_rows' hash: the second index
    in the high 32 bits)."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape((-1, 2)), axis=1)
    key = ((edges[:, 1] + 2**31).astype(np.uint64) << np.uint64(32)) ^ (
        edges[:, 0] + 2**31).astype(np.uint64)
    _, unique, inverse = np.unique(key, return_index=True, return_inverse=True)
    mid = vertices[edges[unique]].mean(axis=1)
    m = inverse.reshape((-1, 3)) + len(vertices)
    split = np.column_stack([faces[:, 0], m[:, 0], m[:, 2], m[:, 0], faces[:, 1], m[:, 1],
                             m[:, 2], m[:, 1], faces[:, 2], m[:, 0], m[:, 1], m[:, 2]])
    return np.vstack((vertices, mid)), split.reshape((-1, 3))


def puff_geometry() -> tuple[np.ndarray, np.ndarray]:
    """(points, faces) of the puff: a low-poly sphere of diameter 1, the points of
    trimesh.creation.icosphere(PUFF_SPLITS, radius=0.5) to the last bit (without importing
    trimesh: a third of a short bake's start)."""
    radius = 0.5
    points, faces = _ICOSAHEDRON.copy(), _ICOSAHEDRON_FACES
    for _ in range(PUFF_SPLITS):
        points, faces = _split(points, faces)
        scalar = np.sqrt(np.dot(points**2, [1, 1, 1]))
        unit = points / scalar.reshape((-1, 1))
        points += unit * (radius - scalar).reshape((-1, 1))
    return np.asarray(points, np.float64), np.asarray(faces, np.int32)


def _mesh(stage: Usd.Stage, path: Sdf.Path, points, faces) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(faces)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(faces.reshape(-1).tolist()))
    normals = _smooth_normals(points, faces).astype(np.float32)
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(normals))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
    mesh.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(
        np.stack([points.min(axis=0), points.max(axis=0)]).astype(np.float32)))
    return mesh


def flame_mesh(stage: Usd.Stage, path: Sdf.Path) -> UsdGeom.Mesh:
    """The flame prototype (flame_geometry): scales are (width, height, width)."""
    return _mesh(stage, path, *flame_geometry())


def puff_mesh(stage: Usd.Stage, path: Sdf.Path) -> UsdGeom.Mesh:
    """The smoke puff prototype (puff_geometry): scales are diameters."""
    return _mesh(stage, path, *puff_geometry())
