"""The USD cache writer and reader (burnbake.io.usd, MODEL §10): round trips, metadata, the
temp-file lifecycle, input errors, periodic saves and USD validation."""

import json
import os

import numpy as np
import pytest
import trimesh
from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdValidation

from burnbake.errors import InputError
from burnbake.io import usd
from burnbake.io.usd import CacheWriter, read_cache_info, read_mesh_frame

FRAMES = range(1, 6)


@pytest.fixture(scope="module")
def sphere():
    m = trimesh.creation.icosphere(subdivisions=1)
    return np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int32)


def frame_arrays(vertices, frame):
    """Known, frame-dependent arrays (not exactly representable in decimal: float32 exactness)."""
    v = len(vertices)
    rng = np.random.default_rng(frame)
    pts = vertices * np.float32(1 + 0.1 * frame)
    return dict(
        points=pts,
        normals=vertices / np.linalg.norm(vertices, axis=1, keepdims=True),
        colors=rng.random((v, 3), dtype=np.float32),
        temperature=rng.random(v, dtype=np.float32) * 900,
        char=rng.random(v, dtype=np.float32),
        state=(np.arange(v) + frame) % 5,  # int64 in: the writer casts
    )


def bake(path, sphere, frames=FRAMES, **kw):
    vertices, faces = sphere
    kw = dict(dict(fps=24.0, start_frame=frames[0], end_frame=frames[-1]), **kw)
    with CacheWriter(path, faces=faces, **kw) as w:
        for f in frames:
            w.write_frame(f, **frame_arrays(vertices, f))
    return path


def face_uvs(faces):
    rng = np.random.default_rng(7)
    return rng.random((len(faces), 3, 2), dtype=np.float32)


@pytest.fixture(scope="module")
def baked(tmp_path_factory, sphere):
    """One cache with uvs and metadata, shared by the read-only tests."""
    path = tmp_path_factory.mktemp("bake") / "burn.usdc"
    meta = {"burnbake": "0.1.0", "preset": {"name": "wood", "hash": "ab12"}, "seed": 2**40 + 3,
            "source": "bunny.ply", "frames": 5, "dt": 0.5}
    bake(path, sphere, face_uv=face_uvs(sphere[1]), metadata=meta, meters_per_unit=0.01,
         roughness=0.6)
    return path, meta


def test_arrays_round_trip_exactly(baked, sphere):
    path, _ = baked
    stage = Usd.Stage.Open(str(path))
    vertices, faces = sphere
    for f in FRAMES:
        got = read_mesh_frame(stage, f)
        want = frame_arrays(vertices, f)
        for key in ("points", "normals", "colors", "temperature", "char"):
            assert got[key].dtype == np.float32
            np.testing.assert_array_equal(got[key], want[key].astype(np.float32), err_msg=key)
        np.testing.assert_array_equal(got["state"], want["state"])
        np.testing.assert_array_equal(got["faces"], faces)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Burn/Mesh"))
    ext = np.asarray(mesh.GetExtentAttr().Get(3))
    pts = frame_arrays(vertices, 3)["points"]
    np.testing.assert_array_equal(ext, [pts.min(0), pts.max(0)])
    # the reader takes a path as well as a stage
    np.testing.assert_array_equal(read_mesh_frame(path, 2)["char"],
                                  frame_arrays(vertices, 2)["char"])


def test_mesh_schema(baked, sphere):
    stage = Usd.Stage.Open(str(baked[0]))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Burn/Mesh"))
    assert list(mesh.GetFaceVertexCountsAttr().Get()) == [3] * len(sphere[1])
    assert mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.rightHanded
    assert mesh.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none
    assert mesh.GetNormalsInterpolation() == UsdGeom.Tokens.vertex
    pvs = UsdGeom.PrimvarsAPI(mesh)
    assert pvs.GetPrimvar("displayColor").GetInterpolation() == UsdGeom.Tokens.vertex
    for name, type_name in (("burn:temperature", Sdf.ValueTypeNames.FloatArray),
                            ("burn:char", Sdf.ValueTypeNames.FloatArray),
                            ("burn:state", Sdf.ValueTypeNames.IntArray)):
        pv = pvs.GetPrimvar(name)
        assert pv.GetInterpolation() == UsdGeom.Tokens.vertex
        assert pv.GetTypeName() == type_name
        assert [int(t) for t in pv.GetAttr().GetTimeSamples()] == list(FRAMES)
    state = pvs.GetPrimvar("burn:state").GetAttr()
    assert state.GetCustomDataByKey("states") == {
        "0": "cold", "1": "ready", "2": "burning", "3": "burnt", "4": "inert"}
    assert "BURNING" in state.GetDocumentation()
    # topology is static: no time samples
    assert mesh.GetFaceVertexIndicesAttr().GetNumTimeSamples() == 0


def test_stage_metadata_and_root(baked):
    path, meta = baked
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 0.01
    assert stage.GetTimeCodesPerSecond() == 24.0 and stage.GetFramesPerSecond() == 24.0
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (1, 5)
    root = stage.GetDefaultPrim()
    assert root.GetPath() == Sdf.Path("/Burn") and root.IsA(UsdGeom.Xform)
    assert dict(stage.GetRootLayer().GetPrimAtPath("/Burn").customData) == meta


def test_up_axis_z(tmp_path, sphere):
    path = bake(tmp_path / "z.usd", sphere, frames=range(10, 12), up_axis="Z", fps=30)
    stage = Usd.Stage.Open(str(path))
    assert path.read_bytes()[:8] == b"PXR-USDC"  # .usd written as crate
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetFramesPerSecond() == 30
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (10, 11)


def test_uv_primvar(baked, sphere, tmp_path):
    stage = Usd.Stage.Open(str(baked[0]))
    st = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/Burn/Mesh")).GetPrimvar("st")
    assert st.GetInterpolation() == UsdGeom.Tokens.faceVarying
    assert st.GetTypeName() == Sdf.ValueTypeNames.TexCoord2fArray
    assert st.GetAttr().GetNumTimeSamples() == 0
    np.testing.assert_array_equal(
        np.asarray(st.ComputeFlattened()).reshape(-1, 3, 2), face_uvs(sphere[1]))
    np.testing.assert_array_equal(read_mesh_frame(stage, 1)["face_uv"], face_uvs(sphere[1]))

    plain = Usd.Stage.Open(str(bake(tmp_path / "nouv.usdc", sphere, frames=range(1, 2))))
    assert not UsdGeom.PrimvarsAPI(plain.GetPrimAtPath("/Burn/Mesh")).HasPrimvar("st")
    assert "face_uv" not in read_mesh_frame(plain, 1)


def test_material_bound(baked):
    stage = Usd.Stage.Open(str(baked[0]))
    mesh = stage.GetPrimAtPath("/Burn/Mesh")
    assert mesh.HasAPI(UsdShade.MaterialBindingAPI)
    material, _ = UsdShade.MaterialBindingAPI(mesh).ComputeBoundMaterial()
    assert material.GetPath() == Sdf.Path("/Burn/Looks/Burnt")
    surface = material.ComputeSurfaceSource()[0]
    assert surface.GetIdAttr().Get() == "UsdPreviewSurface"
    assert surface.GetInput("roughness").Get() == pytest.approx(0.6)
    assert not surface.GetInput("emissiveColor")  # the glow lives in displayColor
    source = surface.GetInput("diffuseColor").GetConnectedSources()[0][0].source
    reader = UsdShade.Shader(source.GetPrim())
    assert reader.GetIdAttr().Get() == "UsdPrimvarReader_float3"
    assert reader.GetInput("varname").Get() == "displayColor"


def test_validation_clean(baked):
    stage = Usd.Stage.Open(str(baked[0]))
    ctx = UsdValidation.ValidationContext(
        UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    errors = ctx.Validate(stage)
    assert [f"{e.GetType()} {e.GetName()}: {e.GetMessage()}" for e in errors] == []


def test_validation_would_notice(tmp_path):
    """The validators do run: a binding without the applied API is reported."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    mesh = UsdGeom.Mesh.Define(stage, "/M")
    material = usd.define_looks(stage, Sdf.Path("/Looks"), roughness=0.5)
    mesh.GetPrim().CreateRelationship("material:binding").SetTargets([material.GetPath()])
    ctx = UsdValidation.ValidationContext(
        UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    errors = ctx.Validate(stage)
    assert any(e.GetType() == UsdValidation.ValidationErrorType.Error for e in errors)


def test_cache_info(baked, sphere):
    path, meta = baked
    info = read_cache_info(path)
    assert info.frames == list(FRAMES)
    assert (info.fps, info.start_frame, info.end_frame) == (24.0, 1, 5)
    assert (info.up_axis, info.meters_per_unit) == ("Y", 0.01)
    assert (info.vertices, info.faces, info.has_uv) == (len(sphere[0]), len(sphere[1]), True)
    assert info.metadata == meta
    v = len(sphere[0])
    for i, f in enumerate(FRAMES):
        states = (np.arange(v) + f) % 5
        for s, name in enumerate(("cold", "ready", "burning", "burnt", "inert")):
            assert info.state_fractions[name][i] == pytest.approx(np.mean(states == s))
    assert json.loads(json.dumps(info.to_json()))["frames"] == list(FRAMES)


def test_cache_info_known_fractions(tmp_path):
    """A hand-built tetrahedron: 2 of 4 burning, 1 burnt, 1 cold."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
    z = np.zeros(4, np.float32)
    with CacheWriter(tmp_path / "t.usdc", faces=faces, fps=24, start_frame=0, end_frame=0) as w:
        w.write_frame(0, points=pts, normals=pts, colors=pts, temperature=z, char=z,
                      state=np.array([2, 2, 3, 0], np.uint8))
    info = read_cache_info(tmp_path / "t.usdc")
    assert info.state_fractions == {"cold": [0.25], "ready": [0.0], "burning": [0.5],
                                    "burnt": [0.25], "inert": [0.0]}
    assert (info.has_uv, info.metadata) == (False, {})


# ---- lifecycle: temp beside the target, renamed on close, removed on abort ----------------


def test_temp_then_rename(tmp_path, sphere):
    vertices, faces = sphere
    target = tmp_path / "out.usdc"
    w = CacheWriter(target, faces=faces, fps=24, start_frame=1, end_frame=2)
    assert w.temp.parent == tmp_path and w.temp.name.endswith(".tmp.usdc")
    assert w.temp.name.startswith(".out.usdc.")
    w.write_frame(1, **frame_arrays(vertices, 1))
    assert os.listdir(tmp_path) == [w.temp.name]
    assert w.close() == target
    assert os.listdir(tmp_path) == ["out.usdc"]
    assert read_cache_info(target).frames == [1]


def test_abort_leaves_target_untouched(tmp_path, sphere):
    vertices, faces = sphere
    target = tmp_path / "out.usdc"
    target.write_bytes(b"previous bake")
    w = CacheWriter(target, faces=faces, fps=24, start_frame=1, end_frame=2)
    w.write_frame(1, **frame_arrays(vertices, 1))
    w.abort()
    w.abort()  # repeatable
    assert os.listdir(tmp_path) == ["out.usdc"]
    assert target.read_bytes() == b"previous bake"
    with pytest.raises(RuntimeError):
        w.write_frame(2, **frame_arrays(vertices, 2))


def test_exception_in_with_block_aborts(tmp_path, sphere):
    vertices, faces = sphere
    with pytest.raises(KeyError):
        with CacheWriter(tmp_path / "out.usdc", faces=faces, fps=24, start_frame=1,
                         end_frame=3) as w:
            w.write_frame(1, **frame_arrays(vertices, 1))
            raise KeyError("simulation failed")
    assert os.listdir(tmp_path) == []


def test_failed_close_removes_temp(tmp_path, sphere, monkeypatch):
    vertices, faces = sphere
    w = CacheWriter(tmp_path / "out.usdc", faces=faces, fps=24, start_frame=1, end_frame=1)
    w.write_frame(1, **frame_arrays(vertices, 1))

    def fail(*a):
        raise OSError("disk full")

    monkeypatch.setattr(usd.os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        w.close()
    assert os.listdir(tmp_path) == []


def test_bad_frame_writes_nothing(tmp_path, sphere):
    vertices, faces = sphere
    path = tmp_path / "out.usdc"
    with CacheWriter(path, faces=faces, fps=24, start_frame=1, end_frame=5) as w:
        w.write_frame(1, **frame_arrays(vertices, 1))
        bad = frame_arrays(vertices, 2)
        bad["char"] = bad["char"][:-1]
        with pytest.raises(ValueError, match="char"):
            w.write_frame(2, **bad)
        with pytest.raises(ValueError, match="outside"):
            w.write_frame(9, **frame_arrays(vertices, 2))
        with pytest.raises(ValueError, match="follow"):
            w.write_frame(1, **frame_arrays(vertices, 1))
        w.write_frame(3, **frame_arrays(vertices, 3))
    stage = Usd.Stage.Open(str(path))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Burn/Mesh"))
    assert list(mesh.GetPointsAttr().GetTimeSamples()) == [1, 3]
    assert list(mesh.GetNormalsAttr().GetTimeSamples()) == [1, 3]


# ---- input errors ------------------------------------------------------------------------


@pytest.mark.parametrize("name,message", [
    ("missing/out.usdc", "output folder does not exist"),
    ("out.abc", "must end with .usdc or .usd"),
    ("out.usda", "must end with .usdc or .usd"),
])
def test_bad_target(tmp_path, sphere, name, message):
    with pytest.raises(InputError, match=message) as e:
        CacheWriter(tmp_path / name, faces=sphere[1], fps=24, start_frame=1, end_frame=2)
    assert e.value.where == str(tmp_path / name)
    assert os.listdir(tmp_path) == []


def test_reader_input_errors(tmp_path, baked):
    with pytest.raises(InputError, match="no such file"):
        read_cache_info(tmp_path / "nope.usdc")
    junk = tmp_path / "junk.usdc"
    junk.write_bytes(b"not a crate file")
    with pytest.raises(InputError, match="not a USD file"):
        read_cache_info(junk)
    other = Usd.Stage.CreateNew(str(tmp_path / "other.usda"))
    UsdGeom.Xform.Define(other, "/Burn")
    other.Save()
    with pytest.raises(InputError, match="/Burn/Mesh"):
        read_cache_info(tmp_path / "other.usda")


# ---- periodic saves ----------------------------------------------------------------------


def test_save_every_gives_complete_file(tmp_path, sphere):
    vertices, faces = sphere
    path = tmp_path / "out.usdc"
    with CacheWriter(path, faces=faces, fps=24, start_frame=1, end_frame=5, save_every=2) as w:
        sizes = []
        for f in FRAMES:
            w.write_frame(f, **frame_arrays(vertices, f))
            sizes.append(os.path.getsize(w.temp))
        # saved after frames 2 and 4 (the crate grows on disk), not after 1, 3, 5
        assert sizes[1] > sizes[0] and sizes[3] > sizes[2]
        assert sizes[2] == sizes[1] and sizes[4] == sizes[3]
    stage = Usd.Stage.Open(str(path))
    for f in FRAMES:
        np.testing.assert_array_equal(read_mesh_frame(stage, f)["temperature"],
                                      frame_arrays(vertices, f)["temperature"])
    assert read_cache_info(path).frames == list(FRAMES)


def test_same_target_twice_in_one_process(tmp_path, sphere):
    """close() releases the layer, so a second bake to the same path starts cleanly."""
    bake(tmp_path / "out.usdc", sphere, frames=range(1, 2))
    bake(tmp_path / "out.usdc", sphere, frames=range(1, 3))
    assert read_cache_info(tmp_path / "out.usdc").frames == [1, 2]
    assert os.listdir(tmp_path) == ["out.usdc"]


def test_direct_copy_matches_from_numpy(tmp_path, sphere, monkeypatch):
    """The memcpy fast path is live on this USD build, and the FromNumpy fallback agrees."""
    assert usd._DIRECT_COPY
    a = np.random.default_rng(1).random((50, 3), dtype=np.float32)
    np.testing.assert_array_equal(np.asarray(usd._vec3f(a, 50, "a")), a)
    np.testing.assert_array_equal(np.asarray(usd._ints(np.arange(9), 9, "i")), np.arange(9))
    monkeypatch.setattr(usd, "_DIRECT_COPY", False)
    path = bake(tmp_path / "slow.usdc", sphere, frames=range(1, 3))
    np.testing.assert_array_equal(read_mesh_frame(path, 2)["points"],
                                  frame_arrays(sphere[0], 2)["points"])



def test_failed_save_is_a_bake_failure(tmp_path, sphere):
    from burnbake.errors import BurnbakeError

    vertices, faces = sphere
    w = CacheWriter(tmp_path / "out.usdc", faces=faces, fps=24, start_frame=1, end_frame=3,
                    save_every=1)
    w.temp.unlink()
    w.temp.mkdir()  # the next save cannot write the crate (works as root, unlike chmod)
    with pytest.raises(BurnbakeError, match="saving the cache failed"):
        w.write_frame(1, **frame_arrays(vertices, 1))
    w.temp.rmdir()
    w.abort()
    assert os.listdir(tmp_path) == []
