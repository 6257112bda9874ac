"""The USD cache: a streaming writer for a bake and a reader for `burnbake info` (MODEL §10).

    /Burn          Xform, the default prim; customData = the bake's metadata
      Mesh         Mesh: topology once, st once (if any); per frame points, normals, extent,
                   displayColor, primvars burn:temperature, burn:char, burn:state
      Looks        Scope of UsdPreviewSurface materials; Looks/Burnt is bound to the mesh

`CacheWriter` owns the stage, its metadata, the periodic saves and the temp-file/rename lifecycle.
Each part of the scene (only the mesh for now; blocks, fire and smoke instancers later) is a small
class that defines its prims once and writes its own arrays at a time code.

This module takes numpy arrays and plain values; it knows nothing of numba, presets or click.
"""

from __future__ import annotations

import ctypes
import os
import pathlib
from dataclasses import asdict, dataclass, field

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom, UsdShade, Vt

from burnbake import config
from burnbake.errors import BurnbakeError, InputError

ROOT_PATH = Sdf.Path("/Burn")
MESH_PATH = ROOT_PATH.AppendChild("Mesh")
LOOKS_PATH = ROOT_PATH.AppendChild("Looks")

# Vertex states as stored in burn:state (MODEL's COLD, READY, BURNING, BURNT, INERT).
from ..physics import STATE_NAMES  # plain constants: physics/__init__ imports no numba

TEMPERATURE_PRIMVAR = "burn:temperature"
CHAR_PRIMVAR = "burn:char"
STATE_PRIMVAR = "burn:state"

_SUFFIXES = (".usdc", ".usd")


# --------------------------------------------------------------------------------------------
# array conversion (numpy → Vt): a shape check, then one copy into a new VtArray


def _checked(a, dtype, shape: tuple, name: str) -> np.ndarray:
    """``a`` as a C-contiguous array of ``dtype``; ``shape`` entries of None match any length."""
    a = np.ascontiguousarray(a, dtype=dtype)
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {a.shape}")
    return a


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


def _direct_copy_works() -> bool:
    """Whether _copy_into_new round-trips on this USD build (else we use FromNumpy)."""
    try:
        probe = np.arange(12, dtype=np.float32).reshape(4, 3)
        return np.array_equal(np.asarray(_copy_into_new(Vt.Vec3fArray, probe)), probe)
    except Exception:
        return False


_DIRECT_COPY = _direct_copy_works()


def _to_vt(vt_type, a: np.ndarray):
    return _copy_into_new(vt_type, a) if _DIRECT_COPY else vt_type.FromNumpy(a)


def _vec3f(a, n: int, name: str) -> Vt.Vec3fArray:
    return _to_vt(Vt.Vec3fArray, _checked(a, np.float32, (n, 3), name))


def _floats(a, n: int, name: str) -> Vt.FloatArray:
    return _to_vt(Vt.FloatArray, _checked(a, np.float32, (n,), name))


def _ints(a, n: int, name: str) -> Vt.IntArray:
    return _to_vt(Vt.IntArray, _checked(a, np.int32, (n,), name))


def _extent(points: np.ndarray) -> Vt.Vec3fArray:
    """The (2, 3) float32 axis-aligned bounds of ``points`` (V, 3); a NaN point gives NaN bounds."""
    # Reducing the contiguous (3, V) transpose is ~20x faster than min(axis=0) on (V, 3).
    cols = np.ascontiguousarray(points.T)
    return Vt.Vec3fArray.FromNumpy(np.stack([cols.min(axis=1), cols.max(axis=1)]))


# --------------------------------------------------------------------------------------------
# parts: each defines its prims once and writes its per-frame arrays


def define_looks(stage: Usd.Stage, looks_path: Sdf.Path, *, roughness: float) -> UsdShade.Material:
    """/Burn/Looks and its Burnt material: a UsdPreviewSurface whose diffuse colour is the mesh's
    displayColor (charring and ember glow are already in it, so there is no emissive term)."""
    UsdGeom.Scope.Define(stage, looks_path)
    material = UsdShade.Material.Define(stage, looks_path.AppendChild("Burnt"))
    mat_path = material.GetPath()

    reader = UsdShade.Shader.Define(stage, mat_path.AppendChild("DisplayColor"))
    reader.CreateIdAttr("UsdPrimvarReader_float3")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("displayColor")
    reader.CreateInput("fallback", Sdf.ValueTypeNames.Float3).Set((0.5, 0.5, 0.5))
    color = reader.CreateOutput("result", Sdf.ValueTypeNames.Float3)

    surface = UsdShade.Shader.Define(stage, mat_path.AppendChild("Surface"))
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(color)
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(roughness))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    return material


def bind_material(prim: Usd.Prim, material: UsdShade.Material) -> None:
    """Bind ``material`` to ``prim``, applying MaterialBindingAPI (validators require it)."""
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


class MeshPart:
    """/Burn/Mesh: a triangle mesh with fixed topology and per-vertex arrays at every frame.

    faces    : (F, 3) int   vertex indices, counter-clockwise (rightHanded)
    face_uv  : (F, 3, 2) float32 or None   per-corner texture coordinates → primvar st
    """

    def __init__(self, stage: Usd.Stage, path: Sdf.Path, *, faces, face_uv=None):
        faces = _checked(faces, np.int32, (None, 3), "faces")
        if len(faces) == 0:
            raise ValueError("faces: the mesh has no triangles")
        if faces.min() < 0:
            raise ValueError("faces: negative vertex index")
        self.n_faces = len(faces)
        self.min_vertices = int(faces.max()) + 1
        self.n_vertices: int | None = None  # fixed by the first frame

        mesh = UsdGeom.Mesh.Define(stage, path)
        self.prim = mesh.GetPrim()
        mesh.CreateFaceVertexCountsAttr(_to_vt(Vt.IntArray, np.full(len(faces), 3, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(_to_vt(Vt.IntArray, faces.reshape(-1)))
        mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)  # a triangle mesh, not a cage
        mesh.CreateDoubleSidedAttr(False)

        primvars = UsdGeom.PrimvarsAPI(mesh)
        if face_uv is not None:
            uv = _checked(face_uv, np.float32, (self.n_faces, 3, 2), "face_uv").reshape(-1, 2)
            # indexed: seams aside, corners share their vertex's uv, so this is ~6x smaller
            values, indices = np.unique(uv, axis=0, return_inverse=True)
            st = primvars.CreatePrimvar(
                "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
            )
            st.Set(Vt.Vec2fArray.FromNumpy(np.ascontiguousarray(values, np.float32)))
            st.SetIndices(Vt.IntArray.FromNumpy(indices.reshape(-1).astype(np.int32)))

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

    def write(self, time: Usd.TimeCode, *, points, normals, colors, temperature, char, state):
        """Sample every per-vertex array at ``time``; all are (V,) or (V, 3), V fixed by frame 1.

        points (V, 3) float32, normals (V, 3) float32 unit, colors (V, 3) float32 linear RGB,
        temperature (V,) float32 in [0, 1], char (V,) float32 in [0, 1], state (V,) int
        (index into STATE_NAMES; any integer dtype).
        """
        pts = _checked(points, np.float32, (self.n_vertices, 3), "points")
        n = len(pts)
        if n < self.min_vertices:
            raise ValueError(f"points: {n} vertices, faces use {self.min_vertices}")
        # Convert and check everything before touching the stage: a bad frame writes nothing.
        values = (
            (self._points, _to_vt(Vt.Vec3fArray, pts)),
            (self._extent, _extent(pts)),
            (self._normals, _vec3f(normals, n, "normals")),
            (self._colors, _vec3f(colors, n, "colors")),
            (self._temperature, _floats(temperature, n, "temperature")),
            (self._char, _floats(char, n, "char")),
            (self._state, _ints(state, n, "state")),
        )
        self.n_vertices = n
        for attr, value in values:
            attr.Set(value, time)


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
    """Streams a bake into a .usdc cache: /Burn (default prim), /Burn/Mesh, /Burn/Looks.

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
    ):
        self.target = check_target(path)
        if save_every < 1:
            raise ValueError(f"save_every: expected >= 1, got {save_every}")
        # a frame count, capped by bytes so a 1 M-vertex bake does not hold a gigabyte unsaved
        frame_bytes = max(1, len(np.unique(faces)) * (3 * 4 * 3 + 4 * 3))
        self.save_every = max(1, min(int(save_every), config.SAVE_EVERY_BYTES // frame_bytes))
        self.start_frame, self.end_frame = int(start_frame), int(end_frame)
        self.temp = self.target.with_name(f".{self.target.name}.{os.getpid()}.tmp.usdc")
        custom = _plain_dict(metadata or {})

        self._stage: Usd.Stage | None = None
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
            self.mesh = MeshPart(stage, MESH_PATH, faces=faces, face_uv=face_uv)
            bind_material(self.mesh.prim, material)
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

    # -- frames -----------------------------------------------------------------------------

    def write_frame(self, frame: int, *, points, normals, colors, temperature, char, state) -> None:
        """Sample the mesh at time code ``frame``; arrays as in MeshPart.write."""
        if self._stage is None:
            raise RuntimeError("write_frame on a closed CacheWriter")
        frame = int(frame)
        if not self.start_frame <= frame <= self.end_frame:
            raise ValueError(f"frame {frame} is outside [{self.start_frame}, {self.end_frame}]")
        if self._last_frame is not None and frame <= self._last_frame:
            raise ValueError(f"frame {frame} does not follow frame {self._last_frame}")
        with Sdf.ChangeBlock():  # one change notification per frame, not one per attribute
            self.mesh.write(
                Usd.TimeCode(frame), points=points, normals=normals, colors=colors,
                temperature=temperature, char=char, state=state,
            )
        self._last_frame = frame
        self.frames_written += 1
        self._unsaved += 1
        if self._unsaved >= self.save_every:
            self._save()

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
        self.mesh = None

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
    faces: int
    has_uv: bool
    metadata: dict = field(default_factory=dict)  # /Burn customData
    # state name → per frame (aligned with `frames`) fraction of vertices in that state
    state_fractions: dict[str, list[float]] = field(default_factory=dict)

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
    points = mesh.GetPointsAttr().Get(frames[0] if frames else Usd.TimeCode.Default())
    counts = mesh.GetFaceVertexCountsAttr().Get()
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
    )


def read_mesh_frame(path_or_stage, frame: int) -> dict[str, np.ndarray]:
    """The mesh arrays at ``frame``: points, normals, colors (V, 3) float32; temperature, char
    (V,) float32; state (V,) int32. Also faces (F, 3) int32 and, when present, face_uv (F, 3, 2)."""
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
        "faces": np.array(mesh.GetFaceVertexIndicesAttr().Get(), np.int32).reshape(-1, 3),
    }
    st = primvars.GetPrimvar("st")
    if st:
        out["face_uv"] = np.array(st.ComputeFlattened(), np.float32).reshape(-1, 3, 2)
    return out
