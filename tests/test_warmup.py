"""`burnbake warmup`: it bakes with every built-in preset, on both sides of the parallel
threshold, and previews to EXR and PNG, and afterwards numba's cache holds the bake's kernels
(so the next process loads them instead of compiling)."""

import json
import os
import pathlib
import subprocess
import sys

import trimesh
from click.testing import CliRunner

from burnbake.cli.main import cli


def test_warmup_runs_every_preset_and_both_previews_and_fills_the_cache(tmp_path):
    from burnbake.backends.cpu import steps_kernel
    from burnbake.inputs.preset.loading import builtin_presets

    r = CliRunner().invoke(cli, ["warmup", "--json", "--threads", "1"])
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    ran = [s["what"] for s in report["steps"]]
    assert [f"bake, preset {name}" for name in builtin_presets()] == ran[:len(builtin_presets())]
    assert "bake, a mesh over the parallel threshold" in ran
    assert "preview to EXR" in ran and "preview to PNG" in ran
    assert all(s["seconds"] > 0 for s in report["steps"])
    folder = pathlib.Path(report["cache_dir"])
    name = steps_kernel.py_func.__qualname__
    assert any(p.name.startswith(f"cpu.{name}") and p.suffix == ".nbi" for p in folder.iterdir())
    # a new process's bake of a small mesh then loads every kernel: numba saves nothing
    mesh = tmp_path / "ball.ply"
    trimesh.creation.icosphere(3).export(mesh)
    code = ("import sys; from burnbake.cli.main import main; sys.exit(main(['bake', sys.argv[1], "
            "'-o', sys.argv[2], '--frames', '1:2', '--quiet', '--device', 'cpu']))")
    run = subprocess.run([sys.executable, "-c", code, str(mesh), str(tmp_path / "b.usdc")],
                         env=dict(os.environ, NUMBA_DEBUG_CACHE="1"), capture_output=True,
                         text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "data loaded" in run.stdout + run.stderr
    assert "data saved" not in run.stdout + run.stderr
