"""``burnbake export --to vat``: a cache → a VAT folder (docs/vat.md), whole or not at all.

The folder is written as ``.NAME.PID.tmp`` beside the output, then renamed into place (an old
export there is replaced only once the new one is complete); a failure leaves nothing.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
from collections.abc import Callable

import numpy as np

from burnbake.base.errors import InputError
from burnbake.base.version import __version__
from burnbake.outputs.usd.reader import CacheReader
from burnbake.outputs.vat.carriers import mesh_carrier, sprite_carrier
from burnbake.outputs.vat.collect import read_mesh_track, read_sprite_track
from burnbake.outputs.vat.images import PRECISIONS, TextureWriter
from burnbake.outputs.vat.layout import FORMAT, LOOKUP_RULE, TEXCOORD_RULE, VERSION, Grid
from burnbake.outputs.vat.textures import write_mesh_textures, write_sprite_textures

MAX_WIDTH_LIMIT = 16384  # the largest texture side desktop engines take
POOLS = {"fire": "Fire", "smoke": "Smoke"}


def check_options(max_width, precision) -> tuple[int, str]:
    """--max-width and --precision, checked (InputError naming the flag)."""
    if isinstance(max_width, bool) or not isinstance(max_width, (int, np.integer)) or not (
            1 <= int(max_width) <= MAX_WIDTH_LIMIT):
        raise InputError("--max-width", f"expected an integer in [1, {MAX_WIDTH_LIMIT}], "
                                        f"got {max_width!r}")
    if precision not in PRECISIONS:
        raise InputError("--precision", f"expected one of {', '.join(PRECISIONS)}, got {precision!r}")
    return int(max_width), precision


def check_topology(reader: CacheReader) -> None:
    if reader.varying:
        raise InputError(f"{reader.path}: structure.topology",
                         "expected constant (a VAT needs one vertex set for every frame: bake "
                         "it with structure.topology: constant, the default), got varying")


def check_output_folder(output: pathlib.Path) -> None:
    """The output's parent must exist; an existing output must be an earlier export (a folder
    holding a burnbake-vat JSON) or empty, so replacing it loses nothing else."""
    if not output.parent.is_dir():
        raise InputError("--output", f"expected a path in an existing folder, got {str(output)!r} "
                                     f"({output.parent} does not exist)")
    if output.exists() or output.is_symlink():
        if not output.is_dir():
            raise InputError("--output", f"expected a folder path (the VAT folder), got "
                                         f"{str(output)!r}, an existing file")
        if any(output.iterdir()) and not _is_export(output):
            raise InputError("--output", f"expected a new folder or an earlier VAT export, got "
                                         f"{str(output)!r}, a folder with other files")


def _is_export(folder: pathlib.Path) -> bool:
    for p in folder.glob("*.json"):
        try:
            if json.loads(p.read_text()).get("format") == FORMAT:
                return True
        except (OSError, ValueError, AttributeError):
            continue
    return False


def export_fps(cache_fps: float, frames: list[int]) -> float:
    """The rate the exported frames play at: the cache's fps over the (mean) frame stride."""
    if len(frames) < 2:
        return float(cache_fps)
    return float(cache_fps) * (len(frames) - 1) / (frames[-1] - frames[0])


def write_vat(cache, output, *, frames: list[int], layers: tuple[str, ...],
              max_width: int = 4096, precision: str = "half",
              camera: Callable[[CacheReader, tuple[str, ...], np.ndarray | None], dict],
              progress: Callable[[str], None] | None = None,
              reader: CacheReader | None = None) -> list[pathlib.Path]:
    """Export ``cache`` (a constant-topology burnbake cache) to the VAT folder ``output``.

    frames: cache frame numbers (checked by the caller); layers: of mesh, fire, smoke (those
    the cache lacks are left out; InputError when none is left). Returns the files written,
    under ``output``. InputError for a varying topology or an unusable output path.
    camera: (reader, layers, boxes) → NAME.json's "camera" (the caller's framing:
    burnbake.run.export gives the preview's); boxes (F, 2, 3) the bounds of what each cache
    frame shows, or None where the export has only some frames. reader: the cache already open (a CacheReader of ``cache``), else it
    is opened here.
    """
    max_width, precision = check_options(max_width, precision)
    output = pathlib.Path(output)
    reader = reader or CacheReader(cache)
    check_topology(reader)
    check_output_folder(output)
    have = [layer for layer in layers
            if layer == "mesh" or POOLS[layer] in reader.pools]
    if not have:
        raise InputError("--layers", f"expected a layer the cache has (mesh"
                         f"{''.join(', ' + k for k, v in POOLS.items() if v in reader.pools)}), "
                         f"got {','.join(layers)}")
    name = pathlib.Path(cache).stem
    temp = output.parent / f".{output.name}.{os.getpid()}.tmp"
    shutil.rmtree(temp, ignore_errors=True)
    temp.mkdir()
    try:
        with TextureWriter() as writer:
            meta, boxes = _write_contents(writer, temp, reader, name, frames, tuple(have),
                                          max_width, precision, progress)
            # the framing's per-frame bounds, known from the tracks when every frame is here
            meta["camera"] = camera(reader, tuple(have),
                                    boxes if list(frames) == reader.frames else None)
            (temp / f"{name}.json").write_text(json.dumps(meta, indent=1) + "\n")
        _engine_files(temp, name, meta, writer.images())
        _replace(temp, output)
    except BaseException:
        shutil.rmtree(temp, ignore_errors=True)
        raise
    return sorted(p for p in output.rglob("*") if p.is_file())


def _write_contents(writer, folder: pathlib.Path, reader: CacheReader, name: str,
                    frames: list[int], layers: tuple[str, ...], max_width: int, precision: str,
                    progress) -> tuple[dict, np.ndarray]:
    """NAME.json's dict (all but the camera) and (F, 2, 3) the bounds of what each exported
    frame shows (as the preview frames them), writing the textures and carriers."""
    say = progress or (lambda _text: None)
    meta = {"format": FORMAT, "version": VERSION, "source": pathlib.Path(reader.path).name,
            "burnbake_version": __version__, "inputs_hash": reader.metadata.get("inputs_hash"),
            "frames": list(frames), "frame_count": len(frames),
            "fps": export_fps(reader.fps, frames), "up_axis": reader.up_axis,
            "meters_per_unit": _meters_per_unit(reader), "precision": precision,
            "layers": list(layers),
            "lookup": {"rule": LOOKUP_RULE, "texcoord": TEXCOORD_RULE},
            "axis_note": "positions are in the cache's units and up axis, as the carriers store "
                         "them (no axis conversion)"}
    json_name = f"{name}.json"
    boxes = np.tile(np.array([[np.inf] * 3, [-np.inf] * 3]), (len(frames), 1, 1))
    if "mesh" in layers:
        boxes = _union(boxes, np.array([reader.mesh_extent(f) for f in frames]))
        say(f"reading the mesh at {len(frames)} frames")
        track = read_mesh_track(reader, frames)
        grid = Grid(track.points.shape[1], len(frames), max_width)
        say(f"writing the mesh textures ({grid.width}x{grid.height})")
        meta["mesh"] = write_mesh_textures(writer, folder, name, track, grid, precision)
        glb, uv_kind = mesh_carrier(track, grid, name=name, json_name=json_name)
        (folder / f"{name}.glb").write_bytes(glb)
        meta["mesh"].update(carrier=f"{name}.glb", carrier_uv=uv_kind)
        del track
    for layer in (k for k in POOLS if k in layers):
        say(f"reading the {layer} pool at {len(frames)} frames")
        track = read_sprite_track(reader, POOLS[layer], frames)
        grid = Grid(track.size.shape[1], len(frames), max_width)
        entry = write_sprite_textures(writer, folder, name, layer, track, grid, precision)
        colour = (1.0, 0.5, 0.1) if layer == "fire" else (0.3, 0.3, 0.3)
        glb = sprite_carrier(grid, entry["bounds_min"], entry["bounds_max"], name=name,
                             layer=layer, json_name=json_name, color=colour)
        (folder / f"{name}_{layer}.glb").write_bytes(glb)
        meta[layer] = {**entry, "carrier": f"{name}_{layer}.glb"}
        boxes = _union(boxes, track.boxes)
    return meta, boxes


def _union(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per frame, the box holding boxes a and b (F, 2, 3)."""
    return np.stack([np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 1], b[:, 1])], 1)


def _meters_per_unit(reader: CacheReader) -> float:
    from pxr import UsdGeom

    return float(UsdGeom.GetStageMetersPerUnit(reader.stage))


def _engine_files(folder: pathlib.Path, name: str, meta: dict, images: dict) -> None:
    """The shaders and the web player (burnbake.outputs.vat.engine); ``images``
    (TextureWriter.images) spares it reading the textures back."""
    from burnbake.outputs.vat.engine import write_engine_files

    write_engine_files(folder, name, meta, textures=images)


def _replace(temp: pathlib.Path, output: pathlib.Path) -> None:
    """Rename ``temp`` onto ``output``; an earlier export there is moved aside first and
    removed after (a folder cannot be renamed over a non-empty one)."""
    old = None
    if output.exists() or output.is_symlink():
        old = output.parent / f".{output.name}.{os.getpid()}.old"
        shutil.rmtree(old, ignore_errors=True)
        os.replace(output, old)
    try:
        os.replace(temp, output)
    except BaseException:
        if old is not None:
            os.replace(old, output)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
