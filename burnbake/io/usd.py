"""The USD cache: a streaming writer for a bake and a reader for `burnbake info` (MODEL §10).

    /Burn          Xform, the default prim; customData = the bake's metadata
      Mesh         Mesh: per frame points, normals, extent, displayColor, primvars
                   burn:temperature, burn:char, burn:state; topology and st once (`constant`),
                   or faceVertexCounts/Indices and the st indices per frame (`varying`)
      Blocks       PointInstancer, purpose guide, prototype Prototypes/Cube (size 1): ids, scales,
                   protoIndices once; positions, orientations, invisibleIds, extent per frame
      Fire         PointInstancer, prototype Prototypes/Flame (sphere, diameter 1): positions,
                   velocities, scales, ids, protoIndices, invisibleIds, extent and primvars
                   displayColor, burn:temperature (one value per instance) per frame
      Smoke        the same with Prototypes/Puff, and primvars displayColor, burn:opacity,
                   displayOpacity
      Looks        Scope of UsdPreviewSurface materials: Burnt (the mesh), Flame, Smoke

`CacheWriter` owns the stage, its metadata, the periodic saves and the temp-file/rename lifecycle.
Each part of the scene (MeshPart, and an InstancerPart for blocks, fire and smoke) is a small class
that defines its prims once and writes its own arrays at a time code. A part checks and converts a
frame's arrays in prepare() and only then writes them, so the writer can refuse a bad frame before
any part has touched the stage.

This module takes numpy arrays and plain values; it knows nothing of numba, presets or click.
"""

from __future__ import annotations

import ctypes
import math
import os
import pathlib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom, UsdShade, Vt

from burnbake import config
from burnbake.errors import BurnbakeError, InputError

ROOT_PATH = Sdf.Path("/Burn")
MESH_PATH = ROOT_PATH.AppendChild("Mesh")
LOOKS_PATH = ROOT_PATH.AppendChild("Looks")
BLOCKS_PATH = ROOT_PATH.AppendChild("Blocks")
FIRE_PATH = ROOT_PATH.AppendChild("Fire")
SMOKE_PATH = ROOT_PATH.AppendChild("Smoke")
INSTANCERS = {"Blocks": BLOCKS_PATH, "Fire": FIRE_PATH, "Smoke": SMOKE_PATH}

# Vertex states as stored in burn:state (MODEL's COLD, READY, BURNING, BURNT, INERT).
from ..physics import STATE_NAMES  # plain constants: physics/__init__ imports no numba

TEMPERATURE_PRIMVAR = "burn:temperature"
CHAR_PRIMVAR = "burn:char"
STATE_PRIMVAR = "burn:state"
OPACITY_PRIMVAR = "burn:opacity"

TOPOLOGIES = ("constant", "varying")

_SUFFIXES = (".usdc", ".usd")

# GfRange3f's empty box, (FLT_MAX, -FLT_MAX): what USD's own extent computations give for an
# instancer with every instance hidden, and what UsdGeomBBoxCache reads as "nothing here".
_FLT_MAX = float(np.finfo(np.float32).max)
_EMPTY_EXTENT = np.array([[_FLT_MAX] * 3, [-_FLT_MAX] * 3], np.float32)


# --------------------------------------------------------------------------------------------
# array conversion (numpy → Vt): a shape check, then one copy into a new VtArray


def _checked(a, dtype, shape: tuple, name: str) -> np.ndarray:
    """``a`` as a C-contiguous array of ``dtype``; ``shape`` entries of None match any length."""
    a = np.ascontiguousarray(a, dtype=dtype)
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {a.shape}")
    return a


def _checked_ints(a, dtype, shape: tuple, name: str) -> np.ndarray:
    """_checked for index and id arrays: a float array is refused rather than truncated (an
    empty one of any dtype is fine, so a plain ``[]`` will do)."""
    raw = np.asarray(a)
    if raw.size and raw.dtype.kind not in "iub":
        raise ValueError(f"{name}: expected integers, got {raw.dtype}")
    return _checked(raw, dtype, shape, name)


def _copy_into_new(vt_type, a: np.ndarray):
    """A new ``vt_type`` holding ``a`` (C-contiguous, matching dtype), by one memcpy.

    FromNumpy converts element by element (~1 GB/s: 1.2 ms for 100k points); a freshly
    allocated VtArray is owned by us alone, so filling its buffer directly is safe and ~10x
    faster. Its numpy view is read-only only because Python cannot see that it is unshared.
    """
    out = vt_type(len(a))
    view = np.asarray(out)
    if view.nbytes != a.nbytes:
        raise AssertionError("VtArray buffer does not match the array")  # caught by the probe
    ctypes.memmove(view.ctypes.data, a.ctypes.data, a.nbytes)
    return out


# Every VtArray type this module fills, with the numpy layout it copies from. Vt.QuathArray
# holds (i, j, k, real) halves, the same order the callers give (and FromNumpy takes).
_VT_LAYOUTS = (
    (Vt.Vec3fArray, np.float32, (3,)),
    (Vt.Vec2fArray, np.float32, (2,)),
    (Vt.FloatArray, np.float32, ()),
    (Vt.IntArray, np.int32, ()),
    (Vt.Int64Array, np.int64, ()),
    (Vt.QuathArray, np.float16, (4,)),
)


def _direct_copy_works() -> bool:
    """Whether _copy_into_new round-trips every type above on this USD build (else FromNumpy)."""
    try:
        for vt_type, dtype, tail in _VT_LAYOUTS:
            probe = np.arange(4 * math.prod(tail), dtype=dtype).reshape((4, *tail))
            if not np.array_equal(np.asarray(_copy_into_new(vt_type, probe)), probe):
                return False
        return True
    except Exception:
        return False


_DIRECT_COPY = _direct_copy_works()


def _to_vt(vt_type, a: np.ndarray):
    return _copy_into_new(vt_type, a) if _DIRECT_COPY else vt_type.FromNumpy(a)


def _vec3f(a, n: int | None, name: str) -> Vt.Vec3fArray:
    return _to_vt(Vt.Vec3fArray, _checked(a, np.float32, (n, 3), name))


def _floats(a, n: int | None, name: str) -> Vt.FloatArray:
    return _to_vt(Vt.FloatArray, _checked(a, np.float32, (n,), name))


def _ints(a, n: int | None, name: str) -> Vt.IntArray:
    return _to_vt(Vt.IntArray, _checked(a, np.int32, (n,), name))


def _extent(points: np.ndarray) -> Vt.Vec3fArray:
    """The (2, 3) float32 axis-aligned bounds of ``points`` (V, 3); a NaN point gives NaN bounds."""
    # Reducing the contiguous (3, V) transpose is ~20x faster than min(axis=0) on (V, 3).
    cols = np.ascontiguousarray(points.T)
    return Vt.Vec3fArray.FromNumpy(np.stack([cols.min(axis=1), cols.max(axis=1)]))


def _rotation_matrices(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) float64 rotations (column vectors) of quaternions ``q`` (N, 4) as (i, j, k, real).

    Not normalised: PointInstancer's instance transforms use this formula on the stored quath
    as is, so a half quaternion a little off unit length gives the matrix USD draws."""
    x, y, z, w = q.astype(np.float64).T
    return np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
    ], axis=1).reshape(-1, 3, 3)


def _instancer_extent(positions, proto_bounds, proto_indices, scales, orientations, visible):
    """The (2, 3) float32 bounds of a PointInstancer's visible instances, as USD computes them:
    each prototype's extent box, scaled, rotated and moved, then boxed again. (Computed here, not
    by ComputeExtentAtTime: it needs the arrays on the stage first, and it bounds only
    default-purpose prototypes, so it gives the guide blocks an empty box.)

    positions (N, 3) float32; proto_bounds (P, 2, 3) float64 prototype extents; proto_indices
    (N,) int32; scales (N, 3) float32 or None; orientations (N, 4) (i, j, k, real) or None;
    visible (N,) bool or None (all). No visible instance gives the empty box.
    """
    if visible is not None:
        positions, proto_indices = positions[visible], proto_indices[visible]
        scales = None if scales is None else scales[visible]
        orientations = None if orientations is None else orientations[visible]
    if len(positions) == 0:
        return _EMPTY_EXTENT
    if len(proto_bounds) == 1:  # one prototype (all of ours): broadcast, no gather
        lo, hi = proto_bounds[0]
    else:
        lo, hi = proto_bounds[proto_indices, 0], proto_bounds[proto_indices, 1]
    center, half = (lo + hi) / 2, (hi - lo) / 2
    if scales is not None:
        center, half = center * scales, half * np.abs(scales)
    if orientations is not None:
        center, half = (np.broadcast_to(a, positions.shape) for a in (center, half))
        rot = _rotation_matrices(orientations)
        center = np.einsum("nij,nj->ni", rot, center)
        half = np.einsum("nij,nj->ni", np.abs(rot), half)
    center = center + positions
    # reduced along contiguous rows of the transposes, as in _extent
    lo, hi = np.ascontiguousarray((center - half).T), np.ascontiguousarray((center + half).T)
    return np.stack([lo.min(axis=1), hi.max(axis=1)]).astype(np.float32)


# --------------------------------------------------------------------------------------------
# looks: UsdPreviewSurface materials under /Burn/Looks


def _primvar_reader(stage, material_path: Sdf.Path, name: str, varname: str, fallback):
    """A UsdPrimvarReader_float3 (a 3-tuple ``fallback``) or _float (a float) shader reading
    ``varname``; returns its ``result`` output."""
    vector = isinstance(fallback, tuple)
    reader = UsdShade.Shader.Define(stage, material_path.AppendChild(name))
    reader.CreateIdAttr("UsdPrimvarReader_float3" if vector else "UsdPrimvarReader_float")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(varname)
    value_type = Sdf.ValueTypeNames.Float3 if vector else Sdf.ValueTypeNames.Float
    reader.CreateInput("fallback", value_type).Set(fallback)
    return reader.CreateOutput("result", value_type)


def _preview_surface(stage, material: UsdShade.Material, *, roughness: float) -> UsdShade.Shader:
    surface = UsdShade.Shader.Define(stage, material.GetPath().AppendChild("Surface"))
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(roughness))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    return surface


def define_looks(stage: Usd.Stage, looks_path: Sdf.Path, *, roughness: float) -> UsdShade.Material:
    """/Burn/Looks and its Burnt material: a UsdPreviewSurface whose diffuse colour is the mesh's
    displayColor (charring and ember glow are already in it, so there is no emissive term)."""
    UsdGeom.Scope.Define(stage, looks_path)
    material = UsdShade.Material.Define(stage, looks_path.AppendChild("Burnt"))
    color = _primvar_reader(stage, material.GetPath(), "DisplayColor", "displayColor",
                            (0.5, 0.5, 0.5))
    surface = _preview_surface(stage, material, roughness=roughness)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(color)
    return material


def define_flame_material(stage: Usd.Stage, looks_path: Sdf.Path) -> UsdShade.Material:
    """Looks/Flame: black diffuse, emission = the instance's displayColor (the flame's colour
    already follows its temperature, so the surface only has to glow with it)."""
    material = UsdShade.Material.Define(stage, looks_path.AppendChild("Flame"))
    color = _primvar_reader(stage, material.GetPath(), "DisplayColor", "displayColor",
                            (1.0, 0.45, 0.1))
    surface = _preview_surface(stage, material, roughness=1.0)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set((0.0, 0.0, 0.0))
    surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(color)
    return material


def define_smoke_material(stage: Usd.Stage, looks_path: Sdf.Path) -> UsdShade.Material:
    """Looks/Smoke: a rough diffuse surface coloured by the instance's displayColor (grey where
    none is read) and as opaque as its displayOpacity, so a puff fades as it ages."""
    material = UsdShade.Material.Define(stage, looks_path.AppendChild("Smoke"))
    path = material.GetPath()
    color = _primvar_reader(stage, path, "DisplayColor", "displayColor", (0.5, 0.5, 0.5))
    opacity = _primvar_reader(stage, path, "DisplayOpacity", "displayOpacity", 1.0)
    surface = _preview_surface(stage, material, roughness=1.0)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(color)
    surface.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(opacity)
    return material


def bind_material(prim: Usd.Prim, material: UsdShade.Material) -> None:
    """Bind ``material`` to ``prim``, applying MaterialBindingAPI (validators require it)."""
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


# --------------------------------------------------------------------------------------------
# parts: each defines its prims once and writes its per-frame arrays


Commit = Callable[[Usd.TimeCode], None]  # writes one prepared frame of a part at a time code


class MeshPart:
    """/Burn/Mesh: a triangle mesh with per-vertex arrays at every frame.

    faces    : (F, 3) int   vertex indices, counter-clockwise (rightHanded); for `varying`
               topology the full face list, which face_ids in write() index
    face_uv  : (F, 3, 2) float32 or None   per-corner texture coordinates → primvar st
    topology : "constant" (faceVertexCounts/Indices and st written once) or "varying"
               (faceVertexCounts/Indices and st's indices sampled at every frame from write()'s
               faces and face_ids; st's values, the distinct uvs of the full list, once)
    """

    def __init__(self, stage: Usd.Stage, path: Sdf.Path, *, faces, face_uv=None,
                 topology: str = "constant"):
        if topology not in TOPOLOGIES:
            raise ValueError(f"topology: expected one of {TOPOLOGIES}, got {topology!r}")
        faces = _checked(faces, np.int32, (None, 3), "faces")
        if len(faces) == 0:
            raise ValueError("faces: the mesh has no triangles")
        if faces.min() < 0:
            raise ValueError("faces: negative vertex index")
        self.topology = topology
        self.varying = topology == "varying"
        self.n_faces = len(faces)
        self.min_vertices = int(faces.max()) + 1
        self.n_vertices: int | None = None  # fixed by the first frame
        # per frame: points, normals, colors (3 float32 each), temperature, char, state (4 bytes)
        self.frame_bytes = len(np.unique(faces)) * (3 * 4 * 3 + 4 * 3)
        if self.varying:  # per face: 3 indices and a count, and 3 st indices
            self.frame_bytes += self.n_faces * 4 * (4 + (3 if face_uv is not None else 0))

        mesh = UsdGeom.Mesh.Define(stage, path)
        self.prim = mesh.GetPrim()
        self._counts = mesh.CreateFaceVertexCountsAttr()
        self._indices = mesh.CreateFaceVertexIndicesAttr()
        if not self.varying:
            self._counts.Set(_to_vt(Vt.IntArray, np.full(len(faces), 3, np.int32)))
            self._indices.Set(_to_vt(Vt.IntArray, faces.reshape(-1)))
        mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)  # a triangle mesh, not a cage
        mesh.CreateDoubleSidedAttr(False)

        primvars = UsdGeom.PrimvarsAPI(mesh)
        self._st_indices = None  # varying topology with uvs: the st indices attribute, sampled
        self._corner_uv: np.ndarray | None = None  # (F, 3) int32 index into st's values
        if face_uv is not None:
            uv = _checked(face_uv, np.float32, (self.n_faces, 3, 2), "face_uv").reshape(-1, 2)
            # indexed: seams aside, corners share their vertex's uv, so this is ~6x smaller
            values, indices = np.unique(uv, axis=0, return_inverse=True)
            corner_uv = np.ascontiguousarray(indices.reshape(-1), np.int32)
            st = primvars.CreatePrimvar(
                "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
            )
            st.Set(Vt.Vec2fArray.FromNumpy(np.ascontiguousarray(values, np.float32)))
            if self.varying:
                # The values stay put; which of them each frame's corners use follows its faces.
                self._st_indices = st.CreateIndicesAttr()
                self._corner_uv = corner_uv.reshape(-1, 3)
            else:
                st.SetIndices(_to_vt(Vt.IntArray, corner_uv))

        # Per-frame attributes: created once here, sampled in write().
        self._points = mesh.CreatePointsAttr()
        self._normals = mesh.CreateNormalsAttr()
        mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
        self._extent = mesh.CreateExtentAttr()
        self._colors = mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).GetAttr()

        def vertex_primvar(name, type_name, doc):
            pv = primvars.CreatePrimvar(name, type_name, UsdGeom.Tokens.vertex)
            pv.GetAttr().SetDocumentation(doc)
            return pv.GetAttr()

        floats, ints = Sdf.ValueTypeNames.FloatArray, Sdf.ValueTypeNames.IntArray
        self._temperature = vertex_primvar(
            TEMPERATURE_PRIMVAR, floats, "Vertex temperature in [0, 1]; 1 at ignition."
        )
        self._char = vertex_primvar(
            CHAR_PRIMVAR, floats, "Char = 1 - L/L0: 0 fresh, 1 burnt out (0 for INERT)."
        )
        states = ", ".join(f"{i} {n.upper()}" for i, n in enumerate(STATE_NAMES))
        self._state = vertex_primvar(STATE_PRIMVAR, ints, f"Vertex state: {states}.")
        self._state.SetCustomDataByKey("states", {str(i): n for i, n in enumerate(STATE_NAMES)})

    def prepare(self, *, points, normals, colors, temperature, char, state, faces=None,
                face_ids=None) -> Commit:
        """Check and convert one frame (as in write()); returns the commit that writes it."""
        pts = _checked(points, np.float32, (self.n_vertices, 3), "points")
        n = len(pts)
        if n < self.min_vertices:
            raise ValueError(f"points: {n} vertices, faces use {self.min_vertices}")
        # Convert and check everything before touching the stage: a bad frame writes nothing.
        values = [
            (self._points, _to_vt(Vt.Vec3fArray, pts)),
            (self._extent, _extent(pts)),
            (self._normals, _vec3f(normals, n, "normals")),
            (self._colors, _vec3f(colors, n, "colors")),
            (self._temperature, _floats(temperature, n, "temperature")),
            (self._char, _floats(char, n, "char")),
            (self._state, _ints(state, n, "state")),
        ]
        if self.varying:
            values += self._topology(faces, face_ids, n)
        elif faces is not None or face_ids is not None:
            raise ValueError("faces: the topology is constant, given once to the constructor")

        def commit(time: Usd.TimeCode) -> None:
            self.n_vertices = n
            for attr, value in values:
                attr.Set(value, time)

        return commit

    def _topology(self, faces, face_ids, n_points: int) -> list:
        """This frame's faceVertexCounts/Indices (and st indices) for varying topology."""
        if faces is None:
            raise ValueError("faces: varying topology needs this frame's faces")
        tri = _checked_ints(faces, np.int32, (None, 3), "faces")
        if tri.size and (tri.min() < 0 or tri.max() >= n_points):
            raise ValueError(f"faces: vertex indices outside [0, {n_points})")
        values = [
            (self._counts, _to_vt(Vt.IntArray, np.full(len(tri), 3, np.int32))),
            (self._indices, _to_vt(Vt.IntArray, tri.reshape(-1))),
        ]
        if face_ids is None:
            if self._st_indices is not None:
                raise ValueError("face_ids: varying topology with uvs needs this frame's face_ids")
            return values
        ids = _checked_ints(face_ids, np.int32, (len(tri),), "face_ids")
        if ids.size and (ids.min() < 0 or ids.max() >= self.n_faces):
            raise ValueError(f"face_ids: outside [0, {self.n_faces}), the constructor's faces")
        if self._st_indices is not None:
            corners = np.ascontiguousarray(self._corner_uv[ids].reshape(-1))
            values.append((self._st_indices, _to_vt(Vt.IntArray, corners)))
        return values

    def write(self, time: Usd.TimeCode, *, points, normals, colors, temperature, char, state,
              faces=None, face_ids=None) -> None:
        """Sample every per-vertex array at ``time``; all are (V,) or (V, 3), V fixed by frame 1.

        points (V, 3) float32, normals (V, 3) float32 unit, colors (V, 3) float32 linear RGB,
        temperature (V,) float32 in [0, 1], char (V,) float32 in [0, 1], state (V,) int
        (index into STATE_NAMES; any integer dtype).
        Varying topology only (refused for constant): faces (F', 3) int32, this frame's
        triangles, indexing the V points (some points may go unused), and face_ids (F',) int32,
        the row of each in the constructor's faces, which keeps st right (needed with face_uv).
        """
        self.prepare(points=points, normals=normals, colors=colors, temperature=temperature,
                     char=char, state=state, faces=faces, face_ids=face_ids)(time)


def _unit_cube(stage: Usd.Stage, path: Sdf.Path) -> UsdGeom.Boundable:
    """A Cube of size 1 at the origin: an instance's scales are then its box's edge lengths."""
    cube = UsdGeom.Cube.Define(stage, path)
    cube.CreateSizeAttr(1.0)
    cube.CreateExtentAttr(Vt.Vec3fArray([(-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)]))  # not size 2's
    return cube


def _unit_sphere(stage: Usd.Stage, path: Sdf.Path) -> UsdGeom.Boundable:
    """A Sphere of radius 0.5 (diameter 1) at the origin: an instance's scales are diameters."""
    sphere = UsdGeom.Sphere.Define(stage, path)
    sphere.CreateRadiusAttr(0.5)
    sphere.CreateExtentAttr(Vt.Vec3fArray([(-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)]))  # not radius 1's
    return sphere


# per-instance primvar types → (VtArray type, per-instance shape)
_PRIMVAR_LAYOUTS = {
    Sdf.ValueTypeNames.FloatArray: (Vt.FloatArray, ()),
    Sdf.ValueTypeNames.Color3fArray: (Vt.Vec3fArray, (3,)),
    Sdf.ValueTypeNames.Float3Array: (Vt.Vec3fArray, (3,)),
}


class InstancerPart:
    """A UsdGeom.PointInstancer of ``count`` instances, its prototypes beneath it.

    prototypes : {name: define(stage, path) → UsdGeom.Boundable with an authored extent}, in
                 protoIndices order; each is defined at <path>/Prototypes/<name>
    count      : N, the length of every per-instance array (fixed: a pool, or the blocks)
    purpose    : a UsdGeom purpose token for the instancer, or None (default, not authored)
    primvars   : {name: (type name, doc)} per-instance primvars (FloatArray → (N,) float32,
                 Color3fArray or Float3Array → (N, 3) float32), interpolation vertex, which on a
                 PointInstancer means one value per instance

    Prototypes sit in an ``over "Prototypes"``: the schema's pattern for keeping them out of
    every generic traversal (and so out of renders and importers, except through the
    instancer); ``over`` rather than ``class`` because importers that skip abstract prims
    (Blender's among them) still reach an ``over``'s children through the prototypes rel.

    write() at Usd.TimeCode.Default() authors static arrays (ids, scales, protoIndices that
    never change); a later frame that omits one reuses it for its extent and checks.
    """

    def __init__(self, stage: Usd.Stage, path: Sdf.Path, *, prototypes: dict, count: int,
                 purpose: str | None = None, primvars: dict | None = None):
        if not prototypes:
            raise ValueError("prototypes: an instancer needs at least one")
        self.label = path.name.lower()  # prefixes its error messages: "fire.ids: ..."
        self.count = int(count)
        self.frame_bytes = 0  # per-frame estimate for the save cap; set by whoever builds it
        instancer = UsdGeom.PointInstancer.Define(stage, path)
        self.prim = instancer.GetPrim()
        protos_path = path.AppendChild("Prototypes")
        self.prototypes = [define(stage, protos_path.AppendChild(name))
                           for name, define in prototypes.items()]
        # Defining the prototypes defined their parent too; now make it the `over`.
        stage.GetPrimAtPath(protos_path).SetSpecifier(Sdf.SpecifierOver)
        instancer.CreatePrototypesRel().SetTargets([p.GetPath() for p in self.prototypes])
        # (P, 2, 3) float64 prototype bounds, for the per-frame extent
        self._proto_bounds = np.array(
            [np.asarray(p.GetExtentAttr().Get(), np.float64) for p in self.prototypes])
        if purpose is not None:
            instancer.CreatePurposeAttr(purpose)

        # Created on first write, so an array this instancer never gets has no empty spec.
        self._create = {
            "positions": instancer.CreatePositionsAttr,
            "orientations": instancer.CreateOrientationsAttr,
            "scales": instancer.CreateScalesAttr,
            "velocities": instancer.CreateVelocitiesAttr,
            "ids": instancer.CreateIdsAttr,
            "proto_indices": instancer.CreateProtoIndicesAttr,
            "invisible_ids": instancer.CreateInvisibleIdsAttr,
        }
        self._attrs: dict[str, Usd.Attribute] = {}
        self._extent = instancer.CreateExtentAttr()
        self._primvars = {}
        api = UsdGeom.PrimvarsAPI(instancer)
        for name, (type_name, doc) in (primvars or {}).items():
            if type_name not in _PRIMVAR_LAYOUTS:
                raise ValueError(f"primvar {name}: unsupported type {type_name}")
            pv = api.CreatePrimvar(name, type_name, UsdGeom.Tokens.vertex)
            if doc:
                pv.GetAttr().SetDocumentation(doc)
            self._primvars[name] = (pv.GetAttr(), *_PRIMVAR_LAYOUTS[type_name])
        self._static: dict[str, np.ndarray] = {}  # what write() put at the default time

    def prepare(self, *, static: bool = False, **arrays) -> Commit:
        """Check and convert one sample (as in write()); returns the commit that writes it.

        ``static``: the sample is for the default time (its arrays then serve later frames)."""
        try:
            return self._prepare(static=static, **arrays)
        except ValueError as e:
            raise ValueError(f"{self.label}.{e}") from None

    def _prepare(self, *, positions=None, orientations=None, scales=None, velocities=None,
                 ids=None, proto_indices=None, invisible_ids=None, primvars=None,
                 static: bool = False) -> Commit:
        n = self.count
        arrays = {}  # the checked numpy arrays, kept as static ones for later frames
        values = []  # (schema array name, VtArray): attributes made on first write
        created = []  # (attribute made in __init__, VtArray): primvars, extent

        def add(key, vt_type, a):
            arrays[key] = a
            values.append((key, _to_vt(vt_type, a)))

        if positions is not None:
            add("positions", Vt.Vec3fArray, _checked(positions, np.float32, (n, 3), "positions"))
        if orientations is not None:
            q = _checked(orientations, np.float32, (n, 4), "orientations")
            # quath, the type importers read; the extent uses the halves that are stored
            add("orientations", Vt.QuathArray, q.astype(np.float16))
        if scales is not None:
            add("scales", Vt.Vec3fArray, _checked(scales, np.float32, (n, 3), "scales"))
        if velocities is not None:
            add("velocities", Vt.Vec3fArray,
                _checked(velocities, np.float32, (n, 3), "velocities"))
        if ids is not None:
            a = _checked_ints(ids, np.int64, (n,), "ids")
            if len(np.unique(a)) != n:
                raise ValueError("ids: not unique (an id names one instance)")
            add("ids", Vt.Int64Array, a)
        if proto_indices is not None:
            a = _checked_ints(proto_indices, np.int32, (n,), "proto_indices")
            if a.size and (a.min() < 0 or a.max() >= len(self.prototypes)):
                raise ValueError(f"proto_indices: outside [0, {len(self.prototypes)})")
            add("proto_indices", Vt.IntArray, a)

        known = {**self._static, **arrays}  # this sample's arrays, else the static ones
        visible = None
        if invisible_ids is not None:
            hidden = _checked_ints(invisible_ids, np.int64, (None,), "invisible_ids")
            # without ids, invisibleIds holds instance indices (the schema's rule)
            names = known["ids"] if "ids" in known else np.arange(n, dtype=np.int64)
            if not np.isin(hidden, names).all():
                raise ValueError("invisible_ids: not ids of this instancer's instances")
            add("invisible_ids", Vt.Int64Array, hidden)
            visible = ~np.isin(names, hidden)
        elif "invisible_ids" in self._static:
            names = known["ids"] if "ids" in known else np.arange(n, dtype=np.int64)
            visible = ~np.isin(names, self._static["invisible_ids"])

        for name, a in (primvars or {}).items():
            if name not in self._primvars:
                raise ValueError(f"primvar {name}: not declared on this instancer")
            attr, vt_type, tail = self._primvars[name]
            a = _checked(a, np.float32, (n, *tail), name)
            arrays[name] = a
            created.append((attr, _to_vt(vt_type, a)))

        if "positions" in known:
            pidx = known.get("proto_indices", np.zeros(n, np.int32))
            box = _instancer_extent(known["positions"], self._proto_bounds, pidx,
                                    known.get("scales"), known.get("orientations"), visible)
            created.append((self._extent, Vt.Vec3fArray.FromNumpy(box)))

        def commit(time: Usd.TimeCode) -> None:
            if static:
                self._static.update(arrays)
            for key, value in values:
                if key not in self._attrs:
                    self._attrs[key] = self._create[key]()
                self._attrs[key].Set(value, time)
            for attr, value in created:
                attr.Set(value, time)

        return commit

    def write(self, time: Usd.TimeCode, **arrays) -> None:
        """Sample the given per-instance arrays at ``time`` (Usd.TimeCode.Default(): static).

        positions (N, 3) float32; orientations (N, 4) float32 unit quaternions (i, j, k, real),
        stored as quath; scales (N, 3) float32; velocities (N, 3) float32 in units per second;
        ids (N,) int64, unique; proto_indices (N,) int32; invisible_ids (K,) int64, ids (or,
        without ids, indices) of hidden instances; primvars {name: (N,) or (N, 3) float32}.
        The extent (of the visible instances) is written whenever positions are known.
        """
        self.prepare(static=time.IsDefault(), **arrays)(time)


# --------------------------------------------------------------------------------------------
# the scene's instancers: blocks, fire, smoke


@dataclass
class BlocksSpec:
    """The structural blocks (MODEL §5), drawn as guide cubes by /Burn/Blocks.

    midpoints (B, 3) float32 rest midpoints (the positions a time-less read sees); scales (B, 3)
    float32 the cell size along each OBB axis; ids (B,) int64 stable block indices, unique;
    color (3,) float guide colour (displayColor of the cube prototype).
    """

    midpoints: np.ndarray
    scales: np.ndarray
    ids: np.ndarray
    color: tuple = (0.2, 0.6, 1.0)


@dataclass
class ParticleSpec:
    """A fixed particle pool (MODEL §8), drawn by /Burn/Fire or /Burn/Smoke.

    count : the pool length N, the same every frame; 0 writes no instancer at all (write_frame
            then takes None, or a dict of empty arrays)
    size  : the nominal particle diameter in scene units, recorded on the instancer as
            customData burnbake:particleSize. The prototype is a sphere of diameter 1, so a
            particle's scales are its diameters in scene units (not multiples of ``size``).
    """

    count: int
    size: float = 1.0


def _blocks_part(stage: Usd.Stage, spec: BlocksSpec) -> InstancerPart:
    mid = _checked(spec.midpoints, np.float32, (None, 3), "blocks.midpoints")
    b = len(mid)
    if b == 0:
        raise ValueError("blocks.midpoints: no blocks (pass blocks=None for none)")
    color = _checked(spec.color, np.float32, (3,), "blocks.color")
    part = InstancerPart(stage, BLOCKS_PATH, prototypes={"Cube": _unit_cube}, count=b,
                         purpose=UsdGeom.Tokens.guide)
    guide = UsdGeom.Cube(part.prototypes[0].GetPrim()).CreateDisplayColorPrimvar(
        UsdGeom.Tokens.constant)
    guide.Set(Vt.Vec3fArray.FromNumpy(color[None]))
    # Static: which blocks exist and their size never change; where they are and which are
    # removed does, per frame.
    part.write(Usd.TimeCode.Default(), positions=mid, proto_indices=np.zeros(b, np.int32),
               ids=spec.ids, scales=spec.scales)
    part.frame_bytes = b * (12 + 8 + 8)  # positions, quath orientations, an invisible id
    return part


def _pool_count(spec: ParticleSpec, name: str) -> int:
    """The pool length of ``spec``, refused (ValueError) if it or the size is not usable."""
    count = int(spec.count)
    if count != spec.count or count < 0:
        raise ValueError(f"{name}.count: expected an integer >= 0, got {spec.count!r}")
    if not (math.isfinite(spec.size) and spec.size > 0):
        raise ValueError(f"{name}.size: expected > 0, got {spec.size!r}")
    return count


def _particles_part(stage: Usd.Stage, path: Sdf.Path, spec: ParticleSpec, *, proto: str,
                    material: UsdShade.Material, primvars: dict) -> InstancerPart:
    count = _pool_count(spec, path.name.lower())
    primvars = {"displayColor": (Sdf.ValueTypeNames.Color3fArray,
                                 "Linear RGB per particle."), **primvars}
    part = InstancerPart(stage, path, prototypes={proto: _unit_sphere}, count=count,
                         primvars=primvars)
    part.prim.SetCustomDataByKey("burnbake:particleSize", float(spec.size))
    bind_material(part.prototypes[0].GetPrim(), material)
    # positions, velocities, scales, colours (12 each), id and invisible id (8 each),
    # protoIndex (4), one float per float primvar
    part.frame_bytes = count * (4 * 12 + 2 * 8 + 4 + 4 * (len(primvars) - 1))
    return part


_BLOCK_KEYS = ("positions", "orientations", "invisible_ids")
_PARTICLE_KEYS = ("positions", "velocities", "scales", "ids", "invisible_ids", "colors")
# pool → (its frame dict's keys, the key of its own value, the primvars that value goes to)
_POOLS = {
    "fire": (_PARTICLE_KEYS + ("temperature",), "temperature", (TEMPERATURE_PRIMVAR,)),
    "smoke": (_PARTICLE_KEYS + ("opacity",), "opacity", (OPACITY_PRIMVAR, "displayOpacity")),
}


def _frame_dict(d, keys: tuple, name: str) -> dict:
    """``d`` checked to hold exactly ``keys``."""
    if not hasattr(d, "keys"):
        raise ValueError(f"{name}: expected a dict of arrays, got {type(d).__name__}")
    missing, extra = set(keys) - set(d.keys()), set(d.keys()) - set(keys)
    if missing or extra:
        raise ValueError(f"{name}: missing keys {sorted(missing)}, unexpected {sorted(extra)}"
                         f" (expected {', '.join(keys)})")
    return d


def _particle_scales(scales, n: int, name: str) -> np.ndarray:
    """(N, 3) float32 scales from (N, 3), or (N,) uniform ones."""
    s = np.asarray(scales)
    if s.ndim == 1:
        s = np.repeat(_checked(s, np.float32, (n,), name)[:, None], 3, axis=1)
    return s


# --------------------------------------------------------------------------------------------
# the writer


def check_target(path) -> pathlib.Path:
    """The output path, refused (InputError) before any work if it cannot be written."""
    target = pathlib.Path(path)
    if target.suffix.lower() not in _SUFFIXES:
        raise InputError(target, "output must end with .usdc or .usd (written as a USD crate)")
    folder = target.parent
    if not folder.is_dir():
        raise InputError(target, "output folder does not exist")
    if target.is_dir():
        raise InputError(target, "output is a folder, expected a .usdc file")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(target, "output folder is not writable")
    return target


def _set_stage_metadata(stage, *, fps, start_frame, end_frame, up_axis, meters_per_unit):
    axis = {"Y": UsdGeom.Tokens.y, "Z": UsdGeom.Tokens.z}.get(str(up_axis).upper())
    if axis is None:
        raise ValueError(f"up_axis: expected 'Y' or 'Z', got {up_axis!r}")
    if not fps > 0:
        raise ValueError(f"fps: expected > 0, got {fps!r}")
    if not meters_per_unit > 0:
        raise ValueError(f"meters_per_unit: expected > 0, got {meters_per_unit!r}")
    if int(end_frame) < int(start_frame):
        raise ValueError(f"end_frame {end_frame} is before start_frame {start_frame}")
    UsdGeom.SetStageUpAxis(stage, axis)
    UsdGeom.SetStageMetersPerUnit(stage, float(meters_per_unit))
    stage.SetTimeCodesPerSecond(float(fps))
    stage.SetFramesPerSecond(float(fps))
    stage.SetStartTimeCode(int(start_frame))
    stage.SetEndTimeCode(int(end_frame))


def _plain_dict(d: dict, where: str = "metadata") -> dict:
    """A copy of ``d`` that VtDictionary takes: str keys; str/int/float/bool or dict values."""
    out = {}
    for k, v in d.items():
        if not isinstance(k, str):
            raise TypeError(f"{where}: key {k!r} is not a str")
        if isinstance(v, dict):
            out[k] = _plain_dict(v, f"{where}.{k}")
        elif isinstance(v, (bool, int, float, str)):
            out[k] = v
        elif isinstance(v, (np.integer, np.floating, np.bool_)):
            out[k] = v.item()
        else:
            raise TypeError(f"{where}.{k}: {type(v).__name__} is not str/int/float/dict")
    return out


class CacheWriter:
    """Streams a bake into a .usdc cache: /Burn (default prim), /Burn/Mesh, /Burn/Looks, and
    /Burn/Blocks, /Burn/Fire, /Burn/Smoke when ``blocks``, ``fire``, ``smoke`` are given (a
    ParticleSpec of count 0 writes no instancer).

    Written to a temporary ``.<name>.<pid>.tmp.usdc`` beside the target, saved every ``save_every``
    frames (a crate layer appends on save, so memory stays flat), renamed into place by close().
    Frames are time codes; they must increase and lie in [start_frame, end_frame]. Use from one
    thread. As a context manager: close() on success, abort() on an exception.
    """

    def __init__(
        self,
        path,
        *,
        faces,
        face_uv=None,
        fps: float,
        start_frame: int,
        end_frame: int,
        up_axis: str = "Y",
        meters_per_unit: float = 1.0,
        metadata: dict | None = None,
        roughness: float = 0.8,
        save_every: int = config.SAVE_EVERY_FRAMES,
        topology: str = "constant",
        blocks: BlocksSpec | None = None,
        fire: ParticleSpec | None = None,
        smoke: ParticleSpec | None = None,
    ):
        self.target = check_target(path)
        if save_every < 1:
            raise ValueError(f"save_every: expected >= 1, got {save_every}")
        self.save_every = int(save_every)  # capped by bytes once the parts exist
        self.start_frame, self.end_frame = int(start_frame), int(end_frame)
        self.temp = self.target.with_name(f".{self.target.name}.{os.getpid()}.tmp.usdc")
        custom = _plain_dict(metadata or {})

        self._stage: Usd.Stage | None = None
        self.mesh: MeshPart | None = None
        self.blocks = self.fire = self.smoke = None  # InstancerPart, or None when absent
        # the pools asked for, so a count-0 pool (no part) still takes fire=/smoke= frames
        self._pools = {"fire": fire is not None, "smoke": smoke is not None}
        self._last_frame: int | None = None
        self._unsaved = 0
        self.frames_written = 0
        try:
            self._stage = stage = self._create_stage()
            _set_stage_metadata(
                stage, fps=fps, start_frame=start_frame, end_frame=end_frame,
                up_axis=up_axis, meters_per_unit=meters_per_unit,
            )
            root = UsdGeom.Xform.Define(stage, ROOT_PATH).GetPrim()
            stage.SetDefaultPrim(root)
            if custom:
                root.SetCustomData(custom)
            material = define_looks(stage, LOOKS_PATH, roughness=roughness)
            self.mesh = MeshPart(stage, MESH_PATH, faces=faces, face_uv=face_uv,
                                 topology=topology)
            bind_material(self.mesh.prim, material)
            if blocks is not None:
                self.blocks = _blocks_part(stage, blocks)
            if fire is not None and _pool_count(fire, "fire"):
                self.fire = _particles_part(
                    stage, FIRE_PATH, fire, proto="Flame",
                    material=define_flame_material(stage, LOOKS_PATH),
                    primvars={TEMPERATURE_PRIMVAR: (
                        Sdf.ValueTypeNames.FloatArray,
                        "Particle temperature in [0, 1]: 1 at spawn, 0 at death.")},
                )
            if smoke is not None and _pool_count(smoke, "smoke"):
                self.smoke = _particles_part(
                    stage, SMOKE_PATH, smoke, proto="Puff",
                    material=define_smoke_material(stage, LOOKS_PATH),
                    primvars={
                        OPACITY_PRIMVAR: (Sdf.ValueTypeNames.FloatArray,
                                          "Particle opacity in [0, 1]; fades as it ages."),
                        "displayOpacity": (Sdf.ValueTypeNames.FloatArray,
                                           "= burn:opacity, for renderers and materials."),
                    },
                )
            # a frame count, capped by bytes so a 1 M-vertex bake does not hold a gigabyte unsaved
            frame_bytes = max(1, sum(p.frame_bytes for p in self._parts()))
            self.save_every = max(1, min(self.save_every, config.SAVE_EVERY_BYTES // frame_bytes))
            self._save()  # the static scene reaches disk now; frames append to it
        except BaseException:
            self.abort()
            raise

    def _create_stage(self) -> Usd.Stage:
        # CreateNew refuses a path whose layer is still open: another live writer in this
        # process for the same target. (A leftover temp file on disk is simply overwritten.)
        if Sdf.Layer.Find(str(self.temp)):
            raise RuntimeError(f"{self.temp}: another writer in this process holds this target")
        try:
            return Usd.Stage.CreateNew(str(self.temp))
        except Tf.ErrorException:
            raise InputError(self.target, f"cannot create the temporary {self.temp.name}") from None

    def _parts(self) -> list:
        return [p for p in (self.mesh, self.blocks, self.fire, self.smoke) if p is not None]

    # -- frames -----------------------------------------------------------------------------

    def write_frame(self, frame: int, *, points, normals, colors, temperature, char, state,
                    faces=None, face_ids=None, blocks=None, fire=None, smoke=None) -> None:
        """Sample every part at time code ``frame``. All arrays are checked before any is
        written: a bad frame raises ValueError and writes nothing.

        Mesh: as in MeshPart.write (faces, face_ids only for varying topology).
        blocks (when the cache has blocks, else None): dict(positions (B, 3) float32,
            orientations (B, 4) float32 unit quaternions (i, j, k, real), invisible_ids (K,)
            int64 the removed blocks' ids; K may be 0).
        fire (when the cache has a fire pool, else None): dict(positions (N, 3) float32,
            velocities (N, 3) float32 units per second, scales (N, 3) float32 diameters or (N,)
            uniform ones, ids (N,) int64 unique (a new id per spawn), invisible_ids (K,) int64
            the dead slots' ids, temperature (N,) float32 in [0, 1], colors (N, 3) float32).
        smoke: the same with opacity (N,) float32 in [0, 1] in place of temperature.
        N is the pool's count, every frame.
        """
        if self._stage is None:
            raise RuntimeError("write_frame on a closed CacheWriter")
        frame = int(frame)
        if not self.start_frame <= frame <= self.end_frame:
            raise ValueError(f"frame {frame} is outside [{self.start_frame}, {self.end_frame}]")
        if self._last_frame is not None and frame <= self._last_frame:
            raise ValueError(f"frame {frame} does not follow frame {self._last_frame}")
        commits = [self.mesh.prepare(
            points=points, normals=normals, colors=colors, temperature=temperature, char=char,
            state=state, faces=faces, face_ids=face_ids,
        )]
        if self.blocks is None:
            if blocks is not None:
                raise ValueError("blocks: this cache has no blocks (CacheWriter blocks=None)")
        else:
            if blocks is None:
                raise ValueError("blocks: this cache has blocks; every frame needs their arrays")
            d = _frame_dict(blocks, _BLOCK_KEYS, "blocks")
            commits.append(self.blocks.prepare(
                positions=d["positions"], orientations=d["orientations"],
                invisible_ids=d["invisible_ids"],
            ))
        for name, d in (("fire", fire), ("smoke", smoke)):
            commit = self._prepare_pool(name, d)
            if commit is not None:
                commits.append(commit)
        time = Usd.TimeCode(frame)
        with Sdf.ChangeBlock():  # one change notification per frame, not one per attribute
            for commit in commits:
                commit(time)
        self._last_frame = frame
        self.frames_written += 1
        self._unsaved += 1
        if self._unsaved >= self.save_every:
            self._save()

    def _prepare_pool(self, name: str, d):
        """The commit for one particle pool's frame, or None where the pool writes nothing."""
        part = getattr(self, name)
        keys, value_key, value_primvars = _POOLS[name]
        if d is None:
            if part is not None:
                raise ValueError(f"{name}: this cache has a {name} pool; every frame needs it")
            return None
        d = _frame_dict(d, keys, name)
        if part is None:
            if not self._pools[name]:
                raise ValueError(f"{name}: this cache has no {name} pool (CacheWriter {name}=None)")
            # a count-0 pool writes nothing, but non-empty arrays for it are a caller's bug
            if any(np.asarray(v).size for v in d.values()):
                raise ValueError(f"{name}: the pool's count is 0, its arrays must be empty")
            return None
        n = part.count
        primvars = {"displayColor": d["colors"], **{p: d[value_key] for p in value_primvars}}
        return part.prepare(
            positions=d["positions"], velocities=d["velocities"],
            scales=_particle_scales(d["scales"], n, f"{name}.scales"), ids=d["ids"],
            # protoIndices every frame alongside ids: some importers read them as a pair
            proto_indices=np.zeros(n, np.int32), invisible_ids=d["invisible_ids"],
            primvars=primvars,
        )

    def _save(self) -> None:
        try:
            saved = self._stage.GetRootLayer().Save()
        except Tf.ErrorException:
            saved = False
        if not saved:  # disk full, folder gone: the bake fails (exit 1), the caller aborts
            raise BurnbakeError(f"{self.temp}: saving the cache failed")
        self._unsaved = 0

    # -- lifecycle --------------------------------------------------------------------------

    def close(self) -> pathlib.Path:
        """Final save, then rename the temp onto the target; returns the target.

        On failure the temp is removed and the error re-raised: the target is never half-written.
        """
        if self._stage is None:
            raise RuntimeError("close on a closed or aborted CacheWriter")
        try:
            self._save()
            self._release()
            os.replace(self.temp, self.target)
        except BaseException:
            self.abort()
            raise
        return self.target

    def abort(self) -> None:
        """Drop the stage and remove the temp file; the target is untouched. Safe to repeat."""
        self._release()
        try:
            self.temp.unlink()
        except FileNotFoundError:
            pass

    def _release(self) -> None:
        # Dropping the last reference closes the layer (and its mapping of the temp file).
        self._stage = None
        self.mesh = self.blocks = self.fire = self.smoke = None

    def __enter__(self) -> CacheWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


# --------------------------------------------------------------------------------------------
# the reader


@dataclass
class CacheInfo:
    """What `burnbake info` prints about a cache."""

    path: str
    fps: float
    start_frame: int
    end_frame: int
    frames: list[int]  # frames with samples
    up_axis: str
    meters_per_unit: float
    vertices: int
    faces: int  # at the first frame (varying topology changes it)
    has_uv: bool
    metadata: dict = field(default_factory=dict)  # /Burn customData
    # state name → per frame (aligned with `frames`) fraction of vertices in that state
    state_fractions: dict[str, list[float]] = field(default_factory=dict)
    topology: str = "constant"  # "varying" when faceVertexIndices has time samples
    blocks: int = 0  # instances of /Burn/Blocks; 0 without it
    # per frame (aligned with `frames`); the instancer lists are empty when it is absent
    blocks_removed: list[int] = field(default_factory=list)  # len(invisibleIds)
    fire_live: list[int] = field(default_factory=list)  # pool length - len(invisibleIds)
    smoke_live: list[int] = field(default_factory=list)

    def to_json(self) -> dict:
        return asdict(self)


def _open_stage(path) -> Usd.Stage:
    p = pathlib.Path(path)
    if not p.exists():
        raise InputError(p, "no such file")
    if not p.is_file():
        raise InputError(p, "not a file, expected a .usdc cache")
    try:
        stage = Usd.Stage.Open(str(p), Usd.Stage.LoadAll)
    except Tf.ErrorException:
        # USD's message is a C++ trace ("Failed to open layer @...@"); say it in one line.
        raise InputError(p, "not a USD file (USD could not open it)") from None
    if stage is None:
        raise InputError(p, "not a USD file")
    if not UsdGeom.Mesh(stage.GetPrimAtPath(MESH_PATH)):
        raise InputError(p, f"not a burnbake cache: no mesh at {MESH_PATH}")
    return stage


def _as_stage(path_or_stage) -> Usd.Stage:
    return path_or_stage if isinstance(path_or_stage, Usd.Stage) else _open_stage(path_or_stage)


def read_cache_info(path) -> CacheInfo:
    """Summarise a cache; InputError for a missing or non-USD file, or one without /Burn/Mesh."""
    stage = _open_stage(path)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(MESH_PATH))
    frames = [int(t) for t in mesh.GetPointsAttr().GetTimeSamples()]
    first = Usd.TimeCode(frames[0]) if frames else Usd.TimeCode.Default()
    points = mesh.GetPointsAttr().Get(first)
    counts = mesh.GetFaceVertexCountsAttr().Get(first)
    state_attr = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(STATE_PRIMVAR).GetAttr()

    fractions: dict[str, list[float]] = {name: [] for name in STATE_NAMES}
    for f in frames:
        s = np.asarray(state_attr.Get(f))
        hist = np.bincount(s[(s >= 0) & (s < len(STATE_NAMES))], minlength=len(STATE_NAMES))
        for name, c in zip(STATE_NAMES, hist):
            fractions[name].append(float(c) / max(len(s), 1))

    # The authored spec, not the composed prim: USD 26 folds schema docs (userDocBrief) into
    # the composed customData.
    root_spec = stage.GetRootLayer().GetPrimAtPath(ROOT_PATH)

    def lengths(attr) -> list[int]:
        return [len(attr.Get(f) or ()) for f in frames]

    blocks, removed, live = 0, [], {"Fire": [], "Smoke": []}
    instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath(BLOCKS_PATH))
    if instancer:
        blocks = len(instancer.GetProtoIndicesAttr().Get(first) or ())
        removed = lengths(instancer.GetInvisibleIdsAttr())
    for name in live:
        instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath(INSTANCERS[name]))
        if instancer:
            pool = lengths(instancer.GetProtoIndicesAttr())
            live[name] = [n - k for n, k in zip(pool, lengths(instancer.GetInvisibleIdsAttr()))]
    varying = mesh.GetFaceVertexIndicesAttr().GetNumTimeSamples() > 0
    return CacheInfo(
        path=str(path),
        fps=float(stage.GetTimeCodesPerSecond()),
        start_frame=int(stage.GetStartTimeCode()),
        end_frame=int(stage.GetEndTimeCode()),
        frames=frames,
        up_axis=str(UsdGeom.GetStageUpAxis(stage)),
        meters_per_unit=float(UsdGeom.GetStageMetersPerUnit(stage)),
        vertices=len(points) if points is not None else 0,
        faces=len(counts) if counts is not None else 0,
        has_uv=bool(UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")),
        metadata=dict(root_spec.customData) if root_spec else {},
        state_fractions=fractions,
        topology="varying" if varying else "constant",
        blocks=blocks,
        blocks_removed=removed,
        fire_live=live["Fire"],
        smoke_live=live["Smoke"],
    )


def read_mesh_frame(path_or_stage, frame: int) -> dict[str, np.ndarray]:
    """The mesh arrays at ``frame``: points, normals, colors (V, 3) float32; temperature, char
    (V,) float32; state (V,) int32. Also faces (F, 3) int32 and, when present, face_uv
    (F, 3, 2) float32, both that frame's (varying topology) or the fixed ones."""
    stage = _as_stage(path_or_stage)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(MESH_PATH))
    if not mesh:
        raise InputError(stage.GetRootLayer().identifier, f"no mesh at {MESH_PATH}")
    primvars = UsdGeom.PrimvarsAPI(mesh)
    t = Usd.TimeCode(frame)

    def get(attr, dtype, shape):
        v = attr.Get(t)
        return np.zeros(shape, dtype) if v is None else np.array(v, dtype=dtype).reshape(shape)

    out = {
        "points": get(mesh.GetPointsAttr(), np.float32, (-1, 3)),
        "normals": get(mesh.GetNormalsAttr(), np.float32, (-1, 3)),
        "colors": get(mesh.GetDisplayColorAttr(), np.float32, (-1, 3)),
        "temperature": get(primvars.GetPrimvar(TEMPERATURE_PRIMVAR).GetAttr(), np.float32, (-1,)),
        "char": get(primvars.GetPrimvar(CHAR_PRIMVAR).GetAttr(), np.float32, (-1,)),
        "state": get(primvars.GetPrimvar(STATE_PRIMVAR).GetAttr(), np.int32, (-1,)),
        "faces": get(mesh.GetFaceVertexIndicesAttr(), np.int32, (-1, 3)),
    }
    st = primvars.GetPrimvar("st")
    if st:
        out["face_uv"] = np.array(st.ComputeFlattened(t), np.float32).reshape(-1, 3, 2)
    return out


def read_instancer_frame(path_or_stage, name: str, frame: int) -> dict[str, np.ndarray]:
    """The arrays of instancer ``name`` ("Blocks", "Fire" or "Smoke") at ``frame``.

    positions (N, 3) float32; ids (N,) int64; proto_indices (N,) int32; invisible_ids (K,)
    int64; where authored, orientations (N, 4) float32 (i, j, k, real), scales and velocities
    (N, 3) float32; and each primvar, under its name ("displayColor", "burn:temperature", ...)
    as (N,) or (N, 3) float32 (keys absent where nothing is authored; invisible_ids is then
    empty). InputError when the cache has no such instancer.
    """
    if name not in INSTANCERS:
        raise ValueError(f"name: expected one of {sorted(INSTANCERS)}, got {name!r}")
    stage = _as_stage(path_or_stage)
    instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath(INSTANCERS[name]))
    if not instancer:
        raise InputError(stage.GetRootLayer().identifier, f"no instancer at {INSTANCERS[name]}")
    t = Usd.TimeCode(frame)

    def get(attr, dtype, shape):
        v = attr.Get(t)
        return None if v is None else np.array(v, dtype=dtype).reshape(shape)

    out = {
        "positions": get(instancer.GetPositionsAttr(), np.float32, (-1, 3)),
        "orientations": get(instancer.GetOrientationsAttr(), np.float32, (-1, 4)),
        "scales": get(instancer.GetScalesAttr(), np.float32, (-1, 3)),
        "velocities": get(instancer.GetVelocitiesAttr(), np.float32, (-1, 3)),
        "ids": get(instancer.GetIdsAttr(), np.int64, (-1,)),
        "proto_indices": get(instancer.GetProtoIndicesAttr(), np.int32, (-1,)),
        "invisible_ids": get(instancer.GetInvisibleIdsAttr(), np.int64, (-1,)),
    }
    if out["invisible_ids"] is None:  # none authored: none hidden
        out["invisible_ids"] = np.zeros(0, np.int64)
    out = {k: v for k, v in out.items() if v is not None}
    for pv in UsdGeom.PrimvarsAPI(instancer).GetPrimvarsWithValues():
        value = pv.ComputeFlattened(t)
        if value is not None:
            out[str(pv.GetPrimvarName())] = np.array(value)
    return out
