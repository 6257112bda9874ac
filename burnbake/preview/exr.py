"""Image files through OpenImageIO: the EXR frames, the PNG frames; whole or not at all.

EXR channels: R, G, B, A half (premultiplied linear HDR), Z float (camera-space depth, inf
where nothing is), heat half (the emission's luminance); zip compression. Each file is written
to a temporary ``.NAME.PID.tmp.EXT`` beside the target and renamed into place once complete.
"""

from __future__ import annotations

import os
import pathlib

import numpy as np

from ..errors import BurnbakeError

EXR_CHANNELS = ("R", "G", "B", "A", "Z", "heat")
EXR_COMPRESSION = "zip"


def temporary_beside(target: pathlib.Path) -> pathlib.Path:
    """``.NAME.PID.tmp.EXT`` in the target's folder (same suffix: OIIO picks the format by it)."""
    return target.parent / f".{target.stem}.{os.getpid()}.tmp{target.suffix}"


def _write(target, spec, pixels: np.ndarray) -> None:
    import OpenImageIO as oiio

    target = pathlib.Path(target)
    tmp = temporary_beside(target)
    try:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise BurnbakeError(f"{target}: OpenImageIO cannot write this format: {oiio.geterror()}")
        ok = out.open(str(tmp), spec) and out.write_image(pixels)
        message = out.geterror()
        ok = out.close() and ok
        if not ok:
            raise BurnbakeError(f"{target}: writing failed: {message or out.geterror()}")
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def exr_pixels(rgba: np.ndarray, z: np.ndarray, heat: np.ndarray) -> np.ndarray:
    """(H, W, 6) float32 interleaved R, G, B, A, Z, heat."""
    return np.concatenate([rgba, z[..., None], heat[..., None]], axis=2)


def write_exr(target, rgba: np.ndarray, z: np.ndarray, heat: np.ndarray, *,
              frame: int | None = None) -> None:
    """Write rgba (H, W, 4), z and heat (H, W) float32 to ``target`` as a zip-compressed EXR."""
    import OpenImageIO as oiio

    h, w = z.shape
    spec = oiio.ImageSpec(w, h, len(EXR_CHANNELS), oiio.TypeHalf)
    spec.channelnames = EXR_CHANNELS
    spec.channelformats = (oiio.TypeHalf,) * 4 + (oiio.TypeFloat, oiio.TypeHalf)
    spec.alpha_channel = 3
    spec.z_channel = 4
    spec.attribute("compression", EXR_COMPRESSION)
    spec.attribute("Software", "burnbake preview")
    if frame is not None:
        spec.attribute("burnbake:frame", int(frame))
    _write(target, spec, exr_pixels(rgba, z, heat))


def write_png(target, rgb: np.ndarray) -> None:
    """Write rgb (H, W, 3) uint8 sRGB to ``target`` as a PNG."""
    import OpenImageIO as oiio

    h, w, _ = rgb.shape
    spec = oiio.ImageSpec(w, h, 3, oiio.TypeUInt8)
    spec.attribute("oiio:ColorSpace", "sRGB")
    # zlib level 3: most of level 6's size at a fraction of its time
    spec.attribute("png:compressionLevel", 3)
    _write(target, spec, np.ascontiguousarray(rgb))
