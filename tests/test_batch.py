"""burnbake batch: manifests validated like presets, isolated jobs, make-like skips, reports.

Jobs bake tiny meshes for a few frames; each batch starts real worker processes.
"""

import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import trimesh
from click.testing import CliRunner

from burnbake.run.batch import load_manifest, plan, run_batch, share_cpus
from burnbake.cli.main import cli
from burnbake.base.errors import InputError
from burnbake.outputs.usd import read_cache_info
from burnbake.outputs.usd.reader import read_inputs_key

FAST = "{heat.spread_speed: 1.0}"


def _manifest(folder: Path, body: str) -> Path:
    path = folder / "assets.yaml"
    path.write_text(body)
    return path


@pytest.fixture
def assets(tmp_path):
    """A folder with two small good meshes and a broken one."""
    trimesh.creation.icosphere(2).export(tmp_path / "ball.obj")
    trimesh.creation.box().export(tmp_path / "box.ply")
    (tmp_path / "broken.obj").write_text("this is not a mesh\n")
    return tmp_path


THREE = f"""
defaults: {{frames: "1:3", overrides: {FAST}}}
jobs:
  - {{name: ball, mesh: ball.obj, output: out/ball.usdc}}
  - {{name: broken, mesh: broken.obj, output: out/broken.usdc}}
  - {{name: box, mesh: box.ply, preset: paper, output: out/box.usdc, seed: 2}}
"""


def _cli(*args, cwd):
    exe = [sys.executable, "-c", "import sys; from burnbake.cli.main import main; main()"]
    return subprocess.run(exe + [str(a) for a in args], capture_output=True, text=True,
                          cwd=cwd, timeout=900)


def test_a_broken_job_fails_alone_and_a_rerun_bakes_nothing(assets):
    m = _manifest(assets, THREE)
    run = _cli("batch", m, "--junit", "junit.xml", "--report", "report.json", cwd=assets)
    assert run.returncode == 1, run.stderr
    summary = run.stderr.strip().splitlines()[-1]
    assert "3 jobs, 2 baked, 0 up to date, 1 failed" in summary
    for name, frames in (("ball", [1, 2, 3]), ("box", [1, 2, 3])):
        assert read_cache_info(assets / "out" / f"{name}.usdc").frames == frames
    assert not (assets / "out" / "broken.usdc").exists()
    assert not list((assets / "out").glob(".*"))  # no temporaries left

    suite = ET.parse(assets / "junit.xml").getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures")) == ("3", "1")
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert set(cases) == {"ball", "broken", "box"}
    failure = cases["broken"].find("failure")
    assert failure is not None and "broken.obj" in failure.get("message")
    assert cases["ball"].find("failure") is None and cases["box"].find("failure") is None

    report = json.loads((assets / "report.json").read_text())
    jobs = {j["name"]: j for j in report["jobs"]}
    assert [j["status"] for j in report["jobs"]] == ["ok", "failed", "ok"]
    assert jobs["ball"]["frames"] == 3 and jobs["ball"]["error"] is None
    assert jobs["ball"]["key"] == read_inputs_key(assets / "out" / "ball.usdc")
    assert report["exit_code"] == 1 and report["counts"] == {"ok": 2, "skipped": 0, "failed": 1}

    # unchanged manifest: both good jobs skipped, their files untouched
    stamps = {n: (assets / "out" / f"{n}.usdc").stat().st_mtime_ns for n in ("ball", "box")}
    again = run_batch(m)
    assert [j.status for j in again.jobs] == ["skipped", "failed", "skipped"]
    assert stamps == {n: (assets / "out" / f"{n}.usdc").stat().st_mtime_ns for n in stamps}

    # --force bakes them again, to the same key
    forced = run_batch(m, force=True)
    assert [j.status for j in forced.jobs] == ["ok", "failed", "ok"]
    assert forced.jobs[0].key == jobs["ball"]["key"]
    assert all((assets / "out" / f"{n}.usdc").stat().st_mtime_ns != stamps[n] for n in stamps)


def test_the_key_follows_every_input_but_the_device(assets):
    def key(**settings):
        text = ", ".join(f"{k}: {v}" for k, v in settings.items())
        m = _manifest(assets, f"jobs: [{{mesh: ball.obj, output: b.usdc, {text}}}]" if text
                      else "jobs: [{mesh: ball.obj, output: b.usdc}]")
        return plan(load_manifest(m), m)[0].key

    base = key()
    changed = [key(seed=1), key(frames='"1:10"'), key(fps=30), key(substeps=3),
               key(overrides="{heat.spread_speed: 0.3}"), key(preset="paper"),
               key(ignite="[[0, 1, 0]]"), key(up_axis="Z"), key(meters_per_unit=0.01)]
    assert len(set(changed + [base])) == len(changed) + 1
    assert key(device="cpu") == base
    trimesh.creation.icosphere(1).export(assets / "ball.obj")
    assert key() != base  # the mesh's bytes


@pytest.mark.parametrize("body, where, what", [
    ("jobs: [{mesh: ball.obj, outptu: b.usdc}]", "jobs[0]: outptu",
     "unknown key (did you mean 'output'?)"),
    ("jobs: [{mesh: ball.obj, output: a.usdc}, {name: two, mesh: ball.obj, output: b.usdc, "
     "fps: fast}]", "jobs[1] (two): fps", "expected a number, got 'fast'"),
    ("defaults: {frames: '9:1'}\njobs: [{mesh: ball.obj, output: b.usdc}]", "defaults.frames",
     "expected START <= END, got 9:1"),
    ("jobs: [{name: x, mesh: ball.obj, output: b.usdc, overrides: {heat.spred_speed: 1}}]",
     "jobs[0] (x): overrides: heat.spred_speed", "unknown key (did you mean 'spread_speed'?)"),
    ("jobs: [{mesh: ball.obj, output: b.usdc, preset: nosuch.yaml}]", "jobs[0]: preset: ",
     "expected an existing preset file"),
    ("jobs: []", "jobs", "expected at least one job"),
    ("jobs: [{mesh: ball.obj, output: b.usdc}, {mesh: box.ply, output: b.usdc}]",
     "jobs[1]: output", "also the output of jobs[0]"),
    ("jobs: [{mesh: ball.obj, output: b.obj}]", "jobs[0]: output", "expected a .usdc or .usd"),
])
def test_a_bad_manifest_is_one_line_naming_the_job_and_key(assets, body, where, what):
    m = _manifest(assets, body)
    with pytest.raises(InputError) as e:
        plan(load_manifest(m), m)
    assert str(e.value).startswith(f"{m}: {where}") and what in str(e.value)


def test_a_bad_manifest_exits_2_and_bakes_nothing(assets):
    m = _manifest(assets, "jobs: [{mesh: ball.obj, output: out/a.usdc}, "
                          "{name: bad, mesh: box.ply, output: out/b.usdc, seed: -1}]")
    r = CliRunner().invoke(cli, ["batch", str(m), "--report", str(assets / "r.json")])
    assert r.exit_code == 2
    assert r.stderr.strip() == (f"burnbake: {m}: jobs[1] (bad): seed: expected an integer "
                                ">= 0, got -1")
    assert not (assets / "out").exists() and not (assets / "r.json").exists()


def test_outputs_outside_the_root_are_refused(assets, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    (assets / "link").symlink_to(elsewhere, target_is_directory=True)
    for output in ("../../x.usdc", str(elsewhere / "x.usdc"), "link/x.usdc"):
        m = _manifest(assets, f"jobs: [{{name: esc, mesh: ball.obj, output: '{output}'}}]")
        with pytest.raises(InputError, match=r"jobs\[0\] \(esc\): output: expected a path "
                                             "inside the output root"):
            plan(load_manifest(m), m)
    # a root that holds it lets it through
    m = _manifest(assets, f"jobs: [{{mesh: ball.obj, output: '{elsewhere / 'x.usdc'}'}}]")
    assert plan(load_manifest(m), m, output_root=elsewhere)[0].output == str(elsewhere / "x.usdc")


def test_jobs_and_threads_share_the_cpus():
    assert share_cpus(5, cpus=8) == (5, 1)
    assert share_cpus(1, cpus=8) == (1, 8)
    assert share_cpus(10, jobs=2, cpus=8) == (2, 4)
    assert share_cpus(10, threads=4, cpus=8) == (2, 4)
    assert share_cpus(3, threads=16, cpus=8) == (1, 16)
    jobs, threads = share_cpus(7, cpus=6)
    assert jobs * threads <= 6


def _temporaries(folder: Path):
    return [p for p in folder.glob(".*") if "tmp" in p.name]


def _batch_until_temporary(manifest: Path, *flags):
    """`burnbake batch` as a subprocess, returned once a bake's temporary is in out/."""
    out = manifest.parent / "out"
    batch = subprocess.Popen(
        [sys.executable, "-c", "import sys; from burnbake.cli.main import main; main()",
         "batch", str(manifest), "--jobs", "1", *map(str, flags)],
        cwd=manifest.parent, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    while not (out.is_dir() and _temporaries(out)):
        if batch.poll() is not None or time.monotonic() > deadline:
            batch.kill()
            pytest.fail(f"no temporary seen: {batch.communicate()[1]}")
        time.sleep(0.01)
    return batch


def test_a_worker_killed_mid_bake_leaves_the_previous_cache(assets):
    trimesh.creation.icosphere(4).export(assets / "big.ply")
    body = "jobs:\n  - {{name: long, mesh: big.ply, output: out/long.usdc, frames: '{f}'}}\n" \
           "  - {{name: ball, mesh: ball.obj, output: out/ball.usdc, frames: '1:2'}}\n"
    m = _manifest(assets, body.format(f="1:2"))
    first = run_batch(m)
    assert [j.status for j in first.jobs] == ["ok", "ok"]
    target = assets / "out" / "long.usdc"
    before = target.read_bytes()

    _manifest(assets, body.format(f="1:4000"))  # new inputs: the long job bakes again
    (assets / "out" / "ball.usdc").unlink()
    batch = _batch_until_temporary(m, "--report", assets / "r.json")
    try:
        temp = _temporaries(assets / "out")[0]
        pid = int(temp.name.split(".")[-3])  # .long.usdc.PID.tmp.usdc
        os.kill(pid, signal.SIGKILL)
        _, stderr = batch.communicate(timeout=600)
    finally:
        if batch.poll() is None:
            batch.kill()
    assert batch.returncode == 1, stderr
    report = json.loads((assets / "r.json").read_text())
    long_job, ball = report["jobs"]
    assert long_job["status"] == "failed" and "SIGKILL" in long_job["error"]
    assert ball["status"] == "ok"  # the rest finish, on a new worker
    assert target.read_bytes() == before  # the previous complete cache, untouched
    assert not _temporaries(assets / "out")


def test_dask_gives_the_same_report_as_local_processes(assets):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    m = _manifest(assets, THREE)
    local = run_batch(m)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        farm = run_batch(m, force=True, scheduler=cluster.scheduler_address)
    same = lambda r: [(j.name, j.status, j.key, j.output, j.frames, j.error)  # noqa: E731
                      for j in r.jobs]
    assert same(farm) == same(local)
    assert [j.status for j in farm.jobs] == ["ok", "failed", "ok"] and farm.exit_code == 1
    # the cluster's own workers (one), not the local share of the CPUs (issue 22)
    assert farm.workers == 1 and farm.threads == max(j.threads for j in farm.jobs)
    assert read_inputs_key(assets / "out" / "box.usdc") == farm.jobs[2].key


def test_an_unreachable_scheduler_is_bad_usage(assets, monkeypatch):
    pytest.importorskip("distributed")
    from burnbake.base import config

    monkeypatch.setattr(config, "DASK_CONNECT_TIMEOUT_S", 2.0)
    m = _manifest(assets, "jobs: [{mesh: ball.obj, output: b.usdc}]")
    with pytest.raises(InputError, match="^--scheduler: "):
        run_batch(m, scheduler="tcp://127.0.0.1:9", report=None)


def test_sigterm_stops_the_batch_and_leaves_no_partial_file(assets):
    trimesh.creation.icosphere(4).export(assets / "big.ply")
    m = _manifest(assets, "jobs:\n  - {name: long, mesh: big.ply, output: out/long.usdc, "
                          "frames: '1:4000'}\n  - {name: next, mesh: ball.obj, output: out/n.usdc}\n")
    batch = _batch_until_temporary(m, "--junit", assets / "j.xml")
    try:
        batch.send_signal(signal.SIGTERM)
        _, stderr = batch.communicate(timeout=120)
    finally:
        if batch.poll() is None:
            batch.kill()
    assert batch.returncode == 128 + signal.SIGTERM, stderr  # 143: cancelled, not failed
    assert "interrupted" in stderr.strip().splitlines()[-1]
    assert list((assets / "out").iterdir()) == []  # no cache, no temporary
    cases = ET.parse(assets / "j.xml").getroot().find("testsuite").findall("testcase")
    assert [c.find("failure") is not None for c in cases] == [True, True]


def test_a_missing_mesh_fails_its_job_without_a_worker(assets):
    m = _manifest(assets, "jobs: [{name: gone, mesh: nothere.obj, output: out/g.usdc}]")
    report = run_batch(m)
    assert [j.status for j in report.jobs] == ["failed"] and report.exit_code == 1
    assert "nothere.obj: expected an existing mesh file" in report.jobs[0].error
    assert report.workers == 0


# ---- issue 22 ------------------------------------------------------------------------------


def test_a_jobs_default_name_is_its_output_path(assets):
    m = _manifest(assets, "jobs: [{mesh: ball.obj, output: out/logs.usdc}]")
    assert [j.name for j in plan(load_manifest(m), m)] == ["out/logs.usdc"]


def test_never_more_workers_than_jobs():
    assert share_cpus(3, jobs=100, cpus=8) == (3, 2)
    assert share_cpus(3, jobs=100, threads=1, cpus=8) == (3, 1)


def test_dry_run_prints_the_plan_and_bakes_nothing(assets):
    m = _manifest(assets, "defaults: {frames: '1:2'}\njobs:\n"
                          "  - {name: ball, mesh: ball.obj, output: out/ball.usdc}\n"
                          "  - {name: box, mesh: box.ply, output: out/box.usdc}\n")
    assert run_batch(m, jobs=1, threads=1, report=None).exit_code == 0
    (assets / "out" / "box.usdc").unlink()
    before = sorted(p.name for p in (assets / "out").iterdir())
    r = CliRunner().invoke(cli, ["batch", str(m), "--dry-run"])
    assert r.exit_code == 0, r.stderr
    assert r.stdout.splitlines() == [
        f"ball: up to date -> {assets / 'out' / 'ball.usdc'}",
        f"box: would bake {assets / 'box.ply'} (wood, frames 1:2) -> {assets / 'out' / 'box.usdc'}"]
    assert r.stderr == (f"burnbake: batch {m} --dry-run: 2 jobs, 1 to bake, 1 up to date, "
                        "0 with errors; nothing was baked\n")
    assert sorted(p.name for p in (assets / "out").iterdir()) == before
    # an unreadable mesh is found now, not at bake time
    (assets / "box.ply").write_text("not a mesh\n")
    r = CliRunner().invoke(cli, ["batch", str(m), "--dry-run"])
    assert r.exit_code == 2 and r.stdout.splitlines()[1].startswith(f"box: ERROR {assets}")


# every numeric setting of a job, just outside the range `burnbake bake` holds it to, and what
# the plan says (the whole line after the job, with one "got")
OUT_OF_RANGE = [
    ("fps: 1.0e-300", "fps: expected a number in [1, 1000], got 1e-300"),  # NaN points once
    ("fps: 0.5", "fps: expected a number in [1, 1000], got 0.5"),
    ("fps: 1001", "fps: expected a number in [1, 1000], got 1001.0"),
    ("fps: .inf", "fps: expected a finite number, got inf"),
    ("substeps: 0", "substeps: expected an integer in [1, 64], got 0"),
    ("substeps: 65", "substeps: expected an integer in [1, 64], got 65"),
    ("seed: -1", "seed: expected an integer >= 0, got -1"),
    ("seed: 1.5", "seed: expected an integer, got 1.5"),
    ("meters_per_unit: 0", "meters_per_unit: expected a number in (0, 1e6], got 0.0"),
    ("meters_per_unit: .nan", "meters_per_unit: expected a finite number, got nan"),
    ("frames: '1:2147483648'", "frames: expected frames in [-2147483647, 2147483647], got "
                               "1:2147483648"),
    ("frames: '3:2'", "frames: expected START <= END, got 3:2"),
    ("ignite: [[0, .nan, 0]]", "ignite[0][1]: expected a finite number, got nan"),
]


@pytest.mark.parametrize("setting, message", OUT_OF_RANGE)
@pytest.mark.parametrize("dry_run", [True, False])
def test_a_numeric_setting_out_of_range_is_refused_when_the_plan_is_made(assets, setting,
                                                                          message, dry_run):
    # the plan refuses it, before any job bakes: the good job first in the manifest is not baked
    m = _manifest(assets, "jobs:\n  - {name: good, mesh: ball.obj, output: out/good.usdc}\n"
                          f"  - {{name: bad, mesh: box.ply, output: out/bad.usdc, {setting}}}\n")
    r = CliRunner().invoke(cli, ["batch", str(m)] + (["--dry-run"] if dry_run else []))
    assert r.exit_code == 2
    assert r.stderr == f"burnbake: {m}: jobs[1] (bad): {message}\n" and r.stdout == ""
    assert not (assets / "out").exists()
    # the same setting in the defaults names the defaults
    m = _manifest(assets, f"defaults: {{{setting}}}\n"
                          "jobs: [{name: good, mesh: ball.obj, output: out/good.usdc}]\n")
    r = CliRunner().invoke(cli, ["batch", str(m), "--dry-run"])
    assert r.exit_code == 2 and r.stderr == f"burnbake: {m}: defaults.{message}\n"


def test_the_fps_range_is_the_bakes_own(assets):
    # the bounds themselves pass the plan (and --fps takes them)
    from burnbake.base import config

    for fps in (config.MIN_FPS, config.MAX_FPS):
        m = _manifest(assets, f"jobs: [{{name: b, mesh: ball.obj, output: out/b.usdc, fps: {fps}}}]")
        (job,) = plan(load_manifest(m), m)
        assert job.fps == fps and job.error is None
