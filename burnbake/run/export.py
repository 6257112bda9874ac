"""``burnbake export``: a cache into what engines import: a VAT folder or an Alembic file.

The writers are outputs/vat and outputs/abc; this entry point sits on the run floor beside
bake, so it can frame the VAT's camera as ``burnbake preview`` does (preview/ lies above
outputs/).

    report = burnbake.export("crate.usdc", to="vat", output="crate.vat")   # ExportReport

Bad input is an InputError naming the flag or file (exit 2), raised before anything is
written; the output appears whole or not at all.
"""

from __future__ import annotations

import pathlib
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from burnbake.base.errors import InputError

TARGETS = ("vat", "abc")


@dataclass
class ExportReport:
    """What an export wrote. files: every file written (a VAT folder's, or the one .abc);
    bytes: their total size; page_bytes: the VAT's web player (NAME.html, which embeds a copy
    of the textures so it opens from file://), counted apart in ``ratio``; cache_bytes: the
    cache's size, for comparison; frames: the cache frames exported, in order; seconds: the
    whole export."""

    cache: str
    to: str
    output: str
    frames: list[int]
    layers: list[str]
    precision: str | None
    files: list[str] = field(default_factory=list)
    bytes: int = 0
    page_bytes: int = 0
    cache_bytes: int = 0
    seconds: float = 0.0
    inputs_hash: str | None = None

    @property
    def ratio(self) -> float:
        """The engine files' bytes (all but the page) over the cache's."""
        return (self.bytes - self.page_bytes) / self.cache_bytes if self.cache_bytes else 0.0

    def to_json(self) -> dict:
        return {**asdict(self), "ratio": round(self.ratio, 6)}


def _alembic_writer():
    """The Alembic writer, once its optional bindings are known to import (else the one-line
    InputError naming the extra, before the cache is read)."""
    from burnbake.outputs.abc.writer import bindings, write_alembic

    bindings()
    return write_alembic


class _KnownExtents:
    """What scene_boxes asks of a FrameLoader (``reader``, ``extent(frame)``) when the
    exporter already has every frame's bounds: the frames are not read again."""

    def __init__(self, reader, boxes):
        self.reader = reader
        self._boxes = dict(zip(reader.frames, boxes))

    def extent(self, frame: int, layers=None):
        return self._boxes[frame]


def preview_camera(reader, layers: tuple[str, ...], boxes=None) -> dict:
    """The preview's auto camera at its first frame (azimuth 0, 20° up, a 512x512 square),
    framing the layers over every frame of the cache as its default (--framing object) does: ``burnbake preview --turns 0`` sees
    the same view. boxes: (F, 2, 3) the bounds of what each cache frame shows, where the
    caller has them (FrameLoader.extent's), else they are read here."""
    from burnbake.base import config
    from burnbake.preview.api import FRAMED_LAYERS, scene_boxes
    from burnbake.preview.camera import UP_VECTORS, orbit_cameras
    from burnbake.preview.frames import FrameLoader

    up_axis = reader.up_axis if reader.up_axis in UP_VECTORS else "Y"
    # the preview's default framing: the mesh and the flames in view, smoke free to leave
    framed = tuple(layer for layer in FRAMED_LAYERS["object"] if layer in layers) or tuple(layers)
    if boxes is not None and framed == tuple(layers):
        loader = _KnownExtents(reader, boxes)
    else:
        loader = FrameLoader(reader, framed)
    boxes = scene_boxes(loader, reader.frames)
    cam = orbit_cameras(boxes, [0.0], width=512, height=512, elevation=20.0, up_axis=up_axis)[0]
    target = 0.5 * (boxes[:, 0].min(0) + boxes[:, 1].max(0))
    return {"position": cam.eye.tolist(), "target": target.tolist(),
            "up": UP_VECTORS[up_axis].tolist(), "vertical_fov_degrees": config.PREVIEW_FOV,
            "aspect": 1.0}


def export(cache, *, to: str = "vat", output, frames=None, max_width: int = 4096,
           precision: str = "half", layers="mesh,fire,smoke",
           progress: Callable[[str], None] | None = None) -> ExportReport:
    """Export ``cache`` (a burnbake .usdc) ``to`` "vat" (a folder at ``output``) or "abc" (an
    Alembic file at ``output``).

    frames: a FrameSpec ("1:240x2", a list) or None (every frame); layers: of mesh, fire,
    smoke (a comma string or a sequence); max_width, precision: the VAT's (half, float,
    png16). progress: called with a line of text per stage.
    """
    from burnbake.base.framespec import parse_frame_spec, parse_layers
    from burnbake.outputs.usd.reader import CacheReader

    t0 = time.perf_counter()
    if to not in TARGETS:
        raise InputError("--to", f"expected one of {', '.join(TARGETS)}, got {to!r}")
    if output is None or not str(output).strip():
        raise InputError("--output", "expected a path, got nothing")
    output = pathlib.Path(output)
    if to == "vat":
        from burnbake.outputs.vat.export import check_options

        check_options(max_width, precision)
    else:
        write_alembic = _alembic_writer()
    layer_list = parse_layers(layers)
    reader = CacheReader(cache)
    frame_list = parse_frame_spec(frames, reader.frames)
    report = ExportReport(cache=str(cache), to=to, output=str(output), frames=frame_list,
                          layers=list(layer_list), precision=precision if to == "vat" else None,
                          cache_bytes=pathlib.Path(cache).stat().st_size,
                          inputs_hash=reader.metadata.get("inputs_hash"))
    if to == "vat":
        from burnbake.outputs.vat.export import write_vat

        files = write_vat(cache, output, frames=frame_list, layers=layer_list,
                          max_width=max_width, precision=precision, camera=preview_camera,
                          progress=progress, reader=reader)
    else:
        del reader  # the writer opens the cache itself and checks the output name

        def frames_done(done, total, _seconds):
            if progress is not None and (done == total or done % 24 == 0):
                progress(f"wrote frame {done}/{total}")

        write_alembic(str(cache), str(output), frames=frame_list, layers=layer_list,
                      progress=frames_done)
        files = [output]
    report.files = [str(p) for p in files]
    report.bytes = sum(p.stat().st_size for p in files)
    page = output / f"{pathlib.Path(cache).stem}.html"
    report.page_bytes = page.stat().st_size if to == "vat" and page in files else 0
    report.seconds = round(time.perf_counter() - t0, 3)
    return report
