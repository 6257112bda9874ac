"""Parts of the scene: each defines its prims once and writes its per-frame arrays.

MeshPart is /Burn/Mesh; InstancerPart a PointInstancer (blocks, fire, smoke) with its prototypes.
A part checks and converts a frame's arrays in prepare() and only then writes them, so the
writer can refuse a bad frame before any part has touched the stage.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pxr import Sdf, Usd, UsdGeom, Vt

from burnbake.outputs.usd.names import (CHAR_PRIMVAR, EMISSION_PRIMVAR, MESH_PRIMVARS, STATE_NAMES, STATE_PRIMVAR,
                    TEMPERATURE_PRIMVAR, TOPOLOGIES)
from burnbake.outputs.usd.vt import (_checked, _checked_ints, _extent, _floats, _instancer_extent,
                                     _hidden_mask, _id_order, _members, _to_vt, _uchars,
                                     _vec3f)


Commit = Callable[[Usd.TimeCode], None]  # writes one prepared frame of a part at a time code


class MeshPart:
    """/Burn/Mesh: a triangle mesh with per-vertex arrays at every frame.

    faces    : (F, 3) int   vertex indices, counter-clockwise (rightHanded); for `varying`
               topology the full face list, which face_ids in write() index
    face_uv  : (F, 3, 2) float32 or None   per-corner texture coordinates → primvar st
    topology : "constant" (faceVertexCounts/Indices and st written once) or "varying"
               (faceVertexCounts/Indices and st's indices sampled at every frame from write()'s
               faces and face_ids; st's values, the distinct uvs of the full list, once)
    primvars : the per-vertex primvars written, a subset of MESH_PRIMVARS (default all); write()
               still takes every array and ignores the others
    velocities : author ``velocities`` (units per second) at every frame; ``fps`` is the
               stage's time codes per second they are measured in

    Velocities are the forward difference of the points, (P(f') − P(f)) · fps / (f' − f) for
    the next frame f', so USD's velocity extrapolation (UsdGeomPointBased.ComputePointsAtTime)
    gives exactly the linear interpolation between frames; frame f's is therefore written when
    frame f' arrives, and the last frame repeats the one before it (finish(); zeros for a
    single frame). Both topologies keep the point count and order every frame (varying drops
    faces, not points), so this holds for either.
    """

    def __init__(self, stage: Usd.Stage, path: Sdf.Path, *, faces, face_uv=None,
                 topology: str = "constant", primvars=MESH_PRIMVARS, velocities: bool = True,
                 fps: float = 24.0):
        if topology not in TOPOLOGIES:
            raise ValueError(f"topology: expected one of {TOPOLOGIES}, got {topology!r}")
        unknown = [p for p in primvars if p not in MESH_PRIMVARS]
        if unknown:
            raise ValueError(f"primvars: expected names from {MESH_PRIMVARS}, got {unknown}")
        if not fps > 0:
            raise ValueError(f"fps: expected > 0, got {fps!r}")
        self.primvars = tuple(p for p in MESH_PRIMVARS if p in primvars)
        self.fps = float(fps)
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

        mesh = UsdGeom.Mesh.Define(stage, path)
        self.prim = mesh.GetPrim()
        # which per-vertex primvars this cache holds (cache.primvars), so a reader can tell a
        # primvar left out on purpose from a damaged file
        self.prim.SetCustomDataByKey("burnbake:primvars", ",".join(self.primvars))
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
        self._velocities = mesh.CreateVelocitiesAttr() if velocities else None
        self._prev: tuple | None = None  # (time code, (V, 3) float32 points) of the last frame
        self._last_velocity: Vt.Vec3fArray | None = None

        def vertex_primvar(name, type_name, doc):
            pv = primvars.CreatePrimvar(name, type_name, UsdGeom.Tokens.vertex)
            pv.GetAttr().SetDocumentation(doc)
            return pv.GetAttr()

        floats = Sdf.ValueTypeNames.FloatArray
        states = ", ".join(f"{i} {n.upper()}" for i, n in enumerate(STATE_NAMES))
        # name → (how to define it, how a frame's array converts); only the chosen are made
        define = {
            "displayColor": lambda: mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).GetAttr(),
            TEMPERATURE_PRIMVAR: lambda: vertex_primvar(
                TEMPERATURE_PRIMVAR, floats, "Vertex temperature in [0, 1]; 1 at ignition."),
            CHAR_PRIMVAR: lambda: vertex_primvar(
                CHAR_PRIMVAR, floats, "Char = 1 - L/L0: 0 fresh, 1 burnt out (0 for INERT)."),
            EMISSION_PRIMVAR: lambda: vertex_primvar(
                EMISSION_PRIMVAR, Sdf.ValueTypeNames.Color3fArray,
                "Light the surface gives off, linear RGB, HDR (0 where cold); displayColor is "
                "the albedo alone."),
            # uchar: the smallest integer type Blender (an INT8 attribute) and Houdini read
            STATE_PRIMVAR: lambda: vertex_primvar(
                STATE_PRIMVAR, Sdf.ValueTypeNames.UCharArray, f"Vertex state: {states}."),
        }
        self._attrs = {name: define[name]() for name in self.primvars}
        if STATE_PRIMVAR in self._attrs:
            self._attrs[STATE_PRIMVAR].SetCustomDataByKey(
                "states", {str(i): n for i, n in enumerate(STATE_NAMES)})

    def prepare(self, *, points, normals, colors, temperature, char, state, faces=None,
                face_ids=None, emission=None) -> Commit:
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
        ]
        convert = {"displayColor": lambda: _vec3f(colors, n, "colors"),
                   TEMPERATURE_PRIMVAR: lambda: _floats(temperature, n, "temperature"),
                   CHAR_PRIMVAR: lambda: _floats(char, n, "char"),
                   STATE_PRIMVAR: lambda: _uchars(state, n, "state"),
                   EMISSION_PRIMVAR: lambda: _vec3f(emission, n, "emission")}
        # (a frame without emission has no burn:emission sample)
        values += [(attr, convert[name]()) for name, attr in self._attrs.items()
                   if name != EMISSION_PRIMVAR or emission is not None]
        if self.varying:
            values += self._topology(faces, face_ids, n)
        elif faces is not None or face_ids is not None:
            raise ValueError("faces: the topology is constant, given once to the constructor")
        pts = pts.copy()  # kept for the next frame's difference; the caller may reuse its array

        def commit(time: Usd.TimeCode) -> None:
            self.n_vertices = n
            for attr, value in values:
                attr.Set(value, time)
            if self._velocities is not None:
                if self._prev is not None:  # the previous frame's velocity, now that P(f') is known
                    t0, p0 = self._prev
                    rate = self.fps / (time.GetValue() - t0.GetValue())
                    step = (pts.astype(np.float64) - p0) * rate
                    self._last_velocity = _to_vt(Vt.Vec3fArray, step.astype(np.float32))
                    self._velocities.Set(self._last_velocity, t0)
                self._prev = (time, pts)

        return commit

    def finish(self) -> None:
        """The last frame's velocities: the one before it repeated (zeros after one frame)."""
        if self._velocities is None or self._prev is None:
            return
        time, pts = self._prev
        last = self._last_velocity
        self._velocities.Set(last if last is not None else
                             _to_vt(Vt.Vec3fArray, np.zeros_like(pts)), time)
        self._prev = None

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
              faces=None, face_ids=None, emission=None) -> None:
        """Sample every per-vertex array at ``time``; all are (V,) or (V, 3), V fixed by frame 1.

        points (V, 3) float32, normals (V, 3) float32 unit, colors (V, 3) float32 linear RGB,
        temperature (V,) float32 in [0, 1], char (V,) float32 in [0, 1], state (V,) int
        (index into STATE_NAMES; any integer dtype); emission (V, 3) float32 linear HDR, or
        None (the frame has no burn:emission sample).
        Varying topology only (refused for constant): faces (F', 3) int32, this frame's
        triangles, indexing the V points (some points may go unused), and face_ids (F',) int32,
        the row of each in the constructor's faces, which keeps st right (needed with face_uv).
        """
        self.prepare(points=points, normals=normals, colors=colors, temperature=temperature,
                     char=char, state=state, faces=faces, face_ids=face_ids,
                     emission=emission)(time)


def _unit_cube(stage: Usd.Stage, path: Sdf.Path) -> UsdGeom.Boundable:
    """A Cube of size 1 at the origin: an instance's scales are then its box's edge lengths."""
    cube = UsdGeom.Cube.Define(stage, path)
    cube.CreateSizeAttr(1.0)
    cube.CreateExtentAttr(Vt.Vec3fArray([(-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)]))  # not size 2's
    return cube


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
        id_order = None
        if ids is not None:
            a = _checked_ints(ids, np.int64, (n,), "ids")
            id_order = _id_order(a)
            if id_order is None:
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
            if "ids" not in known:
                names = np.arange(n, dtype=np.int64)
                id_order = names, names
            elif id_order is None:  # the static ids (unique: checked when they were written)
                id_order = _id_order(known["ids"])
            visible = _hidden_mask(*id_order, hidden)
            if visible is None:
                raise ValueError("invisible_ids: not ids of this instancer's instances")
            add("invisible_ids", Vt.Int64Array, hidden)
        elif "invisible_ids" in self._static:
            names = known["ids"] if "ids" in known else np.arange(n, dtype=np.int64)
            visible = ~_members(np.sort(self._static["invisible_ids"]), names)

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

        # which instances this sample shows (None: all), for a Points twin of the same pool
        commit.visible = visible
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

