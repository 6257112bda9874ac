"""The look of the burn (issue 9's targets as invariants on small meshes): albedo and glow apart,
hard edges kept and smooth surfaces left smooth, outward winding, flames outside the object and
as many as the burning area holds, flames shaped and lit in the cache; per-preset looks."""

import math

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from pxr import Usd, UsdGeom, UsdShade

from burnbake.run.bake import bake
from burnbake.cli.main import cli
from burnbake.model.glow import blackbody_rgb, glow_ramp
from burnbake.model.interior import build_interior
from burnbake.outputs.usd import read_instancer_frame, read_mesh_frame
from burnbake.tools.lookstats import (char_look_stats, corner_normal_share, look_stats,
                                     luminance, spearman, winding_numbers)
from burnbake.inputs.mesh import from_arrays, load_mesh
from burnbake.physics import BURNING, BURNT, COLD, INERT
from burnbake.model import topology
from burnbake.model.topology import smoothing_groups


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    path = tmp_path_factory.mktemp("ball") / "ball.obj"
    trimesh.creation.icosphere(3).export(path)
    return path


@pytest.fixture(scope="module")
def ball_bake(ball, tmp_path_factory):
    """Wood on an icosphere lit at its lowest point, the whole burn (5 s of front, 2 s of fuel)."""
    out = tmp_path_factory.mktemp("wood") / "ball.usdc"
    report = bake(ball, output=out, preset="wood", frames="1:200",
                  overrides=["refine.max_edge=null"])
    return out, report, look_stats(out, every=5, inside_every=10)


def test_char_is_black_and_the_glow_is_emission(ball_bake):
    out, _, stats = ball_bake
    assert stats["albedo_burnt_median"] is not None
    assert stats["albedo_burnt_median"] <= 0.05  # charcoal black, not terracotta
    assert stats["emission_cold_max"] == 0.0  # exactly nothing where it is cold
    base = luminance([0.55, 0.36, 0.20])
    for frame in (1, 60, 120, 200):
        m = read_mesh_frame(out, frame)
        # the albedo never brightens past the wood's: the glow is not in it
        assert luminance(m["colors"]).max() <= base + 1e-6
        assert np.isfinite(m["emission"]).all() and m["emission"].min() >= 0


def test_char_is_black_with_glowing_cracks_behind_a_bright_front(ball_bake):
    # issue 18: behind the front the char is black (under what the key light reflects off it)
    # but for a network of thin glowing cracks; the just-caught band is bright and thin
    out, _, _ = ball_bake
    c = char_look_stats(out, every=5)
    assert c["char_vertices"] > 50
    assert c["char_dark"] >= 0.6
    assert 0.1 <= c["char_glow"] <= 0.3
    m = read_mesh_frame(out, c["band_frame"])
    band = (m["state"] == BURNING) & (m["char"] <= c["band_char"])
    assert luminance(m["emission"][band]).mean() >= 1.0  # the front glows (linear HDR)


def test_the_front_band_is_thin(tmp_path):
    # measured as the distance from the just-caught vertices to the nearest one the front has
    # not reached, so it is at least an edge (icosphere 4: ~0.022 D) and the ragged front of a
    # coarse mesh adds one more; the shipped caches, finer, measure 0.024 (look_targets.py)
    path = tmp_path / "fine.obj"
    trimesh.creation.icosphere(4).export(path)
    out = tmp_path / "fine.usdc"
    bake(path, output=out, preset="wood", frames="1:48", overrides=["refine.max_edge=null"])
    c = char_look_stats(out, every=4)
    assert c["band_vertices"] > 20
    assert c["band_width"] <= 0.05


def test_plastic_soots_black_and_paper_ash_is_grey(ball, tmp_path):
    out = tmp_path / "plastic.usdc"
    bake(ball, output=out, preset="plastic", frames="1:40",
         overrides=["refine.max_edge=null", "heat.spread_speed=1.0", "burn.burn_time=0.6"])
    c = char_look_stats(out, every=5)
    assert c["charred_albedo_end"] is not None and c["charred_albedo_end"] <= 0.05
    out = tmp_path / "paper.usdc"
    bake(ball, output=out, preset="paper", frames="1:100",
         overrides=["refine.max_edge=null", "heat.spread_speed=1.0"])
    c = char_look_stats(out, every=5)
    assert c["burnt_albedo_end"] is not None and 0.25 <= c["burnt_albedo_end"] <= 0.4


def test_flames_stay_outside_the_object(ball_bake):
    _, _, stats = ball_bake
    assert stats["inside_frames"] and stats["inside_max"] <= 0.1


def test_the_fire_grows_with_the_front_and_dies_down(ball_bake):
    out, report, stats = ball_bake
    assert stats["spearman"] >= 0.6
    assert stats["early_pool"] <= 0.25  # a small flame while under 2% of the surface burns
    assert report.fire_live_max > 0.5 * report.fire_count  # and a big fire later


def test_flames_are_lit_meshes_turned_onto_their_motion(ball_bake):
    out, _, _ = ball_bake
    stage = Usd.Stage.Open(str(out))
    for path, look in (("/Burn/Fire/Prototypes/Flame", "Flame"),
                       ("/Burn/Smoke/Prototypes/Puff", "Smoke")):
        prim = stage.GetPrimAtPath(path)
        assert prim.IsA(UsdGeom.Mesh)  # importers bind materials to Mesh prototypes only
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        assert material.GetPath().name == look
    fire = read_instancer_frame(stage, "Fire", 100)
    live = ~np.isin(fire["ids"], fire["invisible_ids"])
    assert live.sum() > 100
    w, h = fire["scales"][live, 0], fire["scales"][live, 1]
    assert np.all(h >= 1.9 * w)  # taller than wide
    assert np.allclose(np.linalg.norm(fire["orientations"][live], axis=1), 1.0, atol=2e-3)
    assert luminance(fire["burn:emission"][live]).mean() > 0.5


def box_mesh(tmp_path):
    path = tmp_path / "box.obj"
    trimesh.creation.box((1.0, 0.6, 0.4)).export(path)
    return path


def test_box_edges_stay_sharp_and_spheres_smooth(ball, tmp_path):
    box = box_mesh(tmp_path)
    out = tmp_path / "box.usdc"
    bake(box, output=out, frames="1:60", overrides=["refine.max_edge=0.05"])
    for frame in (1, 30):
        m = read_mesh_frame(out, frame)
        assert corner_normal_share(m["points"], m["normals"], m["faces"]) >= 0.98, frame
    # without creases the box's corners average across its edges
    flat = tmp_path / "round.usdc"
    bake(box, output=flat, frames="1:1", overrides=["refine.max_edge=0.05"], crease_angle=180)
    m = read_mesh_frame(flat, 1)
    assert corner_normal_share(m["points"], m["normals"], m["faces"]) < 0.95
    # a smooth sphere is not split, whatever the angle
    a, b = tmp_path / "a.usdc", tmp_path / "b.usdc"
    ra = bake(ball, output=a, frames="1:1", overrides=["refine.max_edge=null",
                                                       "structure.enabled=false"])
    rb = bake(ball, output=b, frames="1:1", overrides=["refine.max_edge=null",
                                                       "structure.enabled=false"],
              crease_angle=180)
    assert ra.output_vertices == rb.output_vertices == ra.vertices
    np.testing.assert_array_equal(read_mesh_frame(a, 1)["normals"],
                                  read_mesh_frame(b, 1)["normals"])


def test_creases_are_lines_between_flat_sides(monkeypatch):
    # a bumpy sphere (a scan's noise): sharp edges all over, but bumpy on both sides of them,
    # so it stays (nearly) smooth; by the angle alone it would split all over
    s = trimesh.creation.icosphere(3)
    rng = np.random.default_rng(0)
    v = s.vertices * (1 + 0.06 * rng.standard_normal((len(s.vertices), 1)))
    _, groups = smoothing_groups(v, s.faces, 40.0)
    monkeypatch.setattr(topology, "CREASE_SIDE_FLATNESS", 1e9)
    _, by_angle = smoothing_groups(v, s.faces, 40.0)
    monkeypatch.undo()
    assert len(by_angle) - len(v) > 50
    assert len(groups) - len(v) < 0.3 * (len(by_angle) - len(v))
    # a cube's 12 edges are lines between flat sides: every corner vertex splits in three
    c = trimesh.creation.box()
    _, groups = smoothing_groups(c.vertices, c.faces, 40.0)
    assert len(groups) == 24
    _, groups = smoothing_groups(c.vertices, c.faces, 100.0)
    assert len(groups) == 8


def test_source_normals_decide_where_they_are_trusted():
    cyl = trimesh.creation.cylinder(0.5, 1.0, sections=12)
    v, f = cyl.vertices, cyl.faces
    fn = cyl.face_normals
    # the file's normals: smooth round the side (radial), hard at the caps (the caps' own)
    radial = v[f] * [1, 1, 0]
    r = np.linalg.norm(radial, axis=2, keepdims=True)
    radial = np.divide(radial, r, out=np.zeros_like(radial), where=r > 0)
    side = np.abs(fn[:, 2]) < 0.5
    corner = np.where(side[:, None, None], radial, fn[:, None, :]).astype(np.float32)
    # the side's 30° facets would crease at 10°; the file says they are smooth
    _, by_angle = smoothing_groups(v, f, 10.0)
    _, by_file = smoothing_groups(v, f, 10.0, corner)
    assert len(by_file) < len(by_angle)
    rim = (np.hypot(v[:, 0], v[:, 1]) > 0.1).sum()  # all but the caps' centres
    assert len(by_file) == len(v) + rim  # each rim vertex: one side group and one cap group
    # flipped (untrusted) normals fall back on the angle
    _, flipped = smoothing_groups(v, f, 10.0, -corner)
    assert len(flipped) == len(by_angle)


def test_winding_is_made_consistent_and_outward():
    s = trimesh.creation.icosphere(2)
    rng = np.random.default_rng(4)
    faces = s.faces.copy()
    flip = rng.random(len(faces)) < 0.4
    faces[flip] = faces[flip][:, ::-1]
    m = from_arrays(s.vertices, faces)
    vol = np.einsum("ij,ij->i", m.vertices[m.faces[:, 0]],
                    np.cross(m.vertices[m.faces[:, 1]], m.vertices[m.faces[:, 2]]))
    assert np.all(vol > 0)  # every face outward
    # two pieces, one inside out: each is turned outward on its own
    t = trimesh.creation.torus(1.0, 0.3)
    both = np.concatenate([s.vertices, t.vertices + [4, 0, 0]])
    faces = np.concatenate([s.faces[:, ::-1], t.faces + len(s.vertices)])
    m = from_arrays(both, faces)
    inside = winding_numbers(m.vertices, m.faces, [[0, 0, 0], [5.0, 0, 0], [4, 0, 0]])
    np.testing.assert_allclose(inside, [1, 1, 0], atol=1e-6)


def test_the_inside_test_agrees_with_winding_numbers(models_dir):
    from burnbake.model.blockgrid import build_block_grid
    from burnbake.model.topology import face_blocks

    box = trimesh.creation.box((1, 0.3, 0.6))
    for mesh in (load_mesh(models_dir / "torus.STL"), from_arrays(box.vertices, box.faces)):
        g = build_block_grid(mesh.vertices, (3, 3, 3))
        blocks = face_blocks(mesh.vertices, mesh.faces, g)
        inside = build_interior(mesh.vertices, mesh.faces, blocks, g, resolution=24)
        X, Y, Z = inside.dims
        idx = np.random.default_rng(0).choice(X * Y * Z, 800, replace=False)
        ijk = np.stack([idx // (Y * Z), (idx // Z) % Y, idx % Z], axis=1)
        centres = (ijk + 0.5 - inside.to_voxel[:, 3]) * inside.h
        w = winding_numbers(mesh.vertices, mesh.faces, centres)
        far = np.abs(inside.sdf[idx]) > inside.h  # a voxel away from the surface
        assert far.sum() > 300
        assert ((inside.sdf[idx][far] < 0) == (w[far] > 0.5)).mean() >= 0.99
        # voxels with material near them follow a block; far outside, none
        assert np.all(inside.voxel_block[idx][inside.sdf[idx] < 0] >= 0)


def test_glow_ramps_are_blackbody_like():
    ramp = glow_ramp((900.0, 1500.0), 2.0)
    t = np.linspace(0, 1, len(ramp))
    assert np.all(ramp[0] == 0)
    np.testing.assert_allclose(luminance(ramp), 2.0 * t * t, rtol=1e-5, atol=1e-7)
    hue = ramp[1:, 1] / ramp[1:, 0]
    assert np.all(np.diff(hue) > 0) and hue[0] < 0.05  # deep red warming toward orange
    white = blackbody_rgb(6500.0)
    assert np.allclose(white / white.max(), 1.0, atol=0.07)


def _final_states(out, frame):
    m = read_mesh_frame(out, frame)
    return m, m["state"]


@pytest.mark.parametrize("preset", ["paper", "metal", "charcoal", "plastic"])
def test_each_preset_burns_its_own_way(ball, tmp_path, preset):
    out = tmp_path / f"{preset}.usdc"
    report = bake(ball, output=out, preset=preset, frames="1:120",
                  overrides=["refine.max_edge=null", "heat.spread_speed=0.5"])
    m = read_mesh_frame(out, 120)
    lum = luminance(m["colors"])
    if preset == "metal":  # never chars: heated steel takes a dark oxide scale, glowing dull red
        heated = m["state"] != COLD
        assert heated.any() and np.all(m["state"][heated] == INERT)
        scale = luminance(np.array([[0.13, 0.13, 0.15]]))[0]  # metal.yaml's scorch_color
        assert lum[heated].min() >= scale - 1e-3 and np.median(lum[heated]) < 0.3
        mid = read_mesh_frame(out, 40)
        glow = mid["emission"][mid["state"] == INERT]
        assert glow.max() > 0 and np.all(glow[:, 0] >= glow[:, 1])  # red before anything
    elif preset == "paper":  # chars black, then greys to ash within a couple of seconds
        burnt = m["state"] == BURNT
        assert burnt.any() and np.median(lum[burnt]) > 0.1
    elif preset == "charcoal":  # the coal's cracks glow on long after it burnt out; wood dims
        shares = []
        for name in ("charcoal", "wood"):
            o = tmp_path / f"{name}_short.usdc"
            bake(ball, output=o, preset=name, frames="1:120",
                 overrides=["refine.max_edge=null", "heat.spread_speed=0.5",
                            "burn.burn_time=1.0", "burn.ignition_delay=0.3"])
            late = read_mesh_frame(o, 120)
            burnt = late["state"] == BURNT
            assert burnt.sum() > 100
            shares.append((luminance(late["emission"][burnt]) > 0.1).mean())
        # black coal with a network of glowing cracks (ember_coverage 0.25), not a glowing lump
        assert 0.1 < shares[0] < 0.5 and shares[0] > 2 * shares[1]
    else:  # plastic browns unevenly (blisters) before it blackens
        mid = read_mesh_frame(out, 60)
        c = mid["char"]
        browning = (c > 0.2) & (c < 0.8)
        assert browning.sum() > 20 and luminance(mid["colors"][browning]).std() > 0.01
    assert report.fire_live_max <= report.fire_count


def test_the_crease_angle_flag(tmp_path):
    box = box_mesh(tmp_path)
    counts = []
    for angle in ("40", "180"):
        out = tmp_path / f"box{angle}.usdc"
        r = CliRunner().invoke(cli, ["bake", str(box), "--output", str(out), "--frames", "1:1",
                                     "--quiet", "--json", "--crease-angle", angle])
        assert r.exit_code == 0, r.output
        counts.append(len(read_mesh_frame(out, 1)["points"]))
    assert counts[0] > counts[1]
    r = CliRunner().invoke(cli, ["bake", str(box), "--output", str(tmp_path / "x.usdc"),
                                 "--crease-angle", "200"])
    assert r.exit_code == 2 and "--crease-angle" in r.output
    assert not (tmp_path / "x.usdc").exists()


def test_spearman_and_winding_helpers():
    assert spearman([1, 2, 3, 4], [10, 20, 25, 100]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert spearman([1, 1, 1], [1, 2, 3]) == 0.0
    s = trimesh.creation.icosphere(2)
    w = winding_numbers(s.vertices, s.faces, [[0, 0, 0], [0, 0, 2], [0.5, 0.2, 0.1]])
    np.testing.assert_allclose(w, [1, 0, 1], atol=1e-6)
    assert math.isclose(luminance([1, 1, 1]), 1.0)


@pytest.mark.parametrize("setting,message", [
    ("look.glow_kelvin=[1500,900]", "expected [cold, hot] with cold <= hot, got [1500, 900]"),
    ("look.glow_kelvin=900", "expected a list of 2 temperatures [cold, hot] in kelvin, got 900"),
    ("look.glow_kelvin=[100,900]", "look.glow_kelvin[0]: expected a number in [500, 10000]"),
    ("look.crease_angle=200", "expected a number in [0, 180], got 200"),
    ("look.ember_coverage=1.5", "expected a number in [0, 1], got 1.5"),
    ("particles.fire.density=-1", "expected a number in [0, 1e6], got -1"),
    ("particles.fire.respawn=4", "unknown key"),
])
def test_the_look_keys_refuse_bad_values(setting, message):
    from burnbake.base.errors import InputError
    from burnbake.inputs.preset import load_preset

    with pytest.raises(InputError) as e:
        load_preset("wood", [setting])
    text = str(e.value)
    assert message in text and setting.split("=")[0] in text and "\n" not in text


def test_smoke_takes_the_presets_colour(ball, tmp_path):
    # plastic's soot is black, wood's smoke grey: particles.smoke.color reaches every puff
    out = tmp_path / "c.usdc"
    bake(ball, output=out, preset="wood", frames="1:60",
         overrides=["refine.max_edge=null", "heat.spread_speed=0.5",
                    "particles.smoke.color=[0.05, 0.1, 0.2]"])
    smoke = read_instancer_frame(out, "Smoke", 60)
    live = ~np.isin(smoke["ids"], smoke["invisible_ids"])
    assert live.any()
    np.testing.assert_allclose(smoke["displayColor"][live], [[0.05, 0.1, 0.2]] * live.sum(),
                               atol=1e-6)
