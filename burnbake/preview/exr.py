"""Image files: the EXR frames (OpenEXR), the PNG frames (OpenImageIO); whole or not at all.

EXR channels: R, G, B, A half (premultiplied linear HDR), Z float (camera-space depth, inf
where nothing is), heat half (the emission's luminance); zip compression. Each file is written
to a temporary ``.NAME.PID.tmp.EXT`` beside the target and renamed into place once complete.

EXR goes through the OpenEXR library's own bindings rather than OpenImageIO: OIIO converts a
float buffer into mixed half/float channels pixel by pixel (49 ms of CPU for a 512x512 frame,
against 20 ms here, where each channel is handed over in its own type), and a preview's frame
rate is bound by the encoder. Any EXR reader (OIIO included) reads the file the same.
"""

from __future__ import annotations

import os
import pathlib
from contextlib import contextmanager

import numpy as np

from burnbake.base import interrupt
from burnbake.base.errors import BurnbakeError

EXR_CHANNELS = ("R", "G", "B", "A", "Z", "heat")


def temporary_beside(target: pathlib.Path) -> pathlib.Path:
    """``.NAME.PID.tmp.EXT`` in the target's folder (same suffix: writers pick the format by it)."""
    return target.parent / f".{target.stem}.{os.getpid()}.tmp{target.suffix}"


@contextmanager
def _whole(target: pathlib.Path):
    """A temporary beside ``target`` to write; renamed onto it when the block completes."""
    tmp = temporary_beside(target)
    try:
        yield tmp
        interrupt.checkpoint()  # a signal already received: this frame is not renamed
        with interrupt.deferred():  # renamed and counted as one step (what a signal reports)
            os.replace(tmp, target)
            interrupt.note_image(target)
    finally:
        if tmp.exists():
            tmp.unlink()


def _write(target, spec, pixels: np.ndarray) -> None:
    import OpenImageIO as oiio

    target = pathlib.Path(target)
    with _whole(target) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise BurnbakeError(f"{target}: OpenImageIO cannot write this format: {oiio.geterror()}")
        ok = out.open(str(tmp), spec) and out.write_image(pixels)
        message = out.geterror()
        ok = out.close() and ok
        if not ok:
            raise BurnbakeError(f"{target}: writing failed: {message or out.geterror()}")


def write_exr(target, rgba: np.ndarray, z: np.ndarray, heat: np.ndarray, *,
              frame: int | None = None) -> None:
    """Write rgba (H, W, 4), z and heat (H, W) float32 to ``target`` as a zip-compressed EXR."""
    import OpenEXR

    target = pathlib.Path(target)
    channels = {name: np.ascontiguousarray(rgba[..., c], np.float16)
                for c, name in enumerate(EXR_CHANNELS[:4])}
    channels["Z"] = np.ascontiguousarray(z, np.float32)
    channels["heat"] = np.ascontiguousarray(heat, np.float16)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "Software": "burnbake preview"}
    if frame is not None:
        header["burnbake:frame"] = int(frame)
    with _whole(target) as tmp:
        try:
            with OpenEXR.File(header, channels) as image:
                image.write(str(tmp))
        except Exception as e:  # the bindings raise plain exceptions for I/O errors
            raise BurnbakeError(f"{target}: writing failed: {e}") from None


def write_png(target, rgb: np.ndarray) -> None:
    """Write rgb (H, W, 3) uint8 sRGB to ``target`` as a PNG."""
    import OpenImageIO as oiio

    h, w, _ = rgb.shape
    spec = oiio.ImageSpec(w, h, 3, oiio.TypeUInt8)
    spec.attribute("oiio:ColorSpace", "sRGB")
    # zlib level 3: most of level 6's size at a fraction of its time
    spec.attribute("png:compressionLevel", 3)
    _write(target, spec, np.ascontiguousarray(rgb))
