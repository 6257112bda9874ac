"""Reading a cache back: the summary `burnbake info` prints and one frame's arrays."""

from __future__ import annotations

import pathlib
from dataclasses import asdict, dataclass, field

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom

from burnbake.base.errors import InputError

from burnbake.outputs.usd.names import (BLOCKS_PATH, CHAR_PRIMVAR, EMISSION_PRIMVAR, INSTANCERS, MESH_PATH, POINTS,
                    ROOT_PATH, STATE_NAMES, STATE_PRIMVAR, TEMPERATURE_PRIMVAR)
from burnbake.outputs.usd.checks import INCOMPLETE as _INCOMPLETE
from burnbake.outputs.usd.checks import open_stage_quietly, refuse_incomplete
from burnbake.outputs.usd.target import parse_temp, pid_alive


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
    smoke_live: list[int] = field(default_factory=list)  # (or the Points' length, without one)
    # how the pools are written: "instancer", "points", "both", or "" without particles
    particle_schema: str = ""
    file_bytes: int = 0  # the file's size
    # prim name under /Burn → bytes of its time-sampled arrays at `sample_frame` (uncompressed:
    # what a reader holds in memory for one frame; the crate compresses integer arrays)
    frame_bytes: dict[str, int] = field(default_factory=dict)
    sample_frame: int | None = None  # the frame frame_bytes is measured at (the middle one)

    def to_json(self) -> dict:
        return asdict(self)


def _open_stage(path) -> Usd.Stage:
    p = pathlib.Path(path)
    if not p.exists():
        raise InputError(p, "no such file")
    if not p.is_file():
        raise InputError(p, "not a file, expected a .usdc cache")
    temp = parse_temp(p)
    if temp is not None:
        name, pid = temp
        who = f"pid {pid}, still running" if pid_alive(pid) else f"pid {pid}, no longer running"
        raise InputError(p, f"an unfinished temporary of a bake of {name} ({who}); "
                            f"{_INCOMPLETE} (burnbake clean removes those left behind)")
    try:
        stage = open_stage_quietly(str(p))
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
    """Summarise a cache; InputError for a missing or non-USD file, a burnbake temporary, or
    one without /Burn/Mesh, its points or its burn:state primvar."""
    stage = _open_stage(path)
    try:
        return _cache_info(stage, path)
    except (TypeError, ValueError, IndexError, Tf.ErrorException) as e:  # arrays that disagree
        raise InputError(path, f"{_INCOMPLETE} ({type(e).__name__} reading it)") from None


def _cache_info(stage: Usd.Stage, path) -> CacheInfo:
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(MESH_PATH))
    frames = [int(t) for t in mesh.GetPointsAttr().GetTimeSamples()]
    first = Usd.TimeCode(frames[0]) if frames else Usd.TimeCode.Default()
    points = mesh.GetPointsAttr().Get(first)
    counts = mesh.GetFaceVertexCountsAttr().Get(first)
    state = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(STATE_PRIMVAR)
    # points at every frame, and finite; burn:state unless cache.primvars left it out
    refuse_incomplete(stage, path, frames)
    authored = bool(state) and state.GetAttr().HasAuthoredValue()
    state_attr = state.GetAttr() if authored else None

    # without burn:state (cache.primvars left it out) there are no fractions to give
    fractions: dict[str, list[float]] = {name: [] for name in STATE_NAMES} if state_attr else {}
    for f in frames if state_attr else ():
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
    kinds = set()
    for name in live:
        instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath(INSTANCERS[name]))
        cloud = UsdGeom.Points(stage.GetPrimAtPath(POINTS[f"{name}Points"]))
        kinds |= {"instancer"} if instancer else set()
        kinds |= {"points"} if cloud else set()
        if instancer:
            pool = lengths(instancer.GetProtoIndicesAttr())
            live[name] = [n - k for n, k in zip(pool, lengths(instancer.GetInvisibleIdsAttr()))]
        elif cloud:
            live[name] = lengths(cloud.GetPointsAttr())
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
        particle_schema="both" if len(kinds) == 2 else "".join(kinds),
        file_bytes=pathlib.Path(path).stat().st_size,
        frame_bytes=_frame_bytes(stage, frames[len(frames) // 2]) if frames else {},
        sample_frame=frames[len(frames) // 2] if frames else None,
    )


def _frame_bytes(stage: Usd.Stage, frame: int) -> dict[str, int]:
    """Bytes of each prim's time-sampled values at ``frame``, by prim name, largest first."""
    out = {}
    for prim in stage.Traverse():
        total = 0
        for attr in prim.GetAttributes():
            if attr.GetNumTimeSamples():
                value = attr.Get(frame)
                total += np.asarray(value).nbytes if value is not None else 0
        if total:
            out[str(prim.GetPath().MakeRelativePath(ROOT_PATH))] = total
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def read_mesh_frame(path_or_stage, frame: int) -> dict[str, np.ndarray]:
    """The mesh arrays at ``frame``: points, normals (V, 3) float32; the primvars written (all
    by default): colors (V, 3) float32 (the albedo), emission (V, 3) float32 (linear HDR),
    temperature, char (V,) float32, state (V,) int32; velocities (V, 3) float32 where
    authored. Also faces (F, 3) int32 and, when present,
    face_uv (F, 3, 2) float32, both that frame's (varying topology) or the fixed ones."""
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
        "faces": get(mesh.GetFaceVertexIndicesAttr(), np.int32, (-1, 3)),
    }
    # the primvars cache.primvars wrote (all by default), and velocities where authored
    for key, name, dtype, shape in (("colors", "displayColor", np.float32, (-1, 3)),
                                    ("emission", EMISSION_PRIMVAR, np.float32, (-1, 3)),
                                    ("temperature", TEMPERATURE_PRIMVAR, np.float32, (-1,)),
                                    ("char", CHAR_PRIMVAR, np.float32, (-1,)),
                                    ("state", STATE_PRIMVAR, np.int32, (-1,))):
        pv = primvars.GetPrimvar(name)
        if pv and pv.GetAttr().HasAuthoredValue():
            out[key] = get(pv.GetAttr(), dtype, shape)
    if mesh.GetVelocitiesAttr().HasAuthoredValue():
        out["velocities"] = get(mesh.GetVelocitiesAttr(), np.float32, (-1, 3))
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
    stage, instancer = _named_prim(path_or_stage, INSTANCERS, name, UsdGeom.PointInstancer,
                                   "instancer")  # the stage: held while its prims are read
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
    return {**out, **_primvar_arrays(instancer, t)}


def _named_prim(path_or_stage, table: dict, name: str, schema, what: str):
    """(stage, the ``schema`` prim ``table[name]``) of a cache; ValueError for a name not in
    ``table``, InputError when the cache has none there."""
    if name not in table:
        raise ValueError(f"name: expected one of {sorted(table)}, got {name!r}")
    stage = _as_stage(path_or_stage)
    prim = schema(stage.GetPrimAtPath(table[name]))
    if not prim:
        raise InputError(stage.GetRootLayer().identifier, f"no {what} at {table[name]}")
    return stage, prim


def _primvar_arrays(prim, t: Usd.TimeCode) -> dict[str, np.ndarray]:
    """Each primvar of ``prim`` with a value at ``t``, flattened, under its name."""
    out = {}
    for pv in UsdGeom.PrimvarsAPI(prim).GetPrimvarsWithValues():
        value = pv.ComputeFlattened(t)
        if value is not None:
            out[str(pv.GetPrimvarName())] = np.array(value)
    return out


def read_points_frame(path_or_stage, name: str, frame: int) -> dict[str, np.ndarray]:
    """The arrays of Points prim ``name`` ("FirePoints" or "SmokePoints") at ``frame``: the
    live particles, M of them. positions, velocities (M, 3) float32; widths (M,) float32; ids
    (M,) int64; and each primvar under its name as (M,) or (M, 3) float32. InputError when the
    cache has no such prim."""
    stage, points = _named_prim(path_or_stage, POINTS, name, UsdGeom.Points, "points")
    t = Usd.TimeCode(frame)

    def get(attr, dtype, shape):
        v = attr.Get(t)
        if v is None:  # nothing authored: no points
            return np.zeros((0, *shape[1:]), dtype)
        return np.array(v, dtype=dtype).reshape(shape)

    out = {
        "positions": get(points.GetPointsAttr(), np.float32, (-1, 3)),
        "velocities": get(points.GetVelocitiesAttr(), np.float32, (-1, 3)),
        "widths": get(points.GetWidthsAttr(), np.float32, (-1,)),
        "ids": get(points.GetIdsAttr(), np.int64, (-1,)),
    }
    return {**out, **{k: v.astype(np.float32) for k, v in _primvar_arrays(points, t).items()}}


def _primvar_value(pv, t) -> tuple[np.ndarray, str] | None:
    """A primvar's values at ``t`` (indexed ones expanded) and its interpolation; None when
    nothing is authored."""
    value = pv.Get(t)
    if value is None:
        return None
    a = np.array(value)
    if pv.IsIndexed():
        indices = pv.GetIndices(t)
        if indices is not None:
            a = a[np.asarray(indices, np.int64)]
    return a, str(pv.GetInterpolation())


def _world_matrix(prim, t) -> np.ndarray | None:
    """(4, 4) float64 local-to-world matrix (USD's row-vector convention), None for identity."""
    m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(t), np.float64)
    return None if np.array_equal(m, np.eye(4)) else m


class CacheReader:
    """A cache held open for reading frame after frame (what the preview renders from).

    Prims and attributes are looked up once and a constant topology is read once, so a frame
    costs little more than copying its arrays out of the crate. Frames come back as dicts of
    numpy arrays; primvars as (values, interpolation) pairs, indexed ones expanded.
    InputError for a missing, unreadable or non-burnbake file, as read_cache_info.
    """

    def __init__(self, path):
        self.path = str(path)
        self.stage = _open_stage(path)
        self._mesh = UsdGeom.Mesh(self.stage.GetPrimAtPath(MESH_PATH))
        self.frames = [int(t) for t in self._mesh.GetPointsAttr().GetTimeSamples()]
        if not self.frames:
            raise InputError(self.path, f"not a burnbake cache: {MESH_PATH} has no frames")
        refuse_incomplete(self.stage, self.path, self.frames)  # what info refuses, refused
        self.up_axis = str(UsdGeom.GetStageUpAxis(self.stage))
        self.fps = float(self.stage.GetTimeCodesPerSecond())
        spec = self.stage.GetRootLayer().GetPrimAtPath(ROOT_PATH)
        custom = dict(spec.customData) if spec else {}
        self.metadata = dict(custom.get("burnbake", {}))
        self._has_velocities = self._mesh.GetVelocitiesAttr().HasAuthoredValue()
        self._primvars = {str(pv.GetPrimvarName()): pv
                          for pv in UsdGeom.PrimvarsAPI(self._mesh).GetPrimvars()}
        counts, indices = (self._mesh.GetFaceVertexCountsAttr(),
                           self._mesh.GetFaceVertexIndicesAttr())
        self.varying = indices.GetNumTimeSamples() > 0 or counts.GetNumTimeSamples() > 0
        self._topology = None if self.varying else (
            np.array(counts.Get() or (), np.int32), np.array(indices.Get() or (), np.int32))
        self._instancers = {}
        for name in ("Fire", "Smoke"):
            inst = UsdGeom.PointInstancer(self.stage.GetPrimAtPath(INSTANCERS[name]))
            if inst:
                self._instancers[name] = inst
        self._instancer_attrs = {}  # name -> (attributes, primvars, prototype bounds)
        # particles.schema: points leaves only the Points prims; a pool is read from them
        # where it has no instancer
        self._points = {}
        for name in ("Fire", "Smoke"):
            pts = UsdGeom.Points(self.stage.GetPrimAtPath(POINTS[name + "Points"]))
            if pts and name not in self._instancers:
                self._points[name] = pts

    def mesh_frame(self, frame: int, primvars=None) -> dict:
        """/Burn/Mesh at ``frame``: points (V, 3) float32; counts (F,) and indices (sum counts,)
        int32 (faceVertexCounts/Indices, that frame's for varying topology); normals (N, 3)
        float32 with normals_interpolation; velocities (V, 3) float32 units per second where
        authored; primvars {name: (values, interpolation)} for every
        authored primvar (displayColor, burn:temperature, burn:char, burn:state, burn:emission
        where the cache has it ...), or only those named in ``primvars``; xform (4, 4) float64
        or None (identity)."""
        t = Usd.TimeCode(frame)
        m = self._mesh
        out = {"points": np.array(m.GetPointsAttr().Get(t) or (), np.float32).reshape(-1, 3)}
        if self._topology is None:
            out["counts"] = np.array(m.GetFaceVertexCountsAttr().Get(t) or (), np.int32)
            out["indices"] = np.array(m.GetFaceVertexIndicesAttr().Get(t) or (), np.int32)
        else:
            out["counts"], out["indices"] = self._topology
        normals = m.GetNormalsAttr().Get(t)
        if normals is not None:
            out["normals"] = np.array(normals, np.float32).reshape(-1, 3)
            out["normals_interpolation"] = str(m.GetNormalsInterpolation())
        velocities = m.GetVelocitiesAttr().Get(t) if self._has_velocities else None
        if velocities is not None:
            out["velocities"] = np.array(velocities, np.float32).reshape(-1, 3)
        out["primvars"] = {}
        for name, pv in self._primvars.items():
            value = None if primvars is not None and name not in primvars else _primvar_value(pv, t)
            if value is not None:
                out["primvars"][name] = value
        out["xform"] = _world_matrix(m.GetPrim(), t)
        return out

    def mesh_extent(self, frame: int) -> np.ndarray:
        """(2, 3) float64 bounds of the mesh at ``frame`` in world space (the authored extent,
        else the points')."""
        t = Usd.TimeCode(frame)
        extent = self._mesh.GetExtentAttr().Get(t)
        if extent is not None:
            box = np.array(extent, np.float64).reshape(2, 3)
        else:
            pts = np.array(self._mesh.GetPointsAttr().Get(t) or (), np.float64).reshape(-1, 3)
            if not len(pts):
                return np.array([[np.inf] * 3, [-np.inf] * 3])
            box = np.stack([pts.min(0), pts.max(0)])
        xf = _world_matrix(self._mesh.GetPrim(), t)
        if xf is None:
            return box
        corners = np.array([[box[i, 0], box[j, 1], box[k, 2], 1.0]
                            for i in (0, 1) for j in (0, 1) for k in (0, 1)]) @ xf
        return np.stack([corners[:, :3].min(0), corners[:, :3].max(0)])

    @property
    def instancers(self) -> list[str]:
        """The particle instancers the cache has, of "Fire" and "Smoke"."""
        return list(self._instancers)

    @property
    def pools(self) -> list[str]:
        """The particle pools the cache has, of "Fire" and "Smoke", as instancers or Points."""
        return [name for name in ("Fire", "Smoke")
                if name in self._instancers or name in self._points]

    def pool_frame(self, name: str, frame: int) -> dict:
        """Pool ``name`` at ``frame`` as instancer_frame gives it. From a Points prim (a cache
        written with particles.schema: points): its live particles, each a unit sphere
        prototype (bounds ±0.5) scaled by its width (a diameter), unturned."""
        if name in self._instancers:
            return self.instancer_frame(name, frame)
        pts, t = self._points[name], Usd.TimeCode(frame)
        positions = np.array(pts.GetPointsAttr().Get(t) or (), np.float32).reshape(-1, 3)
        n = len(positions)
        out = {"positions": positions, "proto_indices": np.zeros(n, np.int32),
               "invisible_ids": np.zeros(0, np.int64)}
        widths = pts.GetWidthsAttr().Get(t)
        if widths is not None and len(widths) == n:
            out["scales"] = np.repeat(np.array(widths, np.float32)[:, None], 3, axis=1)
        for key, attr in (("velocities", pts.GetVelocitiesAttr()), ("ids", pts.GetIdsAttr())):
            v = attr.Get(t)
            if v is not None and len(v) == n:
                out[key] = np.array(v, np.int64 if key == "ids" else np.float32).reshape(
                    (n,) if key == "ids" else (n, 3))
        for pv in UsdGeom.PrimvarsAPI(pts).GetPrimvars():
            value = _primvar_value(pv, t)
            if value is not None:
                out[str(pv.GetPrimvarName())] = value
        out["xform"] = _world_matrix(pts.GetPrim(), t)
        out["bounds"] = np.array([[[-0.5] * 3, [0.5] * 3]], np.float64)
        return out

    def instancer_frame(self, name: str, frame: int) -> dict:
        """PointInstancer ``name`` at ``frame``: the arrays read_instancer_frame documents
        (positions, ids, proto_indices, invisible_ids; orientations, scales, velocities where
        authored), each primvar as (values, interpolation), ``xform`` (4, 4) float64 or None,
        and ``bounds`` (P, 2, 3) float64: each prototype's box in the instancer's space before
        the instance transforms (read once: prototypes are not animated)."""
        inst = self._instancers[name]
        if name not in self._instancer_attrs:
            self._instancer_attrs[name] = (
                {"positions": (inst.GetPositionsAttr(), np.float32, (-1, 3)),
                 "orientations": (inst.GetOrientationsAttr(), np.float32, (-1, 4)),
                 "scales": (inst.GetScalesAttr(), np.float32, (-1, 3)),
                 "velocities": (inst.GetVelocitiesAttr(), np.float32, (-1, 3)),
                 "ids": (inst.GetIdsAttr(), np.int64, (-1,)),
                 "proto_indices": (inst.GetProtoIndicesAttr(), np.int32, (-1,)),
                 "invisible_ids": (inst.GetInvisibleIdsAttr(), np.int64, (-1,))},
                {str(pv.GetPrimvarName()): pv for pv in UsdGeom.PrimvarsAPI(inst).GetPrimvars()},
                self._prototype_bounds(inst, Usd.TimeCode(frame)))
        attrs, primvars, bounds = self._instancer_attrs[name]
        t = Usd.TimeCode(frame)
        out = {}
        for key, (attr, dtype, shape) in attrs.items():
            v = attr.Get(t)
            if v is not None:
                out[key] = np.array(v, dtype).reshape(shape)
        out.setdefault("invisible_ids", np.zeros(0, np.int64))
        for key, pv in primvars.items():
            value = _primvar_value(pv, t)
            if value is not None:
                out[key] = value
        out["xform"] = _world_matrix(inst.GetPrim(), t)
        out["bounds"] = bounds
        return out

    def _prototype_bounds(self, inst, t) -> np.ndarray:
        # proxy too: prototypes inherit the instancer's purpose, proxy beside Points (both)
        cache = UsdGeom.BBoxCache(t, [UsdGeom.Tokens.default_, UsdGeom.Tokens.render,
                                      UsdGeom.Tokens.proxy])
        boxes = []
        for path in inst.GetPrototypesRel().GetForwardedTargets():
            box = cache.ComputeRelativeBound(self.stage.GetPrimAtPath(path),
                                             inst.GetPrim()).ComputeAlignedRange()
            boxes.append(np.zeros((2, 3)) if box.IsEmpty() else
                         np.array([box.GetMin(), box.GetMax()], np.float64))
        return np.array(boxes, np.float64).reshape(-1, 2, 3)

    def camera(self, path: str, frame: int) -> dict:
        """The UsdGeom.Camera at ``path``: transform (4, 4) float64 camera-to-world (the camera
        looks down its -Z, +Y up), focal_length and horizontal/vertical_aperture (in the same
        unit), projection ("perspective" or "orthographic"). InputError naming --camera when
        ``path`` is not a camera in this cache."""
        prim = self.stage.GetPrimAtPath(path) if Sdf.Path.IsValidPathString(path) else None
        cam = UsdGeom.Camera(prim) if prim else None
        if not cam:
            raise InputError("--camera", f"no camera at {path!r} in {self.path}")
        gf = cam.GetCamera(Usd.TimeCode(frame))
        return {
            "transform": np.array(gf.transform, np.float64),
            "focal_length": float(gf.focalLength),
            "horizontal_aperture": float(gf.horizontalAperture),
            "vertical_aperture": float(gf.verticalAperture),
            "projection": "orthographic" if gf.projection == gf.Orthographic else "perspective",
        }



def read_inputs_key(path) -> str | None:
    """The inputs key a cache was baked from (/Burn customData["burnbake"]["inputs_hash"]), or
    None for a missing or unreadable file or one without a key. Opens the layer only (no
    stage, no time samples read), so checking many caches is quick."""
    from pxr import Sdf

    p = pathlib.Path(path)
    if not p.is_file():
        return None
    try:
        layer = Sdf.Layer.FindOrOpen(str(p))
    except Tf.ErrorException:
        return None
    spec = layer.GetPrimAtPath(ROOT_PATH) if layer is not None else None
    meta = dict(spec.customData).get("burnbake") if spec is not None else None
    key = meta.get("inputs_hash") if isinstance(meta, dict) else None
    return key if isinstance(key, str) else None
