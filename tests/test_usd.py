"""The USD cache writer and reader (burnbake.outputs.usd, MODEL §10): round trips, metadata, the
temp-file lifecycle, input errors, periodic saves and USD validation."""

import json
import os

import numpy as np
import pytest
import trimesh
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, UsdValidation, Vt

from burnbake.base.errors import InputError
from burnbake.outputs import usd
from burnbake.outputs.usd import vt as usd_vt
from burnbake.outputs.usd import writer as usd_writer
from burnbake.outputs.usd import CacheWriter, read_cache_info, read_mesh_frame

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
                            ("burn:state", Sdf.ValueTypeNames.UCharArray)):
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
    # albedo and glow apart: displayColor is the diffuse colour, burn:emission the emission
    for name, varname in (("diffuseColor", "displayColor"), ("emissiveColor", "burn:emission")):
        source = surface.GetInput(name).GetConnectedSources()[0][0].source
        reader = UsdShade.Shader(source.GetPrim())
        assert reader.GetIdAttr().Get() == "UsdPrimvarReader_float3"
        assert reader.GetInput("varname").Get() == varname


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
    assert sorted(os.listdir(tmp_path)) == sorted([w.temp.name, ".out.usdc.lock"])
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

    monkeypatch.setattr(usd_writer.os, "replace", fail)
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
    ("out.abc", "must end with .usdc, .usd"),
    ("out.usdz", "must end with .usdc, .usd"),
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
    assert usd_vt._DIRECT_COPY
    a = np.random.default_rng(1).random((50, 3), dtype=np.float32)
    np.testing.assert_array_equal(np.asarray(usd_vt._vec3f(a, 50, "a")), a)
    np.testing.assert_array_equal(np.asarray(usd_vt._ints(np.arange(9), 9, "i")), np.arange(9))
    monkeypatch.setattr(usd_vt, "_DIRECT_COPY", False)
    path = bake(tmp_path / "slow.usdc", sphere, frames=range(1, 3))
    np.testing.assert_array_equal(read_mesh_frame(path, 2)["points"],
                                  frame_arrays(sphere[0], 2)["points"])



def test_failed_save_is_a_bake_failure(tmp_path, sphere):
    from burnbake.base.errors import BurnbakeError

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


# ---- varying topology --------------------------------------------------------------------

VARYING_FRAMES = range(1, 5)


def kept_faces(n_faces, frame):
    """Frame 1 keeps every face; later frames drop more, the last keeps 5 out of order."""
    keep = np.arange(n_faces)
    if frame >= 2:
        keep = keep[10:]
    if frame >= 3:
        keep = np.setdiff1d(keep, np.arange(40, 60))
    if frame >= 4:
        keep = keep[[7, 2, 30, 11, 4]]
    return keep.astype(np.int32)


def varying_kwargs(faces, frame):
    keep = kept_faces(len(faces), frame)
    return dict(faces=faces[keep], face_ids=keep)


# ---- blocks and particles ----------------------------------------------------------------

BLOCK_IDS = np.array([3, 5, 8, 13], np.int64)
BLOCK_MIDPOINTS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32) * 0.7
BLOCK_SCALES = np.array([[0.7, 0.7, 0.7], [0.7, 0.5, 0.7], [0.3, 0.7, 0.7], [0.7, 0.7, 0.2]],
                        np.float32)
POOLS = {"fire": 5, "smoke": 4}


def unit_quats(n, seed):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return (q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32)


def blocks_spec():
    return usd.BlocksSpec(midpoints=BLOCK_MIDPOINTS, scales=BLOCK_SCALES, ids=BLOCK_IDS,
                          color=(0.1, 0.8, 0.3))


def block_frame(frame):
    removed = {1: [], 2: [5]}.get(frame, [5, 13])
    return dict(positions=BLOCK_MIDPOINTS + np.float32(0.1 * frame),
                orientations=unit_quats(len(BLOCK_IDS), frame),
                invisible_ids=np.array(removed, np.int64))


def pool_ids(n, frame):
    """Slot 0 respawns every frame (a new id); the others keep theirs."""
    ids = np.arange(n, dtype=np.int64) * 7
    ids[0] = 1000 + frame
    return ids


def pool_hidden(kind, n, frame):
    ids = pool_ids(n, frame)
    if kind == "smoke" and frame == 2:
        return ids  # every puff dead: an empty extent
    return ids[-1:] if frame % 2 else ids[:0]


def pool_frame(kind, frame):
    n = POOLS[kind]
    rng = np.random.default_rng(100 * frame + n)
    d = dict(positions=rng.random((n, 3), dtype=np.float32),
             velocities=rng.random((n, 3), dtype=np.float32) - 0.5,
             ids=pool_ids(n, frame), invisible_ids=pool_hidden(kind, n, frame),
             colors=rng.random((n, 3), dtype=np.float32))
    if kind == "fire":
        d.update(scales=rng.random(n, dtype=np.float32) * 0.2 + 0.05,  # uniform: (N,)
                 temperature=rng.random(n, dtype=np.float32),
                 orientations=unit_quats(n, 50 + frame),
                 emission=rng.random((n, 3), dtype=np.float32) * 8)
    else:
        d.update(scales=rng.random((n, 3), dtype=np.float32) * 0.3 + 0.05,
                 opacity=rng.random(n, dtype=np.float32))
    return d


def full_frame(vertices, faces, frame):
    return dict(frame_arrays(vertices, frame), **varying_kwargs(faces, frame),
                blocks=block_frame(frame), fire=pool_frame("fire", frame),
                smoke=pool_frame("smoke", frame))


def full_writer(path, faces, **kw):
    kw = dict(dict(face_uv=face_uvs(faces), fps=24.0, start_frame=VARYING_FRAMES[0],
                   end_frame=VARYING_FRAMES[-1], topology="varying", blocks=blocks_spec(),
                   fire=usd.ParticleSpec(POOLS["fire"], 0.1),
                   smoke=usd.ParticleSpec(POOLS["smoke"], 0.25)), **kw)
    return CacheWriter(path, faces=faces, **kw)


@pytest.fixture(scope="module")
def full(tmp_path_factory, sphere):
    """A cache with varying topology, uvs, blocks, fire and smoke, shared by read-only tests."""
    vertices, faces = sphere
    path = tmp_path_factory.mktemp("full") / "full.usdc"
    with full_writer(path, faces) as w:
        for f in VARYING_FRAMES:
            w.write_frame(f, **full_frame(vertices, faces, f))
    return path


def validation_errors(stage):
    ctx = UsdValidation.ValidationContext(
        UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [f"{e.GetType()} {e.GetName()}: {e.GetMessage()}" for e in ctx.Validate(stage)]


def test_varying_topology_round_trip(full, sphere):
    vertices, faces = sphere
    uv = face_uvs(faces)
    stage = Usd.Stage.Open(str(full))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Burn/Mesh"))
    st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
    assert st.GetInterpolation() == UsdGeom.Tokens.faceVarying and st.IsIndexed()
    for attr in (mesh.GetFaceVertexCountsAttr(), mesh.GetFaceVertexIndicesAttr(),
                 st.GetIndicesAttr()):
        assert [int(t) for t in attr.GetTimeSamples()] == list(VARYING_FRAMES), attr.GetName()
        assert attr.Get(Usd.TimeCode.Default()) is None  # per frame only, nothing timeless
    sizes = set()
    for f in VARYING_FRAMES:
        keep = kept_faces(len(faces), f)
        got = read_mesh_frame(stage, f)
        np.testing.assert_array_equal(got["faces"], faces[keep])
        np.testing.assert_array_equal(got["face_uv"], uv[keep])  # st follows the faces
        np.testing.assert_array_equal(got["points"], frame_arrays(vertices, f)["points"])
        # everything at this time code agrees with this frame's topology
        counts = mesh.GetFaceVertexCountsAttr().Get(f)
        indices = mesh.GetFaceVertexIndicesAttr().Get(f)
        assert list(counts) == [3] * len(keep) and len(indices) == 3 * len(keep)
        assert len(st.GetIndicesAttr().Get(f)) == len(indices)
        assert UsdGeom.Mesh.ValidateTopology(indices, counts, len(got["points"]))[0]
        assert len(got["normals"]) == len(got["colors"]) == len(got["points"])
        sizes.add(len(keep))
    assert len(sizes) == len(VARYING_FRAMES)  # the face count really changes
    assert validation_errors(stage) == []


def test_varying_topology_without_uv(tmp_path, sphere):
    vertices, faces = sphere
    path = tmp_path / "v.usdc"
    with CacheWriter(path, faces=faces, fps=24, start_frame=1, end_frame=2,
                     topology="varying") as w:
        w.write_frame(1, **frame_arrays(vertices, 1), faces=faces[5:])  # face_ids not needed
        w.write_frame(2, **frame_arrays(vertices, 2), faces=faces[:0])  # every face gone
    info = read_cache_info(path)
    assert (info.topology, info.faces, info.has_uv) == ("varying", len(faces) - 5, False)
    assert read_mesh_frame(path, 2)["faces"].shape == (0, 3)
    assert validation_errors(Usd.Stage.Open(str(path))) == []


def test_topology_arguments_refused(tmp_path, sphere):
    vertices, faces = sphere
    with pytest.raises(ValueError, match="topology"):
        CacheWriter(tmp_path / "x.usdc", faces=faces, fps=24, start_frame=1, end_frame=1,
                    topology="sometimes")
    assert os.listdir(tmp_path) == []
    with CacheWriter(tmp_path / "c.usdc", faces=faces, fps=24, start_frame=1, end_frame=3) as w:
        with pytest.raises(ValueError, match="constant"):
            w.write_frame(1, **frame_arrays(vertices, 1), faces=faces)
        with pytest.raises(ValueError, match="constant"):
            w.write_frame(1, **frame_arrays(vertices, 1), face_ids=np.arange(3))
        w.write_frame(2, **frame_arrays(vertices, 2))
    path = tmp_path / "v.usdc"
    with CacheWriter(path, faces=faces, face_uv=face_uvs(faces), fps=24, start_frame=1,
                     end_frame=9, topology="varying") as w:
        a = frame_arrays(vertices, 1)
        keep = np.arange(10, dtype=np.int32)
        bad = [
            (dict(), "faces"),  # varying needs faces
            (dict(faces=faces[keep]), "face_ids"),  # and, with uvs, face_ids
            (dict(faces=faces[keep], face_ids=keep[:-1]), "face_ids"),
            (dict(faces=faces[keep], face_ids=keep + len(faces) - 5), "face_ids"),
            (dict(faces=faces[keep] + len(vertices), face_ids=keep), "faces"),
            (dict(faces=faces[keep].astype(np.float32), face_ids=keep), "integers"),
        ]
        for kw, message in bad:
            with pytest.raises(ValueError, match=message):
                w.write_frame(2, **a, **kw)
        w.write_frame(3, **a, faces=faces[keep], face_ids=keep)
    stage = Usd.Stage.Open(str(path))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Burn/Mesh"))
    assert list(mesh.GetPointsAttr().GetTimeSamples()) == [3]
    assert list(mesh.GetFaceVertexIndicesAttr().GetTimeSamples()) == [3]


def test_constant_topology_info(baked):
    info = read_cache_info(baked[0])
    assert info.topology == "constant"
    assert (info.blocks, info.blocks_removed, info.fire_live, info.smoke_live) == (0, [], [], [])
    with pytest.raises(InputError, match="/Burn/Blocks"):
        usd.read_instancer_frame(baked[0], "Blocks", 1)


# ---- blocks ------------------------------------------------------------------------------


def instance_matrix(position, quat, scale):
    """USD's instance transform: scale, then rotate, then translate (row vectors)."""
    x, y, z, w = (float(c) for c in quat)
    return (Gf.Matrix4d().SetScale(Gf.Vec3d(*map(float, scale)))
            * Gf.Matrix4d().SetRotate(Gf.Quatd(w, x, y, z))
            * Gf.Matrix4d().SetTranslate(Gf.Vec3d(*map(float, position))))


def test_blocks_round_trip(full):
    stage = Usd.Stage.Open(str(full))
    pi = UsdGeom.PointInstancer(stage.GetPrimAtPath("/Burn/Blocks"))
    assert pi and pi.GetPurposeAttr().Get() == UsdGeom.Tokens.guide
    assert pi.GetPrototypesRel().GetTargets() == [Sdf.Path("/Burn/Blocks/Prototypes/Cube")]
    cube = UsdGeom.Cube(stage.GetPrimAtPath("/Burn/Blocks/Prototypes/Cube"))
    assert cube.GetSizeAttr().Get() == 1.0
    np.testing.assert_array_equal(cube.GetExtentAttr().Get(), [(-0.5,) * 3, (0.5,) * 3])
    assert UsdGeom.Imageable(cube).ComputePurpose() == UsdGeom.Tokens.guide
    np.testing.assert_allclose(cube.GetDisplayColorAttr().Get(), [(0.1, 0.8, 0.3)], rtol=1e-6)
    # the prototypes are out of every generic traversal: only the instancer draws them
    assert stage.GetPrimAtPath("/Burn/Blocks/Prototypes").GetSpecifier() == Sdf.SpecifierOver
    assert cube.GetPath() not in [p.GetPath() for p in stage.Traverse()]
    # static: which blocks, their size and prototype
    for attr in (pi.GetIdsAttr(), pi.GetScalesAttr(), pi.GetProtoIndicesAttr()):
        assert attr.GetNumTimeSamples() == 0, attr.GetName()
    assert not pi.GetVelocitiesAttr().HasAuthoredValue()
    # per frame, every frame (invisibleIds too, empty or not)
    for attr in (pi.GetPositionsAttr(), pi.GetOrientationsAttr(), pi.GetInvisibleIdsAttr(),
                 pi.GetExtentAttr()):
        assert [int(t) for t in attr.GetTimeSamples()] == list(VARYING_FRAMES), attr.GetName()
    assert pi.GetOrientationsAttr().GetTypeName() == Sdf.ValueTypeNames.QuathArray
    assert list(pi.GetInvisibleIdsAttr().Get(1)) == []

    for f in VARYING_FRAMES:
        got = usd.read_instancer_frame(stage, "Blocks", f)
        want = block_frame(f)
        np.testing.assert_array_equal(got["positions"], want["positions"])
        assert got["orientations"].dtype == np.float32
        np.testing.assert_allclose(got["orientations"], want["orientations"], atol=1e-3)
        np.testing.assert_array_equal(got["ids"], BLOCK_IDS)
        np.testing.assert_array_equal(got["scales"], BLOCK_SCALES)
        np.testing.assert_array_equal(got["proto_indices"], [0] * len(BLOCK_IDS))
        np.testing.assert_array_equal(got["invisible_ids"], want["invisible_ids"])
        assert "velocities" not in got
        # the bounds of the visible cubes (ComputeExtentAtTime counts default purpose only,
        # so it would give the guide cubes an empty box)
        bound = UsdGeom.BBoxCache(f, [UsdGeom.Tokens.default_, UsdGeom.Tokens.guide])
        box = bound.ComputeUntransformedBound(pi.GetPrim()).ComputeAlignedRange()
        np.testing.assert_allclose(pi.GetExtentAttr().Get(f), [box.GetMin(), box.GetMax()],
                                   atol=1e-5)

    # frame 2: block 5 removed, the others where they were put
    got = usd.read_instancer_frame(stage, "Blocks", 2)
    visible = BLOCK_IDS != 5
    xforms = pi.ComputeInstanceTransformsAtTime(2, 2)
    assert len(xforms) == visible.sum()
    for m, p, q, s in zip(xforms, got["positions"][visible], got["orientations"][visible],
                          BLOCK_SCALES[visible]):
        np.testing.assert_allclose(np.array(m), np.array(instance_matrix(p, q, s)), atol=1e-6)
    # frame 1.5: no velocities, so positions interpolate and orientations slerp; the mask
    # (invisibleIds) holds frame 1's, all visible
    a, b = (usd.read_instancer_frame(stage, "Blocks", f) for f in (1, 2))
    xforms = pi.ComputeInstanceTransformsAtTime(1.5, 1.5)
    assert len(xforms) == len(BLOCK_IDS)
    for i, m in enumerate(xforms):
        qa, qb = (Gf.Quatd(float(q[3]), *map(float, q[:3]))
                  for q in (a["orientations"][i], b["orientations"][i]))
        q = Gf.Slerp(0.5, qa, qb)
        want = instance_matrix((a["positions"][i] + b["positions"][i]) / 2,
                               (*q.GetImaginary(), q.GetReal()), BLOCK_SCALES[i])
        np.testing.assert_allclose(np.array(m), np.array(want), atol=2e-3)


def test_blocks_info(full):
    info = read_cache_info(full)
    assert info.blocks == len(BLOCK_IDS)
    assert info.blocks_removed == [len(block_frame(f)["invisible_ids"]) for f in VARYING_FRAMES]
    assert info.blocks_removed == [0, 1, 2, 2]


# ---- fire and smoke ----------------------------------------------------------------------


@pytest.mark.parametrize("kind,proto,own", [
    ("fire", "Flame", ("burn:temperature", "burn:emission")),
    ("smoke", "Puff", ("burn:opacity", "displayOpacity")),
])
def test_particles_round_trip(full, kind, proto, own):
    stage = Usd.Stage.Open(str(full))
    name = kind.capitalize()
    n = POOLS[kind]
    pi = UsdGeom.PointInstancer(stage.GetPrimAtPath(f"/Burn/{name}"))
    # the proxy of /Burn/<name>Points (particle_schema both, the default)
    assert pi and pi.GetPurposeAttr().Get() == UsdGeom.Tokens.proxy
    proto_path = Sdf.Path(f"/Burn/{name}/Prototypes/{proto}")
    assert pi.GetPrototypesRel().GetTargets() == [proto_path]
    # a Mesh (importers bind materials to Mesh prototypes only), 1 across
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(proto_path))
    assert mesh and len(mesh.GetPointsAttr().Get()) > 30
    lo, hi = np.asarray(mesh.GetExtentAttr().Get())
    np.testing.assert_allclose(hi[[0, 2]] - lo[[0, 2]], 1.0, atol=0.02)
    np.testing.assert_allclose(hi[1] - lo[1], 1.0, atol=1e-6)
    assert pi.GetPrim().GetCustomDataByKey("burnbake:particleSize") == (
        0.1 if kind == "fire" else 0.25)
    attrs = [pi.GetPositionsAttr(), pi.GetVelocitiesAttr(), pi.GetScalesAttr(),
             pi.GetIdsAttr(), pi.GetProtoIndicesAttr(), pi.GetInvisibleIdsAttr(),
             pi.GetExtentAttr()]
    if kind == "fire":  # flames turn onto their velocity; puffs are round
        attrs.append(pi.GetOrientationsAttr())
    else:
        assert not pi.GetOrientationsAttr().HasAuthoredValue()
    for attr in attrs:
        assert [int(t) for t in attr.GetTimeSamples()] == list(VARYING_FRAMES), attr.GetName()
    pvs = UsdGeom.PrimvarsAPI(pi)
    for pv_name in ("displayColor",) + own:
        pv = pvs.GetPrimvar(pv_name)
        assert pv.GetInterpolation() == UsdGeom.Tokens.vertex, pv_name  # one per instance
        assert [int(t) for t in pv.GetAttr().GetTimeSamples()] == list(VARYING_FRAMES)

    value_key = "temperature" if kind == "fire" else "opacity"
    for f in VARYING_FRAMES:
        got = usd.read_instancer_frame(stage, name, f)
        want = pool_frame(kind, f)
        for key in ("positions", "velocities", "ids", "proto_indices", "scales",
                    "displayColor") + own:
            assert len(got[key]) == n, (key, f)  # the pool's length, every frame
        assert len(np.unique(got["ids"])) == n
        for key in ("positions", "velocities", "ids", "invisible_ids"):
            np.testing.assert_array_equal(got[key], want[key], err_msg=key)
        np.testing.assert_array_equal(got["proto_indices"], np.zeros(n))
        scales = want["scales"] if want["scales"].ndim == 2 else want["scales"][:, None]
        np.testing.assert_array_equal(got["scales"], np.broadcast_to(scales, (n, 3)))
        np.testing.assert_array_equal(got["displayColor"], want["colors"])
        for pv_name in own:
            key = "emission" if pv_name == "burn:emission" else value_key
            np.testing.assert_array_equal(got[pv_name], want[key], err_msg=pv_name)
        if kind == "fire":
            np.testing.assert_allclose(got["orientations"], want["orientations"], atol=1e-3)
        ext = np.asarray(pi.GetExtentAttr().Get(f))
        np.testing.assert_allclose(ext, np.asarray(pi.ComputeExtentAtTime(f, f)), rtol=1e-6)
    assert usd.read_instancer_frame(stage, name, 1)["ids"][0] != \
        usd.read_instancer_frame(stage, name, 2)["ids"][0]  # slot 0 respawned: a new id
    # velocities carry positions between frames (units per second: 24 time codes a second)
    a = usd.read_instancer_frame(stage, name, 3)
    visible = ~np.isin(a["ids"], a["invisible_ids"])
    xforms = pi.ComputeInstanceTransformsAtTime(3.5, 3)
    moved = a["positions"][visible] + a["velocities"][visible] * 0.5 / 24
    np.testing.assert_allclose([np.array(m)[3, :3] for m in xforms], moved, atol=1e-6)


def test_particle_looks(full):
    stage = Usd.Stage.Open(str(full))

    def reader_of(surface, input_name):
        source = surface.GetInput(input_name).GetConnectedSources()[0][0].source
        reader = UsdShade.Shader(source.GetPrim())
        return reader.GetIdAttr().Get(), reader.GetInput("varname").Get()

    for proto, look in (("/Burn/Fire/Prototypes/Flame", "Flame"),
                        ("/Burn/Smoke/Prototypes/Puff", "Smoke")):
        prim = stage.GetPrimAtPath(proto)
        assert prim.HasAPI(UsdShade.MaterialBindingAPI)
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        assert material.GetPath() == Sdf.Path(f"/Burn/Looks/{look}")
    flame = UsdShade.Material(stage.GetPrimAtPath("/Burn/Looks/Flame")).ComputeSurfaceSource()[0]
    assert flame.GetIdAttr().Get() == "UsdPreviewSurface"
    assert tuple(flame.GetInput("diffuseColor").Get()) == (0, 0, 0)
    assert reader_of(flame, "emissiveColor") == ("UsdPrimvarReader_float3", "burn:emission")
    smoke = UsdShade.Material(stage.GetPrimAtPath("/Burn/Looks/Smoke")).ComputeSurfaceSource()[0]
    assert reader_of(smoke, "opacity") == ("UsdPrimvarReader_float", "displayOpacity")
    assert reader_of(smoke, "diffuseColor") == ("UsdPrimvarReader_float3", "displayColor")
    assert not smoke.GetInput("emissiveColor")


def test_particles_info(full):
    info = read_cache_info(full)
    for kind, live in (("fire", info.fire_live), ("smoke", info.smoke_live)):
        n = POOLS[kind]
        assert live == [n - len(pool_hidden(kind, n, f)) for f in VARYING_FRAMES], kind
    assert info.smoke_live[1] == 0  # every puff dead at frame 2
    assert info.topology == "varying"
    assert info.faces == len(kept_faces(80, VARYING_FRAMES[0]))
    assert json.loads(json.dumps(info.to_json()))["fire_live"] == info.fire_live


def test_full_cache_validation_clean(full):
    assert validation_errors(Usd.Stage.Open(str(full))) == []


def test_empty_smoke_extent(full):
    """A frame with every instance hidden writes USD's empty box, as ComputeExtentAtTime does."""
    stage = Usd.Stage.Open(str(full))
    pi = UsdGeom.PointInstancer(stage.GetPrimAtPath("/Burn/Smoke"))
    ext = np.asarray(pi.GetExtentAttr().Get(2))
    assert (ext[0] > ext[1]).all()
    np.testing.assert_array_equal(ext, np.asarray(pi.ComputeExtentAtTime(2, 2)))


def test_count_zero_pool_writes_no_prim(tmp_path, sphere):
    vertices, faces = sphere
    path = tmp_path / "z.usdc"
    with CacheWriter(path, faces=faces, fps=24, start_frame=1, end_frame=4,
                     fire=usd.ParticleSpec(0, 0.1), smoke=usd.ParticleSpec(3, 0.1)) as w:
        smoke = dict(positions=np.zeros((3, 3)), velocities=np.zeros((3, 3)), scales=np.ones(3),
                     ids=[1, 2, 3], invisible_ids=[], opacity=np.ones(3), colors=np.ones((3, 3)))
        empty = {k: np.zeros((0,) + np.shape(v)[1:]) for k, v in smoke.items()}
        empty["temperature"] = empty.pop("opacity")
        empty.update(orientations=np.zeros((0, 4)), emission=np.zeros((0, 3)))
        w.write_frame(1, **frame_arrays(vertices, 1), smoke=smoke)
        w.write_frame(2, **frame_arrays(vertices, 2), fire=empty, smoke=smoke)
        with pytest.raises(ValueError, match="count is 0"):
            w.write_frame(3, **frame_arrays(vertices, 3), smoke=smoke,
                          fire=dict(empty, ids=[4]))
    stage = Usd.Stage.Open(str(path))
    assert not stage.GetPrimAtPath("/Burn/Fire")
    assert not stage.GetPrimAtPath("/Burn/Looks/Flame")
    assert stage.GetPrimAtPath("/Burn/Smoke") and stage.GetPrimAtPath("/Burn/Looks/Smoke")
    info = read_cache_info(path)
    assert (info.fire_live, info.smoke_live) == ([], [3, 3])
    with pytest.raises(InputError, match="/Burn/Fire"):
        usd.read_instancer_frame(stage, "Fire", 1)
    assert validation_errors(stage) == []


def test_bad_instancer_frames_write_nothing(tmp_path, sphere):
    """A bad array in any part refuses the whole frame: no part, the mesh included, is written."""
    vertices, faces = sphere
    path = tmp_path / "bad.usdc"

    def with_(part, **changes):
        d = full_frame(vertices, faces, 2)
        d[part] = dict(d[part], **changes)
        return d

    fire = pool_frame("fire", 2)
    bad = [
        (with_("fire", positions=fire["positions"][:-1]), "fire.positions"),
        (with_("fire", ids=np.zeros(5, np.int64)), "fire.ids: not unique"),
        (with_("fire", ids=fire["ids"].astype(np.float64) + 0.5), "fire.ids: expected integers"),
        (with_("fire", invisible_ids=[12345]), "fire.invisible_ids"),
        (with_("fire", scales=np.ones(4, np.float32)), "fire.scales"),
        (with_("fire", temperature=np.ones(3, np.float32)), "burn:temperature"),
        (with_("smoke", colors=np.ones((4, 4), np.float32)), "smoke.displayColor"),
        (with_("smoke", opacity=None), "smoke.burn:opacity"),
        (with_("blocks", orientations=np.ones((4, 3), np.float32)), "blocks.orientations"),
        (with_("blocks", invisible_ids=[4]), "blocks.invisible_ids"),
        (with_("blocks", positions=np.ones((5, 3), np.float32)), "blocks.positions"),
        (with_("blocks", scales=BLOCK_SCALES), "unexpected"),  # static; not per frame
        (dict(full_frame(vertices, faces, 2), fire={"positions": fire["positions"]}), "missing"),
        (dict(full_frame(vertices, faces, 2), blocks=None), "blocks"),
        (dict(full_frame(vertices, faces, 2), smoke=None), "smoke"),
    ]
    with full_writer(path, faces) as w:
        w.write_frame(1, **full_frame(vertices, faces, 1))
        for frame, message in bad:
            with pytest.raises(ValueError, match=message):
                w.write_frame(2, **frame)
        w.write_frame(3, **full_frame(vertices, faces, 3))
    stage = Usd.Stage.Open(str(path))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Burn/Mesh"))
    assert list(mesh.GetPointsAttr().GetTimeSamples()) == [1, 3]
    for name in ("Blocks", "Fire", "Smoke"):
        prim = stage.GetPrimAtPath(f"/Burn/{name}")
        for attr in prim.GetAttributes():
            if attr.GetNumTimeSamples():
                assert list(attr.GetTimeSamples()) == [1, 3], attr.GetPath()
    np.testing.assert_array_equal(usd.read_instancer_frame(stage, "Fire", 3)["ids"],
                                  pool_frame("fire", 3)["ids"])


def test_instancers_refused_where_absent(tmp_path, sphere):
    vertices, faces = sphere
    with CacheWriter(tmp_path / "m.usdc", faces=faces, fps=24, start_frame=1, end_frame=2) as w:
        for part, d in (("blocks", block_frame(1)), ("fire", pool_frame("fire", 1)),
                        ("smoke", pool_frame("smoke", 1))):
            with pytest.raises(ValueError, match=f"no {part}"):
                w.write_frame(1, **frame_arrays(vertices, 1), **{part: d})
        w.write_frame(2, **frame_arrays(vertices, 2))
    assert read_cache_info(tmp_path / "m.usdc").frames == [2]


@pytest.mark.parametrize("kw,message", [
    (dict(blocks=usd.BlocksSpec(midpoints=BLOCK_MIDPOINTS, scales=BLOCK_SCALES,
                                ids=np.array([1, 1, 2, 3]))), "blocks.ids: not unique"),
    (dict(blocks=usd.BlocksSpec(midpoints=BLOCK_MIDPOINTS, scales=BLOCK_SCALES[:2],
                                ids=BLOCK_IDS)), "blocks.scales"),
    (dict(blocks=usd.BlocksSpec(midpoints=np.zeros((0, 3)), scales=np.zeros((0, 3)),
                                ids=np.zeros(0, np.int64))), "no blocks"),
    (dict(fire=usd.ParticleSpec(-1, 0.1)), "fire.count"),
    (dict(smoke=usd.ParticleSpec(2.5, 0.1)), "smoke.count"),
    (dict(smoke=usd.ParticleSpec(3, 0.0)), "smoke.size"),
])
def test_bad_specs_refused(tmp_path, sphere, kw, message):
    with pytest.raises(ValueError, match=message):
        CacheWriter(tmp_path / "s.usdc", faces=sphere[1], fps=24, start_frame=1, end_frame=2,
                    **kw)
    assert os.listdir(tmp_path) == []


def test_instancer_bytes_cap_save_every(tmp_path, sphere, monkeypatch):
    faces = sphere[1]
    # points, normals, velocities, colours, emission, 2 floats, state
    mesh_bytes = len(np.unique(faces)) * 69
    monkeypatch.setattr(usd_writer.config, "SAVE_EVERY_BYTES", mesh_bytes * 10)
    kw = dict(faces=faces, fps=24, start_frame=1, end_frame=2, save_every=50)
    w = CacheWriter(tmp_path / "a.usdc", **kw)
    assert w.save_every == 10
    w.abort()
    w = CacheWriter(tmp_path / "b.usdc", fire=usd.ParticleSpec(200, 0.1), **kw)
    assert w.save_every == 1  # 200 particles are more bytes a frame than this mesh
    w.abort()


def test_direct_copy_of_instancer_types(tmp_path, sphere, monkeypatch):
    """The memcpy path fills int64 and quath arrays right, and the FromNumpy fallback agrees."""
    ids = np.array([5, -1, 2**40], np.int64)
    q = unit_quats(3, 1).astype(np.float16)
    for direct in (True, False):
        monkeypatch.setattr(usd_vt, "_DIRECT_COPY", direct)
        np.testing.assert_array_equal(np.asarray(usd_vt._to_vt(Vt.Int64Array, ids)), ids)
        quath = usd_vt._to_vt(Vt.QuathArray, q)
        np.testing.assert_array_equal(np.asarray(quath), q)
        assert quath[0].GetReal() == q[0, 3]  # (i, j, k, real) order
    vertices, faces = sphere
    path = tmp_path / "slow.usdc"
    with full_writer(path, faces, end_frame=1) as w:
        w.write_frame(1, **full_frame(vertices, faces, 1))
    got = usd.read_instancer_frame(path, "Blocks", 1)
    np.testing.assert_allclose(got["orientations"], block_frame(1)["orientations"], atol=1e-3)


def test_read_instancer_frame_name(full):
    with pytest.raises(ValueError, match="Blocks"):
        usd.read_instancer_frame(full, "Sparks", 1)


# ---- particles as Points, mesh velocities, what is written, text output -------------------


def live_rows(d, frame_dict_key):
    """The rows of a pool frame's array for its live particles (ids not in invisible_ids)."""
    live = ~np.isin(d["ids"], d["invisible_ids"])
    return np.asarray(d[frame_dict_key])[live]


@pytest.mark.parametrize("kind,own", [
    ("fire", ("burn:temperature",)), ("smoke", ("burn:opacity", "displayOpacity"))])
def test_points_round_trip(full, kind, own):
    """/Burn/FirePoints and /Burn/SmokePoints hold the live particles, their count varying per
    frame, with widths, velocities, ids and the pool's primvars; the render half of a pair."""
    stage = Usd.Stage.Open(str(full))
    name = f"{kind.capitalize()}Points"
    points = UsdGeom.Points(stage.GetPrimAtPath(f"/Burn/{name}"))
    assert points and points.GetPurposeAttr().Get() == UsdGeom.Tokens.render
    assert points.GetProxyPrimRel().GetTargets() == [Sdf.Path(f"/Burn/{kind.capitalize()}")]
    assert points.GetWidthsInterpolation() == UsdGeom.Tokens.vertex
    pvs = UsdGeom.PrimvarsAPI(points)
    for pv_name in ("displayColor",) + own:
        assert pvs.GetPrimvar(pv_name).GetInterpolation() == UsdGeom.Tokens.vertex
    material, _ = UsdShade.MaterialBindingAPI(points.GetPrim()).ComputeBoundMaterial()
    assert material.GetPath() == Sdf.Path(f"/Burn/Looks/{'Flame' if kind == 'fire' else 'Smoke'}")
    value_key = "temperature" if kind == "fire" else "opacity"
    counts = []
    for f in VARYING_FRAMES:
        got = usd.read_points_frame(stage, name, f)
        want = pool_frame(kind, f)
        m = len(live_rows(want, "ids"))
        counts.append(len(got["positions"]))
        assert {len(v) for v in got.values()} == {m}, f
        for key in ("positions", "velocities", "ids"):
            np.testing.assert_array_equal(got[key], live_rows(want, key), err_msg=key)
        scales = live_rows(want, "scales")
        widths = scales.mean(axis=1) if scales.ndim == 2 else scales
        np.testing.assert_allclose(got["widths"], widths, rtol=1e-6)
        np.testing.assert_array_equal(got["displayColor"], live_rows(want, "colors"))
        for pv_name in own:
            np.testing.assert_array_equal(got[pv_name], live_rows(want, value_key))
        ext = np.asarray(points.GetExtentAttr().Get(f))
        want_ext = np.asarray(UsdGeom.Points.ComputeExtent(
            Vt.Vec3fArray.FromNumpy(got["positions"]), Vt.FloatArray.FromNumpy(got["widths"])))
        np.testing.assert_allclose(ext, want_ext, rtol=1e-6)
    assert len(set(counts)) > 1  # a varying count: live particles only
    if kind == "smoke":
        assert counts[1] == 0  # every puff dead at frame 2: an empty Points sample


def test_points_and_info_schema(full, tmp_path, sphere):
    vertices, faces = sphere
    assert read_cache_info(full).particle_schema == "both"
    for schema in ("points", "instancer"):
        path = tmp_path / f"{schema}.usdc"
        with full_writer(path, faces, particle_schema=schema) as w:
            for f in VARYING_FRAMES:
                w.write_frame(f, **full_frame(vertices, faces, f))
        stage = Usd.Stage.Open(str(path))
        info = read_cache_info(path)
        assert info.particle_schema == schema
        for kind in ("fire", "smoke"):
            n = POOLS[kind]
            instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath(f"/Burn/{kind.capitalize()}"))
            points = UsdGeom.Points(stage.GetPrimAtPath(f"/Burn/{kind.capitalize()}Points"))
            assert bool(instancer) == (schema == "instancer")
            assert bool(points) == (schema == "points")
            alone = instancer or points  # alone: the default purpose, drawn everywhere
            assert not alone.GetPurposeAttr().HasAuthoredValue()
            live = info.fire_live if kind == "fire" else info.smoke_live
            assert live == [n - len(pool_hidden(kind, n, f)) for f in VARYING_FRAMES]
        assert validation_errors(stage) == []
    with pytest.raises(ValueError, match="particle_schema"):
        full_writer(tmp_path / "x.usdc", faces, particle_schema="sprites")
    assert not (tmp_path / "x.usdc").exists()


def test_points_refuse_bad_frames(tmp_path, sphere):
    """Points-only: a pool frame with a short array writes nothing (the instancer is not there
    to catch it)."""
    vertices, faces = sphere
    w = full_writer(tmp_path / "p.usdc", faces, particle_schema="points")
    frame = full_frame(vertices, faces, 1)
    frame["fire"] = dict(frame["fire"], velocities=frame["fire"]["velocities"][:2])
    with pytest.raises(ValueError, match="velocities"):
        w.write_frame(1, **frame)
    w.write_frame(1, **full_frame(vertices, faces, 1))  # the bad frame left nothing behind
    w.close()
    got = usd.read_points_frame(tmp_path / "p.usdc", "FirePoints", 1)
    assert len(got["positions"]) == len(live_rows(pool_frame("fire", 1), "ids"))


def test_mesh_velocities_are_the_frame_difference(tmp_path, sphere):
    """velocities(f) = (P(f+1) − P(f)) · fps, so USD's velocity extrapolation lands exactly on
    the next frame; the last frame repeats the one before it."""
    frames = range(3, 8)
    path = bake(tmp_path / "v.usdc", sphere, frames=frames, fps=30.0, save_every=2)
    stage = Usd.Stage.Open(str(path))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Burn/Mesh"))
    assert [int(t) for t in mesh.GetVelocitiesAttr().GetTimeSamples()] == list(frames)
    pts = {f: read_mesh_frame(stage, f)["points"].astype(np.float64) for f in frames}
    for f in frames:
        vel = read_mesh_frame(stage, f)["velocities"]
        nxt = f + 1 if f + 1 in pts else f
        want = (pts[nxt] - pts[nxt - 1]) * 30.0
        np.testing.assert_allclose(vel, want, rtol=1e-5, atol=1e-6)
        assert np.abs(vel).max() > 0
    # halfway between frames: the velocity extrapolation is the linear interpolation
    half = np.asarray(mesh.ComputePointsAtTime(4.5, 4))
    np.testing.assert_allclose(half, (pts[4] + pts[5]) / 2, atol=1e-6)


def test_mesh_velocities_single_frame_and_off(tmp_path, sphere):
    one = Usd.Stage.Open(str(bake(tmp_path / "one.usdc", sphere, frames=range(1, 2))))
    np.testing.assert_array_equal(read_mesh_frame(one, 1)["velocities"], 0)  # nothing moved
    off = Usd.Stage.Open(str(bake(tmp_path / "off.usdc", sphere, velocities=False)))
    assert not UsdGeom.Mesh(off.GetPrimAtPath("/Burn/Mesh")).GetVelocitiesAttr().HasAuthoredValue()
    assert "velocities" not in read_mesh_frame(off, 1)


def test_chosen_primvars_only(tmp_path, sphere):
    path = bake(tmp_path / "p.usdc", sphere, primvars=("displayColor", "burn:temperature"))
    stage = Usd.Stage.Open(str(path))
    pvs = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/Burn/Mesh"))
    names = {str(pv.GetPrimvarName()) for pv in pvs.GetAuthoredPrimvars()}
    assert names == {"displayColor", "burn:temperature"}
    frame = read_mesh_frame(stage, 2)
    np.testing.assert_array_equal(frame["temperature"], frame_arrays(sphere[0], 2)["temperature"])
    assert "char" not in frame and "state" not in frame
    info = read_cache_info(path)
    assert info.frames == list(FRAMES) and info.state_fractions == {}
    full_size = bake(tmp_path / "all.usdc", sphere).stat().st_size
    assert path.stat().st_size < full_size
    with pytest.raises(ValueError, match="primvars"):
        bake(tmp_path / "bad.usdc", sphere, primvars=("burn:heat",))
    assert not (tmp_path / "bad.usdc").exists()


def test_state_is_uchar_and_refused_out_of_range(tmp_path, sphere):
    vertices, faces = sphere
    with CacheWriter(tmp_path / "s.usdc", faces=faces, fps=24, start_frame=1, end_frame=1) as w:
        with pytest.raises(ValueError, match="state"):
            w.write_frame(1, **dict(frame_arrays(vertices, 1), state=np.full(len(vertices), 300)))
        w.write_frame(1, **frame_arrays(vertices, 1))
    stage = Usd.Stage.Open(str(tmp_path / "s.usdc"))
    attr = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/Burn/Mesh")).GetPrimvar("burn:state").GetAttr()
    assert attr.GetTypeName() == Sdf.ValueTypeNames.UCharArray
    np.testing.assert_array_equal(attr.Get(1), (np.arange(len(vertices)) + 1) % 5)


def test_root_kind_component(baked):
    stage = Usd.Stage.Open(str(baked[0]))
    root = stage.GetPrimAtPath("/Burn")
    assert Usd.ModelAPI(root).GetKind() == "component"
    assert root.IsModel() and root.IsComponent()


def test_usda_output_is_text_and_equal(tmp_path, sphere):
    """A .usda target streams through a crate temp and is exported to text at close: the same
    scene, array for array, and no temp left behind."""
    vertices, faces = sphere
    for name in ("t.usda", "t.usdc"):
        with full_writer(tmp_path / name, faces, save_every=1) as w:
            for f in VARYING_FRAMES:
                w.write_frame(f, **full_frame(vertices, faces, f))
    assert sorted(os.listdir(tmp_path)) == ["t.usda", "t.usdc"]
    assert (tmp_path / "t.usda").read_text().startswith("#usda 1.0")
    text, crate = (Usd.Stage.Open(str(tmp_path / n)) for n in ("t.usda", "t.usdc"))
    for f in VARYING_FRAMES:
        for key, value in read_mesh_frame(crate, f).items():
            np.testing.assert_array_equal(read_mesh_frame(text, f)[key], value, err_msg=key)
        for key, value in usd.read_points_frame(crate, "FirePoints", f).items():
            np.testing.assert_array_equal(usd.read_points_frame(text, "FirePoints", f)[key], value)
    assert read_cache_info(tmp_path / "t.usda").frames == list(VARYING_FRAMES)
    assert validation_errors(text) == []


def test_usda_abort_leaves_nothing(tmp_path, sphere):
    vertices, faces = sphere
    w = CacheWriter(tmp_path / "a.usda", faces=faces, fps=24, start_frame=1, end_frame=2)
    w.write_frame(1, **frame_arrays(vertices, 1))
    w.abort()
    assert os.listdir(tmp_path) == []


def test_preset_knows_the_writers_names():
    """cache.primvars and particles.schema accept exactly what the writer writes."""
    from typing import get_args

    from burnbake.inputs.preset import schema

    assert schema.MESH_PRIMVARS == usd.MESH_PRIMVARS
    assert get_args(schema.Particles.model_fields["schema"].annotation) == usd.PARTICLE_SCHEMAS
