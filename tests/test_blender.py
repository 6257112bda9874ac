"""Blender's own USD importer reads the cache whole (examples/blender_import.py).

Skipped unless Blender's `bpy` module is there: importable here, or a Python that has it named
by BURNBAKE_BPY_PYTHON (bpy is 400 MB and pinned to one Python version, so it usually lives in
a venv of its own).
"""

import importlib.util
import json
import os
import subprocess
import sys

import pytest
import trimesh

from conftest import REPO, bake_ball, have_alembic


def _bpy_python():
    if importlib.util.find_spec("bpy") is not None:
        return sys.executable
    return os.environ.get("BURNBAKE_BPY_PYTHON")


pytestmark = pytest.mark.skipif(_bpy_python() is None,
                                reason="bpy is not importable and BURNBAKE_BPY_PYTHON is not set")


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
