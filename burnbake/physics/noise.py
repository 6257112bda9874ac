"""Coherent 3-D value noise in [0, 1): the lattice values are hash draws (MODEL §2, §9)."""

import math

import numpy as np

from ..jit import device
from .rng import STREAM_NOISE, uniform

# Lattice coordinates are offset to stay non-negative before hashing.
_OFFSET = 1 << 20
_SPAN = 1 << 21


@device
def _lattice(seed, i, j, k):
    """The noise value at integer lattice point (i, j, k)."""
    ii = (i + _OFFSET) % _SPAN
    jj = (j + _OFFSET) % _SPAN
    kk = (k + _OFFSET) % _SPAN
    return uniform(seed, STREAM_NOISE, (ii * _SPAN + jj) * _SPAN + kk, 0)


@device
def _fade(t):
    """Quintic smoothstep: C2-continuous interpolation between lattice points."""
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


@device
def value_noise(seed, x, y, z):
    """Trilinearly blended lattice noise at (x, y, z) in lattice units; values in [0, 1)."""
    fx = math.floor(x)
    fy = math.floor(y)
    fz = math.floor(z)
    i = np.int64(fx)
    j = np.int64(fy)
    k = np.int64(fz)
    u = _fade(x - fx)
    v = _fade(y - fy)
    w = _fade(z - fz)
    c000 = _lattice(seed, i, j, k)
    c100 = _lattice(seed, i + 1, j, k)
    c010 = _lattice(seed, i, j + 1, k)
    c110 = _lattice(seed, i + 1, j + 1, k)
    c001 = _lattice(seed, i, j, k + 1)
    c101 = _lattice(seed, i + 1, j, k + 1)
    c011 = _lattice(seed, i, j + 1, k + 1)
    c111 = _lattice(seed, i + 1, j + 1, k + 1)
    x00 = c000 + u * (c100 - c000)
    x10 = c010 + u * (c110 - c010)
    x01 = c001 + u * (c101 - c001)
    x11 = c011 + u * (c111 - c011)
    y0 = x00 + v * (x10 - x00)
    y1 = x01 + v * (x11 - x01)
    return y0 + w * (y1 - y0)
