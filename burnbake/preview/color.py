"""Colour formulas the shading and the sprites share: a blackbody ramp and luminance."""

from __future__ import annotations

import math

from burnbake.physics.jit import device

# second radiation constant hc/k (m·K) and the wavelengths (m) standing in for R, G, B
C2 = 1.4388e-2
WAVE_R = 610e-9
WAVE_G = 550e-9
WAVE_B = 465e-9


@device(inline=True)
def planck(wavelength, kelvin):
    """Planck's spectral radiance up to a constant: λ⁻⁵ / (exp(c₂/(λT)) − 1)."""
    x = C2 / (wavelength * kelvin)
    if x > 80.0:  # exp would overflow float64 long before; the colour is black there anyway
        return 0.0
    return 1.0 / (wavelength ** 5 * (math.exp(x) - 1.0))


@device(inline=True)
def blackbody(kelvin):
    """The chromaticity of a blackbody at ``kelvin`` as linear RGB with its largest component 1
    (deep red at 900 K, orange at 1500 K, yellow-white past 2500 K)."""
    k = max(kelvin, 300.0)
    r = planck(WAVE_R, k)
    g = planck(WAVE_G, k)
    b = planck(WAVE_B, k)
    m = max(r, max(g, b))
    if not m > 0.0:
        return 0.0, 0.0, 0.0
    return r / m, g / m, b / m


@device(inline=True)
def luminance(r, g, b):
    """Rec. 709 luminance of linear RGB."""
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


@device(inline=True)
def ember_glow(t, kelvin_lo, kelvin_hi, intensity):
    """The radiance of a surface at burn temperature t ∈ [0, 1] when the cache authors no
    emission: a blackbody of kelvin_lo + (kelvin_hi − kelvin_lo)·t, as bright as intensity·t³
    (a cooling ember fades fast)."""
    if not t > 0.0:
        return 0.0, 0.0, 0.0
    t = min(t, 1.0)
    r, g, b = blackbody(kelvin_lo + (kelvin_hi - kelvin_lo) * t)
    e = intensity * t * t * t
    return r * e, g * e, b * e
