"""Coherent 3-D value noise in [0, 1): the lattice values are hash draws (MODEL §2, §9).

Also the particles' turbulence (MODEL §8; Bridson, Hourihan and Nordenstam 2007): a potential of
three value-noise fields, all three from one hash per lattice point, with analytic gradients,
and curl noise built on it.
"""

import math

import numpy as np

from burnbake.physics.jit import device
from burnbake.physics.rng import STREAM_CURL, STREAM_NOISE, hash4, uniform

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
def lattice_cell(x, y, z):
    """The lattice cell holding (x, y, z): its corner (i, j, k) int64 and the offsets in it."""
    fx = math.floor(x)
    fy = math.floor(y)
    fz = math.floor(z)
    return np.int64(fx), np.int64(fy), np.int64(fz), x - fx, y - fy, z - fz


@device
def value_noise(seed, x, y, z):
    """Trilinearly blended lattice noise at (x, y, z) in lattice units; values in [0, 1)."""
    i, j, k, tx, ty, tz = lattice_cell(x, y, z)
    u = _fade(tx)
    v = _fade(ty)
    w = _fade(tz)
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


# The curl potential's three fields share one lattice: point (i, j, k)'s hash4(seed, STREAM_CURL,
# i, (j, k)) is split into three 21-bit fields, one per component (a third of the hashing of
# three separate draws; 21 bits are far finer than turbulence needs). i goes in hash4's index
# and (j, k) in its step, so a cell's eight corners share the index rounds of two i values and
# hash4 is mostly the step round per corner.
_FIELD_MASK = np.uint64((1 << 21) - 1)
_SHIFT_X = np.uint64(43)  # component 0: bits 43..63
_SHIFT_Y = np.uint64(22)  # component 1: bits 22..42
_SHIFT_Z = np.uint64(1)  # component 2: bits 1..21
_FIELD_UNIT = 1.0 / (1 << 21)  # a field f is the lattice value f·2⁻²¹ ∈ [0, 1)

# RMS of one raw curl component over space (0.540, measured at 10^5 points for three seeds):
# curl_noise divides by it, so a turbulence strength is the RMS acceleration per axis.
CURL_RMS = 0.54


@device
def lattice3(seed, i, j, k):
    """The curl potential's three lattice values at integer point (i, j, k) (offset and wrapped
    as _lattice's), as the 21-bit fields of one hash: floats f with 0 ≤ f < 2²¹, the values
    being f·2⁻²¹ ∈ [0, 1). (potential_grad blends the fields and scales once: by a power of
    two, so exactly as if it blended the values.)"""
    ii = (i + _OFFSET) % _SPAN
    jj = (j + _OFFSET) % _SPAN
    kk = (k + _OFFSET) % _SPAN
    h = hash4(seed, STREAM_CURL, ii, jj * _SPAN + kk)
    return (float(h >> _SHIFT_X), float((h >> _SHIFT_Y) & _FIELD_MASK),
            float((h >> _SHIFT_Z) & _FIELD_MASK))


@device
def _fade_slope(t):
    """d/dt of the quintic smoothstep: 30 t² (1 − t)²."""
    s = t * (1.0 - t)
    return 30.0 * s * s


@device
def _blend_grad(c000, c100, c010, c110, c001, c101, c011, c111, u, v, w, du, dv, dw):
    """Trilinear blend of eight corner values with faded weights (u, v, w) and the weights'
    slopes (du, dv, dw): (value, d/dx, d/dy, d/dz) in lattice units."""
    # along x, then y, then z; each partial derivative is its weight's slope times the blend
    # over the other two axes of the differences along its own
    ex00 = c100 - c000
    ex10 = c110 - c010
    ex01 = c101 - c001
    ex11 = c111 - c011
    x00 = c000 + u * ex00
    x10 = c010 + u * ex10
    x01 = c001 + u * ex01
    x11 = c011 + u * ex11
    ey0 = x10 - x00
    ey1 = x11 - x01
    y0 = x00 + v * ey0
    y1 = x01 + v * ey1
    ez = y1 - y0
    ex0 = ex00 + v * (ex10 - ex00)
    ex1 = ex01 + v * (ex11 - ex01)
    return y0 + w * ez, du * (ex0 + w * (ex1 - ex0)), dv * (ey0 + w * (ey1 - ey0)), dw * ez


@device
def potential_grad(seed, x, y, z):
    """The curl potential ψ = (ψx, ψy, ψz) at (x, y, z) (lattice units) and its analytic
    gradients: (ψx, ∂ψx/∂x, ∂ψx/∂y, ∂ψx/∂z, ψy, …, ∂ψy/∂z, ψz, …, ∂ψz/∂z), twelve floats.
    Each component is value noise over its field of lattice3, the eight corners hashed once
    for all three; values in [0, 1).

    The quintic fade makes the fields C², so mixed second derivatives agree everywhere and a
    curl built from these gradients is divergence-free to rounding.
    """
    i, j, k, tx, ty, tz = lattice_cell(x, y, z)
    u = _fade(tx)
    v = _fade(ty)
    w = _fade(tz)
    # the fields' unit folded into the slopes (exact: a power of two)
    du = _fade_slope(tx) * _FIELD_UNIT
    dv = _fade_slope(ty) * _FIELD_UNIT
    dw = _fade_slope(tz) * _FIELD_UNIT
    a000, b000, c000 = lattice3(seed, i, j, k)
    a100, b100, c100 = lattice3(seed, i + 1, j, k)
    a010, b010, c010 = lattice3(seed, i, j + 1, k)
    a110, b110, c110 = lattice3(seed, i + 1, j + 1, k)
    a001, b001, c001 = lattice3(seed, i, j, k + 1)
    a101, b101, c101 = lattice3(seed, i + 1, j, k + 1)
    a011, b011, c011 = lattice3(seed, i, j + 1, k + 1)
    a111, b111, c111 = lattice3(seed, i + 1, j + 1, k + 1)
    a, a_x, a_y, a_z = _blend_grad(a000, a100, a010, a110, a001, a101, a011, a111,
                                   u, v, w, du, dv, dw)
    b, b_x, b_y, b_z = _blend_grad(b000, b100, b010, b110, b001, b101, b011, b111,
                                   u, v, w, du, dv, dw)
    c, c_x, c_y, c_z = _blend_grad(c000, c100, c010, c110, c001, c101, c011, c111,
                                   u, v, w, du, dv, dw)
    return (a * _FIELD_UNIT, a_x, a_y, a_z, b * _FIELD_UNIT, b_x, b_y, b_z,
            c * _FIELD_UNIT, c_x, c_y, c_z)


@device
def curl_noise(seed, x, y, z):
    """curl ψ at (x, y, z) (lattice units), ψ = potential_grad's three decorrelated value-noise
    fields: a divergence-free, procedural vector field (Bridson et al. 2007), each component of
    RMS about 1."""
    _, _, a_y, a_z, _, b_x, _, b_z, _, c_x, c_y, _ = potential_grad(seed, x, y, z)
    inv = 1.0 / CURL_RMS
    # curl (ψx, ψy, ψz) = (∂ψz/∂y − ∂ψy/∂z, ∂ψx/∂z − ∂ψz/∂x, ∂ψy/∂x − ∂ψx/∂y)
    return (c_y - b_z) * inv, (a_z - c_x) * inv, (b_x - a_y) * inv
