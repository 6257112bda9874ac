"""Reading (MODEL §1.1): any mesh file trimesh reads, flattened with its transforms into one
triangle list with groups, uvs, colours and normals, then cleaned."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from burnbake.base.errors import InputError
from burnbake.inputs.mesh.clean import prepare
from burnbake.inputs.mesh.rest import RestMesh, refuse

# Formats burnbake accepts (a subset of trimesh's loaders: the ones that carry triangle meshes).
SUPPORTED_FORMATS = ("obj", "ply", "stl", "off", "glb", "gltf", "3mf")
# Optional packages some loaders need, named in the refusal when the loader is missing.
_FORMAT_NEEDS = {"3mf": "lxml"}
# Per-vertex colour given to parts of a scene that have none when another part has colours.
_DEFAULT_COLOR = (1.0, 1.0, 1.0, 1.0)


def _trimesh():
    """trimesh, imported when a mesh is read (its import, with scipy.sparse, networkx and PIL,
    is most of a short bake's start; the other commands never need it)."""
    import trimesh

    return trimesh


def _one_line(exc: BaseException, limit: int = 160) -> str:
    """An exception as a short single line, for wrapping trimesh's errors."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _check_path(path: Path, up_axis: str) -> str:
    """Validate the arguments before any parsing; returns the lower-case extension."""
    where = str(path)
    if up_axis not in ("Y", "Z"):
        raise refuse(f"{where}: up_axis", f"expected 'Y' or 'Z', got {up_axis!r}")
    if not path.exists():
        raise refuse(where, "file not found; expected a path to a mesh file")
    if not path.is_file():
        raise refuse(where, "is not a file; expected a path to a mesh file")
    ext = path.suffix.lower().lstrip(".")
    formats = ", ".join("." + f for f in SUPPORTED_FORMATS)
    if ext not in SUPPORTED_FORMATS:
        shown = f".{ext}" if ext else "no extension"
        raise refuse(where, f"unsupported format ({shown}); expected one of {formats}")
    if ext in _FORMAT_NEEDS and ext not in _trimesh().available_formats():
        need = _FORMAT_NEEDS.get(ext, "an optional trimesh dependency")
        raise refuse(where, f"reading .{ext} needs the Python package {need}; install it")
    if path.stat().st_size == 0:
        raise refuse(where, "file is empty (0 bytes); expected a triangle mesh")
    return ext


def _load_scene(path: Path, ext: str):
    """The file as an unprocessed trimesh.Scene (we weld ourselves); parse errors -> InputError."""
    kwargs = _obj_split(path) if ext == "obj" else {}
    trimesh = _trimesh()
    try:
        loaded = trimesh.load(str(path), force="scene", process=False, **kwargs)
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - any loader failure is bad input, not a crash
        raise refuse(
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
        raise refuse(f"{path}: line {line}",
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


def _loaded_normals(geom) -> np.ndarray | None:
    """(n, 3) float64 vertex normals the file gave (trimesh keeps them in its cache; they are
    not computed here), or None."""
    if "vertex_normals" not in geom._cache:
        return None
    normals = np.asarray(geom._cache["vertex_normals"], dtype=np.float64)
    if normals.shape != (len(geom.vertices), 3) or not np.isfinite(normals).all():
        return None
    return normals


def _turned_normals(normals: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """Unit normals turned by the node transform (its inverse transpose)."""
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


def _part(where: str, vertices, faces, transform, *, geometry: str, node: str,
          nodes: tuple[str, ...], material: str | None, uv=None, normals=None,
          color=None) -> _Part:
    """One geometry instance in world coordinates: its node transform applied to positions
    and normals, and a mirroring transform's winding turned back (uv, normals per corner)."""
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise refuse(where, f"geometry {geometry!r} has face indices outside its vertices")
    transform = np.asarray(transform, dtype=np.float64)
    with np.errstate(all="ignore"):  # an inf coordinate is refused in clean.prepare, in one line
        vertices = vertices @ transform[:3, :3].T + transform[:3, 3]
    face_uv = None if uv is None else uv[faces].astype(np.float32)
    corner_normal = None
    if normals is not None:
        corner_normal = _turned_normals(normals, transform)[faces].astype(np.float32)
    if np.linalg.det(transform[:3, :3]) < 0:
        # A mirroring node turns the winding inside out: swap two corners to keep it CCW.
        faces = faces[:, [0, 2, 1]]
        face_uv = None if face_uv is None else face_uv[:, [0, 2, 1]]
        corner_normal = None if corner_normal is None else corner_normal[:, [0, 2, 1]]
    aliases = [geometry] + ([material] if material is not None else []) + list(nodes)
    return _Part(vertices=vertices, faces=faces, uv=face_uv, color=color, geometry=geometry,
                 node=node, nodes=nodes, aliases=tuple(dict.fromkeys(aliases)),
                 normals=corner_normal)


def _flatten(scene, where: str) -> list[_Part]:
    """Every triangle mesh instance of the scene with its node transform applied."""
    trimesh = _trimesh()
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
        parts.append(_part(where, vertices, faces, transform, geometry=str(geom_name),
                           node=str(node), nodes=tuple(_node_names(scene.graph, node)),
                           material=_material_name(geom), uv=_visual_uv(geom),
                           normals=_loaded_normals(geom), color=_visual_color(geom)))
    if not parts:
        if points:
            raise refuse(
                where,
                f"expected a triangle mesh, found a point cloud with {points} points and no faces",
            )
        if others:
            raise refuse(
                where, f"expected a triangle mesh, found only {others} line/curve geometries"
            )
        raise refuse(where, "expected a triangle mesh, found no faces")
    return parts


def _plain_parts(path: Path, ext: str) -> list[_Part] | None:
    """The one part of a plain PLY file, read without trimesh (inputs/mesh/ply.py), as
    trimesh's scene of it would give it: one geometry named after the file, at the identity;
    None for any other file."""
    if ext != "ply":
        return None
    from burnbake.inputs.mesh.ply import read_plain_ply

    arrays = read_plain_ply(path)
    if arrays is None:
        return None
    name = path.name
    return [_part(str(path), *arrays, np.eye(4), geometry=name, node=name, nodes=(name,),
                  material=None)]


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
    parts = _plain_parts(path, ext) or _flatten(_load_scene(path, ext), str(path))
    vertices, faces, face_uv, face_group, color, normals = _concatenate(parts)
    names = _group_names(parts)
    aliases = tuple(tuple(dict.fromkeys((n,) + p.aliases)) for n, p in zip(names, parts))
    return prepare(
        vertices, faces, face_uv, face_group, color, tuple(names), aliases, str(path), path.name,
        count=count, corner_normal=normals,
    )
