"""Linear HDR → display: over a background, exposed, a filmic curve, sRGB-encoded 8 bits."""

from __future__ import annotations

import numpy as np

from burnbake.physics.jit import device

LUT_SIZE = 4096  # sRGB encoding table entries over [0, 1] (finer than 8 bits can show)


def srgb_lut() -> np.ndarray:
    """(LUT_SIZE,) uint8: the sRGB transfer function of display values i / (LUT_SIZE − 1)."""
    v = np.linspace(0.0, 1.0, LUT_SIZE)
    s = np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1.0 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


@device(inline=True)
def filmic(x):
    """Narkowicz's fit of the ACES film curve: 0 → 0, 1 → 0.80, highlights roll off to 1."""
    if not x > 0.0:  # also NaN: black rather than garbage
        return 0.0
    return min(1.0, (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14))


@device(inline=True)
def tonemap_pixel(p, rgba, background, scale, lut, out):
    """out[p] (H·W, 3) uint8 ← the premultiplied pixel rgba[p] (H·W, 4) float32 laid over
    background (3,) float32, times ``scale`` (2^exposure), through the film curve and the sRGB
    table lut (LUT_SIZE,) uint8 (a table: the transfer function's power is the costly part)."""
    a = min(max(rgba[p, 3], 0.0), 1.0)
    top = lut.shape[0] - 1
    for c in range(3):
        v = (rgba[p, c] + background[c] * (1.0 - a)) * scale
        out[p, c] = lut[int(filmic(v) * top + 0.5)]
