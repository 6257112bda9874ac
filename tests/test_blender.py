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

from conftest import REPO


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
