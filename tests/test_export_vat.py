"""burnbake export --to vat: a NumPy decoder of the folder gives the cache back; the carriers
pass the Khronos glTF-Validator; bad input is one line; the folder is whole or absent."""

import json
import math
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from burnbake.base.errors import InputError
from burnbake.run.export import export
from burnbake.outputs.usd.reader import CacheReader
from burnbake.run.bake import bake
from conftest import bake_ball, have_alembic

# the whole ball catches in 8 frames and burns out fast: flames, smoke and removed blocks
# within 12 frames
FAST = ["heat.spread_speed=2.0", "burn.burn_time=0.3", "burn.ignition_delay=0.0",
        "refine.max_edge=null"]
# short flames hand off to smoke within a few frames; small pools keep the textures small
PARTICLES = ["particles.fire.lifetime=0.1", "particles.fire.count=400",
             "particles.smoke.count=300", "particles.smoke.lifetime=2.0"]
NODE_DIR = pathlib.Path(__file__).parent / "node"
# decode tolerances, times the cache's diagonal D: the bounds per precision
POINT_TOL = {"half": 1e-3, "float": 1e-6, "png16": 2e-5}


# --- the decoder: written from docs/vat.md alone ---------------------------------------------

def read_image(path) -> np.ndarray:
    """(H, W, 4) float64 as a shader samples it: EXR as stored, 16-bit PNG / 65535."""
    import OpenImageIO as oiio

    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # RGB as stored: the channels are data
    image = oiio.ImageInput.open(str(path), config)
    png = str(path).endswith(".png")
    pixels = np.asarray(image.read_image(oiio.UINT16 if png else oiio.FLOAT), np.float64)
    image.close()
    return pixels / 65535.0 if png else pixels


def texels(entry: dict, image: np.ndarray, f: int, count: int) -> np.ndarray:
    """(count, 4): items 0..count-1 at frame index f by the lookup rule."""
    w, r = entry["width"], entry["rows_per_frame"]
    i = np.arange(count)
    return image[f * r + i // w, i % w]


def oct_decode(e):
    x, y = e[:, 0], e[:, 1]
    z = 1.0 - np.abs(x) - np.abs(y)
    fx = np.where(z < 0, (1.0 - np.abs(y)) * np.sign(x + (x == 0)), x)
    fy = np.where(z < 0, (1.0 - np.abs(x)) * np.sign(y + (y == 0)), y)
    v = np.stack([fx, fy, z], 1)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def decode(folder) -> dict:
    """{"meta", "mesh": per frame dicts of points, normals, albedo, emission; "fire"/"smoke":
    per frame (centre, size)} of a VAT folder."""
    folder = pathlib.Path(folder)
    (meta_path,) = folder.glob("*.json")
    meta = json.loads(meta_path.read_text())
    out = {"meta": meta}
    if "mesh" in meta:
        m = meta["mesh"]
        lo, hi = np.array(m["bounds_min"]), np.array(m["bounds_max"])
        ext = np.where(hi > lo, hi - lo, 1.0)
        images = {k: read_image(folder / v) for k, v in m["textures"].items()}
        out["mesh"] = []
        for f in range(meta["frame_count"]):
            t = {k: texels(m, img, f, m["vertex_count"]) for k, img in images.items()}
            out["mesh"].append({
                "points": lo + t["position"][:, :3] * ext,
                "normals": oct_decode(t["normal"][:, :2] * 2 - 1),
                "albedo": t["albedo"][:, :3],
                "emission": t["emission"][:, :3] * m["emission_scale"]})
    for layer in ("fire", "smoke"):
        if layer not in meta:
            continue
        e = meta[layer]
        lo, hi = np.array(e["bounds_min"]), np.array(e["bounds_max"])
        ext = np.where(hi > lo, hi - lo, 1.0)
        pos = read_image(folder / e["textures"]["position"])
        col = read_image(folder / e["textures"]["color"])
        out[layer] = []
        for f in range(meta["frame_count"]):
            p = texels(e, pos, f, e["slot_count"])
            c = texels(e, col, f, e["slot_count"])
            out[layer].append({"centre": lo + p[:, :3] * ext, "size": p[:, 3] * e["size_max"],
                               "color": c[:, :3] * e["emission_scale"], "alpha": c[:, 3]})
    return out


# --- fixtures --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """An icosphere's 12 frames with uv seams, flames, smoke and removed blocks (constant
    topology)."""
    return bake_ball(tmp_path_factory.mktemp("vat"), subdivisions=2, frames="1:12", uv=True,
                     overrides=FAST + PARTICLES)


def cache_frame(reader, frame):
    m = reader.mesh_frame(frame)
    pv = m["primvars"]
    return {"points": m["points"].astype(np.float64), "normals": m["normals"].astype(np.float64),
            "albedo": pv["displayColor"][0], "emission": pv["burn:emission"][0]}


def diagonal(reader) -> float:
    return float(reader.metadata["diagonal"])


# --- layout arithmetic -----------------------------------------------------------------------

def test_grid_wraps_vertices_onto_rows_and_texcoords_hit_texel_centres():
    from burnbake.outputs.vat.layout import Grid

    g = Grid(items=10, frames=3, max_width=4)
    assert (g.width, g.rows_per_frame, g.height) == (4, 3, 9)
    uv = g.texcoord()
    np.testing.assert_allclose(uv[5], [(1 + 0.5) / 4, (1 + 0.5) / 9])
    planes = g.planes(np.float32, lambda f: np.arange(10, dtype=np.float32)[:, None] + 100 * f)
    image = planes[0]
    # item 9 at frame 2: column 1, row 2*3 + 2; padding texels stay 0
    assert image[8, 1] == 209 and image[8, 2] == 0 and image[2, 1] == 9
    assert Grid(items=3, frames=2, max_width=4096).width == 3


def test_uv_seams_split_carrier_vertices():
    from burnbake.outputs.vat.carriers import split_uv_seams

    # two triangles sharing the edge 1-2; vertex 2 has another uv in the second (a seam)
    triangles = np.array([[0, 1, 2], [2, 1, 3]])
    corner_uv = np.array([[[0, 0], [1, 0], [0, 1]], [[0.5, 1], [1, 0], [1, 1]]], np.float32)
    source, uv, tris = split_uv_seams(triangles, corner_uv)
    assert len(source) == 5 and sorted(source.tolist()) == [0, 1, 2, 2, 3]
    np.testing.assert_array_equal(source[tris], triangles)  # each corner keeps its vertex
    np.testing.assert_array_equal(uv[tris], corner_uv)  # and its uv


def test_octahedral_normals_round_trip():
    from burnbake.outputs.vat.layout import oct_encode

    rng = np.random.default_rng(1)
    n = rng.normal(size=(2000, 3))
    n = np.concatenate([n, np.eye(3), -np.eye(3)])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e = oct_encode(n)
    assert np.abs(e).max() <= 1.0
    np.testing.assert_allclose(oct_decode(e.astype(np.float64)), n, atol=1e-6)


# --- decoding the export gives the cache back ------------------------------------------------

@pytest.mark.parametrize("precision", ["half", "float", "png16"])
def test_every_frame_decodes_to_the_cache(cache, tmp_path, precision):
    out = tmp_path / "ball.vat"
    # a narrow texture: the vertices wrap onto several rows a frame
    report = export(cache, to="vat", output=out, precision=precision, max_width=128)
    reader = CacheReader(cache)
    d = diagonal(reader)
    got = decode(out)
    meta = got["meta"]
    assert meta["frames"] == reader.frames == report.frames
    assert meta["mesh"]["rows_per_frame"] > 1 and meta["mesh"]["width"] == 128
    suffix = ".png" if precision == "png16" else ".exr"
    assert all(name.endswith(suffix) for name in meta["mesh"]["textures"].values())
    half = 2.0 ** -11  # half precision's relative step
    for f, frame in enumerate(reader.frames):
        want = cache_frame(reader, frame)
        g = got["mesh"][f]
        error = np.linalg.norm(g["points"] - want["points"], axis=1).max() / d
        assert error <= POINT_TOL[precision], (frame, error)
        cos = (g["normals"] * want["normals"]).sum(1)
        assert cos.min() > math.cos(math.radians(0.5 if precision == "half" else 0.05))
        # albedo and emission within half precision (png16: its quantum of the emission scale)
        quantum = meta["mesh"]["emission_scale"] / 65535 if precision == "png16" else 2.0 ** -24
        np.testing.assert_allclose(g["albedo"], want["albedo"], rtol=half, atol=2 ** -16)
        np.testing.assert_allclose(g["emission"], want["emission"], rtol=half, atol=quantum)
    assert report.bytes == sum(pathlib.Path(p).stat().st_size for p in report.files)
    assert got["mesh"][-1]["emission"].max() > 0  # something glows by the last frame


def quaternion_matrix(q):
    """(n, 3, 3) rotation matrices of (n, 4) unit quaternions (i, j, k, real)."""
    x, y, z, w = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1)], 1)


@pytest.mark.parametrize("precision", ["half", "float", "png16"])
def test_particles_decode_live_slots_and_dead_ones_are_zero(cache, tmp_path, precision):
    out = tmp_path / "p.vat"
    export(cache, to="vat", output=out, layers="fire,smoke", precision=precision)
    got = decode(out)
    assert "mesh" not in got["meta"] and not (out / "ball.glb").exists()
    reader = CacheReader(cache)
    d = diagonal(reader)
    tol = {"half": 2e-3, "float": 1e-6, "png16": 4e-5}[precision]
    seen = {"fire": 0, "smoke": 0}
    for layer, name in (("fire", "Fire"), ("smoke", "Smoke")):
        for f, frame in enumerate(reader.frames):
            inst = reader.instancer_frame(name, frame)
            n = len(inst["positions"])
            box = inst["bounds"][inst["proto_indices"]]
            s = inst.get("scales", np.ones((n, 3))).astype(np.float64)
            q = inst.get("orientations", np.tile([0.0, 0, 0, 1], (n, 1))).astype(np.float64)
            size = ((box[:, 1] - box[:, 0]) * np.abs(s)).max(1)  # the longest full axis
            # a hidden instance, or one of size 0 (a flame at birth), draws nothing: dead
            live = ~np.isin(inst["ids"], inst["invisible_ids"]) & (size > 0)
            g = got[layer][f]
            assert len(g["size"]) == got["meta"][layer]["slot_count"] >= n
            assert (g["size"][:n][~live] == 0).all() and (g["size"][n:] == 0).all()
            assert (g["centre"][:n][~live] == got["meta"][layer]["bounds_min"]).all()
            if not live.any():
                continue
            seen[layer] += int(live.sum())
            offset = 0.5 * (box[:, 0] + box[:, 1]) * s
            centre = (inst["positions"] + np.einsum("nij,nj->ni", quaternion_matrix(q), offset))[live]
            size = size[live]
            assert np.linalg.norm(g["centre"][:n][live] - centre, axis=1).max() <= tol * d
            # png16: a quantum of size_max (sizes) and of the emission scale or 1 (colours)
            quantum = 1 / 65535 if precision == "png16" else 1e-7
            entry = got["meta"][layer]
            np.testing.assert_allclose(g["size"][:n][live], size, rtol=tol,
                                       atol=quantum * entry["size_max"])
            assert (g["size"][:n][live] > 0).all()
            if layer == "smoke":
                np.testing.assert_allclose(g["alpha"][:n][live], inst["burn:opacity"][0][live],
                                           rtol=2 ** -10, atol=max(quantum, 1e-6))
                np.testing.assert_allclose(g["color"][:n][live], inst["displayColor"][0][live],
                                           rtol=2 ** -10, atol=max(quantum, 1e-6))
            else:
                np.testing.assert_allclose(g["color"][:n][live], inst["burn:emission"][0][live],
                                           rtol=2 ** -10,
                                           atol=max(quantum * entry["emission_scale"], 1e-6))
    assert seen["fire"] > 0 and seen["smoke"] > 0  # both pools had live slots to check


# --- the carriers ----------------------------------------------------------------------------

def validate(paths) -> list[dict]:
    """The Khronos glTF-Validator's reports of ``paths`` (tests/node, npm ci)."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed (the Khronos glTF-Validator runs on it)")
    if not (NODE_DIR / "node_modules" / "gltf-validator").is_dir():
        pytest.skip("gltf-validator is not installed: (cd tests/node && npm ci)")
    done = subprocess.run([node, str(NODE_DIR / "validate.js"), *map(str, paths)],
                          capture_output=True, text=True, timeout=120, check=True)
    return json.loads(done.stdout)


def read_glb(path) -> tuple[dict, bytes]:
    import struct

    data = pathlib.Path(path).read_bytes()
    magic, version, total = struct.unpack_from("<III", data)
    assert (magic, version, total) == (0x46546C67, 2, len(data))
    n = struct.unpack_from("<I", data, 12)[0]
    gltf = json.loads(data[20:20 + n])
    return gltf, data[28 + n:]


def accessor(gltf, blob, index) -> np.ndarray:
    acc = gltf["accessors"][index]
    view = gltf["bufferViews"][acc["bufferView"]]
    dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[acc["type"]]
    a = np.frombuffer(blob, dtype, acc["count"] * width, view["byteOffset"])
    return a.reshape(acc["count"], width) if width > 1 else a


def test_carriers_pass_the_validator_and_point_at_their_texels(cache, tmp_path):
    out = tmp_path / "ball.vat"
    export(cache, to="vat", output=out, max_width=100)
    carriers = [out / "ball.glb", out / "ball_fire.glb", out / "ball_smoke.glb"]
    for report in validate(carriers):
        assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]
        assert report["issues"]["numWarnings"] == 0, report["issues"]["messages"]
    got = decode(out)
    meta = got["meta"]
    gltf, blob = read_glb(out / "ball.glb")
    attributes = gltf["meshes"][0]["primitives"][0]["attributes"]
    position = accessor(gltf, blob, attributes["POSITION"])
    texel = accessor(gltf, blob, attributes["TEXCOORD_1"])
    m = meta["mesh"]
    column = np.floor(texel[:, 0] * m["width"]).astype(int)
    row = np.floor(texel[:, 1] * m["height"]).astype(int)
    assert row.max() < m["rows_per_frame"]  # frame 0's rows
    vertex = row * m["width"] + column
    # each carrier vertex's texel holds its own rest position (the frame-0 decode)
    d = diagonal(CacheReader(cache))
    error = np.linalg.norm(got["mesh"][0]["points"][vertex] - position, axis=1).max()
    assert error <= 1e-3 * d
    np.testing.assert_allclose(texel[:, 0] * m["width"] % 1, 0.5, atol=1e-4)  # texel centres
    # TEXCOORD_0 is the cache's uv: each triangle corner's (vertex, st) pair is a carrier vertex
    assert m["carrier_uv"] == "cache st"
    uv = accessor(gltf, blob, attributes["TEXCOORD_0"])
    tris = accessor(gltf, blob, gltf["meshes"][0]["primitives"][0]["indices"]).reshape(-1, 3)
    first = CacheReader(cache).mesh_frame(1)
    st = first["primvars"]["st"][0].reshape(-1, 3, 2)
    np.testing.assert_array_equal(uv[tris], st)
    np.testing.assert_array_equal(vertex[tris], first["indices"].reshape(-1, 3))
    # the sprite carrier: 4 corners per slot, TEXCOORD_1 the slot's texel
    gltf, blob = read_glb(out / "ball_fire.glb")
    attributes = gltf["meshes"][0]["primitives"][0]["attributes"]
    corner = accessor(gltf, blob, attributes["TEXCOORD_0"])
    slot_uv = accessor(gltf, blob, attributes["TEXCOORD_1"])
    slots = meta["fire"]["slot_count"]
    assert len(corner) == 4 * slots and set(map(tuple, corner[:4])) == {(0, 0), (1, 0), (1, 1), (0, 1)}
    w = meta["fire"]["width"]
    slot = (np.floor(slot_uv[:, 1] * meta["fire"]["height"]) * w
            + np.floor(slot_uv[:, 0] * w)).astype(int)
    assert (slot == np.repeat(np.arange(slots), 4)).all()


# --- bad input, whole or nothing ----------------------------------------------------------------

def test_a_varying_topology_cache_is_refused_in_one_line(tmp_path):
    mesh = tmp_path / "ball.ply"
    trimesh.creation.icosphere(1).export(mesh)
    out = tmp_path / "v.usdc"
    bake(mesh, output=out, frames="1:2", quiet=True,
         overrides=FAST + ["structure.topology=varying", "structure.blocks=[2,2,2]"])
    with pytest.raises(InputError, match="structure.topology: constant") as e:
        export(out, to="vat", output=tmp_path / "v.vat")
    assert "\n" not in str(e.value)
    assert not list(tmp_path.glob("*.vat")) and not list(tmp_path.glob(".*tmp"))


def run_cli(*args):
    # the interpreter running the tests (its venv's burnbake), whether or not it is on PATH
    return subprocess.run([sys.executable, "-m", "burnbake", *map(str, args)],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "BURNBAKE_DEBUG": ""})


@pytest.mark.parametrize("args, names", [
    (["missing.usdc", "--to", "vat"], "missing.usdc: no such file"),
    (["CACHE", "--to", "vat", "--frames", "3:99"], "--frames: frame 13 is not in the cache"),
    (["CACHE", "--to", "vat", "--frames", "x"], "--frames: expected START:END"),
    (["CACHE", "--to", "vat", "--max-width", "0"], "--max-width: expected an integer"),
    (["CACHE", "--to", "vat", "--layers", "mesh,sparks"], "--layers: expected a comma-separated"),
    (["CACHE", "--to", "gif"], "'--to'"),
    (["CACHE", "--to", "vat", "--precision", "int8"], "'--precision'"),
])
def test_bad_input_is_one_line_and_writes_nothing(cache, tmp_path, args, names):
    args = [str(cache) if a == "CACHE" else a for a in args]
    done = run_cli("export", *args, "--output", tmp_path / "out.vat")
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("burnbake: ") and names in lines[0], lines
    assert list(tmp_path.iterdir()) == []


def test_alembic_dispatch(cache, tmp_path):
    done = run_cli("export", cache, "--to", "abc", "--output", tmp_path / "x.abc", "--json",
                   "--frames", "1:12x3", "--layers", "mesh,fire")
    if not have_alembic():
        assert done.returncode == 2
        assert done.stderr.strip() == ('burnbake: --to abc: needs the alembic extra '
                                       '(pip install "burnbake[alembic]")')
        return
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["to"] == "abc" and report["frames"] == [1, 4, 7, 10] and report["precision"] is None
    assert report["files"] == [str(tmp_path / "x.abc")]
    assert report["bytes"] == (tmp_path / "x.abc").stat().st_size > 0


def test_output_paths_that_cannot_be_used(cache, tmp_path):
    (tmp_path / "file").write_text("x")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "keep.txt").write_text("mine")
    for output, expect in ((tmp_path / "file", "an existing file"),
                           (tmp_path / "other", "a folder with other files"),
                           (tmp_path / "no" / "such" / "x.vat", "does not exist")):
        with pytest.raises(InputError, match=expect):
            export(cache, to="vat", output=output)
    assert (tmp_path / "other" / "keep.txt").read_text() == "mine"


def test_a_failed_export_leaves_nothing_and_keeps_the_previous_one(cache, tmp_path, monkeypatch):
    import burnbake.outputs.vat.images as images

    out = tmp_path / "ball.vat"
    export(cache, to="vat", output=out, frames="1:4", layers="mesh")
    def contents(folder):  # every file under the folder (shaders/ too, with the engine module)
        return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*")
                if p.is_file()}

    before = contents(out)
    calls = []

    def failing(path, data, precision):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(path, data, precision)

    real = images.write_texture
    monkeypatch.setattr(images, "write_texture", failing)
    with pytest.raises(OSError):
        export(cache, to="vat", output=out, frames="1:12")
    assert contents(out) == before  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ball.vat"]  # no temporary left
    monkeypatch.undo()
    # a new export replaces the old one whole
    report = export(cache, to="vat", output=out, frames="1:12x2")
    assert decode(out)["meta"]["frames"] == [1, 3, 5, 7, 9, 11] == report.frames
    assert decode(out)["meta"]["fps"] == 12.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ball.vat"]


def test_the_engine_files_are_written_last_from_the_arrays_as_stored(cache, tmp_path,
                                                                     monkeypatch):
    import sys
    import types

    seen = {}

    def write_engine_files(folder, name, meta, textures=None):
        # called inside the temporary folder, everything else already there
        seen["folder"], seen["files"] = folder, sorted(p.name for p in folder.iterdir())
        seen["textures"] = {k: read_image(folder / k) for k in textures}
        seen["given"] = {k: np.asarray(v, np.float64) for k, v in textures.items()}
        (folder / f"{name}.html").write_text("<html></html>")
        return [folder / f"{name}.html"]

    monkeypatch.setitem(sys.modules, "burnbake.outputs.vat.engine",
                        types.SimpleNamespace(write_engine_files=write_engine_files))
    for precision in ("half", "png16"):
        out = tmp_path / f"{precision}.vat"
        report = export(cache, to="vat", output=out, precision=precision, max_width=200)
        assert seen["folder"].name.startswith(f".{out.name}.") and not seen["folder"].exists()
        assert "ball.json" in seen["files"] and "ball.glb" in seen["files"]
        assert len(seen["given"]) == 8  # 4 mesh + 2 fire + 2 smoke textures
        for k, image in seen["given"].items():
            np.testing.assert_allclose(image, seen["textures"][k], rtol=0, atol=1e-7, err_msg=k)
        assert report.page_bytes == len("<html></html>") and (out / "ball.html").exists()
        assert report.ratio == (report.bytes - report.page_bytes) / report.cache_bytes


@pytest.mark.parametrize("layers", ["mesh,fire,smoke", "smoke", "mesh"])
def test_the_camera_is_the_previews(cache, tmp_path, layers):
    # the exporter frames from the bounds it already read; the preview reads every frame again
    from burnbake.run.export import preview_camera

    export(cache, to="vat", output=tmp_path / "c.vat", layers=layers)
    got = decode(tmp_path / "c.vat")["meta"]["camera"]
    want = preview_camera(CacheReader(cache), tuple(layers.split(",")))
    for key in ("position", "target", "up"):
        np.testing.assert_allclose(got[key], want[key], rtol=1e-6, atol=1e-7, err_msg=key)
    assert got["vertical_fov_degrees"] == want["vertical_fov_degrees"]


def test_cli_json_report(cache, tmp_path):
    done = run_cli("export", cache, "--to", "vat", "--output", tmp_path / "b.vat", "--json",
                   "--frames", "1:12x4", "--precision", "png16")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["frames"] == [1, 5, 9] and report["to"] == "vat"
    assert report["bytes"] == sum(p.stat().st_size for p in (tmp_path / "b.vat").rglob("*")
                                  if p.is_file())
    assert 0 < report["ratio"] < 10 and report["cache_bytes"] == cache.stat().st_size
    assert done.stderr.count("\n") >= 1 and "wrote" not in done.stderr


# --- the batch manifest's exports -------------------------------------------------------------

def test_a_batch_exports_after_the_bake_and_skips_what_is_up_to_date(tmp_path):
    import xml.etree.ElementTree as ET

    from burnbake.run.batch import run_batch

    trimesh.creation.icosphere(1).export(tmp_path / "ball.obj")
    trimesh.creation.box().export(tmp_path / "box.ply")
    manifest = tmp_path / "assets.yaml"
    manifest.write_text(
        'defaults: {frames: "1:3", exports: [vat], overrides: {heat.spread_speed: 1.0}}\n'
        "jobs:\n"
        "  - {name: ball, mesh: ball.obj, output: out/ball.usdc}\n"
        "  - {name: box, mesh: box.ply, output: out/box.usdc, exports: []}\n")
    report = run_batch(manifest, jobs=1, threads=1, report=tmp_path / "r.json",
                       junit=tmp_path / "j.xml")
    assert report.exit_code == 0
    ball, box = report.jobs
    assert [(e.to, e.status) for e in ball.exports] == [("vat", "ok")] and box.exports == []
    vat = tmp_path / "out" / "ball.vat"
    got = decode(vat)
    assert got["meta"]["frames"] == [1, 2, 3]
    assert got["meta"]["inputs_hash"] == ball.key
    assert not (tmp_path / "out" / "box.vat").exists()
    saved = json.loads((tmp_path / "r.json").read_text())
    assert saved["jobs"][0]["exports"][0]["bytes"] == ball.exports[0].bytes > 0
    assert saved["export_counts"] == {"ok": 1, "skipped": 0, "failed": 0}
    cases = ET.parse(tmp_path / "j.xml").getroot().iter("testcase")
    assert "ball (vat)" in [c.get("name") for c in cases]
    stamp = (vat / "ball.json").stat().st_mtime_ns
    # a second run: the bake and its export are up to date
    again = run_batch(manifest, jobs=1, threads=1)
    assert [j.status for j in again.jobs] == ["skipped", "skipped"]
    assert again.jobs[0].exports[0].status == "skipped"
    assert (vat / "ball.json").stat().st_mtime_ns == stamp
    assert "exports: 0 written, 1 up to date, 0 failed" in again.summary()
    # with abc too: the Alembic file beside the cache (or, without the extra, that export
    # alone fails: exit 1)
    manifest.write_text(manifest.read_text().replace("exports: [vat]", "exports: [vat, abc]"))
    third = run_batch(manifest, jobs=1, threads=1)
    if have_alembic():
        assert [e.status for e in third.jobs[0].exports] == ["skipped", "ok"]
        assert (tmp_path / "out" / "ball.abc").stat().st_size == third.jobs[0].exports[1].bytes
        assert third.exit_code == 0
    else:
        assert [e.status for e in third.jobs[0].exports] == ["skipped", "failed"]
        assert "alembic extra" in third.jobs[0].exports[1].error and third.exit_code == 1


def test_a_bad_exports_key_is_one_line(tmp_path):
    from burnbake.run.batch import load_manifest

    manifest = tmp_path / "m.yaml"
    manifest.write_text("jobs:\n  - {mesh: a.obj, output: a.usdc, exports: [vat, gif]}\n")
    with pytest.raises(InputError, match=r"jobs\[0\]: exports: expected a list of vat and abc"):
        load_manifest(manifest)


# --- the real models ---------------------------------------------------------------------------

@pytest.mark.parametrize("model", ["rabbit.obj", "crate.obj", "Duck.glb", "CesiumMilkTruck.glb"])
def test_the_shared_models_export_and_decode(request, tmp_path, model):
    # the crate ships in examples/; the others in tests/data
    source = (pathlib.Path(__file__).parent.parent / "examples" / model if model == "crate.obj"
              else request.getfixturevalue("models_dir") / model)
    cache = tmp_path / f"{source.stem}.usdc"
    bake(source, output=cache, frames="1:3", overrides=FAST, quiet=True)
    out = tmp_path / f"{source.stem}.vat"
    export(cache, to="vat", output=out)
    reader = CacheReader(cache)
    got = decode(out)
    for f, frame in enumerate(reader.frames):
        want = reader.mesh_frame(frame)["points"]
        error = np.linalg.norm(got["mesh"][f]["points"] - want, axis=1).max()
        assert error <= 1e-3 * diagonal(reader), (frame, error)
    (report,) = validate([out / f"{source.stem}.glb"])
    assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]


def test_a_points_only_cache_keeps_each_particle_in_its_slot(tmp_path):
    # particles.schema: points writes only the live particles: each id gets a slot it keeps
    mesh = tmp_path / "ball.ply"
    trimesh.creation.icosphere(2).export(mesh)
    cache = tmp_path / "pts.usdc"
    bake(mesh, output=cache, frames="1:12", quiet=True,
         overrides=FAST + PARTICLES + ["particles.schema=points"])
    reader = CacheReader(cache)
    assert reader.instancers == [] and reader.pools == ["Fire", "Smoke"]
    out = tmp_path / "pts.vat"
    export(cache, to="vat", output=out, layers="fire", precision="float")
    got = decode(out)["fire"]
    d = diagonal(reader)
    slot_of = {}
    for f, frame in enumerate(reader.frames):
        pts = reader.pool_frame("Fire", frame)
        widths = pts["scales"][:, 0]
        live = widths > 0
        g = got[f]
        assert int((g["size"] > 0).sum()) == int(live.sum())
        for pid, p, w in zip(pts["ids"][live], pts["positions"][live], widths[live]):
            # a unit-sphere prototype scaled by its width: the sprite is the width across
            slot = np.flatnonzero(np.linalg.norm(g["centre"] - p, axis=1) <= 1e-5 * d)
            slot = [s for s in slot if abs(g["size"][s] - w) <= 1e-5 * w]
            assert len(slot) >= 1
            if pid in slot_of:  # an id keeps its slot while it lives
                assert slot_of[pid] in slot
            else:
                slot_of[pid] = slot[0]
    assert len(slot_of) > 0
