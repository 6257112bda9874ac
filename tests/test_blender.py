"""Blender: its own USD importer reads the cache whole (examples/blender_import.py), and the
burnbake add-on (burnbake blender-addon) renders the fire as fire (examples/blender_render.py).

The Blender tests are skipped unless Blender's `bpy` module is there: importable here, or a
Python that has it named by BURNBAKE_BPY_PYTHON (bpy is 400 MB and pinned to one Python
version, so it usually lives in a venv of its own).
"""

import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from conftest import REPO, bake_ball, have_alembic


def _bpy_python():
    if importlib.util.find_spec("bpy") is not None:
        return sys.executable
    return os.environ.get("BURNBAKE_BPY_PYTHON")


needs_bpy = pytest.mark.skipif(_bpy_python() is None,
                               reason="bpy is not importable and BURNBAKE_BPY_PYTHON is not set")
LUMA = np.array([0.2126, 0.7152, 0.0722])


def test_the_addon_is_written_whole_and_is_the_packaged_file(tmp_path):
    from click.testing import CliRunner

    from burnbake.cli.main import cli

    out = tmp_path / "burnbake_cache.py"
    run = CliRunner().invoke(cli, ["blender-addon", "--output", str(out)])
    assert run.exit_code == 0, run.output
    text = out.read_text()
    assert text == (REPO / "burnbake" / "outputs" / "blender_addon.py").read_text()
    compile(text, str(out), "exec")  # valid Python for Blender's interpreter to load
    assert "bl_info" in text and "def register" in text and "def unregister" in text
    for bad in (tmp_path / "addon.txt", tmp_path / "no" / "such" / "addon.py", tmp_path):
        run = CliRunner().invoke(cli, ["blender-addon", "--output", str(bad)])
        lines = run.stderr.strip().splitlines()
        assert run.exit_code == 2 and len(lines) == 1 and lines[0].startswith("burnbake: --output")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["burnbake_cache.py"]


def _read_rgba(path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, path
    pixels = inp.read_image("float")
    inp.close()
    return np.asarray(pixels, np.float64)


@needs_bpy
def test_the_addon_renders_the_wood_rabbit_fire_bright_and_warm(models_dir, tmp_path):
    from burnbake import bake
    from burnbake.cli.blender import write_addon

    cache = tmp_path / "rabbit.usdc"
    bake(models_dir / "rabbit.obj", output=cache, frames="1:100")
    addon = write_addon(tmp_path / "burnbake_cache.py")
    exr = tmp_path / "render.exr"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "blender"))  # not ~/.config
    run = subprocess.run([_bpy_python(), str(REPO / "examples" / "blender_render.py"),
                          str(cache), "--addon", str(addon), "--frame", "100", "--output",
                          str(exr), "--png", str(tmp_path / "render.png"), "--size", "256",
                          "--samples", "16"], capture_output=True, text=True, timeout=900,
                         env=env)
    assert run.returncode == 0, run.stderr[-2000:]
    report = json.loads(run.stdout[run.stdout.index("{"):])
    objects = report["objects"]
    # every point cloud got the add-on's material, reading the cache's attributes
    clouds = {k: v for k, v in objects.items() if v["type"] == "POINTCLOUD"}
    assert set(clouds) == {"FirePoints", "SmokePoints"}
    assert clouds["FirePoints"]["materials"] == ["burnbake Fire"]
    assert "burn:emission" in clouds["FirePoints"]["reads"]
    assert clouds["SmokePoints"]["materials"] == ["burnbake Smoke"]
    assert {"displayColor", "displayOpacity"} <= set(clouds["SmokePoints"]["reads"])
    assert objects["Mesh"]["materials"] == ["Burnt"]
    assert {"displayColor", "burn:emission"} <= set(objects["Mesh"]["reads"])

    image = _read_rgba(exr)
    assert image.shape == (256, 256, 4)
    fire = _read_rgba(report["masks"]["fire"])[:, :, 3] > 0.5
    ground = _read_rgba(report["masks"]["ground"])[:, :, 3] > 0.5
    assert fire.sum() >= 50 and ground.sum() >= 1000  # the flames show, over a ground
    lum = image[:, :, :3] @ LUMA
    assert lum[fire].mean() >= 4.0 * lum[ground].mean()  # bright
    rgb = image[fire, :3]
    assert rgb[:, 0].mean() > rgb[:, 2].mean()  # warm: red above blue
    # nothing untextured: the default material is a flat grey; a flame's colour is saturated
    chroma = (rgb.max(1) - rgb.min(1)) / np.maximum(rgb.max(1), 1e-9)
    assert (chroma < 0.15).mean() < 0.1


@needs_bpy
def test_blender_reads_points_primvars_and_mesh_velocities(tmp_path):
    from burnbake import bake

    mesh = tmp_path / "ball.obj"
    trimesh.creation.icosphere(3).export(mesh)
    out = tmp_path / "ball.usdc"
    bake(mesh, output=out, frames="1:30", overrides=["heat.spread_speed=0.5"])
    run = subprocess.run([_bpy_python(), str(REPO / "examples" / "blender_import.py"), str(out),
                          "--frame", "30"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    objects = json.loads(run.stdout[run.stdout.index("{"):])["objects"]
    fire = objects["FirePoints"]
    assert fire["type"] == "POINTCLOUD" and fire["points"] > 0
    for name in ("displayColor", "burn:temperature", "velocity", "radius"):
        assert name in fire["attributes"], name
    assert fire["burn:temperature"]["n"] == fire["points"]  # one value per live particle
    assert fire["burn:temperature"]["max"] > fire["burn:temperature"]["min"]
    assert "Fire" not in objects  # the proxy instancer is left to viewports
    mesh_obj = objects["Mesh"]
    assert "velocity" in mesh_obj["attributes"] and mesh_obj["velocity"]["nonzero"] > 0


@needs_bpy
@pytest.mark.skipif(not have_alembic(), reason="alembic3d (the burnbake[alembic] extra) is not installed")
def test_blender_alembic_import_gives_the_caches_points_at_three_frames(tmp_path):
    """Blender's own Alembic importer (wm.alembic_import) reads the export: at three frames its
    evaluated mesh and fire points are the cache's, turned from Y-up to Blender's Z-up, and
    its faces run as the cache's (the exporter's clockwise faces reversed back on import)."""
    import numpy as np

    from burnbake.outputs.abc import write_alembic
    from burnbake.outputs.usd.reader import read_mesh_frame, read_points_frame

    cache = bake_ball(tmp_path, overrides=["heat.spread_speed=0.5", "refine.max_edge=null"])
    write_alembic(cache, tmp_path / "ball.abc")
    arrays = tmp_path / "blender.npz"
    run = subprocess.run([_bpy_python(), str(REPO / "examples" / "blender_import.py"),
                          str(tmp_path / "ball.abc"), "--arrays", str(arrays),
                          "--array-frames", "1,15,30"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    objects = json.loads(run.stdout[run.stdout.index("{"):])["objects"]
    assert objects["Mesh"]["type"] == "MESH" and objects["Fire"]["type"] == "POINTCLOUD"
    got = np.load(arrays)

    def z_up(p):  # Blender's importer: Alembic's (x, y, z) is Blender's (x, -z, y)
        return np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)

    first = read_mesh_frame(cache, 1)["points"]
    tol = 1e-6 * float(np.linalg.norm(first.max(0) - first.min(0)))
    for frame in (1, 15, 30):
        want = read_mesh_frame(cache, frame)
        assert np.abs(got[f"Mesh/{frame}/co"] - z_up(want["points"])).max() <= tol, frame
        assert np.array_equal(got[f"Mesh/{frame}/loop_totals"], np.full(len(want["faces"]), 3))
        assert np.array_equal(got[f"Mesh/{frame}/corners"], want["faces"].reshape(-1))
        fire = z_up(read_points_frame(cache, "FirePoints", frame)["positions"])
        blender_fire = got[f"Fire/{frame}/co"]
        assert len(blender_fire) == len(fire)
        order = lambda p: p[np.lexsort(p.T)]  # noqa: E731  the same points, in any order
        assert np.abs(order(blender_fire) - order(fire)).max(initial=0) <= tol, frame
    assert len(got["Fire/30/co"]) > 0  # the last frame has flames
