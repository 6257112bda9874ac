"""Mesh preparation (MODEL §1): loading, flattening, welding, cleaning, refinement, refusals."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import trimesh

from burnbake.base import config
from burnbake.base.errors import InputError
from burnbake.inputs.mesh import (
    RestMesh,
    bbox_diagonal,
    count_pieces,
    drop_degenerate,
    face_components,
    faces_named,
    from_arrays,
    load_mesh,
    mesh_edges,
    refine,
    weld,
)

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"

# file (tests/data) -> (vertices, faces) after welding and cleaning, as this trimesh loads them
SHARED = {
    "Duck.glb": (2108, 4212),
    "CesiumMilkTruck.glb": (1840, 3624),
    "rabbit.obj": (644, 1252),
    "torus.STL": (4350, 8700),  # STL: 3 vertices per face until welded
}


def model(name: str) -> Path:
    from conftest import MODELS as shipped  # tests/data (conftest)

    return shipped / name


@pytest.fixture(scope="module")
def loaded():
    """Each shared model loaded once for the module (loading is the slow part)."""
    cache: dict[str, RestMesh] = {}

    def get(name: str) -> RestMesh:
        if name not in cache:
            cache[name] = load_mesh(model(name))
        return cache[name]

    return get


def signed_volume(vertices, faces) -> float:
    """Sum of origin tetrahedra: the orientation-sensitive volume of a closed surface."""
    t = np.asarray(vertices)[np.asarray(faces)]
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


def total_area(vertices, faces) -> float:
    t = np.asarray(vertices)[np.asarray(faces)]
    return float(0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum())


def edge_lengths(mesh: RestMesh) -> np.ndarray:
    e = mesh_edges(mesh.faces)
    return np.linalg.norm(mesh.vertices[e[:, 1]] - mesh.vertices[e[:, 0]], axis=1)


def edge_use(faces) -> np.ndarray:
    """How many faces use each unique edge (2 everywhere on a closed manifold)."""
    f = np.asarray(faces, dtype=np.int64)
    directed = np.sort(np.stack([f, np.roll(f, -1, axis=1)], axis=-1).reshape(-1, 2), axis=1)
    return np.unique(directed, axis=0, return_counts=True)[1]


def directed_edges_unique(faces) -> bool:
    """Consistent winding: no directed edge appears twice (neighbours traverse it oppositely)."""
    f = np.asarray(faces, dtype=np.int64)
    directed = np.stack([f, np.roll(f, -1, axis=1)], axis=-1).reshape(-1, 2)
    return len(np.unique(directed, axis=0)) == len(directed)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ---------------------------------------------------------------------------------------------
# the shared models


@pytest.mark.parametrize("name", sorted(SHARED))
def test_shared_models_load_clean(loaded, name):
    m = loaded(name)
    assert (len(m.vertices), len(m.faces)) == SHARED[name]
    assert m.vertices.dtype == np.float64 and m.vertices.flags.c_contiguous
    assert m.faces.dtype == np.int32 and m.faces.flags.c_contiguous
    assert np.isfinite(m.vertices).all()
    assert m.faces.min() == 0 and m.faces.max() == len(m.vertices) - 1
    assert len(np.unique(m.faces)) == len(m.vertices)  # no unused vertices
    assert drop_degenerate(m.vertices, m.faces).all()  # nothing left to drop
    assert m.face_group.shape == (len(m.faces),) and m.face_group.dtype == np.int32
    assert m.face_group.max() < len(m.group_names) == len(m.group_aliases)
    assert len(set(m.group_names)) == len(m.group_names)
    assert m.source == name
    assert m.diagonal > 0 and m.pieces >= 1
    if m.face_uv is not None:
        assert m.face_uv.shape == (len(m.faces), 3, 2) and m.face_uv.dtype == np.float32


def test_chair_welds_its_split_seams(chair_path):
    from conftest import CHAIR_BOXES

    m = load_mesh(chair_path)
    boxes = len(CHAIR_BOXES)
    # as exported: every side of every box is its own piece (its own four vertices)
    assert m.pieces_before_weld == 6 * boxes
    scene = trimesh.load(chair_path, force="scene", process=False)
    raw = trimesh.util.concatenate(list(scene.geometry.values()))
    # counting only manifold edges also parts each side's two triangles: their diagonal is used
    # by four faces (the triangles and their reversed twins), so a side is two pieces
    assert count_pieces(raw.faces, manifold_only=True) == 2 * 6 * boxes
    # welded: one closed box per object, 8 corners and 12 triangles (the reversed twins dropped)
    assert (m.pieces, len(m.vertices), len(m.faces)) == (boxes, 8 * boxes, 12 * boxes)
    assert (edge_use(m.faces) == 2).all() and directed_edges_unique(m.faces)
    volume = sum(np.prod(np.subtract(hi, lo)) for _, lo, hi in CHAIR_BOXES)
    assert signed_volume(m.vertices, m.faces) == pytest.approx(volume)  # wound outward
    labels = face_components(m.faces)
    for k in range(boxes):
        assert len(np.unique(m.face_group[labels == k])) == 1  # a piece is one object
    assert sorted(m.group_names) == sorted(name for name, _, _ in CHAIR_BOXES)
    # Seams survive as face-varying UVs: some welded vertices carry different UVs per corner.
    corner_uv = m.face_uv.reshape(-1, 2)
    corner_vertex = m.faces.ravel()
    uv_per_vertex = np.unique(np.c_[corner_vertex, corner_uv], axis=0)
    assert len(uv_per_vertex) > len(m.vertices)


def test_milk_truck_is_assembled_with_node_transforms(loaded):
    m = loaded("CesiumMilkTruck.glb")
    scene = trimesh.load(model("CesiumMilkTruck.glb"), force="scene")
    expected = scene.to_geometry().bounds  # trimesh's own flattening (was dump(concatenate=True))
    np.testing.assert_allclose([m.vertices.min(0), m.vertices.max(0)], expected, atol=1e-9)
    # Two instances of one wheel geometry, each moved by its own node: centres 2.8 apart in x.
    assert {"Wheels@2", "Wheels@4"} <= set(m.group_names)
    wheels = faces_named(m, "Wheels")
    assert wheels.sum() == 2 * 768 and (faces_named(m, "wheels") == wheels).all()
    centres = [
        m.vertices[m.faces[faces_named(m, g)]].reshape(-1, 3).mean(0) for g in ("2", "4")
    ]
    assert abs(centres[1][0] - centres[0][0]) == pytest.approx(2.785, abs=0.01)
    assert faces_named(m, "glass").sum() == 56
    # Glass has no UVs while the body has: its faces get zeros, the body's are real.
    assert np.all(m.face_uv[faces_named(m, "glass")] == 0.0)
    assert m.face_uv[faces_named(m, "truck")].max() > 0.5
    assert directed_edges_unique(m.faces)  # mirrored/moved nodes keep the winding


def test_duck_has_face_varying_uvs_and_its_node_scale(loaded):
    m = loaded("Duck.glb")
    assert m.face_uv.shape == (len(m.faces), 3, 2) and m.face_uv.dtype == np.float32
    assert 0.0 <= m.face_uv.min() and m.face_uv.max() <= 1.0
    assert np.ptp(m.face_uv, axis=(0, 1)).min() > 0.5  # a real atlas, not a constant
    # The duck's node scales it by 0.01: the raw geometry is ~250 units across.
    assert m.diagonal == pytest.approx(2.538, abs=0.01)
    assert m.group_names == ("LOD3spShape",) and "blinn3-fx" in m.group_aliases[0]
    assert m.pieces == 1 and m.pieces_before_weld == 10


def test_rabbit_objects_are_groups_and_z_up_changes_nothing(loaded):
    m = loaded("rabbit.obj")
    assert len(m.group_names) == 9 and "sphere1" in m.group_names
    assert np.bincount(m.face_group).sum() == len(m.faces)
    z = load_mesh(model("torus.STL"), up_axis="Z")
    np.testing.assert_array_equal(z.vertices, loaded("torus.STL").vertices)
    assert z.pieces_before_weld == 8700 and z.pieces == 1
    assert edge_use(z.faces).tolist() == [2] * len(mesh_edges(z.faces))


def test_refine_rabbit_conforms_and_keeps_the_surface(loaded):
    m = loaded("rabbit.obj")
    max_edge = 0.03 * m.diagonal
    r = refine(m, max_edge)
    assert edge_lengths(m).max() > max_edge  # it had work to do
    assert edge_lengths(r).max() <= max_edge
    assert len(r.faces) > 4 * len(m.faces)
    assert np.all(edge_use(r.faces) == 2)  # was watertight, still is: no T-junction cracks
    assert directed_edges_unique(r.faces)
    v0, v1 = signed_volume(m.vertices, m.faces), signed_volume(r.vertices, r.faces)
    assert np.sign(v1) == np.sign(v0) and v1 == pytest.approx(v0, rel=1e-12)
    area = total_area(m.vertices, m.faces)
    assert total_area(r.vertices, r.faces) == pytest.approx(area, rel=1e-12)
    assert r.pieces == m.pieces and count_pieces(r.faces) == m.pieces
    assert r.faces.dtype == np.int32 and r.vertices.dtype == np.float64
    assert r.face_group.shape == (len(r.faces),)
    assert np.bincount(r.face_group).min() > 0  # every rabbit part still has faces


def test_refine_duck_carries_uvs_per_corner(loaded):
    m = loaded("Duck.glb")
    r = refine(m, 0.05 * m.diagonal)
    assert r.face_uv.shape == (len(r.faces), 3, 2)
    assert 0.0 <= r.face_uv.min() and r.face_uv.max() <= 1.0  # midpoints of in-range UVs


# ---------------------------------------------------------------------------------------------
# weld and clean


def test_weld_merges_within_tolerance_only():
    tol = 1e-3
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    near = tri + [0.5 * tol, 0, 0]  # every vertex within tolerance of its twin
    far = tri + [0, 0, 10 * tol]  # ten tolerances away: must stay apart
    vertices = np.concatenate([tri, near, far])
    faces = np.arange(9).reshape(3, 3)
    v, f = weld(vertices, faces, tol)
    assert len(v) == 6
    np.testing.assert_array_equal(f[0], f[1])  # the near copy now uses the same vertices
    assert len(set(f[2]) & set(f[0])) == 0
    np.testing.assert_array_equal(v[:3], tri)  # clusters keep their first member's position
    assert f.dtype == np.int32 and v.dtype == np.float64


def test_load_welds_near_coincident_vertices_and_keeps_the_first_colour(tmp_path):
    # Two quads' worth of triangles sharing an edge, the shared edge's vertices duplicated
    # 1e-9 apart (D = sqrt(5), tolerance ~2.2e-6): one piece after the weld.
    vertices = np.array(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1 + 1e-9, 0, 0], [2, 0, 0], [1, 1 + 1e-9, 0]], float
    )
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    colors = np.array(
        [[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 255], [9, 9, 9, 255], [255] * 4, [1] * 4],
        np.uint8,
    )
    mesh = trimesh.Trimesh(vertices, faces, vertex_colors=colors, process=False)
    path = tmp_path / "two.ply"
    mesh.export(path)
    m = load_mesh(path)
    assert m.pieces_before_weld == 2 and m.pieces == 1
    assert len(m.vertices) == 4
    assert m.vertex_color.shape == (4, 4) and m.vertex_color.dtype == np.float32
    np.testing.assert_allclose(m.vertex_color[1], [0, 1, 0, 1])  # vertex 1's, not vertex 3's
    assert 0.0 <= m.vertex_color.min() and m.vertex_color.max() <= 1.0


def test_drop_degenerate_and_duplicates():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [1, 1, 1]], float)
    faces = np.array(
        [
            [0, 1, 2],  # kept
            [0, 0, 2],  # repeated index
            [0, 1, 3],  # collinear: zero area
            [2, 1, 0],  # same vertex set as face 0, other winding: duplicate
            [1, 2, 0],  # same set, same winding: duplicate
            [1, 4, 2],  # kept
            [4, 1, 2],  # duplicate of the previous (a rotation of it reversed)
        ]
    )
    np.testing.assert_array_equal(drop_degenerate(v, faces), [1, 0, 0, 0, 0, 1, 0])
    m = from_arrays(v, faces)
    assert len(m.faces) == 2 and len(m.vertices) == 4  # vertex 3 was only used by a dropped face
    # the first of the duplicates is the one kept (its winding then follows the orientation)
    assert sorted(m.faces[0]) == [0, 1, 2]


def test_box_helpers():
    box = trimesh.creation.box()
    edges = mesh_edges(box.faces)
    assert edges.shape == (18, 2) and edges.dtype == np.int32
    assert np.all(edges[:, 0] < edges[:, 1])
    assert bbox_diagonal(box.vertices) == pytest.approx(np.sqrt(3))
    assert bbox_diagonal(np.zeros((0, 3))) == 0.0
    two = np.concatenate([box.faces, box.faces + 8])
    assert count_pieces(two) == 2
    # Touching at one vertex only is still two pieces (pieces join along edges).
    assert count_pieces(np.array([[0, 1, 2], [2, 3, 4]])) == 2


# ---------------------------------------------------------------------------------------------
# refine


def equilateral(side=1.0) -> RestMesh:
    v = np.array([[0, 0, 0], [side, 0, 0], [side / 2, side * np.sqrt(3) / 2, 0]])
    uv = np.array([[[0, 0], [1, 0], [0.5, 1]]], np.float32)
    return from_arrays(v, [[0, 1, 2]], face_uv=uv)


@pytest.mark.parametrize("levels", [1, 2, 3])
def test_refine_single_triangle_analytic(levels):
    m = equilateral()
    # The halved lengths after `levels` splits, plus rounding slack (a float half-edge may be
    # 0.25 + 1 ulp).
    max_edge = 0.5**levels * (1 + 1e-9)
    r = refine(m, max_edge)
    assert len(r.faces) == 4**levels  # every split is the 1-to-4 pattern
    assert edge_lengths(r).max() <= max_edge
    assert total_area(r.vertices, r.faces) == pytest.approx(np.sqrt(3) / 4, rel=1e-12)
    n = 2**levels  # a triangular lattice of n + 1 points a side
    assert len(r.vertices) == (n + 1) * (n + 2) // 2
    normals = np.cross(
        r.vertices[r.faces[:, 1]] - r.vertices[r.faces[:, 0]],
        r.vertices[r.faces[:, 2]] - r.vertices[r.faces[:, 0]],
    )
    assert np.all(normals[:, 2] > 0)  # counter-clockwise, like the original


def test_refine_uvs_interpolate_linearly():
    m = equilateral()
    r = refine(m, 0.2)
    # UVs are an affine function of position on one triangle: every refined corner must match it.
    a, b, c = m.vertices
    uv_a, uv_b, uv_c = m.face_uv[0].astype(np.float64)
    basis = np.linalg.lstsq(np.c_[b - a, c - a][:2], np.eye(2), rcond=None)[0]
    corners = r.vertices[r.faces][..., :2] - a[:2]
    bary = corners @ basis.T  # (F, 3, 2) weights of b and c
    expected = uv_a + bary[..., :1] * (uv_b - uv_a) + bary[..., 1:] * (uv_c - uv_a)
    np.testing.assert_allclose(r.face_uv, expected, atol=1e-6)
    # First split: a new vertex's UV is the mean of its edge's endpoints.
    once = refine(m, 0.9)
    mid_ab = np.flatnonzero(np.all(np.isclose(once.vertices, (a + b) / 2), axis=1))[0]
    uv_at = once.face_uv[once.faces == mid_ab]
    np.testing.assert_allclose(uv_at, np.broadcast_to((uv_a + uv_b) / 2, uv_at.shape), atol=1e-7)


def test_refine_keeps_uv_seams_and_interpolates_colours():
    # Two triangles sharing edge 1-2 whose UVs disagree across it (a seam).
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    faces = np.array([[0, 1, 2], [1, 3, 2]])
    uv = np.array([[[0, 0], [1, 0], [0, 1]], [[5, 5], [6, 6], [7, 7]]], np.float32)
    color = np.array([[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1], [1, 1, 1, 1]], np.float32)
    m = from_arrays(v, faces, face_uv=uv, vertex_color=color, face_group=[0, 1],
                    group_names=("left", "right"))
    r = refine(m, 1.2)  # only the 1.414 diagonal splits
    assert len(r.faces) == 4 and len(r.vertices) == 5
    mid = 4
    np.testing.assert_allclose(r.vertices[mid], [0.5, 0.5, 0])
    np.testing.assert_allclose(r.vertex_color[mid], [0, 0.5, 0.5, 1])
    left = r.face_uv[(r.faces == mid) & (r.face_group == 0)[:, None]]
    right = r.face_uv[(r.faces == mid) & (r.face_group == 1)[:, None]]
    np.testing.assert_allclose(left, [[0.5, 0.5]] * 2)
    np.testing.assert_allclose(right, [[6, 6]] * 2)  # mean of its (5,5) and (7,7): seam kept
    assert np.bincount(r.face_group).tolist() == [2, 2]


def test_refine_box_stays_watertight_and_oriented():
    box = trimesh.creation.box(extents=(1.0, 0.4, 0.25))
    m = from_arrays(box.vertices, box.faces)
    r = refine(m, 0.17)
    assert edge_lengths(r).max() <= 0.17
    assert np.all(edge_use(r.faces) == 2)  # conforming: no edge has only one face
    assert directed_edges_unique(r.faces)
    assert signed_volume(r.vertices, r.faces) == pytest.approx(0.1, rel=1e-12)
    assert refine(r, 0.17).faces.shape == r.faces.shape  # already fine: unchanged


def test_refine_refuses_bad_max_edge_and_too_many_faces(monkeypatch):
    m = equilateral()
    for bad in (0.0, -1.0, float("nan"), "big"):
        with pytest.raises(InputError) as err:
            refine(m, bad)
        assert err.value.where == "refine.max_edge"
    monkeypatch.setattr(config, "MAX_REFINED_FACES", 100)
    with pytest.raises(InputError) as err:
        refine(m, 0.01)
    text = str(err.value)
    assert text.startswith("refine.max_edge: 0.01") and "100" in text and "\n" not in text


# ---------------------------------------------------------------------------------------------
# refusals


def refused(path, **kwargs) -> str:
    with pytest.raises(InputError) as err:
        load_mesh(path, **kwargs)
    text = str(err.value)
    assert "\n" not in text and Path(path).name in text
    assert err.value.exit_code == 2
    return text


def test_refuses_missing_file(tmp_path):
    assert "not found" in refused(tmp_path / "nothere.obj")


def test_refuses_unknown_extension(tmp_path):
    text = refused(write(tmp_path, "points.xyz", "1 2 3\n4 5 6\n"))
    assert ".xyz" in text and ".obj" in text and ".glb" in text


def test_refuses_point_cloud(tmp_path):
    path = tmp_path / "cloud.ply"
    trimesh.PointCloud(np.random.default_rng(0).random((100, 3))).export(path)
    assert "point cloud with 100 points and no faces" in refused(path)


def test_refuses_empty_and_faceless_files(tmp_path):
    assert "empty" in refused(write(tmp_path, "empty.obj", ""))
    assert "no faces" in refused(write(tmp_path, "lonely.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"))
    assert "no faces" in refused(write(tmp_path, "hollow.stl", "solid x\nendsolid x\n"))


def test_refuses_non_finite_coordinates(tmp_path):
    text = refused(write(tmp_path, "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"))
    assert "non-finite" in text and "vertex 1" in text


def test_refuses_zero_extent(tmp_path):
    path = write(tmp_path, "dot.obj", "v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n")
    assert "zero extent" in refused(path)


def test_flat_plane_is_fine(tmp_path):
    path = tmp_path / "plane.obj"
    plane = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]], [[0, 2, 1], [0, 3, 2]])
    plane.export(path)
    m = load_mesh(path)
    assert len(m.faces) == 2 and m.diagonal == pytest.approx(np.sqrt(2))


def test_refuses_unparsable_and_collinear_files(tmp_path):
    assert "cannot be read" in refused(write(tmp_path, "junk.glb", "definitely not a glb"))
    line = write(tmp_path, "line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    assert "degenerate" in refused(line)


def test_refuses_bad_up_axis(tmp_path):
    path = write(tmp_path, "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert "'Y' or 'Z'" in refused(path, up_axis="X")
    assert len(load_mesh(path, up_axis="Z").faces) == 1


def test_mirroring_node_keeps_outward_winding(tmp_path):
    box = trimesh.creation.box()
    scene = trimesh.Scene()
    scene.add_geometry(box, node_name="mirrored", transform=np.diag([-1.0, 1.0, 1.0, 1.0]))
    path = tmp_path / "mirror.glb"
    scene.export(path)
    m = load_mesh(path)
    assert signed_volume(m.vertices, m.faces) == pytest.approx(1.0)
    assert "mirrored" in m.group_aliases[0]


# ---------------------------------------------------------------------------------------------
# the project's own examples


def test_examples_are_current_and_load(tmp_path):
    spec = importlib.util.spec_from_file_location("make_examples", EXAMPLES / "make_examples.py")
    make = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make)
    make.write_examples(tmp_path)
    for name, pieces, groups in (("crate.obj", 33, 4), ("logpile.obj", 6, 6)):
        committed = EXAMPLES / name
        assert committed.read_bytes() == (tmp_path / name).read_bytes(), "rerun make_examples.py"
        assert committed.stat().st_size < 300_000
        m = load_mesh(committed)
        assert m.pieces == pieces and len(m.group_names) == groups
        assert len(m.faces) < 3000 and m.face_uv is not None
        assert m.vertices[:, 1].min() == pytest.approx(0.0, abs=1e-6)  # Y-up, on the ground
        assert np.all(edge_use(m.faces) == 2) and signed_volume(m.vertices, m.faces) > 0
    crate = load_mesh(EXAMPLES / "crate.obj")
    assert np.ptp(crate.vertices, axis=0) == pytest.approx([0.62, 0.6, 0.62], abs=0.02)
    logs = load_mesh(EXAMPLES / "logpile.obj")
    assert 0.75 < np.ptp(logs.vertices[:, 0]) < 0.95
