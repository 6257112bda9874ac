"""The block grid's frame and the puff without trimesh (model/obb.py, outputs/usd/prototypes.py)
against trimesh's own answers: equal to the last bit, or trimesh asked where it would repair."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from burnbake.model import blockgrid, obb
from burnbake.outputs.usd import prototypes

REPO = Path(__file__).resolve().parent.parent
MESHES = sorted((REPO / "tests" / "data").glob("*.*")) + sorted((REPO / "examples").glob("*.obj"))
MESHES = [p for p in MESHES if p.suffix.lower() in (".obj", ".ply", ".stl", ".glb")]


def hull_sample(rest: np.ndarray, monkeypatch) -> np.ndarray:
    """The points blockgrid._obb_frame fits (its strided hull sample), caught on their way."""
    seen = []
    real = obb.oriented_frame
    with monkeypatch.context() as patch:
        patch.setattr(obb, "oriented_frame", lambda points: seen.append(points) or real(points))
        blockgrid._obb_frame(rest)
    return seen[0]


def point_sets():
    rng = np.random.default_rng(0)
    sets = {}
    for i in range(40):
        n = int(rng.integers(4, 300))
        points = rng.normal(size=(n, 3)) * rng.uniform(0.1, 5, 3)
        if i % 4 == 1:  # a turned cube's worth of uniform points
            points = rng.uniform(-1, 1, (n, 3)) @ trimesh.transformations.random_rotation_matrix(
                rng.random(3))[:3, :3].T
        elif i % 4 == 2:  # a coarse lattice: many coplanar hull points, ties among directions
            points = np.round(points, 1)
        elif i % 4 == 3:  # nearly flat
            points = points * [1, 1, 1e-3]
        sets[f"random{i}"] = points
    sets["lattice"] = np.array(np.meshgrid(*[np.arange(4.0)] * 3)).reshape(3, -1).T
    sets["doubled"] = np.repeat(rng.normal(size=(30, 3)), 2, axis=0)
    sets["tetrahedron"] = np.eye(4)[:, :3]
    for name, mesh in {"sphere": trimesh.creation.icosphere(3), "box": trimesh.creation.box(),
                       "torus": trimesh.creation.torus(1, 0.3),
                       "cylinder": trimesh.creation.cylinder(0.5, 2)}.items():
        sets[name] = np.asarray(mesh.vertices)
    return sets


@pytest.mark.parametrize("name, points", sorted(point_sets().items()))
def test_the_frame_is_trimeshs_to_the_last_bit(name, points):
    mine = obb.oriented_frame(points)
    theirs, _ = trimesh.bounds.oriented_bounds(points)
    assert mine is not None  # none of these needs trimesh's repairs
    assert np.array_equal(mine, theirs)


@pytest.mark.parametrize("path", MESHES, ids=lambda p: p.name)
def test_each_meshs_block_frame_is_trimeshs(path, monkeypatch):
    """What a bake fits: the mesh's strided hull sample (blockgrid._obb_frame)."""
    rest = np.asarray(trimesh.load(str(path), force="mesh", process=False).vertices, np.float64)
    points = hull_sample(rest, monkeypatch)
    mine = obb.oriented_frame(points)
    assert mine is not None and np.array_equal(mine, trimesh.bounds.oriented_bounds(points)[0])
    assert np.array_equal(blockgrid._obb_frame(rest), mine)


def test_a_flat_point_set_is_left_to_trimesh():
    """qhull refuses a plane: trimesh fits it in 2D, and the block grid gets its answer."""
    rng = np.random.default_rng(3)
    flat = rng.normal(size=(50, 3)) * [1, 1, 0]
    assert obb.oriented_frame(flat) is None
    assert np.array_equal(blockgrid._obb_frame(flat), trimesh.bounds.oriented_bounds(flat)[0])


def test_transform_points_is_trimeshs():
    rng = np.random.default_rng(5)
    points = rng.normal(size=(100, 3))
    matrix = trimesh.transformations.random_rotation_matrix(rng.random(3))
    matrix[:3, 3] = [1, -2, 3]
    for m in (matrix, np.eye(4), np.eye(4) + 1e-10):
        assert np.array_equal(obb.transform_points(points, m),
                              trimesh.transformations.transform_points(points, m))


@pytest.mark.parametrize("splits", [1, 2, 3])
def test_the_puff_is_trimeshs_icosphere(monkeypatch, splits):
    monkeypatch.setattr(prototypes, "PUFF_SPLITS", splits)
    points, faces = prototypes.puff_geometry()
    sphere = trimesh.creation.icosphere(subdivisions=splits, radius=0.5)
    assert np.array_equal(points, sphere.vertices) and np.array_equal(faces, sphere.faces)
    assert faces.dtype == np.int32 and len(points) == 10 * 4**splits + 2
