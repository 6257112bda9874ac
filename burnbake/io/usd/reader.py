"""Reading a cache back: the summary `burnbake info` prints and one frame's arrays."""

from __future__ import annotations

import pathlib
from dataclasses import asdict, dataclass, field

import numpy as np
from pxr import Tf, Usd, UsdGeom

from burnbake.errors import InputError

from .names import (BLOCKS_PATH, CHAR_PRIMVAR, EMISSION_PRIMVAR, INSTANCERS, MESH_PATH,
                    ROOT_PATH, STATE_NAMES, STATE_PRIMVAR, TEMPERATURE_PRIMVAR)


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
    (V,) float32; state (V,) int32; emission (V, 3) float32 where the cache has it. Also faces (F, 3) int32 and, when present, face_uv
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
    emission = primvars.GetPrimvar(EMISSION_PRIMVAR)
    if emission and emission.GetAttr().Get(t) is not None:
        out["emission"] = get(emission.GetAttr(), np.float32, (-1, 3))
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

