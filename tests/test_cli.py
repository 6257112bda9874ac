"""The command line: through click's CliRunner and as a subprocess of the installed command.

Every bad input exits 2 with one line on stderr, names what was wrong, and leaves no file.
"""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from burnbake.cli.main import cli


@pytest.fixture(scope="module")
def mesh(tmp_path_factory):
    path = tmp_path_factory.mktemp("mesh") / "ball.obj"
    trimesh.creation.icosphere(2).export(path)
    return path


def invoke(*args):
    result = CliRunner().invoke(cli, [str(a) for a in args])
    return result


def test_bake_json_and_info(mesh, tmp_path):
    out = tmp_path / "ball.usdc"
    r = invoke("bake", mesh, "--output", out, "--frames", "1:8", "--json", "--quiet",
               "--set", "heat.spread_speed=1.0", "--ignite", "0,1,0")
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["vertices"] > 100 and report["end_frame"] == 8 and report["steps"] == 14
    assert out.exists()
    r = invoke("info", out, "--json")
    assert r.exit_code == 0
    info = json.loads(r.stdout)
    assert info["frames"] == list(range(1, 9))
    assert info["state_fractions"]["cold"][0] > 0.9
    r = invoke("info", out)
    assert r.exit_code == 0 and "burning" in r.stdout and "ball.obj" in r.stdout
    assert "removed" in r.stdout and f"blocks      {report['blocks']}" in r.stdout


def test_info_reports_blocks_removed_over_time(mesh, tmp_path):
    out = tmp_path / "gone.usdc"
    r = invoke("bake", mesh, "--output", out, "--frames", "1:40", "--json", "--quiet",
               "--set", "heat.spread_speed=1.0", "--set", "burn.burn_time=0.3",
               "--set", "structure.topology=varying")
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["blocks_removed"] > 0 and report["topology"] == "varying"
    info = json.loads(invoke("info", out, "--json").stdout)
    removed = info["blocks_removed"]
    assert removed[0] == 0 and removed[-1] == report["blocks_removed"]
    assert all(b >= a for a, b in zip(removed, removed[1:]))
    text = invoke("info", out, "--every", "1").stdout
    assert "topology    varying" in text
    header = [line for line in text.splitlines() if line.strip().startswith("frame ")][0]
    last = [line for line in text.splitlines() if line.strip().startswith("40 ")][0]
    column = header.split().index("removed")
    assert last.split()[column] == str(report["blocks_removed"])
    assert "fire" in header.split() and "smoke" in header.split()


def test_progress_goes_to_stderr(mesh, tmp_path):
    r = invoke("bake", mesh, "--output", tmp_path / "p.usdc", "--frames", "1:3")
    assert r.exit_code == 0
    assert r.stdout == ""
    assert "frame 3/3" in r.stderr and "steps/s" in r.stderr


def test_presets_list_and_show():
    r = invoke("presets", "list")
    assert r.exit_code == 0
    names = [line.split()[0] for line in r.stdout.splitlines()]
    assert names == ["charcoal", "metal", "paper", "plastic", "wood"]
    r = invoke("presets", "show", "paper")
    assert r.exit_code == 0
    assert "spread_speed" in r.stdout and "ember_temperature" in r.stdout


def _bad_files(tmp_path):
    cloud = tmp_path / "cloud.ply"
    trimesh.PointCloud(np.random.default_rng(0).normal(size=(50, 3))).export(cloud)
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    flat = tmp_path / "point.obj"
    flat.write_text("v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n")
    unknown = tmp_path / "mesh.xyz"
    unknown.write_text("1 2 3\n")
    bad_preset = tmp_path / "bad.yaml"
    bad_preset.write_text("deform:\n  density: 1.5\n")
    return {"cloud": cloud, "empty": empty, "nan": nan, "flat": flat, "unknown": unknown,
            "bad_preset": bad_preset}


BAD = [
    # (args after 'bake' with {mesh}, {out} and files, words the one line must contain)
    (["{missing}", "--output", "{out}"], ["missing.obj"]),
    (["{cloud}", "--output", "{out}"], ["cloud.ply", "point cloud"]),
    (["{empty}", "--output", "{out}"], ["empty.obj"]),
    (["{nan}", "--output", "{out}"], ["nan.obj"]),
    (["{flat}", "--output", "{out}"], ["point.obj"]),
    (["{unknown}", "--output", "{out}"], ["mesh.xyz"]),
    (["{mesh}", "--output", "{out}", "--preset", "woood"], ["woood"]),
    (["{mesh}", "--output", "{out}", "--preset", "{bad_preset}"], ["bad.yaml", "deform.density", "1.5"]),
    (["{mesh}", "--output", "{out}", "--set", "heat.spred_speed=1"], ["heat.spred_speed", "spread_speed"]),
    (["{mesh}", "--output", "{out}", "--set", "deform.density=2"], ["deform.density", "2"]),
    (["{mesh}", "--output", "{out}", "--set", "nonsense"], ["--set"]),
    (["{mesh}", "--output", "{out}", "--frames", "10:1"], ["--frames"]),
    (["{mesh}", "--output", "{out}", "--frames", "a:b"], ["--frames"]),
    (["{mesh}", "--output", "{out}", "--ignite", "1,2"], ["--ignite"]),
    (["{mesh}", "--output", "{out}", "--device", "cuda"], ["cuda"]),
    (["{mesh}", "--output", "{out}", "--device", "tpu"], ["--device"]),
    (["{mesh}", "--output", "{out}", "--substeps", "0"], ["--substeps"]),
    (["{mesh}", "--output", "{out}", "--fps", "-1"], ["--fps"]),
    (["{mesh}", "--output", "{nofolder}"], ["output folder"]),
    (["{mesh}", "--output", "{wrongext}"], [".usdc"]),
    (["{mesh}"], ["--output"]),
    (["{mesh}", "--output", "{out}", "--up-axis", "X"], ["--up-axis"]),
]


@pytest.mark.parametrize("args,words", BAD, ids=[" ".join(a[1:4]) for a, _ in BAD])
def test_bad_input_exits_2_with_one_line_and_no_file(mesh, tmp_path, args, words):
    files = _bad_files(tmp_path)
    names = dict(files, mesh=mesh, out=tmp_path / "out.usdc", missing=tmp_path / "missing.obj",
                 nofolder=tmp_path / "no" / "such" / "x.usdc", wrongext=tmp_path / "out.abc")
    before = set(p.name for p in tmp_path.iterdir())
    r = invoke("bake", *[a.format(**{k: str(v) for k, v in names.items()}) for a in args])
    assert r.exit_code == 2, (r.output, r.exception)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    assert set(p.name for p in tmp_path.iterdir()) == before  # nothing left behind


def test_info_of_a_bad_file_exits_2(tmp_path):
    junk = tmp_path / "junk.usdc"
    junk.write_text("not usd")
    for path in (junk, tmp_path / "missing.usdc"):
        r = invoke("info", path)
        assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1


def test_the_installed_command(mesh, tmp_path):
    exe = shutil.which("burnbake") or str(__import__("pathlib").Path(sys.executable).with_name("burnbake"))
    r = subprocess.run([exe, "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "bake" in r.stdout
    out = tmp_path / "sub.usdc"
    r = subprocess.run([exe, "bake", str(mesh), "--output", str(out), "--frames", "1:4",
                        "--quiet", "--device", "cpu"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.exists() and r.stderr == ""
    r = subprocess.run([exe, "bake", str(tmp_path / "nope.obj"), "--output", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([exe, "bake", "--bogus"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_an_interrupted_bake_leaves_no_file(mesh, tmp_path, sig):
    import signal

    exe = shutil.which("burnbake") or str(__import__("pathlib").Path(sys.executable).with_name("burnbake"))
    out = tmp_path / "long.usdc"
    proc = subprocess.Popen([exe, "bake", str(mesh), "--output", str(out), "--frames", "1:5000",
                             "--device", "cpu"], stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    for line in proc.stderr:  # wait until frames are being written
        if "frame " in line:
            break
    proc.send_signal(getattr(signal, sig))
    rest = proc.stderr.read()
    assert proc.wait(timeout=60) == 128 + getattr(signal, sig)  # 130 / 143: a cancel
    assert "nothing was written" in rest.strip().splitlines()[-1]
    assert list(tmp_path.iterdir()) == []


def test_presets_list_shows_sources(tmp_path, monkeypatch):
    (tmp_path / "wood.yaml").write_text("extends: wood\ndescription: studio wood\n")
    monkeypatch.setenv("BURNBAKE_PRESET_PATH", str(tmp_path))
    r = invoke("presets", "list")
    assert r.exit_code == 0
    lines = r.stdout.splitlines()
    assert lines[0].split()[:2] == ["wood", str(tmp_path / "wood.yaml")]
    hidden = next(line for line in lines if "hidden by" in line)
    assert hidden.split()[:2] == ["wood", "built-in"]
    r = invoke("presets", "list", "--json")
    assert json.loads(r.stdout)[0]["description"] == "studio wood"


def test_primvars_and_particles_flags(mesh, tmp_path):
    from pxr import Usd, UsdGeom

    out = tmp_path / "p.usda"
    r = invoke("bake", mesh, "--output", out, "--frames", "1:4", "--primvars",
               "displayColor,burn:state", "--particles", "points", "--quiet")
    assert r.exit_code == 0, r.stderr
    stage = Usd.Stage.Open(str(out))
    names = {str(p.GetPrimvarName()) for p in
             UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/Burn/Mesh")).GetAuthoredPrimvars()}
    assert names == {"displayColor", "burn:state"}
    assert stage.GetPrimAtPath("/Burn/FirePoints") and not stage.GetPrimAtPath("/Burn/Fire")
    r = invoke("bake", mesh, "--output", tmp_path / "q.usdc", "--primvars", "burn:heat")
    assert r.exit_code == 2 and not (tmp_path / "q.usdc").exists()
    assert r.stderr.strip() == ("burnbake: --primvars: expected some of displayColor, "
                                "burn:emission, burn:temperature, burn:char, burn:state "
                                "(comma-separated) or none, got 'burn:heat'")


def test_bake_and_info_agree_on_vertex_counts(mesh, tmp_path):
    """Both say the welded vertices and the points written (split where blocks meet)."""
    out = tmp_path / "agree.usdc"
    r = invoke("bake", mesh, "--output", out, "--frames", "1:2")
    assert r.exit_code == 0, r.stderr
    said = r.stderr.splitlines()[-1]
    counts = said.split(" frames, ")[1].split(", ")[0]
    assert "welded vertices written as" in counts
    info = invoke("info", out)
    assert f"  mesh        {counts}, " in info.stdout
    assert "a frame; arrays at frame" in info.stdout  # bytes per frame, from the file


def test_structure_off_reports_no_blocks(mesh, tmp_path):
    out = tmp_path / "flat.usdc"
    r = invoke("bake", mesh, "--output", out, "--frames", "1:2", "--set",
               "structure.enabled=false")
    assert r.exit_code == 0, r.stderr
    assert "blocks" not in r.stderr.splitlines()[-1]
    r = invoke("bake", mesh, "--output", out, "--frames", "1:2", "--set",
               "structure.enabled=false", "--json", "--quiet")
    report = json.loads(r.stdout)
    assert (report["blocks"], report["blocks_removed"]) == (0, 0)
    assert report["vertices"] == report["output_vertices"]
    info = invoke("info", out)
    assert "blocks" not in info.stdout and "removed" not in info.stdout
    assert json.loads(invoke("info", out, "--json").stdout)["blocks"] == 0


def test_dash_v_and_whole_command_summaries():
    """Issue 22: -V as well as --version; the top-level help shows each command's summary
    whole (click cut them at 45 characters with '...')."""
    from burnbake import __version__

    for flag in ("-V", "--version"):
        r = invoke(flag)
        assert (r.exit_code, r.stdout) == (0, f"burnbake, version {__version__}\n")
    r = invoke("--help")
    commands = r.stdout.split("Commands:", 1)[1]
    assert r.exit_code == 0 and "..." not in commands
    text = " ".join(r.stdout.split())
    for summary in ("Summarise a cache: frames, vertex counts, size a frame, burn progress "
                    "over time, metadata.",
                    "Compare two caches sample by sample (a CPU and a CUDA bake); exit 1 if "
                    "they differ.",
                    "Remove the temporaries and locks that killed bakes left under PATH (a "
                    "folder tree)."):
        assert summary in text
