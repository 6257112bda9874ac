"""The Alembic objects of an export: /Burn (an Xform) holding three transform-and-shape pairs,
/Burn/Mesh/MeshShape (a PolyMesh), /Burn/Fire/FireShape and /Burn/Smoke/SmokeShape (Points).
Each shape is given one sample per frame.

Why a transform above each shape (Maya's convention): importers make one object per Xform and
take a shape under it as that object's data, named after the Xform. With the shapes straight
under /Burn, Blender names all three objects "Burn" (Burn, Burn.001, Burn.002).

The bindings arrive as ``abc``, a namespace of the alembic3d modules (Abc, AbcGeom,
AbcCoreAbstract) and imath, so this module imports nothing optional itself.
"""

from __future__ import annotations

from burnbake.outputs.abc.arrays import Held

# USD interpolation → Alembic geometry scope name
_SCOPES = {"vertex": "kVertexScope", "varying": "kVaryingScope",
           "faceVarying": "kFacevaryingScope", "uniform": "kUniformScope",
           "constant": "kConstantScope"}


def _scope(abc, interpolation: str):
    return getattr(abc.AbcGeom.GeometryScope, _SCOPES.get(interpolation, "kVertexScope"))


class Params:
    """The arbitrary geometry parameters of one schema (.arbGeomParams): (N,) float32 values
    become Float params, (N, 3) C3f ones with the ``rgb`` interpretation (Cd, emission)."""

    def __init__(self, abc, schema, time_sampling: int):
        self.abc = abc
        self._compound = schema.getArbGeomParams()
        self._time_sampling = time_sampling
        self._params: dict = {}  # name → (param, is colour)

    def set(self, held: Held, params: dict, where: str) -> None:
        """Sample every parameter: {name: (values, interpolation)}. The names of the first call
        are the set; a later frame must have them all (ValueError naming ``where``)."""
        g = self.abc.AbcGeom
        if not self._params:
            for name, (values, interpolation) in params.items():
                colour = values.ndim == 2
                kind = g.OC3fGeomParam if colour else g.OFloatGeomParam
                param = kind(self._compound, name, False, _scope(self.abc, interpolation), 1,
                             self._time_sampling)
                self._params[name] = (param, colour)
        missing = sorted(set(self._params) - set(params))
        if missing:
            raise ValueError(f"{where}: {missing[0]} is missing at this frame (the first had it)")
        for name, (param, colour) in self._params.items():
            values, interpolation = params[name]
            sample = (g.OC3fGeomParamSample if colour else g.OFloatGeomParamSample)(
                held.c3f(values) if colour else held.floats(values), _scope(self.abc, interpolation))
            held.arrays.append(sample)
            param.set(sample)


class MeshObject:
    """/Burn/Mesh: a PolyMesh with positions, normals, velocities and uvs every frame, and the
    topology every frame for a varying cache, on the first only for a constant one (Alembic
    then reads it as homogeneous: one topology, moving points)."""

    def __init__(self, abc, parent, time_sampling: int):
        self.abc = abc
        self._xform = static_xform(abc, parent, "Mesh", time_sampling)
        self._mesh = abc.AbcGeom.OPolyMesh(self._xform, "MeshShape", time_sampling)
        self._schema = self._mesh.getSchema()
        self._params = Params(abc, self._schema, time_sampling)

    def write(self, sample: dict) -> None:
        """One frame: source.MeshSource.sample's dict."""
        g, held = self.abc.AbcGeom, Held(self.abc.imath)
        s = g.OPolyMeshSchemaSample()
        s.setPositions(held.v3f(sample["points"]))
        if sample["indices"] is not None:  # every frame (varying), or the first (constant)
            s.setFaceIndices(held.ints(sample["indices"], "mesh.indices"))
            s.setFaceCounts(held.ints(sample["counts"], "mesh.counts"))
            if sample["uv"] is not None:  # with their faces: a constant topology's are constant
                uvs = g.OV2fGeomParamSample(held.v2f(sample["uv"]),
                                            g.GeometryScope.kFacevaryingScope)
                held.arrays.append(uvs)
                s.setUVs(uvs)
        if sample["normals"] is not None:
            normals = g.ON3fGeomParamSample(
                held.v3f(sample["normals"]), _scope(self.abc, sample["normals_interpolation"]))
            held.arrays.append(normals)
            s.setNormals(normals)
        if sample["velocities"] is not None:
            s.setVelocities(held.v3f(sample["velocities"]))
        self._schema.set(s)
        self._params.set(held, sample["params"], "mesh")


class PointsObject:
    """/Burn/Fire or /Burn/Smoke: Points of the live particles (their number changes every
    frame) with ids, velocities, widths (diameters) and the pool's colours."""

    def __init__(self, abc, parent, name: str, time_sampling: int):
        self.abc = abc
        self.name = name
        self._xform = static_xform(abc, parent, name, time_sampling)
        self._points = abc.AbcGeom.OPoints(self._xform, name + "Shape", time_sampling)
        self._schema = self._points.getSchema()
        self._params = Params(abc, self._schema, time_sampling)

    def write(self, sample: dict) -> None:
        """One frame: source.pool_sample's dict."""
        g, held = self.abc.AbcGeom, Held(self.abc.imath)
        s = g.OPointsSchemaSample(held.v3f(sample["positions"]),
                                  held.ints(sample["ids"], f"{self.name}.ids"))
        s.setVelocities(held.v3f(sample["velocities"]))
        widths = g.OFloatGeomParamSample(held.floats(sample["widths"]),
                                         g.GeometryScope.kVertexScope)
        held.arrays.append(widths)
        s.setWidths(widths)
        self._schema.set(s)
        self._params.set(held, sample["params"], self.name)


def static_xform(abc, parent, name: str, time_sampling: int, x_degrees: float = 0.0):
    """An Xform with one sample: identity, or a turn of ``x_degrees`` about +X."""
    xform = abc.AbcGeom.OXform(parent, name, time_sampling)
    sample = abc.AbcGeom.XformSample()
    if x_degrees:
        sample.setXRotation(x_degrees)
    xform.getSchema().set(sample)
    return xform


def root_xform(abc, top, time_sampling: int, up_axis: str):
    """/Burn: identity for a Y-up cache; for a Z-up one the turn that stands it up in Alembic's
    Y-up world (+Z → +Y, +Y → -Z), so the points below stay the cache's own."""
    return static_xform(abc, top, "Burn", time_sampling,
                        -90.0 if str(up_axis).upper() == "Z" else 0.0)
