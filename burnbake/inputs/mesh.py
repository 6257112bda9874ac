"""Mesh preparation (MODEL §1): load any mesh trimesh reads, flatten, weld, clean and refine it.

Everything here is plain numpy/scipy/trimesh: it runs once per bake, before the kernels. The result
is a :class:`RestMesh`, the welded triangle mesh every later stage burns.

Bad input is refused with :class:`burnbake.base.errors.InputError` (one line naming the file and what was
expected), never a traceback.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from burnbake.base import config
from burnbake.base.errors import InputError
from burnbake.inputs.winding import orient_faces

# Formats burnbake accepts (a subset of trimesh's loaders: the ones that carry triangle meshes).
SUPPORTED_FORMATS = ("obj", "ply", "stl", "off", "glb", "gltf", "3mf")
# Optional packages some loaders need, named in the refusal when the loader is missing.
_FORMAT_NEEDS = {"3mf": "lxml"}
# Per-vertex colour given to parts of a scene that have none when another part has colours.
_DEFAULT_COLOR = (1.0, 1.0, 1.0, 1.0)


@dataclass(frozen=True, eq=False)
class RestMesh:
    """A welded triangle mesh ready to burn.

    Attributes:
        vertices: (V, 3) float64, C-contiguous, rest positions in the file's units.
        faces: (F, 3) int32, C-contiguous, counter-clockwise corner indices into ``vertices``.
            Every vertex is used by at least one face.
        face_uv: (F, 3, 2) float32 face-varying UVs (one per face corner) or None when the source
            had none. Seams survive welding because UVs live on corners, not vertices.
        face_group: (F,) int32 index into ``group_names``: the scene part a face came from.
        group_names: one unique name per group: the geometry name, or ``"geometry@node"`` when one
            geometry is instanced by several nodes (the truck's two wheel nodes).
        group_aliases: per group, every name it answers to (its group name, geometry name, material
            name, node names and their named ancestors). Select faces with :func:`faces_named`.
        vertex_color: (V, 4) float32 RGBA in [0, 1] when the source had per-vertex colours, else
            None.
        source: the file's base name.
        pieces: edge-connected components after welding (:func:`count_pieces`).
        pieces_before_weld: the same count as loaded, before welding (``chair_model.obj``: 2,216;
            trimesh.split's 6,766 also splits it along its double-sided, non-manifold edges).
            Both are -1 when the mesh was loaded with ``count=False``.
        corner_normal: (F, 3, 3) float32 the source's normal at each face corner (zeros where
            the source had none), or None when it had none anywhere: where the file's author
            wanted hard edges (topology.smoothing_groups reads it).
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_uv: np.ndarray | None
    face_group: np.ndarray
    group_names: tuple[str, ...]
    vertex_color: np.ndarray | None
    source: str
    pieces: int
    pieces_before_weld: int
    group_aliases: tuple[tuple[str, ...], ...] = ()
    corner_normal: np.ndarray | None = None

    def __post_init__(self):
        # Catch programming errors at construction, not deep inside a kernel.
        v, f = self.vertices, self.faces
        if v.dtype != np.float64 or v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"vertices must be (V, 3) float64, got {v.shape} {v.dtype}")
        if f.dtype != np.int32 or f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces must be (F, 3) int32, got {f.shape} {f.dtype}")
        if self.face_uv is not None and self.face_uv.shape != (len(f), 3, 2):
            raise ValueError(f"face_uv must be ({len(f)}, 3, 2), got {self.face_uv.shape}")
        if self.face_group.shape != (len(f),):
            raise ValueError(f"face_group must be ({len(f)},), got {self.face_group.shape}")
        if len(f) and (self.face_group.min() < 0 or self.face_group.max() >= len(self.group_names)):
            raise ValueError("face_group must index into group_names")
        if self.corner_normal is not None and self.corner_normal.shape != (len(f), 3, 3):
            raise ValueError(f"corner_normal must be ({len(f)}, 3, 3), got "
                             f"{self.corner_normal.shape}")
        if self.vertex_color is not None and self.vertex_color.shape != (len(v), 4):
            raise ValueError(f"vertex_color must be ({len(v)}, 4), got {self.vertex_color.shape}")
        if not self.group_aliases:
            object.__setattr__(self, "group_aliases", tuple((n,) for n in self.group_names))

    @property
    def diagonal(self) -> float:
        """D: the diagonal of the vertices' axis-aligned bounding box (float)."""
        return bbox_diagonal(self.vertices)


# ---------------------------------------------------------------------------------------------
# small pure helpers


def bbox_diagonal(vertices: np.ndarray) -> float:
    """Length of the axis-aligned bounding-box diagonal of (V, 3) points; 0.0 for no points."""
    vertices = np.asarray(vertices, dtype=np.float64)
    if len(vertices) == 0:
        return 0.0
    return float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))


def mesh_edges(faces: np.ndarray) -> np.ndarray:
    """Unique undirected edges of (F, 3) faces: (E, 2) int32, each row sorted (low, high)."""
    edges, _ = _unique_edges(faces)
    return edges


def _unique_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique edges and where each face uses them.

    Returns (E, 2) int32 unique sorted edges and (F, 3) int64 edge id of each face's edge k, the
    edge from corner k to corner k + 1.
    """
    faces = np.asarray(faces)
    if len(faces) == 0:
        return np.zeros((0, 2), np.int32), np.zeros((0, 3), np.int64)
    directed = np.stack([faces, np.roll(faces, -1, axis=1)], axis=-1).reshape(-1, 2)
    directed = np.sort(directed, axis=1).astype(np.int64)
    # Encode each pair as one int64 key so np.unique runs on a 1-D array (much faster than axis=0).
    n = int(directed.max()) + 1
    keys = directed[:, 0] * n + directed[:, 1]
    unique_keys, inverse = np.unique(keys, return_inverse=True)
    edges = np.stack([unique_keys // n, unique_keys % n], axis=1).astype(np.int32)
    return edges, inverse.reshape(-1, 3)


def count_pieces(faces: np.ndarray, *, manifold_only: bool = False) -> int:
    """Connected components of (F, 3) faces, two faces joining when they share an edge.

    By default an edge joins every face that uses it, however many: two parts touching at a single
    vertex stay two pieces, a fin on a non-manifold edge belongs to its body. ``manifold_only``
    joins faces only across edges used by exactly two faces, which is what ``trimesh.split``
    counts (``chair_model.obj`` as loaded: 6,766, inflated by its double-sided faces).
    """
    return int(face_components(faces, manifold_only=manifold_only).max(initial=-1)) + 1


def face_components(faces: np.ndarray, *, manifold_only: bool = False) -> np.ndarray:
    """(F,) int64 piece label of each face from 0, in order of first face (see count_pieces)."""
    faces = np.asarray(faces)
    n_faces = len(faces)
    if n_faces == 0:
        return np.zeros(0, np.int64)
    edges, face_edge = _unique_edges(faces)
    # Bipartite graph faces <-> edges: faces are connected exactly when they share an edge.
    rows = np.repeat(np.arange(n_faces), 3)
    cols = face_edge.ravel()
    if manifold_only:
        linked = (np.bincount(cols, minlength=len(edges)) == 2)[cols]
        rows, cols = rows[linked], cols[linked]
    size = n_faces + len(edges)
    graph = coo_matrix(
        (np.ones(len(rows), np.int8), (rows, n_faces + cols)), shape=(size, size)
    )
    labels = connected_components(graph, directed=False)[1][:n_faces]
    # Relabel 0..k-1 in order of first face so labels are dense and stable.
    _, first, dense = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[dense]


def _weld_map(vertices: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Clusters of points within ``tolerance`` (transitively).

    Returns ``keep`` (V',) int64, the first (lowest) original index of each cluster in ascending
    order, and ``inverse`` (V,) int64, the new index of every original vertex.
    """
    n = len(vertices)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = cKDTree(vertices).query_pairs(r=float(tolerance), output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n, dtype=np.int64), np.arange(n, dtype=np.int64)
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    n_comp, labels = connected_components(graph, directed=False)
    first = np.full(n_comp, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n, dtype=np.int64))
    # Order clusters by their first member so the welded mesh keeps the file's vertex order.
    order = np.argsort(first, kind="stable")
    rank = np.empty(n_comp, np.int64)
    rank[order] = np.arange(n_comp)
    return first[order], rank[labels]


def weld(
    vertices: np.ndarray, faces: np.ndarray, tolerance: float
) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices closer than ``tolerance`` (absolute distance; clusters merge transitively).

    Each cluster keeps the position of its lowest-index member. Args: vertices (V, 3) float,
    faces (F, 3) int. Returns (V', 3) float64 vertices and (F, 3) int32 remapped faces (faces may
    become degenerate: see :func:`drop_degenerate`).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    keep, inverse = _weld_map(vertices, tolerance)
    return (
        np.ascontiguousarray(vertices[keep]),
        np.ascontiguousarray(inverse[np.asarray(faces)], dtype=np.int32),
    )


def drop_degenerate(
    vertices: np.ndarray, faces: np.ndarray, diagonal: float | None = None
) -> np.ndarray:
    """Which faces to keep: (F,) bool, False for degenerate and duplicate faces.

    Degenerate: a repeated corner index or twice the area below ``config.DEGENERATE_AREA · D²`` (D is
    ``diagonal``, by default the vertices' bbox diagonal). Duplicate: the same vertex set as an
    earlier face, whatever the winding (the first one is kept).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) == 0:
        return np.zeros(0, bool)
    d = bbox_diagonal(vertices) if diagonal is None else float(diagonal)
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    keep = (a != b) & (b != c) & (c != a)
    double_area = np.linalg.norm(
        np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a]), axis=1
    )
    keep &= double_area >= config.DEGENERATE_AREA * d * d
    candidates = np.flatnonzero(keep)
    rows = np.sort(faces[candidates], axis=1)
    n = int(faces.max()) + 1
    if n < 2_097_152:  # n³ fits int64: one key per vertex set, a 1-D unique (~10x axis=0's)
        _, first = np.unique((rows[:, 0] * n + rows[:, 1]) * n + rows[:, 2], return_index=True)
    else:
        _, first = np.unique(rows, axis=0, return_index=True)
    keep[:] = False
    keep[candidates[first]] = True
    return keep


# ---------------------------------------------------------------------------------------------
# loading


def _refuse(where, message: str) -> InputError:
    """An InputError whose message is guaranteed to be one line."""
    return InputError(str(where), " ".join(str(message).split()))


def _one_line(exc: BaseException, limit: int = 160) -> str:
    """An exception as a short single line, for wrapping trimesh's errors."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _check_path(path: Path, up_axis: str) -> str:
    """Validate the arguments before any parsing; returns the lower-case extension."""
    where = str(path)
    if up_axis not in ("Y", "Z"):
        raise _refuse(f"{where}: up_axis", f"expected 'Y' or 'Z', got {up_axis!r}")
    if not path.exists():
        raise _refuse(where, "file not found; expected a path to a mesh file")
    if not path.is_file():
        raise _refuse(where, "is not a file; expected a path to a mesh file")
    ext = path.suffix.lower().lstrip(".")
    formats = ", ".join("." + f for f in SUPPORTED_FORMATS)
    if ext not in SUPPORTED_FORMATS:
        shown = f".{ext}" if ext else "no extension"
        raise _refuse(where, f"unsupported format ({shown}); expected one of {formats}")
    if ext not in trimesh.available_formats():
        need = _FORMAT_NEEDS.get(ext, "an optional trimesh dependency")
        raise _refuse(where, f"reading .{ext} needs the Python package {need}; install it")
    if path.stat().st_size == 0:
        raise _refuse(where, "file is empty (0 bytes); expected a triangle mesh")
    return ext


def _load_scene(path: Path, ext: str):
    """The file as an unprocessed trimesh.Scene (we weld ourselves); parse errors -> InputError."""
    kwargs = _obj_split(path) if ext == "obj" else {}
    try:
        loaded = trimesh.load(str(path), force="scene", process=False, **kwargs)
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - any loader failure is bad input, not a crash
        raise _refuse(
            path, f"cannot be read as a mesh ({type(exc).__name__}: {_one_line(exc)})"
        ) from exc
    if not isinstance(loaded, trimesh.Scene):
        loaded = trimesh.Scene(loaded)
    return loaded


# an index 0 in a face line (v, vt or vn): OBJ counts from 1, and trimesh would read 0 as -1,
# the last vertex
_OBJ_ZERO_INDEX = re.compile(rb"^[ \t]*f[ \t][^\n]*?(?<![\w.+-])[-+]?0+(?=[/ \t\r\n]|$)",
                             re.MULTILINE)


def _obj_split(path: Path) -> dict:
    """trimesh OBJ options: one geometry per `o` object, or per `g` group when there are no `o`s.

    So parts are nameable by regions (trimesh's default splits by material only, and calls a
    material it can't find in a missing .mtl "material_0"); splitting by both would name parts
    "object_group". A face with an index 0 is refused (InputError naming the line).
    """
    try:
        with open(path, "rb") as handle:
            text = handle.read()
    except OSError:
        return {}
    zero = _OBJ_ZERO_INDEX.search(text)
    if zero is not None:
        line = text.count(b"\n", 0, zero.start()) + 1
        raise _refuse(f"{path}: line {line}",
                      "face index 0; expected OBJ indices from 1 (or negative, counting back)")
    has_objects = re.search(rb"^[ \t]*o[ \t]", text, re.MULTILINE) is not None
    return {"split_objects": True} if has_objects else {"split_groups": True}


_GENERATED_NODE = re.compile(r"_[0-9a-f]{6}")  # trimesh.util.unique_id(6): uuid4 hex


def _node_names(graph, node: str) -> list[str]:
    """The node and its ancestors below the root, minus names trimesh made up for glTF primitives.

    trimesh names the extra primitive frames "<parent>_<6 random chars>": they differ run to run,
    so they can't be region names.
    """
    parents = graph.transforms.parents
    names = []
    while node in parents:
        parent = parents[node]
        generated = node.startswith(f"{parent}_") and _GENERATED_NODE.fullmatch(
            node[len(parent) :]
        )
        if not generated:
            names.append(str(node))
        node = parent
    return names


@dataclass
class _Part:
    """One flattened scene instance, in world coordinates (private)."""

    vertices: np.ndarray  # (n, 3) float64
    faces: np.ndarray  # (m, 3) int64
    uv: np.ndarray | None  # (m, 3, 2) float32 per corner
    color: np.ndarray | None  # (n, 4) float32
    geometry: str
    node: str  # the scene frame (may be a name trimesh made up)
    nodes: tuple[str, ...]  # the node's own name and its ancestors', the made-up ones left out
    aliases: tuple[str, ...]
    normals: np.ndarray | None = None  # (m, 3, 3) float32 per corner, when the file has them


def _visual_uv(geom) -> np.ndarray | None:
    """(n, 2) per-vertex UVs of a trimesh geometry, or None."""
    uv = getattr(geom.visual, "uv", None)
    if uv is None:
        return None
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[0] != len(geom.vertices) or uv.shape[1] < 2:
        return None  # a malformed attribute: treat as absent rather than misindex
    return uv[:, :2]


def _loaded_normals(geom, transform) -> np.ndarray | None:
    """(n, 3) float64 unit vertex normals the file gave (trimesh keeps them in its cache; they
    are not computed here), turned by the node transform (its inverse transpose), or None."""
    if "vertex_normals" not in geom._cache:
        return None
    normals = np.asarray(geom._cache["vertex_normals"], dtype=np.float64)
    if normals.shape != (len(geom.vertices), 3) or not np.isfinite(normals).all():
        return None
    normals = normals @ np.linalg.inv(transform[:3, :3])  # rows: n' = M^-T n
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)


def _visual_color(geom) -> np.ndarray | None:
    """(n, 4) float32 RGBA in [0, 1] when the geometry has per-vertex colours, else None."""
    visual = geom.visual
    colors = None
    if getattr(visual, "kind", None) == "vertex" and hasattr(visual, "vertex_colors"):
        colors = visual.vertex_colors
    else:
        # glTF COLOR_0 next to a texture lands in TextureVisuals.vertex_attributes.
        attrs = getattr(visual, "vertex_attributes", None) or {}
        colors = attrs.get("color")
    if colors is None:
        return None
    colors = np.asarray(colors)
    if colors.ndim != 2 or colors.shape[0] != len(geom.vertices) or colors.shape[1] not in (3, 4):
        return None
    if np.issubdtype(colors.dtype, np.integer):
        colors = colors.astype(np.float32) / 255.0
    colors = np.clip(colors.astype(np.float32), 0.0, 1.0)
    if colors.shape[1] == 3:
        colors = np.concatenate([colors, np.ones((len(colors), 1), np.float32)], axis=1)
    return colors


def _material_name(geom) -> str | None:
    material = getattr(geom.visual, "material", None)
    name = getattr(material, "name", None)
    return str(name) if name else None


def _flatten(scene, where: str) -> list[_Part]:
    """Every triangle mesh instance of the scene with its node transform applied."""
    parts: list[_Part] = []
    points, others = 0, 0
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh):
            if isinstance(geom, trimesh.PointCloud):
                points += len(geom.vertices)
            else:
                others += 1
            continue
        faces = np.asarray(geom.faces, dtype=np.int64).reshape(-1, 3)
        vertices = np.asarray(geom.vertices, dtype=np.float64).reshape(-1, 3)
        if len(faces) == 0:
            points += len(vertices)
            continue
        if faces.min() < 0 or faces.max() >= len(vertices):
            raise _refuse(where, f"geometry {geom_name!r} has face indices outside its vertices")
        transform = np.asarray(transform, dtype=np.float64)
        with np.errstate(all="ignore"):  # an inf coordinate is refused in _prepare, in one line
            vertices = vertices @ transform[:3, :3].T + transform[:3, 3]
        uv = _visual_uv(geom)
        face_uv = None if uv is None else uv[faces].astype(np.float32)
        normals = _loaded_normals(geom, transform)
        corner_normal = None if normals is None else normals[faces].astype(np.float32)
        if np.linalg.det(transform[:3, :3]) < 0:
            # A mirroring node turns the winding inside out: swap two corners to keep it CCW.
            faces = faces[:, [0, 2, 1]]
            face_uv = None if face_uv is None else face_uv[:, [0, 2, 1]]
            corner_normal = None if corner_normal is None else corner_normal[:, [0, 2, 1]]
        aliases = [str(geom_name)]
        if (material := _material_name(geom)) is not None:
            aliases.append(material)
        nodes = tuple(_node_names(scene.graph, node))
        aliases += nodes
        parts.append(
            _Part(
                vertices=vertices,
                faces=faces,
                uv=face_uv,
                color=_visual_color(geom),
                geometry=str(geom_name),
                node=str(node),
                nodes=nodes,
                aliases=tuple(dict.fromkeys(aliases)),
                normals=corner_normal,
            )
        )
    if not parts:
        if points:
            raise _refuse(
                where,
                f"expected a triangle mesh, found a point cloud with {points} points and no faces",
            )
        if others:
            raise _refuse(
                where, f"expected a triangle mesh, found only {others} line/curve geometries"
            )
        raise _refuse(where, "expected a triangle mesh, found no faces")
    return parts


def _group_names(parts: list[_Part]) -> list[str]:
    """Unique group name per part: the geometry, qualified by the node when it is instanced."""
    counts: dict[str, int] = {}
    for part in parts:
        counts[part.geometry] = counts.get(part.geometry, 0) + 1
    names, seen = [], set()
    for part in parts:
        name = part.geometry
        if counts[name] > 1:
            name = f"{part.geometry}@{part.nodes[0] if part.nodes else part.node}"
        base, k = name, 1
        while name in seen:  # unnamed duplicate nodes: keep names unique and stable
            k += 1
            name = f"{base}#{k}"
        seen.add(name)
        names.append(name)
    return names


def _concatenate(parts: list[_Part]):
    """Stack parts into one mesh: vertices, faces, face_uv|None, face_group, vertex_color|None."""
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts])
    vertices = np.concatenate([p.vertices for p in parts])
    faces = np.concatenate([p.faces + off for p, off in zip(parts, offsets)])
    face_group = np.concatenate(
        [np.full(len(p.faces), i, np.int32) for i, p in enumerate(parts)]
    )
    face_uv = None
    if any(p.uv is not None for p in parts):
        # Parts without UVs get zeros so the primvar covers every face.
        face_uv = np.concatenate(
            [
                p.uv if p.uv is not None else np.zeros((len(p.faces), 3, 2), np.float32)
                for p in parts
            ]
        )
    normals = None
    if any(p.normals is not None for p in parts):
        # zeros: no normal there (the crease angle decides)
        normals = np.concatenate([p.normals if p.normals is not None
                                  else np.zeros((len(p.faces), 3, 3), np.float32) for p in parts])
    color = None
    if any(p.color is not None for p in parts):
        color = np.concatenate(
            [
                p.color if p.color is not None else np.tile(
                    np.array(_DEFAULT_COLOR, np.float32), (len(p.vertices), 1)
                )
                for p in parts
            ]
        )
    return vertices, faces, face_uv, face_group, color, normals


def load_mesh(path: str | os.PathLike, *, up_axis: str = "Y", count: bool = True) -> RestMesh:
    """Load, flatten, weld and clean a mesh file (MODEL §1.1, §1.2, §1.5).

    Args:
        path: an OBJ, PLY, STL, OFF, glTF/GLB or 3MF file.
        up_axis: "Y" or "Z". Coordinates are not changed (the stage records the up axis); the value
            is only validated so the API is stable.
        count: count the connected pieces before and after welding (``pieces``,
            ``pieces_before_weld``; -1 when False). A bake does not need them, and on a
            1 M-vertex mesh they cost seconds.

    Returns: the welded :class:`RestMesh`.

    Raises: InputError (one line, naming the file) for a missing, unsupported, unreadable or empty
    file, a file with no faces, non-finite coordinates or zero extent.
    """
    path = Path(path)
    ext = _check_path(path, up_axis)
    parts = _flatten(_load_scene(path, ext), str(path))
    vertices, faces, face_uv, face_group, color, normals = _concatenate(parts)
    names = _group_names(parts)
    aliases = tuple(tuple(dict.fromkeys((n,) + p.aliases)) for n, p in zip(names, parts))
    return _prepare(
        vertices, faces, face_uv, face_group, color, tuple(names), aliases, str(path), path.name,
        count=count, corner_normal=normals,
    )


def from_arrays(
    vertices: np.ndarray,
    faces: np.ndarray,
    *,
    face_uv: np.ndarray | None = None,
    vertex_color: np.ndarray | None = None,
    face_group: np.ndarray | None = None,
    group_names: tuple[str, ...] = ("mesh",),
    source: str = "<arrays>",
) -> RestMesh:
    """A RestMesh from arrays, prepared exactly as :func:`load_mesh` prepares a file.

    Args: vertices (V, 3) float; faces (F, 3) int, counter-clockwise; face_uv (F, 3, 2) or None;
    vertex_color (V, 4) RGBA in [0, 1] or None; face_group (F,) int into ``group_names`` (default
    all 0). Welds, drops degenerate/duplicate faces and unused vertices. Raises InputError naming
    ``source`` for non-finite coordinates, no faces or zero extent.
    """
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise _refuse(source, "expected a triangle mesh, found no faces")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise _refuse(source, "face indices outside the vertices; expected 0 <= index < V")
    if face_group is None:
        face_group = np.zeros(len(faces), np.int32)
    face_uv = None if face_uv is None else np.asarray(face_uv, np.float32).reshape(-1, 3, 2)
    color = None if vertex_color is None else np.asarray(vertex_color, np.float32).reshape(-1, 4)
    return _prepare(
        vertices, faces, face_uv, np.asarray(face_group, np.int32), color,
        tuple(group_names), (), source, source,
    )


def _prepare(vertices, faces, face_uv, face_group, color, names, aliases, where, source,
             count=True, corner_normal=None):
    """Validate, weld, drop degenerate/duplicate faces and unused vertices, wind the faces
    consistently outward (burnbake.inputs.winding); build the RestMesh."""
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        raise _refuse(
            where,
            f"{int(bad.sum())} of {len(vertices)} vertices have non-finite coordinates (NaN or "
            f"inf; the first is vertex {int(np.flatnonzero(bad)[0])}); expected finite numbers",
        )
    pieces_before = count_pieces(faces) if count else -1
    used = vertices[np.unique(faces)]
    with np.errstate(over="ignore", invalid="ignore"):  # 1e308 coordinates: refused below
        diagonal = bbox_diagonal(used)
    if diagonal == 0.0:
        raise _refuse(
            where, "all vertices coincide (zero extent); expected a mesh with a nonzero size"
        )
    if not config.MIN_DIAGONAL <= diagonal <= config.MAX_DIAGONAL:
        raise _refuse(
            where, f"bounding-box diagonal {diagonal:.3g}; expected {config.MIN_DIAGONAL:g} to "
                   f"{config.MAX_DIAGONAL:g} units (scale the file; --meters-per-unit names the unit)"
        )

    keep, inverse = _weld_map(vertices, config.WELD_TOLERANCE * diagonal)
    vertices = vertices[keep]
    color = None if color is None else color[keep]  # a cluster keeps its first vertex's colour
    faces = inverse[faces]

    good = drop_degenerate(vertices, faces, diagonal)
    if not good.any():
        raise _refuse(where, "every face is degenerate (zero area); expected a triangle mesh")
    faces, face_group = faces[good], face_group[good]
    face_uv = None if face_uv is None else face_uv[good]
    corner_normal = None if corner_normal is None else corner_normal[good]
    vertices, faces, color = _compact(vertices, faces, color)
    faces, flipped = orient_faces(vertices, faces)
    if flipped.any():  # per-corner attributes follow their corners
        for corner in (face_uv, corner_normal):
            if corner is not None:
                corner[flipped] = corner[flipped][:, [0, 2, 1]]

    return RestMesh(
        vertices=np.ascontiguousarray(vertices, dtype=np.float64),
        faces=np.ascontiguousarray(faces, dtype=np.int32),
        face_uv=None if face_uv is None else np.ascontiguousarray(face_uv, dtype=np.float32),
        face_group=np.ascontiguousarray(face_group, dtype=np.int32),
        group_names=names,
        vertex_color=None if color is None else np.ascontiguousarray(color, dtype=np.float32),
        source=source,
        pieces=count_pieces(faces) if count else -1,
        pieces_before_weld=pieces_before,
        group_aliases=aliases,
        corner_normal=None if corner_normal is None else np.ascontiguousarray(corner_normal,
                                                                              np.float32),
    )


def _compact(vertices, faces, color):
    """Drop vertices no face uses; returns vertices, faces (int64), color (or None)."""
    used = np.zeros(len(vertices), bool)
    used[faces.ravel()] = True
    if used.all():
        return vertices, faces, color
    remap = np.cumsum(used) - 1
    return vertices[used], remap[faces], None if color is None else color[used]


def faces_named(mesh: RestMesh, name: str) -> np.ndarray:
    """(F,) bool: faces whose group answers to ``name`` (group, geometry, material or node name)."""
    groups = [i for i, aliases in enumerate(mesh.group_aliases) if name in aliases]
    return np.isin(mesh.face_group, np.asarray(groups, dtype=np.int32))


# ---------------------------------------------------------------------------------------------
# refinement (MODEL §1.3)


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
        raise _refuse("refine.max_edge", f"expected a positive length, got {max_edge!r}") from None
    if not np.isfinite(max_edge) or max_edge <= 0.0:
        raise _refuse("refine.max_edge", f"expected a positive length, got {max_edge!r}")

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
    while True:
        edges, face_edge = _unique_edges(faces)
        lengths = np.linalg.norm(vertices[edges[:, 1]] - vertices[edges[:, 0]], axis=1)
        split = lengths > max_edge
        if not split.any():
            break
        new_count = len(faces) + int(split[face_edge].sum())
        if new_count > config.MAX_REFINED_FACES:
            raise _refuse(
                "refine.max_edge",
                f"{max_edge:g} would refine {mesh.source} past {config.MAX_REFINED_FACES:,} "
                f"triangles; expected a larger max_edge (the mesh's diagonal is {mesh.diagonal:g})",
            )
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
