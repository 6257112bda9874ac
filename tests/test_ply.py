"""The plain-PLY reader (inputs/mesh/ply.py) against trimesh's reading of the same files: the
same arrays and names where it reads a file, trimesh (and its refusals) for every other file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from burnbake.base.errors import InputError
from burnbake.inputs.mesh import load_mesh, read
from burnbake.inputs.mesh.ply import read_plain_ply

REPO = Path(__file__).resolve().parent.parent
# every mesh the repository ships (tests/data, examples/)
SOURCES = sorted((REPO / "tests" / "data").glob("*.*")) + sorted((REPO / "examples").glob("*.obj"))
SOURCES = [p for p in SOURCES if p.suffix.lower() in (".obj", ".ply", ".stl", ".glb")]


def trimesh_parts(path: Path):
    return read._flatten(read._load_scene(path, "ply"), str(path))


def assert_same_parts(own, theirs):
    assert len(own) == len(theirs) == 1
    a, b = own[0], theirs[0]
    for key in ("vertices", "faces", "uv", "color", "normals"):
        x, y = getattr(a, key), getattr(b, key)
        assert (x is None) == (y is None), key
        if x is not None:
            assert x.dtype == y.dtype and x.shape == y.shape, key
            assert np.array_equal(x, y, equal_nan=True), key
    assert (a.geometry, a.node, a.nodes, a.aliases) == (b.geometry, b.node, b.nodes, b.aliases)


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: p.name)
@pytest.mark.parametrize("encoding", ["binary", "ascii"])
def test_a_plain_ply_reads_as_trimesh_reads_it(source, encoding, tmp_path):
    """Every shipped mesh as a plain PLY of its positions and triangles (what scanners write):
    read without trimesh, the arrays are equal to the last bit."""
    mesh = trimesh.load(str(source), force="mesh", process=False)
    path = tmp_path / f"{source.stem} copy.ply"  # a space: the name is the region name
    path.write_bytes(trimesh.exchange.ply.export_ply(
        trimesh.Trimesh(mesh.vertices, mesh.faces, process=False), encoding=encoding))
    own = read._plain_parts(path, "ply")
    assert own is not None
    assert_same_parts(own, trimesh_parts(path))


def scanner_ply(tmp_path: Path, *, binary: bool, double: bool = False) -> Path:
    """A PLY as a scanner writes it (the Stanford bunny's layout): extra per-vertex scalars
    between and after x, y, z."""
    rng = np.random.default_rng(4)
    vertices = rng.normal(size=(40, 3))
    faces = rng.integers(0, 40, size=(60, 3))
    kind, code = ("double", "f8") if double else ("float", "f4")
    header = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
              "comment zipper output", "element vertex 40", f"property {kind} x",
              "property float confidence", f"property {kind} y", f"property {kind} z",
              "property uchar intensity", "element face 60",
              "property list uchar int vertex_indices", "end_header"]
    head = ("\n".join(header) + "\n").encode()
    conf = rng.random(40)
    if binary:
        vrows = np.zeros(40, [("x", code), ("c", "<f4"), ("y", code), ("z", code), ("i", "u1")])
        vrows["x"], vrows["y"], vrows["z"] = vertices.T
        vrows["c"], vrows["i"] = conf, 7
        frows = np.zeros(60, [("n", "u1"), ("f", "<i4", (3,))])
        frows["n"], frows["f"] = 3, faces
        body = vrows.tobytes() + frows.tobytes()
    else:
        body = "".join(f"{float(x)!r} {c:.6f} {float(y)!r} {float(z)!r} 7 \n"
                       for (x, y, z), c in zip(vertices, conf))
        body = (body + "".join(f"3 {a} {b} {c}\n" for a, b, c in faces)).encode()
    path = tmp_path / f"scan_{binary}_{double}.ply"
    path.write_bytes(head + body)
    return path


@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("double", [False, True])
def test_a_scanners_ply_with_extra_scalars_reads_as_trimesh_reads_it(tmp_path, binary, double):
    path = scanner_ply(tmp_path, binary=binary, double=double)
    own = read._plain_parts(path, "ply")
    assert own is not None
    assert_same_parts(own, trimesh_parts(path))
    # float coordinates arrive as float32 values, widened (as trimesh gives them)
    v = own[0].vertices
    assert double or np.array_equal(v, v.astype(np.float32).astype(np.float64))


def test_other_plys_are_left_to_trimesh(tmp_path):
    """Colours, normals, texture coordinates, quads, other elements, big-endian: not plain."""
    box = trimesh.creation.box()
    cases = {
        "colour": trimesh.Trimesh(box.vertices, box.faces, vertex_colors=[255, 0, 0, 255]),
        "normals": box,
    }
    for name, mesh in cases.items():
        (tmp_path / f"{name}.ply").write_bytes(
            trimesh.exchange.ply.export_ply(mesh, encoding="ascii", vertex_normal=True))
    quad = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")
    (tmp_path / "quad.ply").write_text(quad)
    (tmp_path / "big.ply").write_text(quad.replace("ascii", "binary_big_endian"))
    (tmp_path / "uv.ply").write_text(quad.replace("property float z\n",
                                                  "property float z\nproperty float s\n"))
    (tmp_path / "edge.ply").write_text(quad.replace("end_header", "element edge 0\nend_header"))
    for name in ("colour", "normals", "quad", "big", "uv", "edge"):
        assert read_plain_ply(tmp_path / f"{name}.ply") is None, name
    mesh = load_mesh(tmp_path / "quad.ply")  # trimesh splits the quad
    assert mesh.faces.shape == (2, 3)
    colour = load_mesh(tmp_path / "colour.ply")
    assert colour.vertex_color is not None and np.allclose(colour.vertex_color[:, 0], 1.0)


BAD = {
    "trunc.ply": b"ply\nformat ascii 1.0\nelement vertex 100\nproperty float x\n"
                 b"property float y\nproperty float z\nelement face 1\n"
                 b"property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n",
    "cloud.ply": b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 b"property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
                 b"end_header\n0 0 0\n1 0 0\n0 1 0\n",
    "outside.ply": b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                   b"property float y\nproperty float z\nelement face 1\n"
                   b"property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
                   b"3 0 1 7\n",
    "word.ply": b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                b"property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                b"end_header\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n",
    "nan.ply": b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
               b"property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
               b"end_header\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n",
    "short.ply": b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                 b"property float y\nproperty float z\nelement face 1\n"
                 b"property list uchar int vertex_indices\nend_header\n" + bytes(30),
    "noheader.ply": b"ply\nformat ascii 1.0\nelement vertex 3\n",
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_plys_are_refused_as_before(tmp_path, name, monkeypatch):
    """The same one-line refusal whether or not the plain reader is tried first."""
    path = tmp_path / name
    path.write_bytes(BAD[name])
    with pytest.raises(InputError) as own:
        load_mesh(path)
    monkeypatch.setattr(read, "_plain_parts", lambda path, ext: None)
    with pytest.raises(InputError) as theirs:
        load_mesh(path)
    assert str(own.value) == str(theirs.value)
    assert "\n" not in str(own.value) and name in str(own.value)


def test_a_plain_ply_loads_to_the_same_rest_mesh(tmp_path, monkeypatch):
    """The whole load (weld, clean) from either reader: equal arrays and regions."""
    path = scanner_ply(tmp_path, binary=True)
    own = load_mesh(path)
    monkeypatch.setattr(read, "_plain_parts", lambda path, ext: None)
    theirs = load_mesh(path)
    for key in ("vertices", "faces", "face_group"):
        assert np.array_equal(getattr(own, key), getattr(theirs, key)), key
    assert (own.group_names, own.group_aliases) == (theirs.group_names, theirs.group_aliases)
