"""The preparation's small helpers against the library calls they stand in for: cross_rows
against np.cross (the same numbers), corner_components against scipy's connected_components
(the same pieces), and smoothing groups on a box and on two boxes pinched at a corner."""

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from burnbake.base.vectors import cross_rows, face_cross
from burnbake.model.topology import corner_components, smoothing_groups


def test_cross_rows_is_np_cross_to_the_bit():
    rng = np.random.default_rng(0)
    for dtype in (np.float64, np.float32):
        a = (rng.normal(size=(5000, 3)) * 10.0 ** rng.integers(-8, 8, (5000, 1))).astype(dtype)
        b = (rng.normal(size=(5000, 3)) * 10.0 ** rng.integers(-8, 8, (5000, 1))).astype(dtype)
        out = cross_rows(a, b)
        assert out.dtype == np.cross(a, b).dtype and np.array_equal(out, np.cross(a, b))
    mesh = trimesh.creation.icosphere(2)
    p, f = mesh.vertices, mesh.faces
    assert np.array_equal(face_cross(p, f), np.cross(p[f[:, 1]] - p[f[:, 0]],
                                                     p[f[:, 2]] - p[f[:, 0]]))


def _same_partition(a, b):
    # a's pieces and b's map one to one
    pairs = np.unique(np.stack([a, b], 1), axis=0)
    return len(pairs) == len(np.unique(a)) == len(np.unique(b))


def test_corner_components_are_scipys_pieces():
    rng = np.random.default_rng(1)
    for count, edges in ((1, 0), (10, 0), (50, 30), (2000, 1500), (2000, 6000)):
        rows = rng.integers(0, count, edges)
        cols = rng.integers(0, count, edges)
        label = corner_components(count, rows.astype(np.int64), cols.astype(np.int64))
        graph = coo_matrix((np.ones(edges, np.int8), (rows, cols)), shape=(count, count))
        pieces, ref = connected_components(graph, directed=False)
        assert _same_partition(label, ref) and label.max() + 1 == pieces
        # numbered by each piece's lowest node
        first = [np.flatnonzero(label == k)[0] for k in range(pieces)]
        assert np.all(np.diff(first) > 0)


def test_smoothing_groups_split_at_creases_and_a_pinched_vertex():
    box = trimesh.creation.box()
    corner_group, group_vertex = smoothing_groups(box.vertices, box.faces, 30.0)
    # every cube corner meets three faces at right angles: three groups a vertex
    assert len(group_vertex) == 3 * len(box.vertices)
    assert np.array_equal(np.bincount(group_vertex), np.full(len(box.vertices), 3))
    # two boxes sharing only a corner: that vertex has two groups even when all is smooth
    tet = trimesh.creation.box()
    v = np.r_[tet.vertices, tet.vertices + [1.0, 1.0, 1.0]]
    f = np.r_[tet.faces, tet.faces + len(tet.vertices)]
    # weld the second copy's (-½, -½, -½) onto the first's (½, ½, ½)
    far = int(np.argmin(np.abs(tet.vertices - 0.5).sum(1)))
    near = int(np.argmin(np.abs(tet.vertices + 0.5).sum(1))) + len(tet.vertices)
    f[f == near] = far
    corner_group, group_vertex = smoothing_groups(v, f, 179.0)
    assert np.sum(group_vertex == far) == 2
