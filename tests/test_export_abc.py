"""The Alembic export (burnbake.outputs.abc): read back through the alembic3d bindings, the
archive holds every exported frame of the cache.

The oracle is the cache itself, read through pxr: the mesh through read_mesh_frame and the
pools through their UsdGeom.Points prims (read_points_frame), a different path from the
exporter's (CacheReader and the PointInstancers' live slots). Skipped where the optional
extra (alembic3d) is absent, except the test of the message that absence gives.
"""

import os
import sys

import numpy as np
import pytest
import trimesh
from conftest import bake_ball, have_alembic

from burnbake.base.errors import BurnbakeError, InputError
from burnbake.outputs.usd.reader import read_mesh_frame, read_points_frame

HAVE_ALEMBIC = have_alembic()
needs_alembic = pytest.mark.skipif(not HAVE_ALEMBIC,
                                   reason="alembic3d (the burnbake[alembic] extra) is not installed")
# a small ball that catches quickly, with short-lived flames that all turn to smoke, so 30
# frames hold a mesh, fire and smoke
_OVERRIDES = ["heat.spread_speed=0.5", "refine.max_edge=null", "particles.fire.lifetime=0.2",
              "particles.fire.smoke_handoff=1.0"]


@pytest.fixture(scope="module")
def ball_cache(tmp_path_factory):
    return bake_ball(tmp_path_factory.mktemp("abc"), overrides=_OVERRIDES, uv=True)


@pytest.fixture(scope="module")
def ball_abc(ball_cache):
    from burnbake.outputs.abc import write_alembic

    out = ball_cache.with_suffix(".abc")
    report = write_alembic(ball_cache, out)
    return out, report


# -- reading an archive back through the bindings ------------------------------------------------

def _open(path):
    from alembic3d import Abc

    archive = Abc.IArchive(str(path))
    return archive, archive.getTop()


def _child(obj, path):
    for name in path.strip("/").split("/"):
        obj = obj.getChild(name)
        assert obj.valid(), path
    return obj


def _children(top, path):
    return [c.getName() for c in _child(top, path).children]


def _selector(schema, index):
    """The sample selector of sample ``index`` (alembic3d's ISampleSelector(int) reads the int
    as a time, so a sample is picked by its time)."""
    from alembic3d import Abc

    return Abc.ISampleSelector(schema.getTimeSampling().getSampleTime(index))


def _param(schema, name, selector):
    from alembic3d import AbcGeom

    arb = schema.getArbGeomParams()
    header = arb.getPropertyHeader(name)
    kind = AbcGeom.IC3fGeomParam if AbcGeom.IC3fGeomParam.matches(header) else AbcGeom.IFloatGeomParam
    param = kind(arb, name)
    values = np.array(param.getExpandedValue(selector).getVals(), np.float32)
    return values.reshape((-1, 3) if kind is AbcGeom.IC3fGeomParam else (-1,)), param


def _mesh_sample(top, index):
    from alembic3d import AbcGeom

    schema = AbcGeom.IPolyMesh(_child(top, "/Burn/Mesh"), "MeshShape").getSchema()
    sel = _selector(schema, index)
    s = schema.getValue(sel)
    out = {"points": np.array(s.getPositions(), np.float32),
           "indices": np.array(s.getFaceIndices(), np.int64),
           "counts": np.array(s.getFaceCounts(), np.int64),
           "velocities": np.array(s.getVelocities(), np.float32),
           "normals": np.array(schema.getNormalsParam().getExpandedValue(sel).getVals(), np.float32),
           "normals_scope": str(schema.getNormalsParam().getScope())}
    uvs = schema.getUVsParam()
    if uvs.valid():
        out["uv"] = np.array(uvs.getExpandedValue(sel).getVals(), np.float32)
        out["uv_scope"] = str(uvs.getScope())
    for name in ("Cd", "emission", "temperature", "char"):
        out[name], param = _param(schema, name, sel)
        out[name + "_scope"] = str(param.getScope())
    return out, schema


def _points_sample(top, name, index):
    from alembic3d import AbcGeom

    schema = AbcGeom.IPoints(_child(top, f"/Burn/{name}"), f"{name}Shape").getSchema()
    sel = _selector(schema, index)
    s = schema.getValue(sel)
    out = {"positions": np.array(s.getPositions(), np.float32).reshape(-1, 3),
           "ids": np.array(s.getIds(), np.int64),
           "velocities": np.array(s.getVelocities(), np.float32).reshape(-1, 3),
           "widths": np.array(schema.getWidthsParam().getExpandedValue(sel).getVals(), np.float32)}
    params = schema.getArbGeomParams()
    for i in range(params.getNumProperties()):
        key = params.getPropertyHeader(i).getName()
        out[key] = _param(schema, key, sel)[0]
    return out, schema


def _diagonal(points):
    return float(np.linalg.norm(points.max(0) - points.min(0)))


def _reversed_faces(indices, counts):
    """Each face's corners reversed (Alembic's clockwise order back to USD's)."""
    out, start = [], 0
    for c in counts:
        out.extend(indices[start:start + c][::-1])
        start += c
    return np.array(out, np.int64)


# -- the mesh --------------------------------------------------------------------------------------

@needs_alembic
def test_every_frame_of_the_mesh_reads_back_equal_to_the_cache(ball_cache, ball_abc):
    path, report = ball_abc
    archive, top = _open(path)
    _, schema = _mesh_sample(top, 0)
    assert schema.getNumSamples() == 30 == report.frames
    first = read_mesh_frame(ball_cache, 1)
    tol = 1e-6 * _diagonal(first["points"])
    for i, frame in enumerate(range(1, 31)):
        cache = read_mesh_frame(ball_cache, frame)
        got, _ = _mesh_sample(top, i)
        assert np.abs(got["points"] - cache["points"]).max() <= tol, frame
        assert np.array_equal(got["counts"], np.full(len(cache["faces"]), 3))
        # Alembic's faces run clockwise: reversed, each is the cache's face
        assert np.array_equal(_reversed_faces(got["indices"], got["counts"]), cache["faces"].reshape(-1))
        assert np.abs(got["normals"] - cache["normals"]).max() <= 1e-6
        assert got["normals_scope"] == "kVertexScope"
        assert np.abs(got["velocities"] - cache["velocities"]).max() <= 1e-6
        assert np.abs(got["Cd"] - cache["colors"]).max() <= 1e-6  # displayColor as Cd
        assert np.abs(got["emission"] - cache["emission"]).max() <= 1e-6
        assert np.abs(got["temperature"] - cache["temperature"]).max() <= 1e-6
        assert np.abs(got["char"] - cache["char"]).max() <= 1e-6
        assert all(got[k + "_scope"] == "kVertexScope" for k in ("Cd", "emission", "temperature", "char"))
        # face-varying uvs, reversed with their faces
        uv = got["uv"].reshape(-1, 3, 2)[:, ::-1]
        assert got["uv_scope"] == "kFacevaryingScope"
        assert np.abs(uv - cache["face_uv"]).max() <= 1e-6
    assert np.abs(read_mesh_frame(ball_cache, 30)["points"] - first["points"]).max() > 10 * tol
    assert np.abs(read_mesh_frame(ball_cache, 30)["temperature"]).max() > 0  # the ball burns
    # one topology, moving points: what importers read as a deforming mesh
    assert str(schema.getTopologyVariance()) == "kHomogenousTopology"


@needs_alembic
def test_the_pools_read_back_as_the_caches_live_particles(ball_cache, ball_abc):
    path, report = ball_abc
    assert report.objects == ["/Burn/Mesh/MeshShape", "/Burn/Fire/FireShape", "/Burn/Smoke/SmokeShape"]
    archive, top = _open(path)
    assert _children(top, "/Burn") == ["Mesh", "Fire", "Smoke"]
    seen = {"Fire": 0, "Smoke": 0}
    for name, value_keys in (("Fire", {"temperature": "burn:temperature", "emission": "burn:emission"}),
                             ("Smoke", {"opacity": "burn:opacity"})):
        for i, frame in enumerate(range(1, 31)):
            got, schema = _points_sample(top, name, i)
            cache = read_points_frame(ball_cache, name + "Points", frame)
            order = np.argsort(got["ids"])
            want = np.argsort(cache["ids"])
            assert np.array_equal(got["ids"][order], cache["ids"][want]), (name, frame)
            for key in ("positions", "velocities", "widths"):
                assert np.abs(got[key][order] - cache[key][want]).max(initial=0) <= 1e-6, (name, key)
            assert np.abs(got["Cd"][order] - cache["displayColor"][want]).max(initial=0) <= 1e-6
            for key, primvar in value_keys.items():
                assert np.abs(got[key][order] - cache[primvar][want]).max(initial=0) <= 1e-6
            seen[name] = max(seen[name], len(got["ids"]))
        assert schema.getNumSamples() == 30
    assert seen["Fire"] > 100 and seen["Smoke"] > 10  # the test saw particles, not empty pools


# -- time ------------------------------------------------------------------------------------------

@needs_alembic
def test_one_uniform_time_sampling_at_the_cache_fps(ball_abc):
    from alembic3d import Abc, AbcGeom

    path, report = ball_abc
    archive, top = _open(path)
    assert report.fps == 24.0
    schemas = [_mesh_sample(top, 0)[1], _points_sample(top, "Fire", 0)[1],
               _points_sample(top, "Smoke", 0)[1]]
    for schema in schemas:
        ts = schema.getTimeSampling()
        kind = ts.getTimeSamplingType()
        assert kind.isUniform() and kind.getTimePerCycle() == pytest.approx(1 / 24, abs=1e-12)
        assert [ts.getSampleTime(i) for i in (0, 29)] == pytest.approx([1 / 24, 30 / 24], abs=1e-12)
    params = AbcGeom.IC3fGeomParam(schemas[0].getArbGeomParams(), "Cd")
    assert params.getTimeSampling().getSampleTime(29) == pytest.approx(30 / 24)
    assert Abc.GetArchiveStartAndEndTime(archive) == pytest.approx((1 / 24, 30 / 24))


@needs_alembic
def test_a_frame_subset_with_a_stride_steps_by_it(ball_cache, tmp_path):
    from burnbake.outputs.abc import write_alembic

    out = tmp_path / "sub.abc"
    report = write_alembic(ball_cache, out, frames="2:30x4", layers="mesh")
    assert report.frame_list == [2, 6, 10, 14, 18, 22, 26, 30] and report.frames == 8
    assert report.objects == ["/Burn/Mesh/MeshShape"]
    archive, top = _open(out)
    assert _children(top, "/Burn") == ["Mesh"]  # layers: the mesh only
    for i, frame in enumerate(report.frame_list):
        got, schema = _mesh_sample(top, i)
        assert np.array_equal(got["points"], read_mesh_frame(ball_cache, frame)["points"])
    ts = schema.getTimeSampling()
    assert ts.getTimeSamplingType().isUniform()
    assert ts.getTimeSamplingType().getTimePerCycle() == pytest.approx(4 / 24)
    assert ts.getSampleTime(0) == pytest.approx(2 / 24) and schema.getNumSamples() == 8


@needs_alembic
def test_uneven_frames_are_sampled_at_their_own_times(ball_cache, tmp_path):
    from burnbake.outputs.abc import write_alembic

    out = tmp_path / "uneven.abc"
    write_alembic(ball_cache, out, frames="3,4,9", layers=("mesh", "fire"))
    archive, top = _open(out)
    got, schema = _mesh_sample(top, 2)
    ts = schema.getTimeSampling()
    assert ts.getTimeSamplingType().isAcyclic()
    assert [ts.getSampleTime(i) for i in range(3)] == pytest.approx([3 / 24, 4 / 24, 9 / 24])
    assert np.array_equal(got["points"], read_mesh_frame(ball_cache, 9)["points"])


# -- conventions -----------------------------------------------------------------------------------

@needs_alembic
def test_a_z_up_cache_keeps_its_points_under_a_turn_that_stands_it_up(tmp_path):
    from alembic3d import AbcGeom

    from burnbake import bake
    from burnbake.outputs.abc import write_alembic

    mesh = tmp_path / "box.obj"
    trimesh.creation.box(extents=(1.0, 2.0, 3.0)).export(mesh)
    cache = tmp_path / "box.usdc"
    bake(mesh, output=cache, frames="1:3", up_axis="Z", threads=1,
         overrides=["refine.max_edge=null", "particles.fire.count=0", "particles.smoke.count=0"])
    write_alembic(cache, tmp_path / "box.abc")
    archive, top = _open(tmp_path / "box.abc")
    got, _ = _mesh_sample(top, 2)
    points = read_mesh_frame(cache, 3)["points"]
    assert np.array_equal(got["points"], points)
    burn = AbcGeom.IXform(top, "Burn").getSchema().getValue()
    m = np.array([[burn.getMatrix()[i][j] for j in range(4)] for i in range(4)])  # row vectors
    turned = points @ m[:3, :3] + m[3, :3]
    # the cache's up (+Z, its tallest side) is Alembic's +Y
    assert np.allclose(turned[:, 1], points[:, 2], atol=1e-6)
    assert np.allclose(turned[:, 2], -points[:, 1], atol=1e-6)
    assert _children(top, "/Burn") == ["Mesh"]  # a cache without pools
    with pytest.raises(InputError, match="--layers: the cache has none of fire,smoke "
                                         r"\(it has mesh\)"):
        write_alembic(cache, tmp_path / "pools.abc", layers="fire,smoke")
    assert not (tmp_path / "pools.abc").exists()


@needs_alembic
def test_varying_topology_writes_the_faces_every_frame(tmp_path):
    from burnbake.outputs.abc import write_alembic

    cache = bake_ball(tmp_path, subdivisions=2, frames="1:3",
                      overrides=["structure.topology=varying", "refine.max_edge=null"])
    write_alembic(cache, tmp_path / "ball.abc")
    archive, top = _open(tmp_path / "ball.abc")
    for i in range(3):
        got, schema = _mesh_sample(top, i)
        cache_frame = read_mesh_frame(cache, i + 1)
        assert np.array_equal(_reversed_faces(got["indices"], got["counts"]),
                              cache_frame["faces"].reshape(-1))
        assert np.array_equal(got["points"], cache_frame["points"])
    assert schema.getNumSamples() == 3


# -- whole or not at all, bad input ----------------------------------------------------------------

@needs_alembic
@pytest.mark.parametrize("failure", [RuntimeError("disk on fire"), KeyboardInterrupt()])
def test_a_failed_export_leaves_the_earlier_file_and_no_temporary(ball_cache, tmp_path, failure):
    from burnbake.outputs.abc import write_alembic

    out = tmp_path / "ball.abc"
    out.write_bytes(b"the earlier export")

    def progress(done, total, seconds):
        if done == 3:
            raise failure

    with pytest.raises(BurnbakeError if isinstance(failure, RuntimeError) else KeyboardInterrupt) as e:
        write_alembic(ball_cache, out, progress=progress)
    if isinstance(failure, RuntimeError):
        assert "disk on fire" in str(e.value) and e.value.exit_code == 1
    assert out.read_bytes() == b"the earlier export"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ball.abc"]


@needs_alembic
def test_a_complete_export_replaces_the_earlier_file(ball_cache, tmp_path):
    from burnbake.outputs.abc import write_alembic

    out = tmp_path / "ball.abc"
    out.write_bytes(b"the earlier export")
    seen = []
    report = write_alembic(ball_cache, out, frames="1:5", progress=lambda *a: seen.append(a[:2]))
    assert seen == [(i, 5) for i in range(1, 6)]
    assert report.files == [str(out)] and report.bytes == out.stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ball.abc"]
    archive, top = _open(out)
    assert _mesh_sample(top, 4)[1].getNumSamples() == 5


@needs_alembic
@pytest.mark.parametrize("case, where, words", [
    ("frames", "--frames", "frame 31 is not in the cache (its frames: 1:30)"),
    ("layers", "--layers", "expected a comma-separated subset"),
    ("suffix", "--output", "expected an .abc file name, got '"),
    ("folder", "--output", "expected a path in an existing folder, got '"),
    ("cache", "missing.usdc", "no such file"),
])
def test_bad_input_is_one_line_and_writes_nothing(ball_cache, tmp_path, case, where, words):
    from burnbake.outputs.abc import write_alembic

    args = {"cache_path": ball_cache, "output_path": tmp_path / "out.abc"}
    if case == "frames":
        args["frames"] = "1:99"
    elif case == "layers":
        args["layers"] = "mesh,sparks"
    elif case == "suffix":
        args["output_path"] = tmp_path / "out.usdc"
    elif case == "folder":
        args["output_path"] = tmp_path / "no" / "x.abc"
    else:
        args["cache_path"] = tmp_path / "missing.usdc"
    with pytest.raises(InputError) as e:
        write_alembic(**args)
    assert e.value.exit_code == 2 and where in str(e.value) and words in str(e.value)
    assert "\n" not in str(e.value)
    assert list(tmp_path.iterdir()) == []


def test_without_the_extra_the_export_says_which_to_install(monkeypatch, tmp_path):
    from burnbake.outputs.abc import write_alembic

    monkeypatch.setitem(sys.modules, "alembic3d", None)  # import alembic3d raises ImportError
    with pytest.raises(InputError) as e:
        write_alembic(tmp_path / "any.usdc", tmp_path / "out.abc")
    assert str(e.value) == '--to abc: needs the alembic extra (pip install "burnbake[alembic]")'
    assert e.value.exit_code == 2 and not os.listdir(tmp_path)


def test_importing_the_exporter_does_not_import_the_bindings():
    import subprocess

    code = ("import sys, burnbake.outputs.abc; "
            "print(sorted({'alembic3d', 'imath'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
