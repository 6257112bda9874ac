"""Blackbody-like glow ramps: tables of linear RGB emission over temperature, built once per bake.

The colour at normalised temperature t ∈ (0, 1] is the chromaticity of a black body at
kelvin = cold + t·(hot − cold) (Planck's law through the CIE 1931 observer into linear Rec. 709,
scaled to luminance 1), and its brightness intensity·t², so a preset sets the hue range (a dull
red 800 K for cooling iron, 1900 K for a paper flame) and the luminance at full heat, and the
glow fades smoothly to exactly 0 at t = 0. The kernels interpolate the table
(physics.look.glow_color); this module is host-side numpy.
"""

from __future__ import annotations

import numpy as np

# samples of a ramp over t ∈ [0, 1]
RAMP_SIZE = 64
# Planck's second radiation constant hc/k, m·K
_C2 = 1.4387769e-2
# CIE XYZ → linear Rec. 709 (sRGB primaries, D65 white)
_XYZ_TO_RGB = np.array([[3.2404542, -1.5371385, -0.4985314],
                        [-0.9692660, 1.8760108, 0.0415560],
                        [0.0556434, -0.2040259, 1.0572252]])
_LUMA = np.array([0.2126, 0.7152, 0.0722])


def _lobe(x, mu, s1, s2):
    t = (x - mu) / np.where(x < mu, s1, s2)
    return np.exp(-0.5 * t * t)


def cie_xyz(nm: np.ndarray) -> np.ndarray:
    """(N, 3) CIE 1931 colour-matching functions at wavelengths nm, by Wyman, Sloan and
    Shirley's multi-lobe Gaussian fit (2013; within a few percent of the tables)."""
    x = (1.056 * _lobe(nm, 599.8, 37.9, 31.0) + 0.362 * _lobe(nm, 442.0, 16.0, 26.7)
         - 0.065 * _lobe(nm, 501.1, 20.4, 26.2))
    y = 0.821 * _lobe(nm, 568.8, 46.9, 40.5) + 0.286 * _lobe(nm, 530.9, 16.3, 31.1)
    z = 1.217 * _lobe(nm, 437.0, 11.8, 36.0) + 0.681 * _lobe(nm, 459.0, 26.0, 13.8)
    return np.stack([x, y, z], axis=1)


def blackbody_rgb(kelvin) -> np.ndarray:
    """(..., 3) linear Rec. 709 colour of black bodies at `kelvin`, luminance 1 (negative
    channels, outside the gamut, clipped to 0 before scaling)."""
    k = np.atleast_1d(np.asarray(kelvin, np.float64))
    nm = np.arange(380.0, 781.0, 5.0)
    lam = nm * 1e-9
    # relative spectral radiance; the constant factor cancels in the normalisation
    spectrum = 1.0 / (lam[None, :] ** 5 * np.expm1(_C2 / (lam[None, :] * k.reshape(-1, 1))))
    xyz = spectrum @ cie_xyz(nm)
    rgb = np.clip(xyz @ _XYZ_TO_RGB.T, 0.0, None)
    rgb /= (rgb @ _LUMA)[:, None]
    return rgb.reshape(np.shape(kelvin) + (3,))


def glow_ramp(kelvin: tuple[float, float], intensity: float, size: int = RAMP_SIZE
              ) -> np.ndarray:
    """(size, 3) float32: row i the emission at t = i / (size − 1), blackbody chromaticity at
    kelvin[0] + t·(kelvin[1] − kelvin[0]) times intensity·t² (row 0 is 0)."""
    t = np.linspace(0.0, 1.0, size)
    cold, hot = float(kelvin[0]), float(kelvin[1])
    rgb = blackbody_rgb(cold + t * (hot - cold))
    return np.ascontiguousarray(rgb * (float(intensity) * t * t)[:, None], np.float32)
