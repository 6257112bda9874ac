"""A reader for plain PLY files (MODEL §1.1): triangles and positions, ASCII or binary
little-endian, nothing else.

trimesh's import (with networkx, PIL and scipy.optimize) is a third of a short bake's start, and
the common scanned mesh is exactly this kind of file: positions (plus scalars a bake ignores,
such as a scanner's confidence) and triangles. For such a file this gives the arrays trimesh's
loader gives, read the way it reads them (each coordinate parsed as float64, cast to the declared
type, then to float64). Anything else (colours, normals, texture coordinates, other elements,
polygons, big-endian, a header or body this does not recognise, a file with no faces) returns
None and trimesh reads the file, so every other case, errors included, is what it always was.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

# trimesh.exchange.ply's names for the PLY scalar types
_TYPES = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "int8": "i1",
          "int16": "i2", "int32": "i4", "int64": "i8", "uint": "u4", "uint8": "u1",
          "uint16": "u2", "uint32": "u4", "uint64": "u8", "float": "f4", "float16": "f2",
          "float32": "f4", "float64": "f8", "double": "f8"}
# vertex properties trimesh turns into normals, colours or texture coordinates: such a file is
# left to trimesh
_VERTEX_EXTRAS = {"nx", "ny", "nz", "red", "green", "blue", "alpha", "texture_u", "texture_v",
                  "u", "v", "s", "t"}
_FACE_LISTS = ("vertex_indices", "vertex_index")
# the header is read only this far: a longer one is not a plain file
_HEADER_LIMIT = 1 << 16


class _NotPlain(Exception):
    """The file is not the plain kind this module reads (trimesh reads it instead)."""


def _header(blob: bytes):
    """(ascii, vertex properties [(name, dtype)], vertex count, face (count type, index type),
    face count, data offset) of a plain PLY header; _NotPlain for anything else."""
    end = blob.find(b"end_header", 0, _HEADER_LIMIT)
    newline = blob.find(b"\n", end)
    if end < 0 or newline < 0:
        raise _NotPlain
    try:
        lines = [line.strip() for line in blob[:end].decode("ascii").split("\n")]
    except UnicodeDecodeError:
        raise _NotPlain from None
    if blob[end:newline].strip() != b"end_header" or len(lines) < 3 or lines[0] != "ply":
        raise _NotPlain
    fmt = lines[1].split()
    if fmt not in (["format", "ascii", "1.0"], ["format", "binary_little_endian", "1.0"]):
        raise _NotPlain
    elements: list[list] = []  # [name, count, [property words]]
    for line in lines[2:-1]:
        words = line.split()
        if not words or "texturefile" in line.lower():
            raise _NotPlain
        if words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append([words[1], int(words[2]), []])
        elif words[0] == "property" and elements and len(words) in (3, 5):
            elements[-1][2].append(words[1:])
        else:
            raise _NotPlain
    if lines[-1] != "" or [e[0] for e in elements] != ["vertex", "face"]:
        raise _NotPlain
    (_, n_vertex, vertex_props), (_, n_face, face_props) = elements
    vertex = []
    for prop in vertex_props:
        if len(prop) != 2 or prop[0] not in _TYPES or prop[1] in _VERTEX_EXTRAS:
            raise _NotPlain
        vertex.append((prop[1], "<" + _TYPES[prop[0]]))
    names = [name for name, _ in vertex]
    if len(set(names)) != len(names) or not {"x", "y", "z"} <= set(names):
        raise _NotPlain
    if len(face_props) != 1:
        raise _NotPlain
    prop = face_props[0]
    if (len(prop) != 4 or prop[0] != "list" or prop[3] not in _FACE_LISTS
            or prop[1] not in _TYPES or prop[2] not in _TYPES):
        raise _NotPlain
    if n_vertex == 0 or n_face == 0:
        raise _NotPlain  # trimesh's refusals (a point cloud, no faces) say it
    face = ("<" + _TYPES[prop[1]], "<" + _TYPES[prop[2]])
    return fmt[1] == "ascii", vertex, n_vertex, face, n_face, newline + 1


def _binary(data: memoryview, vertex, n_vertex, face, n_face):
    vertex_type = np.dtype(vertex)
    face_type = np.dtype([("count", face[0]), ("index", face[1], (3,))])
    if len(data) != n_vertex * vertex_type.itemsize + n_face * face_type.itemsize:
        raise _NotPlain  # polygons, or a truncated file (trimesh says which)
    rows = np.frombuffer(data, vertex_type, count=n_vertex)
    faces = np.frombuffer(data, face_type, count=n_face, offset=n_vertex * vertex_type.itemsize)
    if not (faces["count"] == 3).all():
        raise _NotPlain
    vertices = np.column_stack([rows[c] for c in "xyz"])
    return vertices, faces["index"]


def _ascii(data: memoryview, vertex, n_vertex, face, n_face):
    try:
        text = bytes(data).decode("utf-8")
    except UnicodeDecodeError:
        raise _NotPlain from None
    lines = text.splitlines()  # as trimesh splits them (so \r, \v and \f end a line too)
    if len(lines) < n_vertex + n_face:
        raise _NotPlain
    columns = len(vertex)
    if any(len(line.split()) != columns for line in lines[:n_vertex]):
        raise _NotPlain
    if any(len(line.split()) != 4 for line in lines[n_vertex:n_vertex + n_face]):
        raise _NotPlain
    # np.fromstring is the parser trimesh uses, a line at a time; whitespace separates alike
    # a token that is not a number stops it early: a warning, or an error in later numpys
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            table = np.fromstring("\n".join(lines[:n_vertex]), sep=" ")
            rows = np.fromstring("\n".join(lines[n_vertex:n_vertex + n_face]), sep=" ")
        except ValueError:
            raise _NotPlain from None
    if table.size != n_vertex * columns or rows.size != n_face * 4:
        raise _NotPlain  # a token that is not a number
    table = table.reshape(n_vertex, columns)
    rows = rows.reshape(n_face, 4)
    if not (rows[:, 0] == 3).all():
        raise _NotPlain
    names = [name for name, _ in vertex]
    types = dict(vertex)
    vertices = np.column_stack(
        [table[:, names.index(c)].astype(types[c]) for c in "xyz"])
    return vertices, rows[:, 1:].astype(face[1])


def read_plain_ply(path: Path):
    """(vertices (n, 3) float64, faces (m, 3) int64) of a plain PLY file, exactly as trimesh
    reads them; None when the file is any other kind (trimesh reads it)."""
    try:
        blob = path.read_bytes()
    except OSError:
        return None
    try:
        ascii_, vertex, n_vertex, face, n_face, offset = _header(blob)
        read = _ascii if ascii_ else _binary
        vertices, faces = read(memoryview(blob)[offset:], vertex, n_vertex, face, n_face)
    except _NotPlain:
        return None
    vertices = np.asarray(vertices, np.float64)
    faces = np.asarray(faces, np.int64)
    if faces.min() < 0 or faces.max() >= len(vertices):
        return None
    return vertices, faces
