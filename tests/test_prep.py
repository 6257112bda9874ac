"""The preparation's small helpers against the library calls they stand in for: cross_rows
against np.cross (the same numbers), and smoothing groups on a box and on two boxes pinched at
a corner."""

import numpy as np
import trimesh

from burnbake.base.vectors import cross_rows, face_cross
from burnbake.model.topology import smoothing_groups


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
