"""`burnbake warmup`: it bakes with every built-in preset, on both sides of the parallel
threshold, and previews to EXR and PNG, and afterwards numba's cache holds the bake's kernels
(so the next process loads them instead of compiling)."""

import json
import pathlib

from click.testing import CliRunner

from burnbake.cli.main import cli


def test_warmup_runs_every_preset_and_both_previews_and_fills_the_cache():
    from burnbake.backends.cpu import CpuBackend, steps_kernel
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
    assert CpuBackend.kernels_cached() is True
