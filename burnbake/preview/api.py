"""``preview()``: a baked cache in, EXR (or PNG) turntable frames and a contact sheet out.

Everything the caller asks for is checked before the first frame is rendered; the cache is
read back through pxr (never the simulation's memory), so a preview also proves the cache is
complete. Each image appears whole or not at all.
"""

from __future__ import annotations

import math
import os
import pathlib
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field

import numpy as np

from burnbake.base import config
from burnbake.base.errors import InputError

DEVICES = ("auto", "cpu")
FRAMINGS = ("object", "all")
# what the auto camera keeps in view: the object (the mesh and its flames; smoke may rise out of
# the frame) or everything the layers show
FRAMED_LAYERS = {"object": ("mesh", "fire"), "all": ("mesh", "fire", "smoke")}
WRITE_AHEAD = 2  # rendered frames that may wait for the writer thread


@dataclass
class PreviewReport:
    """What a preview did; ``to_json()`` is what ``burnbake preview --json`` prints.

    Seconds: read (the frame through pxr into arrays) and render (the kernels) on the calling
    thread; write (tone mapping, encoding and the file) and sheet (the contact sheet's
    thumbnails) on the writer thread, overlapping the next frame's read and render; seconds and
    ms_per_frame are the whole wall time (ms_per_frame and frames_per_second after prepare:
    opening the cache and framing the animation).
    """

    cache: str
    output: str
    format: str
    width: int
    height: int
    layers: list
    camera: str
    framing: str
    ground: bool
    device: str
    frames: list = field(default_factory=list)
    files: list = field(default_factory=list)
    contact_sheet: str | None = None
    seconds: float = 0.0
    prepare_seconds: float = 0.0
    read_seconds: float = 0.0
    render_seconds: float = 0.0
    write_seconds: float = 0.0
    sheet_seconds: float = 0.0
    ms_per_frame: float = 0.0
    frames_per_second: float = 0.0

    def to_json(self) -> dict:
        return asdict(self)


def _check_folder(path: pathlib.Path, flag: str) -> None:
    """The folder ``path`` goes in exists (or can be made) and is writable; else InputError."""
    folder = path.parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        raise InputError(flag, f"{path}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(flag, f"{path}: folder {folder} is not writable")


def _union(boxes) -> np.ndarray:
    boxes = np.asarray(boxes, np.float64)
    return np.stack([boxes[:, 0].min(0), boxes[:, 1].max(0)])


def scene_boxes(loader, frames, layers=None) -> np.ndarray:
    """(K, 2, 3) bounds of what ``layers`` (default: the loader's) show at each frame in
    ``frames``, those that show anything (else the mesh's rest box, else a unit box)."""
    boxes = np.array([loader.extent(f, layers) for f in frames]).reshape(-1, 2, 3)
    boxes = boxes[np.isfinite(boxes).all(axis=(1, 2)) & (boxes[:, 1] >= boxes[:, 0]).all(1)]
    if len(boxes):
        return boxes
    rest = loader.reader.mesh_extent(frames[0])
    if np.isfinite(rest).all():
        return rest[None]
    return np.array([[[-0.5] * 3, [0.5] * 3]])


def make_ground(loader, box, up_axis: str):
    """The ground disc at the rest floor (the lowest point of the first frame along up), under
    the middle of ``box``; its checker cell a fraction of the bake's diagonal."""
    from burnbake.preview.camera import FRONTS, UP_VECTORS
    from burnbake.preview.render import Ground

    up = UP_VECTORS[up_axis]
    reader = loader.reader
    rest = reader.mesh_frame(reader.frames[0])["points"].astype(np.float64)
    floor = float((rest @ up).min()) if len(rest) else float(box[0] @ up)
    centre = box.mean(0)
    centre = centre - (centre @ up - floor) * up
    span = box[1] - box[0]
    horizontal = span - (span @ up) * up
    diagonal = float(reader.metadata.get("diagonal", 0.0)) or float(np.linalg.norm(span))
    _, side = FRONTS[up_axis]
    radius = config.PREVIEW_GROUND_RADIUS * max(float(np.linalg.norm(horizontal)) / 2.0,
                                                 diagonal / 2.0)
    return Ground(floor, centre, radius, config.PREVIEW_GROUND_CELL * diagonal, side,
                  np.cross(side, up))


def preview(cache, *, output, frames=None, size="512x512", turns: float = 1.0,
            elevation: float = 20.0, camera: str = "auto", layers="mesh,fire,smoke",
            framing: str = "object", ground: bool = True, format: str | None = None,
            contact_sheet=None, device: str = "auto", progress=None, quiet: bool = True,
            threads: int | None = None) -> PreviewReport:
    """Render ``cache`` (a burnbake .usdc) to images named by ``output`` (a ``#`` run becomes
    the frame number: 'preview/turntable.####.exr').

    frames: a usdrecord FrameSpec ('1:240x4', '1:120', '7', '1,5,9') or None (every frame);
    size: 'WxH' or (w, h); turns: turns of the auto camera over the frames; elevation: its
    height in degrees; camera: 'auto' or the path of a UsdGeom.Camera in the cache; layers:
    any of mesh, fire, smoke; framing: what the auto camera keeps in view at every frame,
    'object' (the mesh and its flames: smoke may leave the frame) or 'all' (whatever the
    layers show, smoke included); ground: draw the ground disc; format: 'exr' or 'png' (default:
    the output's suffix); contact_sheet: a .png to write the grid of frames to; progress:
    called as progress(done_frames, total_frames, seconds) after each frame; threads: the
    renderer's threads (default: BURNBAKE_THREADS, else the CPUs this process may use).
    Raises InputError for bad input (before any file is written) and BurnbakeError when
    writing fails.
    """
    from burnbake.outputs.usd import CacheReader
    from burnbake.preview.camera import UP_VECTORS
    from burnbake.preview.frames import FrameLoader
    from burnbake.base.threads import apply_threads
    from burnbake.preview.spec import OutputPattern, parse_frame_spec, parse_layers, parse_size

    t_start = time.perf_counter()
    apply_threads(threads)
    width, height = parse_size(size)
    layers = parse_layers(layers)
    sheet_path = _check_options(turns, elevation, framing, device, format, contact_sheet)
    reader = CacheReader(cache)
    frame_list = parse_frame_spec(frames, reader.frames)
    pattern = OutputPattern(output, frame_list, format)
    _check_folder(pattern.path(frame_list[0]), "--output")
    up_axis = reader.up_axis if reader.up_axis in UP_VECTORS else "Y"
    if camera != "auto":
        reader.camera(camera, frame_list[0])  # refuses a missing camera before any work
    if not quiet and kernels_cached() is False:  # ~20 s with no frame out: say why, once
        # the cache and the flags have passed (a refused cache compiles nothing)
        print("burnbake: compiling the preview's kernels (first run; numba caches them for "
              "later previews)", file=sys.stderr)
    if device == "auto" and not quiet:
        print("burnbake: device auto: using the CPU renderer", file=sys.stderr)

    from burnbake.preview.render import Renderer
    from burnbake.preview.sheet import ContactSheet

    loader = FrameLoader(reader, layers)
    boxes = scene_boxes(loader, reader.frames)
    box = _union(boxes)  # the light's shadow map and the ground cover everything shown
    floor = make_ground(loader, box, up_axis) if ground else None
    cams = _cameras(loader, camera, framing, layers, boxes, frame_list, turns, elevation,
                    width, height, up_axis)
    up = UP_VECTORS[up_axis]
    renderer = Renderer(width, height)
    sheet = ContactSheet(sheet_path) if sheet_path is not None else None
    report = PreviewReport(cache=str(cache), output=str(output), format=pattern.format,
                           width=width, height=height, layers=list(layers), camera=camera,
                           framing=framing, ground=bool(ground), device="cpu",
                           frames=frame_list)
    pattern.path(frame_list[0]).parent.mkdir(parents=True, exist_ok=True)
    report.prepare_seconds = time.perf_counter() - t_start

    _render_frames(loader, renderer, pattern, sheet, report, frame_list, cams, layers, box,
                   up_axis, floor, up, progress, t_start)
    if sheet is not None:
        t0 = time.perf_counter()
        report.contact_sheet = str(sheet.save())
        report.sheet_seconds += time.perf_counter() - t0
    report.seconds = time.perf_counter() - t_start
    frames_time = report.seconds - report.prepare_seconds
    report.ms_per_frame = 1e3 * frames_time / len(frame_list)
    report.frames_per_second = len(frame_list) / frames_time if frames_time > 0 else 0.0
    return report


def _cameras(loader, camera, framing, layers, boxes, frame_list, turns, elevation, width,
             height, up_axis):
    """One Camera per frame: the cache's camera prim, or the auto turntable around what
    ``framing`` keeps in view (boxes: what every layer shows, per frame of the cache)."""
    from burnbake.preview.camera import orbit_cameras, prim_camera, turn_angles

    if camera != "auto":
        return [prim_camera(loader.reader.camera(camera, f), width=width, height=height)
                for f in frame_list]
    framed = [layer for layer in FRAMED_LAYERS[framing] if layer in layers]
    if framing != "all" and framed:
        boxes = scene_boxes(loader, loader.reader.frames, framed)
    return orbit_cameras(boxes, turn_angles(frame_list, turns), width=width, height=height,
                         elevation=float(elevation), up_axis=up_axis)


def _check_options(turns, elevation, framing, device, format, contact_sheet):
    """Refuse a bad --turns, --elevation, --framing, --device, --format or --contact-sheet
    (before any file is read); returns the contact sheet's path or None."""
    if not math.isfinite(float(turns)):
        raise InputError("--turns", f"expected a finite number, got {turns!r}")
    if not -89.0 <= float(elevation) <= 89.0:
        raise InputError("--elevation", f"expected degrees in [-89, 89], got {elevation!r}")
    if framing not in FRAMINGS:
        raise InputError("--framing", f"expected one of {', '.join(FRAMINGS)}, got {framing!r}")
    if device not in DEVICES:
        raise InputError("--device", f"expected one of {', '.join(DEVICES)} (the preview "
                         f"renders on the CPU), got {device!r}")
    if format is not None and format not in ("exr", "png"):
        raise InputError("--format", f"expected exr or png, got {format!r}")
    if contact_sheet is None:
        return None
    sheet_path = pathlib.Path(contact_sheet)
    if sheet_path.suffix.lower() != ".png":
        raise InputError("--contact-sheet", f"expected a .png file name, got {str(sheet_path)!r}")
    _check_folder(sheet_path, "--contact-sheet")
    return sheet_path


def _render_frames(loader, renderer, pattern, sheet, report, frame_list, cams, layers, box,
                   up_axis, floor, up, progress, t_start):
    """Read, render and write every frame into ``report``: the frames are read and rendered
    here while one writer thread encodes the one before."""
    from burnbake.preview.camera import key_light
    from burnbake.preview.exr import write_exr, write_png
    from burnbake.preview.frames import MeshFrame

    def emit(f, image):
        """Encode and write frame f (and its thumbnail): on the writer thread."""
        t0 = time.perf_counter()
        target = pattern.path(f)
        rgb = None
        if pattern.format == "exr":
            write_exr(target, image.rgba, image.z, image.heat, frame=f)
        else:
            rgb = renderer.tonemap(image)
            write_png(target, rgb)
        t1 = time.perf_counter()
        if sheet is not None:
            sheet.add(f, rgb if rgb is not None else renderer.tonemap(image))
        report.files.append(str(target))
        report.write_seconds += t1 - t0
        report.sheet_seconds += time.perf_counter() - t1

    # One writer thread: encoding a frame (OIIO and the numba kernels release the GIL)
    # overlaps reading and rendering the next; at most WRITE_AHEAD frames wait for it.
    pending: list = []
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="burnbake-preview") as pool:
        try:
            for i, (f, cam) in enumerate(zip(frame_list, cams)):
                t0 = time.perf_counter()
                mesh = loader.mesh(f) if "mesh" in layers else MeshFrame.empty()
                sprites = loader.sprites(f)
                t1 = time.perf_counter()
                image = renderer.render(mesh, sprites, cam, key_light(cam, box, up_axis),
                                        floor, up)
                t2 = time.perf_counter()
                report.read_seconds += t1 - t0
                report.render_seconds += t2 - t1
                while len(pending) >= WRITE_AHEAD:
                    pending.pop(0).result()  # a writer failure surfaces here
                pending.append(pool.submit(emit, f, image))
                if progress is not None:
                    progress(i + 1, len(frame_list), time.perf_counter() - t_start)
            for job in pending:
                job.result()
        except BaseException:
            for job in pending:
                job.cancel()
            raise


def kernels_cached() -> bool | None:
    """Whether numba's disk cache holds the launchers every preview runs (the mesh's: a warm
    start); False on a first run, when compiling them takes about 20 s; None when the cache
    cannot be inspected. The sprites' launchers compile only for caches with particles."""
    from burnbake.preview import kernels as k

    always = (k.project_kernel, k.rect_kernel, k.bin_rects, k.raster_kernel, k.shade_kernel,
              k.tonemap_kernel)
    try:
        return all(kernel._cache._cache_file._load_index() for kernel in always)
    except Exception:
        return None
