"""The web player (NAME.html of `burnbake export --to vat`) in a real browser: headless
Chromium, WebGL 2 on its software rasteriser (SwiftShader), driven by playwright-core
(tests/browser). A still at #frame=N must cover what `burnbake preview` of the same frame and
camera covers (intersection over union of the mesh masks >= 0.9), at frames before, during and
after the crate falls apart, so a decoder that ignored the animation would fail."""

import json
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from burnbake.preview import preview
from burnbake.run.bake import bake

REPO = pathlib.Path(__file__).resolve().parent.parent
BROWSER_DIR = REPO / "tests" / "browser"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
NODE = shutil.which("node")
if CHROMIUM is None:
    pytest.skip("chromium is absent (Debian: apt-get install chromium)", allow_module_level=True)
if NODE is None or not (BROWSER_DIR / "node_modules" / "playwright-core").is_dir():
    pytest.skip("playwright-core is not installed (cd tests/browser && npm ci)",
                allow_module_level=True)

# a burn fast enough that blocks are removed by frame 6 and the pieces fall by frame 14
FAST = ["burn.burn_time=0.15", "heat.spread_speed=3", "burn.ignition_delay=0",
        "refine.max_edge=null", "particles.fire.count=300", "particles.smoke.count=200",
        "particles.fire.lifetime=0.1", "particles.smoke.lifetime=0.15",
        "particles.smoke.smolder_rate=20"]
FRAMES = (1, 8, 14)  # whole, burning (slats bent and collapsing), fallen apart
SIZE = 512  # the JSON's camera is the preview's at a 512x512 square
MIN_IOU = 0.9


def export(cache, output, layers, precision="half") -> pathlib.Path:
    result = subprocess.run([sys.executable, "-m", "burnbake", "export", str(cache), "--to", "vat",
                             "--output", str(output), "--layers", layers, "--precision", precision,
                             "--quiet"],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return output / f"{cache.stem}.html"


def shoot(jobs, tmp) -> list[dict]:
    """Run tests/browser/shot.js over jobs [{url, out, width, height, interact?}]."""
    jobs_path = tmp / "jobs.json"
    jobs_path.write_text(json.dumps(jobs))
    result = subprocess.run([NODE, str(BROWSER_DIR / "shot.js"), CHROMIUM, str(jobs_path)],
                            capture_output=True, text=True, timeout=600, cwd=BROWSER_DIR)
    assert result.returncode == 0, result.stdout + result.stderr
    return [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]


def still_url(page: pathlib.Path, frame: int) -> str:
    return f"{page.as_uri()}#frame={frame}&size={SIZE}x{SIZE}&aa=0"


def preview_mask(path) -> np.ndarray:
    """(H, W) bool: the preview EXR's alpha (coverage of the mesh) over one half."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    pixels = np.asarray(inp.read_image("float"))
    inp.close()
    return pixels[:, :, 3] > 0.5


def screenshot(path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB")).astype(np.int16)


def drawn_mask(rgb: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels not of the background (the commonest colour: the page clears to
    one flat colour)."""
    colours, counts = np.unique(rgb.reshape(-1, 3), axis=0, return_counts=True)
    return np.abs(rgb - colours[counts.argmax()]).max(axis=2) > 2


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum()) / max(1, int((a | b).sum()))


@pytest.fixture(scope="module")
def crate(tmp_path_factory):
    """The crate's fast burn (16 frames), its VAT pages (mesh only; all layers) and the
    preview of FRAMES with the export's camera (turns 0: azimuth 0 at every frame)."""
    tmp = tmp_path_factory.mktemp("player")
    cache = tmp / "crate.usdc"
    bake(REPO / "examples" / "crate.obj", output=cache, frames="1:16", overrides=FAST)
    mesh_page = export(cache, tmp / "mesh_vat", "mesh")
    full_page = export(cache, tmp / "full_vat", "mesh,fire,smoke")
    png_page = export(cache, tmp / "png16_vat", "mesh", precision="png16")
    preview(cache, output=str(tmp / "preview" / "crate.####.exr"),
            frames=",".join(map(str, FRAMES)), size=f"{SIZE}x{SIZE}", turns=0.0,
            layers="mesh", ground=False)
    return {"tmp": tmp, "mesh_page": mesh_page, "full_page": full_page, "png_page": png_page,
            "preview": {f: tmp / "preview" / f"crate.{f:04d}.exr" for f in FRAMES}}


@pytest.fixture(scope="module")
def stills(crate):
    """The player's stills: the mesh-only page at FRAMES, the full page at the middle frame."""
    tmp = crate["tmp"]
    jobs = [{"url": still_url(crate["mesh_page"], f), "out": str(tmp / f"mesh.{f:04d}.png"),
             "width": SIZE, "height": SIZE} for f in FRAMES]
    jobs.append({"url": still_url(crate["full_page"], FRAMES[1]), "out": str(tmp / "full.png"),
                 "width": SIZE, "height": SIZE})
    # the page alone, away from the files it was made from: it needs none of them
    alone = tmp / "alone" / "crate.html"
    alone.parent.mkdir()
    shutil.copy(crate["full_page"], alone)
    jobs.append({"url": f"{alone.as_uri()}#size={SIZE}x{SIZE}",
                 "out": str(tmp / "played.png"), "width": SIZE, "height": SIZE,
                 "interact": True})
    jobs.append({"url": still_url(crate["png_page"], FRAMES[1]), "out": str(tmp / "png16.png"),
                 "width": SIZE, "height": SIZE})
    return shoot(jobs, tmp)


def test_stills_match_the_preview_in_silhouette(crate, stills):
    rest = preview_mask(crate["preview"][FRAMES[0]])
    for frame, shot in zip(FRAMES, stills):
        assert shot["ready"] and shot["error"] is None, shot
        assert shot["frameIndex"] == frame - 1 and shot["playing"] is False
        expected = preview_mask(crate["preview"][frame])
        got = drawn_mask(screenshot(shot["out"]))
        assert expected.sum() > 5000  # the crate fills a good part of the frame
        score = iou(got, expected)
        assert score >= MIN_IOU, (frame, score)
        if frame != FRAMES[0]:
            # the burn changed the silhouette: the rest pose would not pass at this frame
            assert iou(expected, rest) < MIN_IOU - 0.05, frame
            assert iou(got, rest) < MIN_IOU, frame


def test_a_png16_export_plays_the_same(crate, stills):
    """The 16-bit PNG textures (quantised within the bounds) give the same still."""
    shot = stills[5]
    assert shot["ready"] and shot["error"] is None, shot
    got = drawn_mask(screenshot(shot["out"]))
    assert iou(got, preview_mask(crate["preview"][FRAMES[1]])) >= MIN_IOU
    assert iou(got, drawn_mask(screenshot(stills[1]["out"]))) >= 0.98  # the half EXRs' still


def test_sprites_are_drawn_over_the_mesh(crate, stills):
    mesh_only = screenshot(stills[1]["out"])
    full = stills[3]
    assert full["ready"] and full["error"] is None, full
    with_sprites = screenshot(full["out"])
    changed = np.abs(with_sprites - mesh_only).max(axis=2) > 8
    assert changed.sum() > 200  # flames (added light) and smoke over and around the crate
    # flames add light: where the image changed it mostly got brighter
    gain = (with_sprites - mesh_only).sum(axis=2)[changed]
    assert (gain > 0).mean() > 0.5


def test_the_page_plays_pauses_scrubs_and_follows_the_hash(stills):
    played = stills[4]
    assert played["ready"] and played["error"] is None, played
    assert played["startedPlaying"] and played["advanced"]
    assert played["pausedAfterClick"] and played["heldWhilePaused"]
    assert played["sliderFrame"] == 2
    assert played["hashFrame"] == 15  # frame=999999: the last of the 16
    assert "fps" in played["label"]


def test_the_page_is_self_contained(stills):
    """Nothing but the page loads (shot.js blocks and reports any other request); no script
    error; the files beside the page are not needed."""
    for shot in stills:
        assert not [m for m in shot["console"] if m.startswith(("blocked request", "pageerror"))]
