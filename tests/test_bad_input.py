"""The bad-input corpus: meshes, presets, flags and caches burnbake must refuse (issue 11).

Every case runs the command line through click's CliRunner (the same run() the installed
command calls; a few through the installed command too) and asserts the contract: the exit
code, exactly one line on stderr that names the file or flag, no traceback, no Python warning,
nothing left in the output folder, and every input byte for byte as it was.
"""

import hashlib
import os
import shutil
import stat
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from burnbake.cli.main import cli

TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
TETRA_FACES = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
TETRA = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n" + TETRA_FACES


def _stage(path: Path, *, points: bool, state: bool, nan_at: int | None = None) -> None:
    """A stage with /Burn/Mesh, with or without its points and burn:state primvar, at frames
    1 and 2 (``nan_at``: that frame's points are NaN)."""
    from pxr import Sdf, Usd, UsdGeom, Vt

    stage = Usd.Stage.CreateNew(str(path))
    mesh = UsdGeom.Mesh.Define(stage, "/Burn/Mesh")
    triangle = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    if points:
        mesh.CreateFaceVertexCountsAttr([3])
        mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
        for frame in (1, 2):
            at = [(float("nan"),) * 3] * 3 if frame == nan_at else triangle
            mesh.GetPointsAttr().Set(Vt.Vec3fArray(at), frame)
    if state:
        pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("burn:state", Sdf.ValueTypeNames.IntArray)
        pv.Set(Vt.IntArray([0, 2, 3]), 1)
    stage.GetRootLayer().Save()


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A folder of bad (and a few good) inputs, made once."""
    d = tmp_path_factory.mktemp("inputs")
    trimesh.creation.icosphere(1).export(d / "ball.obj")
    files = {
        "zero.obj": TRIANGLE + "f 0 1 2\n",
        "vt0.obj": TRIANGLE + "vt 0 0\nf 1/1 2/1 3/1\nf 1/0 2/1 3/1\n",
        "outside.obj": TRIANGLE + "f 1 2 9\n",
        "inf.obj": "v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n",
        "nan.obj": "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",
        "huge.obj": "v 0 0 0\nv 1e308 0 0\nv -1e308 1e308 0\nf 1 2 3\n",
        "tiny.obj": "v 0 0 0\nv 1e-20 0 0\nv 0 1e-20 0\nv 0 0 1e-20\n" + TETRA_FACES,
        "points.obj": TRIANGLE,
        "flat.obj": "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
        "same.obj": "v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n",
        "empty.obj": "",
        "notes.txt": TETRA,
        "trunc.ply": "ply\nformat ascii 1.0\nelement vertex 100\nproperty float x\n"
                     "property float y\nproperty float z\nelement face 1\n"
                     "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n",
        "unknown.yaml": "heaat: {spread_speed: 0.1}\n",
        "range.yaml": "deform: {density: 1.5}\n",
        "type.yaml": "burn: {burn_time: fast}\n",
        "syntax.yaml": "heat: {spread_speed: 0.1\n",
        "list.yaml": "- heat\n- burn\n",
        "dup.yaml": "heat: {spread_speed: 0.1}\nheat: {spread_speed: 0.2}\n",
        "bomb.yaml": "a: &a [x, x, x, x, x, x, x, x, x]\n"
                     + "".join(f"{k}: &{k} [{', '.join(['*' + p] * 9)}]\n"
                               for p, k in zip("abcdefgh", "bcdefghi")),
        "deep.yaml": "a: " + "[" * 200 + "]" * 200 + "\n",
        "preset.txt": "heat: {spread_speed: 0.1}\n",
    }
    for name, text in files.items():
        (d / name).write_text(text)
    (d / "latin1.yaml").write_bytes(b"# caf\xe9\nheat: {spread_speed: 0.1}\n")
    (d / "latin1.obj").write_bytes(b"# caf\xe9 \xb0C\n" + TETRA.encode())
    (d / "big.yaml").write_text("# " + "x" * (1 << 20) + "\n")
    rng = np.random.default_rng(11)
    for name in ("junk.ply", "junk.stl", "junk.glb"):
        (d / name).write_bytes(rng.bytes(4096))
    (d / "junk.usdc").write_bytes(b"PXR-USDC" + rng.bytes(512))
    (d / "empty.usdc").write_bytes(b"")
    (d / "folder.obj").mkdir()
    (d / "folder.yaml").mkdir()
    (d / "folder.usdc").mkdir()
    for name in ("fifo.obj", "fifo.yaml", "fifo.usdc"):
        os.mkfifo(d / name)
    from pxr import Usd

    other = Usd.Stage.CreateNew(str(d / "nomesh.usdc"))
    other.DefinePrim("/Other")
    other.GetRootLayer().Save()
    _stage(d / "nopoints.usdc", points=False, state=True)
    _stage(d / "nostate.usdc", points=True, state=False)
    # a complete-looking cache under a temporary's name (a killed bake's leftover)
    _stage(d / ".t.usdc.4194999.tmp.usdc", points=True, state=True)
    _stage(d / "twin.usdc", points=True, state=True)
    _stage(d / "nanpoints.usdc", points=True, state=True, nan_at=2)
    (d / "cycle.usda").write_text("#usda 1.0\n(\n    subLayers = [@./loop.usda@, @./twin.usdc@]\n)\n")
    (d / "loop.usda").write_text("#usda 1.0\n(\n    subLayers = [@./cycle.usda@]\n)\n")
    (d / "lost.usda").write_text("#usda 1.0\n(\n    subLayers = [@./nothere.usda@, "
                                 "@./twin.usdc@]\n)\n")
    (d / "blank.yaml").write_text("")
    (d / "comments.yaml").write_text("# heat: {spread_speed: 0.2}\n# all commented out\n")
    (d / "m.yaml").write_text("jobs: [{mesh: ball.obj, output: m.usdc}]\n")
    (d / "lostmesh.yaml").write_text("jobs: [{mesh: ball.obj, output: a.usdc}, "
                                     "{mesh: nothere.obj, output: b.usdc}]\n")
    return d


def _snapshot(folder: Path) -> dict:
    """Name -> (mode, size, mtime, sha256) of everything in ``folder``; FIFOs are not read."""
    out = {}
    for p in sorted(folder.iterdir()):
        st = p.lstat()
        digest = (hashlib.sha256(p.read_bytes()).hexdigest()
                  if stat.S_ISREG(st.st_mode) else None)
        out[p.name] = (st.st_mode, st.st_size, st.st_mtime_ns, digest)
    return out


B = "bake {in}/ball.obj -q -o {out}/o.usdc --frames 1:2"
# (id, command line, exit code, what the one line must contain)
CASES = [
    # meshes
    ("mesh-missing", "bake {in}/nope.obj -o {out}/o.usdc", 2, ["nope.obj", "not found"]),
    ("mesh-folder", "bake {in}/folder.obj -o {out}/o.usdc", 2, ["folder.obj"]),
    ("mesh-fifo", "bake {in}/fifo.obj -o {out}/o.usdc", 2, ["fifo.obj", "not a file"]),
    ("mesh-device", "bake /dev/null -o {out}/o.usdc", 2, ["/dev/null"]),
    ("mesh-empty", "bake {in}/empty.obj -o {out}/o.usdc", 2, ["empty.obj", "empty"]),
    ("mesh-format", "bake {in}/notes.txt -o {out}/o.usdc", 2, ["notes.txt", "unsupported"]),
    ("obj-index-0", "bake {in}/zero.obj -o {out}/o.usdc", 2, ["zero.obj: line 4", "index 0"]),
    ("obj-vt-index-0", "bake {in}/vt0.obj -o {out}/o.usdc", 2, ["vt0.obj: line 6", "index 0"]),
    ("obj-index-outside", "bake {in}/outside.obj -o {out}/o.usdc", 2, ["outside.obj"]),
    ("obj-inf", "bake {in}/inf.obj -o {out}/o.usdc", 2, ["inf.obj", "non-finite"]),
    ("obj-nan", "bake {in}/nan.obj -o {out}/o.usdc", 2, ["nan.obj", "non-finite"]),
    ("obj-huge", "bake {in}/huge.obj -o {out}/o.usdc", 2, ["huge.obj", "diagonal"]),
    ("obj-tiny", "bake {in}/tiny.obj -o {out}/o.usdc", 2, ["tiny.obj", "diagonal"]),
    ("obj-points", "bake {in}/points.obj -o {out}/o.usdc", 2, ["points.obj", "point cloud"]),
    ("obj-flat", "bake {in}/flat.obj -o {out}/o.usdc", 2, ["flat.obj", "degenerate"]),
    ("obj-coincide", "bake {in}/same.obj -o {out}/o.usdc", 2, ["same.obj", "coincide"]),
    ("ply-truncated", "bake {in}/trunc.ply -o {out}/o.usdc", 2, ["trunc.ply"]),
    ("ply-junk", "bake {in}/junk.ply -o {out}/o.usdc", 2, ["junk.ply"]),
    ("stl-junk", "bake {in}/junk.stl -o {out}/o.usdc", 2, ["junk.stl"]),
    ("glb-junk", "bake {in}/junk.glb -o {out}/o.usdc", 2, ["junk.glb"]),
    # presets
    ("preset-missing", B + " --preset {in}/nope.yaml", 2, ["nope.yaml", "no such file"]),
    ("preset-unknown-name", B + " --preset wod", 2, ["wod", "did you mean 'wood'"]),
    ("preset-folder", B + " --preset {in}/folder.yaml", 2, ["folder.yaml", "folder"]),
    ("preset-fifo", B + " --preset {in}/fifo.yaml", 2, ["fifo.yaml", "FIFO"]),
    ("preset-device", B + " --preset /dev/zero", 2, ["/dev/zero"]),
    ("preset-suffix", B + " --preset {in}/preset.txt", 2, ["preset.txt", ".yaml"]),
    ("preset-not-utf8", B + " --preset {in}/latin1.yaml", 2, ["latin1.yaml", "UTF-8"]),
    ("preset-syntax", B + " --preset {in}/syntax.yaml", 2, ["syntax.yaml", "line"]),
    ("preset-list", B + " --preset {in}/list.yaml", 2, ["list.yaml", "mapping"]),
    ("preset-unknown-key", B + " --preset {in}/unknown.yaml", 2,
     ["unknown.yaml: heaat", "did you mean 'heat'"]),
    ("preset-range", B + " --preset {in}/range.yaml", 2, ["range.yaml: deform.density", "1.5"]),
    ("preset-type", B + " --preset {in}/type.yaml", 2, ["type.yaml: burn.burn_time", "fast"]),
    ("preset-duplicate", B + " --preset {in}/dup.yaml", 2, ["dup.yaml", "duplicate key"]),
    ("preset-alias-bomb", B + " --preset {in}/bomb.yaml", 2, ["bomb.yaml", "alias"]),
    ("preset-deep", B + " --preset {in}/deep.yaml", 2, ["deep.yaml", "deep"]),
    ("preset-too-big", B + " --preset {in}/big.yaml", 2, ["big.yaml", "1 MiB"]),
    ("presets-show-unknown", "presets show nope", 2, ["nope", "unknown preset"]),
    # flags
    ("set-unknown-key", B + " --set heaat.x=1", 2, ["--set heaat", "did you mean 'heat'"]),
    ("set-unknown-leaf", B + " --set heat.spred_speed=1", 2, ["--set heat.spred_speed"]),
    ("set-range", B + " --set heat.spread_speed=-1", 2, ["--set heat.spread_speed"]),
    ("set-no-value", B + " --set heat", 2, ["--set", "key.path=value"]),
    ("set-yaml", B + " --set heat.spread_speed=[", 2, ["--set heat.spread_speed", "YAML"]),
    ("fps-inf", B + " --fps inf", 2, ["--fps", "finite"]),
    ("fps-nan", B + " --fps nan", 2, ["--fps", "finite"]),
    ("fps-zero", B + " --fps 0", 2, ["--fps"]),
    ("fps-negative", B + " --fps -24", 2, ["--fps"]),
    ("fps-text", B + " --fps fast", 2, ["--fps"]),
    ("mpu-inf", B + " --meters-per-unit inf", 2, ["--meters-per-unit", "finite"]),
    ("mpu-nan", B + " --meters-per-unit nan", 2, ["--meters-per-unit", "finite"]),
    ("mpu-zero", B + " --meters-per-unit 0", 2, ["--meters-per-unit"]),
    ("frames-too-many", "bake {in}/ball.obj -q -o {out}/o.usdc --frames 1:100000000", 2,
     ["--frames", "100,000,000 frames", "free"]),
    ("frames-reversed", B + " --frames 5:1", 2, ["--frames", "START <= END"]),
    ("frames-text", B + " --frames a:b", 2, ["--frames", "START:END"]),
    ("substeps-zero", B + " --substeps 0", 2, ["--substeps"]),
    ("substeps-many", B + " --substeps 1000", 2, ["--substeps"]),
    ("seed-text", B + " --seed lucky", 2, ["--seed"]),
    ("ignite-two", B + " --ignite 1,2", 2, ["--ignite", "X,Y,Z"]),
    ("ignite-nan", B + " --ignite nan,0,0", 2, ["--ignite", "finite"]),
    ("ignite-inf", B + " --ignite 0,inf,0", 2, ["--ignite", "finite"]),
    ("device-cuda", B + " --device cuda", 2, ["cuda"]),
    ("up-axis", B + " --up-axis X", 2, ["--up-axis"]),
    ("unknown-flag", B + " --bogus", 2, ["--bogus"]),
    ("output-suffix", "bake {in}/ball.obj -o {out}/o.abc", 2, ["o.abc", ".usdc"]),
    ("output-no-folder", "bake {in}/ball.obj -o {out}/no/o.usdc", 2, ["folder does not exist"]),
    ("output-is-folder", "bake {in}/ball.obj -o {in}/folder.usdc", 2, ["folder.usdc", "folder"]),
    ("output-name-too-long", "bake {in}/ball.obj -o {out}/" + "n" * 252 + ".usdc", 2,
     ["257 bytes", "at most 255"]),
    # caches for info
    ("info-missing", "info {in}/nope.usdc", 2, ["nope.usdc", "no such file"]),
    ("info-folder", "info {in}/folder.usdc", 2, ["folder.usdc"]),
    ("info-fifo", "info {in}/fifo.usdc", 2, ["fifo.usdc", "not a file"]),
    ("info-junk", "info {in}/junk.usdc", 2, ["junk.usdc", "not a USD file"]),
    ("info-empty", "info {in}/empty.usdc", 2, ["empty.usdc"]),
    ("info-no-mesh", "info {in}/nomesh.usdc", 2, ["nomesh.usdc", "not a burnbake cache"]),
    ("info-no-points", "info {in}/nopoints.usdc", 2,
     ["nopoints.usdc", "not a complete burnbake cache"]),
    ("info-no-state", "info {in}/nostate.usdc", 2,
     ["nostate.usdc", "not a complete burnbake cache", "burn:state"]),
    ("info-temporary", "info {in}/.t.usdc.4194999.tmp.usdc", 2,
     ["unfinished temporary", "t.usdc", "no longer running", "burnbake clean"]),
    ("clean-missing", "clean {in}/nope", 2, ["nope", "no such file"]),
    # issue 22: the inputs that still crashed or wrote what they should refuse
    ("set-glow-1e300", B + " --set look.glow_intensity=1.0e+300", 2,
     ["--set look.glow_intensity: expected a number in [0, 1e6], got 1e+300"]),
    ("set-ignition-delay-1e300", B + " --set burn.ignition_delay=1.0e+300", 2,
     ["--set burn.ignition_delay: expected a number in [0, 10000], got 1e+300"]),
    ("set-cooldown-1e300", B + " --set burn.cooldown=1.0e+300", 2, ["--set burn.cooldown"]),
    ("preset-empty", B + " --preset {in}/blank.yaml", 2, ["blank.yaml", "says nothing"]),
    ("preset-comments-only", B + " --preset {in}/comments.yaml", 2,
     ["comments.yaml", "says nothing"]),
    ("frames-near-2**63", B + " --frames 9223372036854775806:9223372036854775807", 2,
     ["--frames: expected frames in [-2147483647, 2147483647]"]),
    ("frames-near-minus-2**63", B + " --frames -9223372036854775808:-9223372036854775807", 2,
     ["--frames: expected frames in [-2147483647, 2147483647]"]),
    ("fps-1e308", B + " --fps 1e308", 2, ["--fps: expected frames per second in [1, 1000]"]),
    ("fps-1e-300", B + " --fps 1e-300", 2, ["--fps: expected frames per second in [1, 1000]"]),
    ("output-proc", "bake {in}/ball.obj -q -o /proc/x.usdc", 2,
     ["/proc/x.usdc", "expected a folder that can hold the cache"]),
    ("compare-nan-differs", "compare {in}/twin.usdc {in}/nanpoints.usdc", 1, ["differ"]),
    ("compare-tolerance-nan", "compare {in}/twin.usdc {in}/twin.usdc --tolerance nan", 2,
     ["--tolerance: expected a finite number >= 0, got nan"]),
    ("compare-tolerance-negative", "compare {in}/twin.usdc {in}/twin.usdc --tolerance -1", 2,
     ["--tolerance: expected a finite number >= 0, got -1"]),
    ("info-nan-points", "info {in}/nanpoints.usdc", 2,
     ["nanpoints.usdc", "non-finite points (NaN or inf) at 1 of 2 frames: 2"]),
    ("preview-nan-points", "preview {in}/nanpoints.usdc -q -o {out}/p.#.png", 2,
     ["nanpoints.usdc", "non-finite points (NaN or inf) at 1 of 2 frames: 2"]),
    ("preview-no-state", "preview {in}/nostate.usdc -q -o {out}/p.#.png", 2,
     ["nostate.usdc", "not a complete burnbake cache", "burn:state"]),
    ("info-sublayer-cycle", "info {in}/cycle.usda", 2,
     ["cycle.usda: USD could not compose it: Sublayer hierarchy", "has cycles"]),
    ("info-sublayer-unreadable", "info {in}/lost.usda", 2,
     ["lost.usda: USD could not compose it: Could not load sublayer", "nothere.usda"]),
    ("preview-sublayer-cycle", "preview {in}/cycle.usda -q -o {out}/p.#.png", 2,
     ["cycle.usda: USD could not compose it"]),
    ("batch-report-no-folder", "batch {in}/m.yaml --report {out}/no/such/dir/r.json", 2,
     ["--report: expected a file in an existing folder"]),
    ("batch-junit-no-folder", "batch {in}/m.yaml --junit {out}/no/j.xml", 2,
     ["--junit: expected a file in an existing folder"]),
    ("batch-dry-run-missing-mesh", "batch {in}/lostmesh.yaml --dry-run", 2,
     ["--dry-run: 2 jobs, 1 to bake, 0 up to date, 1 with errors; nothing was baked"]),
]


def _argv(line: str, inp: Path, out: Path) -> list[str]:
    return [a.replace("{in}", str(inp)).replace("{out}", str(out)) for a in line.split()]


def _check(code, stderr, out, before, inp, want_code, fragments):
    lines = stderr.strip().splitlines()
    assert code == want_code, stderr
    assert len(lines) == 1, stderr
    assert lines[0].startswith("burnbake: ") and "Traceback" not in stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert sorted(p.name for p in out.iterdir()) == []  # nothing half-written, no lock left
    assert _snapshot(inp) == before  # inputs untouched


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input(case, inputs, tmp_path):
    _, line, want_code, fragments = case
    before = _snapshot(inputs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = CliRunner().invoke(cli, _argv(line, inputs, tmp_path))
    noisy = [w for w in caught if not issubclass(w.category, DeprecationWarning)]
    assert noisy == [], [str(w.message) for w in noisy]  # a numpy RuntimeWarning, say
    _check(r.exit_code, r.stderr, tmp_path, before, inputs, want_code, fragments)


INSTALLED = ["obj-index-0", "preset-fifo", "fps-inf", "info-temporary", "obj-inf",
             "info-sublayer-cycle", "info-sublayer-unreadable"]


@pytest.mark.parametrize("case", [c for c in CASES if c[0] in INSTALLED], ids=INSTALLED)
def test_bad_input_installed_command(case, inputs, tmp_path):
    """The same through the console script (its entry point, its warnings filter)."""
    exe = shutil.which("burnbake") or str(Path(sys.executable).with_name("burnbake"))
    _, line, want_code, fragments = case
    before = _snapshot(inputs)
    r = subprocess.run([exe, *_argv(line, inputs, tmp_path)], capture_output=True, text=True,
                       timeout=120, env={**os.environ, "PYTHONWARNINGS": "always"})
    _check(r.returncode, r.stderr, tmp_path, before, inputs, want_code, fragments)


ACCEPTED = [
    # (id, command line): inputs that look odd but are right, baked as documented
    ("seed-2**64", B + f" --seed {2**64 + 7}"),
    ("seed-negative", B + " --seed -3"),
    ("ignite-far", B + " --ignite 1e308,1e308,1e308"),
    ("obj-latin1-comment", "bake {in}/latin1.obj -q -o {out}/o.usdc --frames 1:2"),
    ("output-250-bytes", "bake {in}/ball.obj -q -o {out}/" + "n" * 245 + ".usdc --frames 1:2"),
]


@pytest.mark.parametrize("case", ACCEPTED, ids=[c[0] for c in ACCEPTED])
def test_accepted_input(case, inputs, tmp_path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = CliRunner().invoke(cli, _argv(case[1], inputs, tmp_path))
    assert r.exit_code == 0 and r.stderr == "", r.stderr
    assert [w for w in caught if not issubclass(w.category, DeprecationWarning)] == []
    assert [p.suffix for p in tmp_path.iterdir()] == [".usdc"]  # the cache alone


def test_seeds_reduce_modulo_2_64():
    from burnbake.physics.rng import reduce_seed

    assert [reduce_seed(s) for s in (0, 7, -1, 2**63 - 1)] == [0, 7, -1, 2**63 - 1]
    assert reduce_seed(2**63) == -2**63 and reduce_seed(2**64 + 7) == 7
    assert reduce_seed(-1) == reduce_seed(2**64 - 1) and reduce_seed(10**30) < 2**63


# ---- issue 22 ------------------------------------------------------------------------------


def test_a_mesh_name_with_a_newline_is_one_line(inputs, tmp_path):
    name = tmp_path / "two\nlines.obj"
    r = CliRunner().invoke(cli, ["bake", str(name), "-o", str(tmp_path / "o.usdc")])
    assert r.exit_code == 2
    assert r.stderr == (f"burnbake: '{tmp_path}/two\\nlines.obj': file not found; expected a "
                        "path to a mesh file\n")


def test_a_refused_preview_does_not_say_it_compiles(inputs, tmp_path, monkeypatch):
    """A first preview says it compiles its kernels, but only once the cache has passed: a
    cache it refuses gets the refusal alone (it said "compiling …" first, compiling nothing)."""
    import burnbake.preview.api as api

    monkeypatch.setattr(api, "kernels_cached", lambda: False)  # as on a first run
    r = CliRunner().invoke(cli, _argv("preview {in}/nanpoints.usdc -o {out}/p.#.png", inputs,
                                      tmp_path))
    assert r.exit_code == 2
    assert r.stderr.count("\n") == 1 and "non-finite points" in r.stderr, r.stderr


def test_a_frame_with_a_non_finite_value_is_never_written(inputs, tmp_path, monkeypatch):
    """The last guard behind the presets' ranges: should a kernel still overflow, the bake
    fails naming the primvar and the frame, and no cache claims success."""
    from burnbake.outputs.usd.writer import CacheWriter

    write = CacheWriter.write_frame

    def overflow_at_2(self, frame, **arrays):
        if frame == 2:
            arrays["emission"] = arrays["emission"].copy()
            arrays["emission"][7] = np.inf
        return write(self, frame, **arrays)

    monkeypatch.setattr(CacheWriter, "write_frame", overflow_at_2)
    r = CliRunner().invoke(cli, _argv(B, inputs, tmp_path))
    assert r.exit_code == 1
    assert r.stderr == ("burnbake: bake failed: frame 2: /Burn/Mesh.burn:emission holds 3 "
                        "non-finite values (NaN or inf); a cache with them is never written\n")
    assert list(tmp_path.iterdir()) == []


def _numeric_keys(model=None, prefix=()):
    """Every number of the schema a preset sets, dotted (lists of numbers such as colours and
    points excluded: their elements are checked by the same types)."""
    import typing

    from burnbake.inputs.preset.schema import Preset, _is_model, _unwrap

    model = model or Preset
    out = []
    for name, f in model.model_fields.items():
        tp = _unwrap(f.annotation)
        if _is_model(tp) and typing.get_origin(_unwrap_optional(f.annotation)) is not tuple:
            out += _numeric_keys(tp, prefix + (name,))
        elif tp in (int, float):
            out.append(".".join(prefix + (name,)))
    return out


def _unwrap_optional(tp):
    import types
    import typing

    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return next(a for a in typing.get_args(tp) if a is not type(None))
    return tp


# the ball unrefined and small pools: each bake of the corpus takes well under a second
CORPUS_BASE = [("refine.max_edge", "null"), ("particles.fire.count", "64"),
               ("particles.smoke.count", "64")]
CORPUS_VALUES = ["0", "-1", ".nan", ".inf", "-.inf", "1.0e+300", "1.0e-300"]


def _corpus_presets():
    from burnbake.inputs.preset import builtin_presets

    return builtin_presets()


@pytest.mark.parametrize("value", CORPUS_VALUES)
@pytest.mark.parametrize("preset", _corpus_presets())
def test_every_preset_number_at_an_extreme(preset, value, inputs, tmp_path):
    """Issue 22's corpus: every numeric key of every preset at 0, negative, NaN, ±inf, 1e300
    and 1e-300. Each is refused in one line naming the key, or accepted; the accepted ones of
    a (preset, value) bake together (2 frames of a small ball; halved where two of them
    refuse each other), and the cache they write is finite (the writer refuses any frame
    that is not: a bake that exits 0 wrote only finite numbers)."""
    from burnbake.base.errors import InputError
    from burnbake.inputs.preset import load_preset

    keys = _numeric_keys()
    assert len(keys) >= 70  # the issue counted 73
    accepted = []
    for key in keys:
        try:
            load_preset(preset, [f"{key}={value}"])
        except InputError as e:
            assert e.where == f"--set {key}" and "\n" not in str(e), str(e)
            assert "expected" in e.message, str(e)
            continue
        accepted.append(key)
    assert value not in (".nan", ".inf", "-.inf", "1.0e+300") or accepted == []

    def bake_together(group):
        try:
            load_preset(preset, [f"{k}={value}" for k in group])
        except InputError:  # a pair that excludes each other (spread_speed, delta_r): split
            assert len(group) > 1
            half = len(group) // 2
            return bake_together(group[:half]) + bake_together(group[half:])
        argv = _argv(f"bake {{in}}/ball.obj -q -o {{out}}/o.usdc --frames 1:2 --device cpu "
                     f"--preset {preset}", inputs, tmp_path)
        # small and quick unless the group sets these itself (a later --set wins)
        for k, v in CORPUS_BASE:
            argv += ["--set", f"{k}={v}"]
        for k in group:
            argv += ["--set", f"{k}={value}"]
        r = CliRunner().invoke(cli, argv)
        lines = r.stderr.strip().splitlines()
        if r.exit_code == 2:  # refused at bake time (a refinement too fine): one line, a key
            assert len(lines) == 1 and lines[0].startswith("burnbake: "), r.stderr
            if len(group) == 1:
                return [lines[0]]
            refusing = [k for k in group if k in lines[0]]  # the others still bake
            assert refusing, r.stderr
            return [lines[0]] + bake_together([k for k in group if k not in refusing])
        assert r.exit_code == 0, (group, r.stderr)
        (tmp_path / "o.usdc").unlink()
        return []

    refused = bake_together(accepted) if accepted else []
    for line in refused:  # the only bake-time refusal of the corpus: refine.max_edge 1e-300
        assert "refine.max_edge" in line, line


def _bounds(key):
    """(lo, hi, lo_open, hi_open) of a numeric preset key, as its schema type holds it."""
    import typing

    from pydantic import AfterValidator

    from burnbake.inputs.preset.schema import Preset, _unwrap

    model = Preset
    *path, last = key.split(".")
    for part in path:
        model = _unwrap(model.model_fields[part].annotation)
    field = model.model_fields[last]
    todo = [field.annotation, *field.metadata]
    while todo:
        item = todo.pop()
        if isinstance(item, AfterValidator) and hasattr(item.func, "bounds"):
            return item.func.bounds
        todo += typing.get_args(item)
    raise AssertionError(f"{key} has no range")


def _at_bound(key, side):
    """The value of ``key`` at its range's ``side`` ("lower"/"upper"), as --set text: the bound,
    or for an open bound the nearest value the range admits (5e-324 above an open 0)."""
    import math

    lo, hi, lo_open, hi_open = _bounds(key)
    whole = isinstance(lo, int) and isinstance(hi, int)
    if side == "lower":
        value = (lo + 1 if whole else math.nextafter(lo, math.inf)) if lo_open else lo
    else:
        value = (hi - 1 if whole else math.nextafter(hi, -math.inf)) if hi_open else hi
    return repr(int(value) if whole else float(value))


def _numbers_are_finite(path):
    """How many numbers the cache holds, every attribute of every prim at every time sample
    read back with USD; fails naming the first one that is NaN or inf."""
    from pxr import Usd

    stage = Usd.Stage.Open(str(path))
    count = 0
    for prim in stage.Traverse():
        for attr in prim.GetAttributes():
            for time in attr.GetTimeSamples() or [Usd.TimeCode.Default()]:
                value = attr.Get(time)
                if value is None or isinstance(value, (str, bool)):
                    continue
                try:
                    numbers = np.asarray(value, dtype=np.float64)
                except (TypeError, ValueError):  # tokens, asset paths
                    continue
                assert np.isfinite(numbers).all(), (str(attr.GetPath()), time)
                count += numbers.size
    return count


def _named(error, group):
    """The key of ``group`` a one-line refusal is about: one its message names beside the key
    it is reported at (the other of an exclusive pair, the key a cross-check compares), else
    that key."""
    text = str(error)
    named = [k for k in group if f"{k}:" not in text and f"{k} " in f"{error.message} "]
    (key,) = named[:1] or [k for k in group if text.split(": ")[0].endswith(k)
                           or f"{k}:" in text]
    return key


@pytest.mark.parametrize("side", ["lower", "upper"])
def test_every_preset_number_at_its_range_bounds_bakes_finite(side, inputs, tmp_path):
    """The claim behind the ranges: every numeric key at its own lower (then upper) bound, all
    of them in one bake of 3 frames of a small ball (split only where the preset or the bake
    refuses a key in one line naming it: an exclusive pair, a cross-check, a refinement too
    fine), writes a cache whose every number, read back with USD, is finite."""
    from burnbake.base.errors import InputError
    from burnbake.inputs.preset import load_preset
    from burnbake.run.bake import bake

    keys = _numeric_keys()
    baked, refused = [], {}

    def bake_group(group, values=None):
        values = values or {k: _at_bound(k, side) for k in group}
        sets = [f"{k}={values[k]}" for k in group]
        try:
            load_preset("wood", sets)
            out = tmp_path / f"{side}{len(baked)}.usdc"
            bake(inputs / "ball.obj", output=out, frames="1:3", overrides=sets, threads=1,
                 quiet=True, device="cpu")
        except InputError as e:
            if len(group) == 1:
                refused[group[0]] = str(e)
                return 0
            key = _named(e, group)  # apart: the rest together, then the key alone
            return bake_group([k for k in group if k != key]) + bake_group([key])
        baked.append(group)
        return _numbers_are_finite(out)

    numbers = bake_group(keys)
    assert sorted([k for group in baked for k in group] + list(refused)) == sorted(keys)
    assert len(baked) <= 4 and numbers > 100_000
    if side == "lower":  # 5e-324 D between refined vertices: past the triangle cap
        assert list(refused) == ["refine.max_edge"], refused
        assert "would refine ball.obj past" in refused["refine.max_edge"]
    else:  # 1e6 needs heat_index >= 2e6, past its own range: its largest with heat_index's
        assert list(refused) == ["heat.irregularity.amplitude"], refused
        assert "expected heat_index >= 2 * heat.irregularity.amplitude" in str(refused)
        pair = ["heat.heat_index", "heat.irregularity.amplitude"]
        assert bake_group(pair, dict(zip(pair, ["1e6", "5e5"]))) > 10_000
        assert len(baked) <= 5
