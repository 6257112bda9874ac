"""The VAT's texture files: RGBA EXR (half or float, zip) or 16-bit RGBA PNG; small PNG bytes.

EXR goes through the OpenEXR bindings (each channel handed over in its own type, as the
preview's frames); 16-bit PNG through OpenImageIO (its encoder picks the row filters). The
export writes these into its temporary folder, so a file here need not be whole on its own;
TextureWriter overlaps one file's compression with building the next image.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from burnbake.base.errors import BurnbakeError

PRECISIONS = ("half", "float", "png16")
SUFFIX = {"half": ".exr", "float": ".exr", "png16": ".png"}
PNG16_MAX = 65535


STORED = {"half": np.float16, "float": np.float32, "png16": np.uint16}


def encode(values: np.ndarray, precision: str) -> np.ndarray:
    """Values in the layout's ranges → what a file of ``precision`` stores: float16, float32,
    or uint16 quantised over [0, 1] (clamped)."""
    if precision == "png16":
        return np.round(np.clip(values, 0.0, 1.0) * PNG16_MAX).astype(np.uint16)
    return np.asarray(values).astype(STORED[precision])


def write_texture(path, data: np.ndarray, precision: str) -> None:
    """Write (4, H, W) channel planes ``data`` (encoded: STORED[precision]) to ``path``."""
    if precision == "png16":
        _write_png16(path, data)
    else:
        _write_exr(path, data)


class TextureWriter:
    """Writes textures on one background thread, so the next image is built while this one
    is compressed (the encoders release the GIL). At most one write is in flight: ``write``
    waits for the one before (and raises its error); leaving the block waits for the last."""

    def __init__(self):
        from concurrent.futures import ThreadPoolExecutor

        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="burnbake-vat")
        self._pending = None

    def write(self, path, data: np.ndarray, precision: str) -> None:
        self.wait()
        self._pending = self._pool.submit(write_texture, path, data, precision)

    def wait(self) -> None:
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.result()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        try:
            self.wait()  # a failure of ours or of the write: the file is done with either way
        finally:
            self._pool.shutdown(wait=True)


def _write_exr(path, data: np.ndarray) -> None:
    import OpenEXR

    from burnbake.base.threads import available_cpus

    if OpenEXR.global_thread_count() < available_cpus():  # zip the line blocks in parallel
        OpenEXR.set_global_thread_count(available_cpus())
    channels = {name: data[c] for c, name in enumerate("RGBA")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "Software": "burnbake export (burnbake-vat/1)"}
    try:
        with OpenEXR.File(header, channels) as image:
            image.write(str(path))
    except Exception as e:  # the bindings raise plain exceptions for I/O errors
        raise BurnbakeError(f"{path}: writing failed: {e}") from None


def _write_png16(path, data: np.ndarray) -> None:
    import OpenImageIO as oiio

    c, h, w = data.shape
    data = np.moveaxis(data, 0, -1)  # OIIO takes interleaved pixels
    spec = oiio.ImageSpec(w, h, c, oiio.TypeUInt16)
    spec.attribute("png:compressionLevel", 3)  # most of 6's size at a fraction of its time
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise BurnbakeError(f"{path}: OpenImageIO cannot write PNG: {oiio.geterror()}")
    ok = out.open(str(path), spec) and out.write_image(np.ascontiguousarray(data))
    message = out.geterror()
    ok = out.close() and ok
    if not ok:
        raise BurnbakeError(f"{path}: writing failed: {message or out.geterror()}")


def read_texture(path) -> np.ndarray:
    """(H, W, 4) float64 of a texture this module wrote, as a decoder sees it: EXR values as
    stored, PNG values / 65535 (row 0 the top row)."""
    import OpenImageIO as oiio

    image = oiio.ImageInput.open(str(path))
    if image is None:
        raise BurnbakeError(f"{path}: cannot read: {oiio.geterror()}")
    try:
        png = str(path).lower().endswith(".png")
        pixels = image.read_image(oiio.UINT16 if png else oiio.FLOAT)
    finally:
        image.close()
    pixels = np.asarray(pixels, np.float64)
    return pixels / PNG16_MAX if png else pixels


def png_bytes(rgb8: np.ndarray) -> bytes:
    """(H, W, 3) uint8 → the bytes of an 8-bit RGB PNG (what a glTF carrier embeds)."""
    h, w, _ = rgb8.shape
    rows = np.concatenate([np.zeros((h, 1), np.uint8), rgb8.reshape(h, w * 3)], 1)

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows.tobytes(), 6)) + chunk(b"IEND", b""))


def srgb8(linear: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] → sRGB-encoded uint8 (glTF's colour textures are sRGB)."""
    x = np.clip(np.asarray(linear, np.float64), 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.round(s * 255).astype(np.uint8)
