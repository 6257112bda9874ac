"""Whole bakes through the Python API: real meshes, every preset, the cache they write."""

import subprocess
from pathlib import Path
import sys

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom, UsdValidation

from burnbake.run.bake import bake
from burnbake.outputs.usd import read_cache_info, read_mesh_frame
from burnbake.physics import BURNING, BURNT, COLD, READY

# the real meshes tests/data ships, and "chair": conftest's chair of boxes, written as a split,
# double-sided export
SHARED = ["Duck.glb", "CesiumMilkTruck.glb", "rabbit.obj", "torus.STL", "chair"]
PRESETS = ["wood", "paper", "plastic", "metal", "charcoal"]
FAST = ["heat.spread_speed=1.0"]  # the whole story in a few frames


def _validation_errors(path):
    stage = Usd.Stage.Open(str(path))
    ctx = UsdValidation.ValidationContext(
        UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [e for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error]


@pytest.fixture(scope="module")
def sphere_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("mesh") / "sphere.ply"
    trimesh.creation.icosphere(3).export(path)
    return path


@pytest.mark.parametrize("name", SHARED)
def test_every_shared_mesh_bakes(request, models_dir, tmp_path, name):
    out = tmp_path / "out.usdc"
    up = "Z" if name == "torus.STL" else "Y"
    source = request.getfixturevalue("chair_path") if name == "chair" else models_dir / name
    report = bake(source, output=out, frames="1:6", overrides=FAST, up_axis=up)
    assert out.exists() and not list(tmp_path.glob(".*tmp*"))
    info = read_cache_info(out)
    assert info.frames == list(range(1, 7))
    assert info.vertices == report.output_vertices and info.up_axis == up
    assert report.output_vertices >= report.vertices  # split where blocks meet
    last = read_mesh_frame(out, 6)
    assert np.isfinite(last["points"]).all() and np.isfinite(last["normals"]).all()
    assert (last["state"] != COLD).any()
    assert not _validation_errors(out)


@pytest.mark.parametrize("preset", PRESETS)
def test_every_preset_bakes(sphere_path, tmp_path, preset):
    out = tmp_path / f"{preset}.usdc"
    report = bake(sphere_path, output=out, preset=preset, frames="1:36", overrides=FAST)
    assert report.preset == preset
    last = read_mesh_frame(out, 36)
    if preset == "metal":  # INERT: heats, sags, never burns
        assert not np.isin(last["state"], [READY, BURNING, BURNT]).any()
        assert last["char"].max() == 0 and last["temperature"].max() > 0
    else:
        assert np.isin(last["state"], [BURNING, BURNT]).any()


def test_rabbit_burn_spreads_outward_and_deforms(models_dir, tmp_path):
    from burnbake.inputs.mesh import load_mesh

    rest = load_mesh(models_dir / "rabbit.obj").vertices
    point = rest[300]  # on the flank
    out = tmp_path / "rabbit.usdc"
    bake(models_dir / "rabbit.obj", output=out, preset="wood", frames="1:48",
         ignite=[point], overrides=["heat.spread=single"])
    first = read_mesh_frame(out, 1)
    d = np.linalg.norm(first["points"] - point, axis=1)
    reached_radius = []
    for frame in (12, 24, 36, 48):
        f = read_mesh_frame(out, frame)
        heated = f["state"] != COLD
        assert d[heated].mean() < d[~heated].mean()  # the heated region is around the point
        reached_radius.append(np.percentile(d[heated], 90))
    assert all(b > a for a, b in zip(reached_radius, reached_radius[1:]))  # and it grows
    moved = np.linalg.norm(read_mesh_frame(out, 48)["points"] - first["points"], axis=1)
    diag = np.linalg.norm(first["points"].max(0) - first["points"].min(0))
    assert moved.max() > 0.005 * diag  # the mesh deforms
    assert np.allclose(moved[d > np.percentile(d, 99)], 0)  # far away nothing has moved yet


def test_the_same_bake_twice_gives_identical_arrays(sphere_path, tmp_path):
    a, b = tmp_path / "a.usdc", tmp_path / "b.usdc"
    for out in (a, b):
        bake(sphere_path, output=out, frames="1:10", seed=7,
             overrides=FAST + ["heat.spread=multi", "heat.spawn.interval=0.05"])
    for frame in range(1, 11):
        fa, fb = read_mesh_frame(a, frame), read_mesh_frame(b, frame)
        for key in fa:
            assert np.array_equal(fa[key], fb[key]), (frame, key)
    assert read_cache_info(a).metadata == read_cache_info(b).metadata


def test_stage_metadata_and_layout(sphere_path, tmp_path):
    out = tmp_path / "m.usdc"
    bake(sphere_path, output=out, frames="5:9", fps=30.0, up_axis="Z", meters_per_unit=0.01,
         seed=3)
    stage = Usd.Stage.Open(str(out))
    assert stage.GetDefaultPrim().GetPath() == "/Burn"
    assert UsdGeom.GetStageUpAxis(stage) == "Z"
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    assert stage.GetTimeCodesPerSecond() == 30 and stage.GetFramesPerSecond() == 30
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (5, 9)
    meta = read_cache_info(out).metadata["burnbake"]
    assert meta["seed"] == 3 and meta["preset"] == "wood" and len(meta["preset_hash"]) == 64
    assert meta["source"] == "sphere.ply" and len(meta["inputs_hash"]) == 64
    mesh = stage.GetPrimAtPath("/Burn/Mesh")
    pts = UsdGeom.Mesh(mesh).GetPointsAttr()
    assert pts.GetTimeSamples() == [5, 6, 7, 8, 9]
    # Z-up: gravity sags along Z
    p5, p9 = read_mesh_frame(out, 5)["points"], read_mesh_frame(out, 9)["points"]
    assert (p9[:, 2] <= p5[:, 2] + 1e-7).all()


def test_uvs_survive_as_face_varying_st(models_dir, tmp_path):
    out = tmp_path / "duck.usdc"
    bake(models_dir / "Duck.glb", output=out, frames="1:2")
    assert read_cache_info(out).has_uv


def test_a_cpu_bake_of_a_ply_imports_neither_numba_cuda_nor_trimesh(sphere_path, tmp_path):
    """A wood bake (structure, particles) of a plain PLY: the reader, the block grid's frame
    and the puff do without trimesh (a third of a short bake's start)."""
    code = (
        "import sys; from burnbake.run.bake import bake; "
        f"bake({str(sphere_path)!r}, output={str(tmp_path / 'x.usdc')!r}, frames='1:2', "
        "device='auto'); "
        "bad = [m for m in sys.modules if m.startswith(('numba.cuda', 'numba_cuda', 'trimesh'))]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    # cwd away from the checkout, so the installed package is imported, not the source tree
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr


def test_regions_set_constants_where_they_select(sphere_path, tmp_path):
    # the lower half is metal: it heats but never burns; the rest burns
    region = 'regions=[{name: base, box: {min: [0, 0, 0], max: [1, 0.5, 1]}, set: {burn_time: 0}}]'
    out = tmp_path / "r.usdc"
    bake(sphere_path, output=out, frames="1:40", overrides=FAST + [region])
    f = read_mesh_frame(out, 40)
    rest = read_mesh_frame(out, 1)["points"]
    lower, upper = rest[:, 1] < -0.05, rest[:, 1] > 0.05
    assert (f["state"][lower] == 4).all()  # INERT
    assert np.isin(f["state"][upper], [BURNING, BURNT]).mean() > 0.5


def test_the_iron_braces_example(tmp_path):
    # examples/crate_iron_braces.yaml: the crate's braces are INERT, the rest of it burns
    from burnbake.inputs.mesh import load_mesh

    examples = Path(__file__).resolve().parent.parent / "examples"
    out = tmp_path / "crate.usdc"
    bake(examples / "crate.obj", output=out, preset=str(examples / "crate_iron_braces.yaml"),
         frames="1:60", overrides=["heat.spread_speed=1.0", "refine.max_edge=0.1"])
    states = read_mesh_frame(out, 60)["state"]
    assert (states == 4).any() and np.isin(states, [BURNING, BURNT]).any()
    assert load_mesh(examples / "crate.obj").group_names.count("braces") == 1


def test_a_failing_bake_leaves_nothing_behind(sphere_path, tmp_path, monkeypatch):
    # the simulation fails half way: no cache, no temporary file, the writer thread stopped
    import threading

    from burnbake.run import sim as sim_module

    calls = {"n": 0}
    real_advance = sim_module.Simulation.advance

    def failing_advance(self, count):
        calls["n"] += 1
        if calls["n"] == 5:
            raise RuntimeError("boom")
        return real_advance(self, count)

    monkeypatch.setattr(sim_module.Simulation, "advance", failing_advance)
    out = tmp_path / "fail.usdc"
    with pytest.raises(RuntimeError, match="boom"):
        bake(sphere_path, output=out, frames="1:30")
    assert list(tmp_path.iterdir()) == []
    assert not [t for t in threading.enumerate() if t.name == "burnbake-writer"]


# --- blocks in the cache (MODEL §5–6, §10) ---------------------------------------------------


def _block_components(model, removed_ids):
    from burnbake.tools.oracles.steps import reference_components

    g = model.blocks
    left = np.ones(g.count, bool)
    left[np.asarray(removed_ids, np.int64)] = False
    return reference_components(left, g.neighbor_ptr, g.neighbors)


def _model_for(path, overrides=()):
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.mesh import load_mesh
    from burnbake.inputs.preset import load_preset

    return prepare(load_mesh(path), load_preset("wood", list(overrides)), CpuBackend(), fps=24.0,
                   substeps=2, seed=0)[0]


def test_chair_blocks_tilt_and_fall_away_in_one_piece(chair_path, tmp_path):
    from burnbake.outputs.usd import read_instancer_frame

    path = chair_path  # four thin legs under a seat: removing a block there could part them
    out = tmp_path / "chair.usdc"
    # the paper's blocks (support off): removal never splits the object
    report = bake(path, output=out, preset="wood", frames="1:120",
                  overrides=["structure.support=false"])
    assert report.blocks_removed > 0
    model = _model_for(path)
    assert model.block_count == report.blocks
    start = _block_components(model, [])
    stage = Usd.Stage.Open(str(out))
    first = read_instancer_frame(stage, "Blocks", 1)
    assert len(first["invisible_ids"]) == 0
    np.testing.assert_array_equal(first["ids"], np.arange(report.blocks))
    removed_before = set()
    for frame in range(1, 121, 7):
        b = read_instancer_frame(stage, "Blocks", frame)
        removed = set(b["invisible_ids"].tolist())
        assert removed_before <= removed  # removed stays removed
        assert _block_components(model, sorted(removed)) == start  # never splits the chair
        removed_before = removed
    last = read_instancer_frame(stage, "Blocks", 120)
    assert len(last["invisible_ids"]) == report.blocks_removed
    # blocks turned: orientations differ from the OBB axes the first frame has
    turned = np.abs(last["orientations"] - first["orientations"]).max(axis=1)
    assert (turned > 0.01).sum() >= 5
    # removed blocks' faces have collapsed to zero area; the others have not
    mesh = read_mesh_frame(stage, 120)
    p = mesh["points"].astype(np.float64)
    f = mesh["faces"]
    area = np.linalg.norm(np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]), axis=1)
    gone = np.isin(model.topology.face_block, list(removed_before))
    assert np.all(area[gone] == 0) and np.mean(area[~gone] > 0) > 0.999
    assert not _validation_errors(out)
    # a whole chair is written in the guide purpose, so renders skip the cubes
    assert UsdGeom.Imageable(stage.GetPrimAtPath("/Burn/Blocks")).GetPurposeAttr().Get() == "guide"


def test_rabbit_varying_topology_drops_removed_faces(models_dir, tmp_path):
    from burnbake.outputs.usd import read_instancer_frame

    path = models_dir / "rabbit.obj"
    out = tmp_path / "rabbit.usdc"
    report = bake(path, output=out, preset="wood", frames="1:96",
                  overrides=["structure.topology=varying"])
    model = _model_for(path, ["structure.topology=varying"])
    # the welded mesh, split only along creases
    assert report.topology == "varying" and report.output_vertices == model.topology.vertex_count
    assert report.vertices <= report.output_vertices < 1.1 * report.vertices
    assert report.blocks_removed > 0
    info = read_cache_info(out)
    assert info.topology == "varying"
    assert info.blocks_removed[-1] == report.blocks_removed
    counts = []
    for frame in (1, 48, 72, 96):
        mesh = read_mesh_frame(out, frame)
        removed = read_instancer_frame(out, "Blocks", frame)["invisible_ids"]
        kept = ~np.isin(model.topology.face_block, removed)
        np.testing.assert_array_equal(mesh["faces"], model.topology.faces[kept])
        assert len(mesh["points"]) == model.topology.vertex_count
        counts.append(len(mesh["faces"]))
    assert counts[0] == model.face_count and counts[-1] < counts[0]
    assert all(b <= a for a, b in zip(counts, counts[1:]))
    assert not _validation_errors(out)


def test_the_same_block_bake_twice_gives_identical_instancers(sphere_path, tmp_path):
    from burnbake.outputs.usd import read_instancer_frame

    a, b = tmp_path / "a.usdc", tmp_path / "b.usdc"
    for out in (a, b):
        bake(sphere_path, output=out, frames="1:30", seed=4,
             overrides=FAST + ["burn.burn_time=0.3", "structure.rotation=random"])
    assert read_cache_info(a).blocks_removed[-1] > 0
    for frame in (1, 15, 30):
        fa, fb = read_instancer_frame(a, "Blocks", frame), read_instancer_frame(b, "Blocks", frame)
        assert fa.keys() == fb.keys()
        for key in fa:
            assert np.array_equal(fa[key], fb[key]), (frame, key)


# --- fire and smoke in the cache (MODEL §8, §10) ---------------------------------------------


@pytest.fixture(scope="module")
def rabbit_fire(tmp_path_factory):
    """A wood bake of the rabbit ignited at its base (the lowest vertex), 72 frames."""
    from conftest import MODELS

    out = tmp_path_factory.mktemp("fire") / "rabbit.usdc"
    report = bake(MODELS / "rabbit.obj", output=out, preset="wood", frames="1:72", seed=2)
    return out, report


def _live(inst):
    return ~np.isin(inst["ids"], inst["invisible_ids"])


def test_flames_climb_with_the_front_and_smoke_rises_above(rabbit_fire):
    from burnbake.outputs.usd import read_instancer_frame

    out, report = rabbit_fire
    assert report.fire_live_max > 1000 and report.smoke_live_max > 100
    stage = Usd.Stage.Open(str(out))
    fire_h, smoke_h, front_h, live = [], [], [], []
    for frame in (36, 48, 60, 72):
        mesh = read_mesh_frame(stage, frame)
        burning = mesh["state"] == BURNING
        fire = read_instancer_frame(stage, "Fire", frame)
        smoke = read_instancer_frame(stage, "Smoke", frame)
        live_fire, live_smoke = _live(fire), _live(smoke)
        assert live_fire.sum() > 50 and burning.any() and live_smoke.any()
        live.append(live_fire.sum())
        front_h.append(np.median(mesh["points"][burning, 1]))
        fire_h.append(np.median(fire["positions"][live_fire, 1]))
        smoke_h.append(np.median(smoke["positions"][live_smoke, 1]) if live_smoke.any() else -np.inf)
        # flames are at the burning surface: most within a few flame sizes of a burning vertex
        tree = __import__("scipy.spatial").spatial.cKDTree(mesh["points"][burning])
        d, _ = tree.query(fire["positions"][live_fire])
        diag = np.linalg.norm(np.ptp(mesh["points"], axis=0))
        assert np.median(d) < 0.05 * diag
    assert all(b > a for a, b in zip(front_h, front_h[1:]))  # the front climbs from the base
    assert np.corrcoef(front_h, fire_h)[0, 1] > 0.9  # and the flames with it
    assert all(b > a for a, b in zip(live, live[1:]))  # the fire grows with the front
    assert all(s > f for s, f in zip(smoke_h[1:], fire_h[1:]))  # smoke above the flames


def test_particle_arrays_are_pool_length_with_unique_ids_and_true_velocities(rabbit_fire):
    from burnbake.outputs.usd import read_instancer_frame

    out, report = rabbit_fire
    stage = Usd.Stage.Open(str(out))
    fps = stage.GetTimeCodesPerSecond()
    checked = 0
    for name, count in (("Fire", report.fire_count), ("Smoke", report.smoke_count)):
        prev = None
        for frame in range(30, 41):
            inst = read_instancer_frame(stage, name, frame)
            for key in ("positions", "velocities", "scales", "ids", "proto_indices"):
                assert len(inst[key]) == count, (name, frame, key)
            assert len(np.unique(inst["ids"])) == count
            assert set(inst["invisible_ids"].tolist()) <= set(inst["ids"].tolist())
            if prev is not None:
                # a particle alive in both frames moved by about its velocity × 1/fps
                same, a, b = np.intersect1d(prev["ids"][_live(prev)], inst["ids"][_live(inst)],
                                            return_indices=True)
                ia = np.nonzero(_live(prev))[0][a]
                ib = np.nonzero(_live(inst))[0][b]
                moved = (inst["positions"][ib] - prev["positions"][ia]) * fps
                mean_v = 0.5 * (prev["velocities"][ia] + inst["velocities"][ib])
                err = np.linalg.norm(moved - mean_v, axis=1)
                scale = np.linalg.norm(mean_v, axis=1)
                assert np.median(err / np.maximum(scale, 1e-9)) < 0.05, name
                checked += len(same)
            prev = inst
    assert checked > 1000


def test_instancers_evaluate_at_and_between_frames(rabbit_fire):
    from burnbake.outputs.usd import read_instancer_frame

    out, _ = rabbit_fire
    stage = Usd.Stage.Open(str(out))
    fps = stage.GetTimeCodesPerSecond()
    for name in ("Fire", "Smoke", "Blocks"):
        pi = UsdGeom.PointInstancer(stage.GetPrimAtPath(f"/Burn/{name}"))
        assert pi
        at = read_instancer_frame(stage, name, 40)
        xf = np.array(pi.ComputeInstanceTransformsAtTime(Usd.TimeCode(40), Usd.TimeCode(40)))
        mask = np.asarray(pi.ComputeMaskAtTime(Usd.TimeCode(40)), bool) if name != "Blocks" else None
        live = _live(at)
        if mask is not None and len(mask):
            np.testing.assert_array_equal(mask, live)
        n = len(xf)
        assert n == live.sum() or n == len(at["ids"])
        translations = xf[:, 3, :3]
        expected = at["positions"][live] if n == live.sum() else at["positions"]
        np.testing.assert_allclose(translations, expected, rtol=0, atol=1e-5)
        if name == "Blocks":
            continue
        # between frames USD moves each instance along its authored velocity
        half = np.array(pi.ComputeInstanceTransformsAtTime(Usd.TimeCode(40.5), Usd.TimeCode(40)))
        assert len(half) == n
        moved = expected + (at["velocities"][live] if n == live.sum() else at["velocities"]) * (0.5 / fps)
        np.testing.assert_allclose(half[:, 3, :3], moved, rtol=0, atol=1e-4)
        assert not np.allclose(half[:, 3, :3], translations)


def test_a_pool_of_zero_writes_no_instancer(sphere_path, tmp_path):
    out = tmp_path / "nofire.usdc"
    report = bake(sphere_path, output=out, frames="1:12",
                  overrides=FAST + ["particles.fire.count=0", "particles.smoke.count=50"])
    stage = Usd.Stage.Open(str(out))
    assert not stage.GetPrimAtPath("/Burn/Fire")
    assert not stage.GetPrimAtPath("/Burn/Looks/Flame")
    assert stage.GetPrimAtPath("/Burn/Smoke") and report.fire_live_max == 0
    info = read_cache_info(out)
    assert info.fire_live == [] and len(info.smoke_live) == 12
    assert not _validation_errors(out)


def test_the_same_fire_bake_twice_gives_identical_particles(sphere_path, tmp_path):
    from burnbake.outputs.usd import read_instancer_frame

    a, b = tmp_path / "a.usdc", tmp_path / "b.usdc"
    for out in (a, b):
        bake(sphere_path, output=out, frames="1:16", seed=9, overrides=FAST)
    c = tmp_path / "c.usdc"
    bake(sphere_path, output=c, frames="1:16", seed=10, overrides=FAST)
    for name in ("Fire", "Smoke"):
        fa, fb = read_instancer_frame(a, name, 16), read_instancer_frame(b, name, 16)
        for key in fa:
            assert np.array_equal(fa[key], fb[key]), (name, key)
        if len(fa["invisible_ids"]) < len(fa["ids"]):  # something alive: the seed shows
            assert not np.array_equal(fa["positions"], read_instancer_frame(c, name, 16)["positions"])
    assert len(read_instancer_frame(a, "Fire", 16)["invisible_ids"]) < 3000
