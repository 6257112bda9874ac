"""A cache's exported frames as arrays: the mesh's per-vertex tracks and the pools' sprite slots.

Read through the cache reader (outputs/usd/reader.py), in world space (a prim's transform is
applied, as the preview draws it). Nothing here writes files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from burnbake.outputs.usd.names import EMISSION_PRIMVAR, MESH_PATH
from burnbake.preview.frames import DEFAULT_ALBEDO, DEFAULT_SMOKE, triangulate

_PER_VERTEX = ("vertex", "varying")


@dataclass
class MeshTrack:
    """The mesh over F exported frames, N vertices, T triangles (constant topology).

    points (F, N, 3) float32; normals (F, N, 3) float32 (the cache's per-vertex normals, else
    area-weighted unit ones of the triangles; only their direction is used); albedo, emission (F, N, 3) float32 linear
    (displayColor, burn:emission; absent ones are DEFAULT_ALBEDO and 0); triangles (T, 3) int32
    vertex indices; corner_uv (T, 3, 2) float32 the cache's st per triangle corner, or None.
    """

    points: np.ndarray
    normals: np.ndarray
    albedo: np.ndarray
    emission: np.ndarray
    triangles: np.ndarray
    corner_uv: np.ndarray | None


@dataclass
class SpriteTrack:
    """One pool (fire or smoke) over F frames as S fixed slots.

    centre (F, S, 3) float32 world centre of each live sprite; size (F, S) float32 its full
    width (twice its longest half-axis, as the preview draws it), 0 for a dead slot; color
    (F, S, 3) float32 (fire: burn:emission, else displayColor; smoke: displayColor); opacity
    (F, S) float32 (smoke's burn:opacity / displayOpacity; 1 for fire). Dead slots are 0.
    """

    centre: np.ndarray
    size: np.ndarray
    color: np.ndarray
    opacity: np.ndarray

    @property
    def live(self) -> np.ndarray:
        return self.size > 0


def _world(points: np.ndarray, xform: np.ndarray | None) -> np.ndarray:
    return points if xform is None else (points @ xform[:3, :3] + xform[3, :3]).astype(np.float32)


def _per_vertex(value, n: int, default) -> np.ndarray:
    """(n, 3) float32 of a primvar (values, interpolation), or ``default`` where it does not fit."""
    if value is not None:
        a, interpolation = value
        a = np.asarray(a, np.float32).reshape(-1, 3)
        if interpolation in _PER_VERTEX and len(a) == n:
            return a
        if interpolation == "constant" and len(a):
            return np.repeat(a[:1], n, 0)
    return np.broadcast_to(np.float32(default), (n, 3))


def vertex_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(N, 3) float32 area-weighted unit normals of the triangles about each vertex (+up where
    a vertex has none)."""
    p = points.astype(np.float64)
    a, b, c = p[triangles[:, 0]], p[triangles[:, 1]], p[triangles[:, 2]]
    face = np.cross(b - a, c - a)
    out = np.zeros_like(p)
    for k in range(3):
        np.add.at(out, triangles[:, k], face)
    return unit(out)


def unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` scaled to unit length; zero rows become (0, 1, 0)."""
    v = np.asarray(v, np.float64)
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(length > 1e-20, v / np.where(length > 1e-20, length, 1.0),
                    np.array([0.0, 1.0, 0.0])).astype(np.float32)


def read_mesh_track(reader, frames: list[int]) -> MeshTrack:
    """The mesh at each of ``frames`` (a constant-topology cache)."""
    first = reader.mesh_frame(frames[0])
    tri_corner, _ = triangulate(first["counts"], first["indices"])
    triangles = np.asarray(first["indices"], np.int32)[tri_corner].reshape(-1, 3)
    corner_uv = None
    st = first["primvars"].get("st")
    if st is not None:
        values, interpolation = st
        values = np.asarray(values, np.float32).reshape(-1, 2)
        if interpolation == "faceVarying" and len(values) == len(first["indices"]):
            corner_uv = values[tri_corner]
        elif interpolation in _PER_VERTEX and len(values) == len(first["points"]):
            corner_uv = values[triangles]
    n = len(first["points"])
    shape = (len(frames), n, 3)
    track = MeshTrack(points=np.zeros(shape, np.float32), normals=np.zeros(shape, np.float32),
                      albedo=np.zeros(shape, np.float32), emission=np.zeros(shape, np.float32),
                      triangles=triangles, corner_uv=corner_uv)
    direct = _direct_attributes(reader, first, n)
    for k, frame in enumerate(frames):
        if direct is not None and k > 0:
            for key, attr in direct.items():
                value = np.asarray(attr.Get(frame), np.float32)
                if value.shape != (n, 3):  # a constant topology keeps its point count
                    raise ValueError(f"frame {frame}: {key} of shape {value.shape}, expected "
                                     f"({n}, 3)")
                getattr(track, key)[k] = value
        else:
            _fill_frame(track, k, first if k == 0 else reader.mesh_frame(frame), n, frame)
    return track


def _direct_attributes(reader, first: dict, n: int) -> dict | None:
    """MeshTrack field → the USD attribute to read it from frame by frame (the quick path:
    mesh_frame also reads every other primvar), or None where a frame needs mesh_frame's
    general handling: a transform on the mesh, normals or colours that are not plain
    per-vertex arrays."""
    from pxr import UsdGeom

    mesh = UsdGeom.Mesh(reader.stage.GetPrimAtPath(str(MESH_PATH)))
    if first["xform"] is not None or UsdGeom.Xformable(mesh).TransformMightBeTimeVarying():
        return None
    normals = first.get("normals")
    if normals is None or first.get("normals_interpolation") not in _PER_VERTEX \
            or len(normals) != n:
        return None
    out = {"points": mesh.GetPointsAttr(), "normals": mesh.GetNormalsAttr()}
    primvars = UsdGeom.PrimvarsAPI(mesh)
    for key, name in (("albedo", "displayColor"), ("emission", EMISSION_PRIMVAR)):
        pv = primvars.GetPrimvar(name)
        value = first["primvars"].get(name)
        if not pv or value is None or pv.IsIndexed() or value[1] not in _PER_VERTEX \
                or len(value[0]) != n or pv.GetAttr().GetNumTimeSamples() == 0:
            return None
        out[key] = pv.GetAttr()
    return out


def _fill_frame(track: MeshTrack, k: int, m: dict, n: int, frame: int) -> None:
    """Frame index ``k`` of ``track`` from mesh_frame's dict ``m`` (the general path)."""
    if len(m["points"]) != n:  # a constant topology keeps its point count; say so if not
        raise ValueError(f"frame {frame}: {len(m['points'])} points, expected {n}")
    track.points[k] = _world(m["points"], m["xform"])
    normals = m.get("normals")
    if normals is not None and m.get("normals_interpolation") in _PER_VERTEX \
            and len(normals) == n:
        if m["xform"] is not None:
            normals = normals @ np.linalg.inv(m["xform"][:3, :3]).T
        track.normals[k] = unit(normals)
    else:
        track.normals[k] = vertex_normals(track.points[k], track.triangles)
    track.albedo[k] = _per_vertex(m["primvars"].get("displayColor"), n, DEFAULT_ALBEDO)
    track.emission[k] = _per_vertex(m["primvars"].get(EMISSION_PRIMVAR), n, (0.0, 0.0, 0.0))


def _column(d: dict, key: str, n: int, width: int, default) -> np.ndarray:
    """A per-instance array of pool frame ``d`` ((values, interpolation) pairs for primvars),
    (n, width) float32, ``default`` where absent or the wrong length."""
    value = d.get(key)
    if isinstance(value, tuple):
        value, interpolation = value
        value = np.asarray(value, np.float32).reshape(-1, width)
        if interpolation == "constant" and len(value):
            value = np.repeat(value[:1], n, 0)
    if value is None or len(value) != n:
        return np.broadcast_to(np.float32(default), (n, width))
    return np.asarray(value, np.float32).reshape(n, width)


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (n, 3) ``v`` by unit quaternions (n, 4) (i, j, k, real)."""
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(norm > 0, q / np.where(norm > 0, norm, 1.0), np.array([0.0, 0.0, 0.0, 1.0]))
    u, w = q[:, :3], q[:, 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def sprite_slots(d: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pool frame ``d`` (CacheReader.pool_frame) → (centre (n, 3), size (n,), live (n,) bool) per
    array slot: the centre of each instance's scaled, turned prototype box and twice its
    longest half-axis (the preview's sprite; the instancer's transform applied)."""
    positions = np.asarray(d.get("positions", np.zeros((0, 3))), np.float64).reshape(-1, 3)
    n = len(positions)
    ids = d.get("ids")
    ids = np.arange(n) if ids is None or len(ids) != n else ids
    bounds = np.asarray(d["bounds"], np.float64).reshape(-1, 2, 3)
    proto = d.get("proto_indices")
    proto = np.zeros(n, np.int32) if proto is None or len(proto) != n else proto
    live = ~np.isin(ids, d["invisible_ids"]) & (proto >= 0) & (proto < max(len(bounds), 1))
    live &= np.isfinite(positions).all(axis=1)
    if not len(bounds):
        bounds = np.zeros((1, 2, 3))
    box = bounds[np.clip(proto, 0, len(bounds) - 1)]
    scales = _column(d, "scales", n, 3, (1.0, 1.0, 1.0)).astype(np.float64)
    q = _column(d, "orientations", n, 4, (0.0, 0.0, 0.0, 1.0)).astype(np.float64)
    centre = positions + _rotate(q, 0.5 * (box[:, 0] + box[:, 1]) * scales)
    half = 0.5 * (box[:, 1] - box[:, 0]) * np.abs(scales)  # the box's half-axes, local
    xf = d.get("xform")
    if xf is not None:
        centre = centre @ xf[:3, :3] + xf[3, :3]
        # each turned half-axis through the transform; the longest is the radius
        axes = np.stack([_rotate(q, np.eye(3)[k] * half[:, k:k + 1]) for k in range(3)], 1)
        radius = np.linalg.norm(axes @ xf[:3, :3], axis=2).max(1)
    else:
        radius = half.max(1)  # a rotation keeps each half-axis's length
    return centre, 2.0 * radius * live, live


def read_sprite_track(reader, name: str, frames: list[int]) -> SpriteTrack:
    """Pool ``name`` ("Fire" or "Smoke") at each of ``frames``. An instancer's array index is
    the slot; a Points-only pool (live particles only) gives each id the first free slot."""
    per_frame = [reader.pool_frame(name, f) for f in frames]
    from_points = name not in reader.instancers
    slots = _assign_slots(per_frame) if from_points else None
    if from_points:
        count = max((int(s.max()) + 1 for s in slots if len(s)), default=0)
    else:
        count = max((len(d.get("positions", ())) for d in per_frame), default=0)
    shape = (len(frames), count)
    track = SpriteTrack(centre=np.zeros((*shape, 3), np.float32), size=np.zeros(shape, np.float32),
                        color=np.zeros((*shape, 3), np.float32),
                        opacity=np.zeros(shape, np.float32))
    for k, d in enumerate(per_frame):
        centre, size, live = sprite_slots(d)
        n = len(centre)
        index = slots[k] if from_points else np.arange(n)
        index, live = index[live], np.flatnonzero(live)
        if name == "Fire":
            color = _column(d, EMISSION_PRIMVAR, n, 3, (0.0, 0.0, 0.0)) \
                if EMISSION_PRIMVAR in d else _column(d, "displayColor", n, 3, (1.0, 1.0, 1.0))
            opacity = np.ones(n, np.float32)
        else:
            color = _column(d, "displayColor", n, 3, DEFAULT_SMOKE)
            alpha_key = "burn:opacity" if "burn:opacity" in d else "displayOpacity"
            opacity = _column(d, alpha_key, n, 1, (1.0,))[:, 0]
        track.centre[k, index] = centre[live]
        track.size[k, index] = size[live]
        track.color[k, index] = color[live]
        track.opacity[k, index] = opacity[live]
    return track


def _assign_slots(per_frame: list[dict]) -> list[np.ndarray]:
    """For Points pools: per frame, the slot of each particle, an id keeping its slot while it
    lives and a new id taking the lowest slot free."""
    held: dict[int, int] = {}
    out = []
    for d in per_frame:
        ids = d.get("ids")
        n = len(d.get("positions", ()))
        ids = np.arange(n) if ids is None or len(ids) != n else np.asarray(ids)
        alive = set(int(i) for i in ids)
        held = {i: s for i, s in held.items() if i in alive}
        used = set(held.values())
        free = (s for s in range(n + len(used) + 1) if s not in used)
        slots = np.empty(n, np.int64)
        for j, i in enumerate(ids):
            i = int(i)
            if i not in held:
                held[i] = next(free)
            slots[j] = held[i]
        out.append(slots)
    return out
