"""The interior grid (MODEL §8) and its nearest-point search (model.nearest): the search against
scipy's cKDTree (the same distances to the bit, the lower index on exact ties), the grid's
distances against a sphere's and a cube's analytic ones, and against the grid built with
cKDTree on real meshes."""

import numpy as np
import numba
import pytest
import trimesh
from scipy.spatial import cKDTree

from burnbake.inputs.mesh import load_mesh
from burnbake.model import interior as I
from burnbake.model.blockgrid import build_block_grid
from burnbake.model.nearest import PointGrid
from burnbake.model.topology import face_blocks


def brute_nearest(points, queries, bound):
    """(distance, index) by testing every point: squared distances summed x, y, z, the lowest
    index among those exactly as near, nothing at or beyond the bound."""
    d = points[None, :, :] - queries[:, None, :]
    d2 = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]
    index = np.argmin(d2, axis=1)  # the first of equal minima
    best = d2[np.arange(len(queries)), index]
    found = best < bound * bound
    return np.where(found, np.sqrt(best), np.inf), np.where(found, index, len(points))


@pytest.mark.parametrize("count", [1, 7, 300, 4000])
@pytest.mark.parametrize("bound", [0.04, 0.3, np.inf])
def test_point_grid_is_ckdtree(count, bound):
    rng = np.random.default_rng(count)
    points = rng.random((count, 3)) * [1.0, 0.5, 2.0]
    queries = rng.random((2000, 3)) * 3.0 - 1.0  # many outside the points' box
    dist, index = PointGrid(points, 0.05).query(queries, bound)
    ref_dist, ref_index = cKDTree(points).query(queries, distance_upper_bound=bound)
    assert np.array_equal(dist, ref_dist)  # to the bit, inf where none is near enough
    assert np.array_equal(index, ref_index)  # random points: no ties
    if np.isfinite(bound) and count >= 300:  # both answers met
        assert np.isinf(dist).any() and np.isfinite(dist).any()


@pytest.mark.parametrize("cell", [0.3, 1.0, 2.5])
def test_point_grid_ties_take_the_lower_index(cell):
    # a lattice listed twice (the second copy first in index order is the later one), queried
    # at half-steps: most queries have several points exactly as near
    lattice = np.stack(np.meshgrid(*[np.arange(6.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    points = np.concatenate([lattice[::-1], lattice])
    queries = np.stack(np.meshgrid(*[np.arange(-1.5, 7.0, 0.5)] * 3, indexing="ij"),
                       -1).reshape(-1, 3)
    for bound in (1.0, 1.5, np.inf):
        dist, index = PointGrid(points, cell).query(queries, bound)
        ref_dist, ref_index = brute_nearest(points, queries, bound)
        assert np.array_equal(dist, ref_dist)
        assert np.array_equal(index, ref_index)
    # bound 1: a query 1 from its nearest point finds nothing (strictly within, as cKDTree)
    dist, _ = PointGrid(points, cell).query(np.array([[0.0, 0.0, -1.0]]), 1.0)
    assert np.isinf(dist[0])


def test_point_grid_empty_and_thread_counts():
    dist, index = PointGrid(np.zeros((0, 3)), 1.0).query(np.ones((3, 3)))
    assert np.isinf(dist).all() and (index == 0).all()
    assert len(PointGrid(np.ones((4, 3)), 1.0).query(np.zeros((0, 3)))[0]) == 0
    rng = np.random.default_rng(3)
    grid = PointGrid(rng.random((5000, 3)), 0.02)
    queries = rng.random((20000, 3))
    before = numba.get_num_threads()
    try:
        answers = []
        for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(threads)
            answers.append(grid.query(queries, 0.05))
    finally:
        numba.set_num_threads(before)
    for dist, index in answers[1:]:
        assert np.array_equal(dist, answers[0][0]) and np.array_equal(index, answers[0][1])


def _interior(rest, faces, resolution=I.RESOLUTION):
    grid = build_block_grid(rest, (4, 4, 4))
    return I.build_interior(rest, faces, face_blocks(rest, faces, grid), grid, resolution), grid


def _centres(interior):
    dims = interior.dims.astype(np.int64)
    origin = -interior.to_voxel[:, 3] * interior.h
    ijk = np.stack(np.unravel_index(np.arange(int(np.prod(dims))), tuple(dims)), -1)
    return origin + (ijk + 0.5) * interior.h


@pytest.mark.parametrize("shape", ["sphere", "cube"])
def test_interior_distances_are_the_shapes(shape):
    if shape == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=4)
        exact = lambda c: np.linalg.norm(c, axis=1) - 1.0  # noqa: E731
        chord = 1.0 - np.cos(np.radians(3.0))  # the icosphere's facets lie inside by ≤ this
    else:
        mesh = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
        def exact(c):
            q = np.abs(c) - 1.0
            return (np.linalg.norm(np.maximum(q, 0.0), axis=1)
                    + np.minimum(np.max(q, axis=1), 0.0))
        chord = 0.0
    # turned off the axes: a ray along one that runs exactly through an edge of the mesh can
    # count its two faces twice or not at all (the icosphere has edges in the axis planes)
    turn = trimesh.transformations.euler_matrix(0.3, 0.5, 0.7)[:3, :3]
    rest = np.asarray(mesh.vertices, np.float64) @ turn.T
    faces = np.asarray(mesh.faces, np.int32)
    interior, _ = _interior(rest, faces, 24)
    h, band = interior.h, I.BAND * interior.h
    sdf, truth = interior.sdf.astype(np.float64), exact(_centres(interior) @ turn)
    near = np.abs(truth) < band - h  # surely within the band: an exact-ish distance there
    assert near.sum() > 1000
    # the nearest sample is at most about half a voxel's lattice step off the nearest point
    # (a lattice triangle's circumradius: at most h / √3)
    assert np.abs(sdf[near] - truth[near]).max() <= h / np.sqrt(3.0) + chord
    assert np.all(np.sign(sdf[np.abs(truth) > h]) == np.sign(truth[np.abs(truth) > h]))
    far = np.abs(truth) > band + h
    assert np.array_equal(np.abs(sdf[far]), np.full(far.sum(), band, np.float32))


def _interior_by_ckdtree(rest, faces, interior, grid):
    """The voxel arrays as the interior made them with scipy's cKDTree (before model.nearest),
    and each close voxel's nearest sample by it."""
    h, dims = interior.h, interior.dims.astype(np.int64)
    centres = _centres(interior)
    pts, _, owner = I.surface_samples(rest, faces, h)
    dist, near = cKDTree(pts).query(centres, distance_upper_bound=I.BAND * h)
    close = np.isfinite(dist)
    fb = face_blocks(rest, faces, grid)
    block = np.full(len(centres), -1, np.int64)
    block[close] = fb[owner[near[close]]]
    vertex = np.full(len(centres), -1, np.int64)
    _, vertex[close] = cKDTree(rest).query(centres[close])
    assert tuple(dims) == tuple(interior.dims)
    return dist, close, block, vertex, pts, owner, centres, fb


@pytest.mark.parametrize("path", ["tests/data/rabbit.obj", "tests/data/torus.STL",
                                  "examples/crate.obj"])
def test_interior_matches_the_ckdtree_grid(path):
    mesh = load_mesh(path)
    rest, faces = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int32)
    interior, grid = _interior(rest, faces)
    dist, close, block, vertex, pts, owner, centres, fb = _interior_by_ckdtree(
        rest, faces, interior, grid)
    # the distances: the same to the bit (float32 of the same float64)
    assert np.array_equal(np.abs(interior.sdf[close]), dist[close].astype(np.float32))
    assert (np.abs(interior.sdf[~close]) == np.float32(I.BAND * interior.h)).all()
    # the blocks: the same but where two samples (a shared edge's, twice) are exactly as near;
    # there the lower-index sample's face's block
    ours = interior.voxel_block.astype(np.int64)
    differ = np.flatnonzero(close & (ours != block))
    assert len(differ) < 0.2 * close.sum()
    if len(differ):
        d_ours, i_ours = PointGrid(pts, interior.h).query(centres[differ], I.BAND * interior.h)
        assert np.array_equal(d_ours, dist[differ])
        assert np.array_equal(ours[differ], fb[owner[i_ours]])
        # every sample within the distance (and a hair): the lowest index of the nearest
        around = cKDTree(pts).query_ball_point(centres[differ], dist[differ] * (1 + 1e-9))
        for i, c, candidates in zip(i_ours, centres[differ], around):
            _, lowest = brute_nearest(pts[np.sort(candidates)], c[None], np.inf)
            assert i == np.sort(candidates)[lowest[0]]
    # the nearest vertex: the same, ties aside (none on these meshes but the crate's corners)
    vdiff = np.flatnonzero(interior.voxel_vertex.astype(np.int64) != vertex)
    for k in vdiff:
        a, b = rest[interior.voxel_vertex[k]] - centres[k], rest[vertex[k]] - centres[k]
        assert a @ a == pytest.approx(b @ b, rel=1e-12) and interior.voxel_vertex[k] < vertex[k]


def test_interior_of_a_flat_sheet_and_coincident_points():
    # a square of zero thickness: the points span nothing along z (one cell that way)
    rest = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    interior, _ = _interior(rest, faces, 12)
    centres = _centres(interior)
    h = interior.h
    over = (np.abs(centres[:, 2]) < I.BAND * h - h) & (centres[:, :2] > h).all(1) & (
        centres[:, :2] < 1 - h).all(1)
    # above the sheet's middle the distance is the height (no inside: a sheet holds none)
    assert over.any()
    np.testing.assert_allclose(interior.sdf[over], np.abs(centres[over, 2]), atol=0.6 * h)
    assert (interior.voxel_vertex[over] >= 0).all()
    # every point at one place: the lowest index answers, at its distance
    same = np.repeat([[0.5, 0.5, 0.5]], 5, axis=0)
    dist, index = PointGrid(same, 0.1).query(np.array([[0.5, 0.5, 1.5], [9.0, 0.5, 0.5]]))
    assert np.array_equal(index, [0, 0]) and np.allclose(dist, [1.0, 8.5])
