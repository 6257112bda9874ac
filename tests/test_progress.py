"""The bake's progress display (burnbake.cli.progress) and the phases bake() reports."""

import io
import json

import pytest
import trimesh

from burnbake.cli.progress import BakeProgress


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_plain_lines_name_each_phase_and_rates_exclude_compiling():
    clock, out = Clock(), io.StringIO()
    with BakeProgress(out, live=False, every=0.0, clock=clock) as p:
        p.phase("load", mesh="bunny.ply")
        clock.t = 0.5
        p.phase("compile", cached=False)
        clock.t = 40.5  # a 40 s compile
        p.phase("bake", total=11, steps_per_frame=2)
        for done in range(1, 12):  # a frame every 0.1 s after the first
            p(done, 11, 2 * (done - 1), clock.t)
            clock.t += 0.1
        p.phase("finish", output="out.usdc")
        clock.t += 0.3
    lines = out.getvalue().splitlines()
    # no line while the inputs are checked (a bad one is then the only line), one when done
    assert lines[0] == "burnbake: loaded the preset and the mesh in 0.5 s"
    assert lines[1].startswith("burnbake: compiling kernels (first run")
    assert lines[2] == "burnbake: compiled the kernels in 40.0 s"
    assert lines[3] == "burnbake: baking 11 frames, 2 steps each"
    assert "- steps/s" in lines[4] and "ETA -" in lines[4]  # frame 1: no rate yet
    # 2 steps a frame, a frame each 0.1 s: 20 steps/s; the 40 s compile does not count
    assert lines[-3].startswith("burnbake: frame 11/11  steps 20  20 steps/s")
    assert lines[-3].endswith("ETA 0.0s")
    assert "ETA 0.9s" in lines[5]  # frame 2 of 11: nine frames to go at 10 frames/s
    assert lines[-2] == "burnbake: writing the last frames and committing out.usdc"
    assert lines[-1] == "burnbake: committed in 0.3 s"


def test_plain_frame_lines_are_throttled_but_the_last_always_shows():
    clock, out = Clock(), io.StringIO()
    p = BakeProgress(out, live=False, every=2.0, clock=clock)
    p.phase("bake", total=100)
    for done in range(1, 101):
        p(done, 100, done, clock.t)
        clock.t += 0.05  # 5 s in all: a line at 0 s, 2 s, 4 s and the last
    frames = [line for line in out.getvalue().splitlines() if "frame " in line]
    assert len(frames) == 4 and frames[-1].startswith("burnbake: frame 100/100")


def test_a_failed_bake_does_not_claim_its_phase_finished():
    out = io.StringIO()
    with pytest.raises(RuntimeError):
        with BakeProgress(out, live=False) as p:
            p.phase("compile", cached=False)
            raise RuntimeError("boom")
    assert "compiled" not in out.getvalue()


def test_live_display_draws_phases_and_frames():
    clock, out = Clock(), io.StringIO()
    with BakeProgress(out, live=True, clock=clock) as p:
        p.phase("compile", cached=False)
        clock.t = 30.0
        p.phase("bake", total=4)
        for done in range(1, 5):
            p(done, 4, done * 2, clock.t)
            clock.t += 1.0
        p.phase("finish", output="x.usdc")
    text = out.getvalue()
    assert "✓ compiled the kernels in 30.0 s" in text
    assert "✓ baked 4 frames (8 steps)" in text
    assert "✓ committed in" in text


def test_live_display_of_a_failed_bake_keeps_only_finished_phases():
    out = io.StringIO()
    with pytest.raises(RuntimeError):
        with BakeProgress(out, live=True) as p:
            p.phase("load", mesh="x.obj")
            raise RuntimeError("bad mesh")
    assert "✓" not in out.getvalue() and "loaded" not in out.getvalue()


def test_bake_reports_its_phases_in_order(tmp_path):
    from burnbake import bake

    mesh = tmp_path / "ball.obj"
    trimesh.creation.icosphere(2).export(mesh)

    class Recorder:
        def __init__(self):
            self.events = []

        def phase(self, name, **info):
            self.events.append(name)

        def __call__(self, done, total, steps, seconds):
            self.events.append(done)

    rec = Recorder()
    report = bake(mesh, output=tmp_path / "b.usdc", frames="1:3", progress=rec)
    assert rec.events[0] == "load" and rec.events[1] in ("compile", "prepare")
    assert rec.events[2:] == ["bake", 1, 2, 3, "finish"]
    assert report.steps_per_second == pytest.approx(report.steps / report.simulate_seconds)
    assert report.prepare_seconds >= report.load_seconds + report.compile_seconds
    assert report.seconds >= report.prepare_seconds + report.simulate_seconds


def test_cold_cache_is_announced_as_compiling(tmp_path, monkeypatch):
    """Where numba's cache does not hold the kernels, the CLI says it is compiling them."""
    from click.testing import CliRunner

    from burnbake.backends.cpu import CpuBackend
    from burnbake.cli.main import cli

    monkeypatch.setattr(CpuBackend, "kernels_cached", staticmethod(lambda sizes: False))
    mesh = tmp_path / "ball.obj"
    trimesh.creation.icosphere(1).export(mesh)
    r = CliRunner().invoke(cli, ["bake", str(mesh), "--output", str(tmp_path / "c.usdc"),
                                 "--frames", "1:2"])
    assert r.exit_code == 0, r.stderr
    assert "burnbake: compiling kernels (first run" in r.stderr
    monkeypatch.setattr(CpuBackend, "kernels_cached", staticmethod(lambda sizes: True))
    r = CliRunner().invoke(cli, ["bake", str(mesh), "--output", str(tmp_path / "w.usdc"),
                                 "--frames", "1:2"])
    assert "loading the kernels and building the model" in r.stderr
    assert "compiling" not in r.stderr


def test_a_warm_bake_says_it_loads_the_kernels_it_launches(tmp_path):
    """Issue 22: numba's index was asked for steps_kernel, which small bakes never launch (they
    launch a variant, steps_kernel__s_...), so every warm bake said it was compiling. After one
    bake the kernels are on disk: the next one announces loading them and reports compiled
    false, from the real cache (no patch)."""
    from click.testing import CliRunner

    from burnbake.cli.main import cli

    mesh = tmp_path / "ball.obj"
    trimesh.creation.icosphere(1).export(mesh)
    for name in ("first", "second"):  # the first may compile (a cold cache); the second not
        r = CliRunner().invoke(cli, ["bake", str(mesh), "--output", str(tmp_path / f"{name}.usdc"),
                                     "--frames", "1:2", "--json", "--device", "cpu"])
        assert r.exit_code == 0, r.stderr
    assert "loading the kernels and building the model" in r.stderr
    assert "compiling" not in r.stderr and "compiled the kernels" not in r.stderr
    assert json.loads(r.stdout)["compiled"] is False


def test_the_live_rate_is_the_simulations_and_the_eta_counts_the_writers_backlog():
    """Issue 22: the bar's steps/s counted the frames' outputs and writing (89-174 against the
    summary's 237-250) and its ETA left out the frames still queued for the writer."""
    clock, out = Clock(), io.StringIO()
    p = BakeProgress(out, live=False, every=0.0, clock=clock)
    p.phase("bake", total=11, steps_per_frame=2)
    for done in range(1, 12):
        # a frame each 0.1 s of wall, of which the simulation took 0.02 s: 100 steps/s
        p.timing(0.02 * (done - 1), unwritten=3 if done < 11 else 0)
        p(done, 11, 2 * (done - 1), clock.t)
        clock.t += 0.1
    lines = [line for line in out.getvalue().splitlines() if "frame " in line]
    assert "  100 steps/s  " in lines[-1]
    assert "ETA 1.2s" in lines[1]  # frame 2: 9 frames to go and 3 queued, at 0.1 s a frame
    assert lines[-1].endswith("ETA 0.0s")


def test_a_first_preview_says_it_compiles_and_a_warm_one_does_not(tmp_path):
    """Issue 22: a first preview sat silent for ~20 s while its kernels compiled."""
    from click.testing import CliRunner

    from burnbake import bake
    from burnbake.cli.main import cli
    from burnbake.preview.api import kernels_cached

    mesh = tmp_path / "ball.obj"
    trimesh.creation.icosphere(1).export(mesh)
    bake(mesh, output=tmp_path / "c.usdc", frames="1:2")
    cold = kernels_cached() is False
    runs = [CliRunner().invoke(cli, ["preview", str(tmp_path / "c.usdc"), "-o",
                                     str(tmp_path / f"{n}.#.png"), "--size", "32x32"])
            for n in ("a", "b")]
    assert all(r.exit_code == 0 for r in runs), runs[0].stderr
    said = ["compiling the preview's kernels (first run" in r.stderr for r in runs]
    assert said == [cold, False] and kernels_cached() is True
