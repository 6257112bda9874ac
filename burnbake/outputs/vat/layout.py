"""The burnbake-vat/1 layout's arithmetic (docs/vat.md): the texel grid, bounds, octahedral normals.

N items (vertices or particle slots), F frames, W = min(N, max_width) columns, R = ceil(N / W)
rows a frame; the texture is W wide and F * R high. Item i at frame index f lies at column
i % W, row f * R + i // W; row 0 is the image's top row. Everything here is plain NumPy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FORMAT = "burnbake-vat"
VERSION = 1
LOOKUP_RULE = "column = i % W; row = f * R + i // W; row 0 is the image's top row"
TEXCOORD_RULE = "TEXCOORD_1 = ((i % W + 0.5)/W, (i // W + 0.5)/(F*R)); v_top(f) = TEXCOORD_1.y + f/F"


@dataclass(frozen=True)
class Grid:
    """Where N items of F frames lie in a texture at most ``max_width`` texels wide."""

    items: int
    frames: int
    max_width: int

    @property
    def width(self) -> int:
        return max(1, min(self.items, self.max_width))

    @property
    def rows_per_frame(self) -> int:
        return max(1, math.ceil(self.items / self.width))

    @property
    def height(self) -> int:
        return self.frames * self.rows_per_frame

    def planes(self, dtype, values, constants=(), encode=None) -> np.ndarray:
        """(C, height, width) channel planes (what an EXR stores, one contiguous plane per
        channel): the first k channels from ``values(f)`` → (N, k) for each frame index f
        (a frame at a time: no (F, N, C) temporaries), then one channel per value of
        ``constants``; ``encode`` (values → dtype) applied to both; padding texels 0."""
        encode = encode or (lambda v: v)
        first = encode(values(0))
        k = first.shape[1]
        out = np.zeros((k + len(constants), self.frames, self.rows_per_frame * self.width), dtype)
        for f in range(self.frames):
            out[:k, f, :self.items] = (first if f == 0 else encode(values(f))).T
        for c, value in enumerate(constants):
            out[k + c, :, :self.items] = encode(np.float32(value))
        return out.reshape(len(out), self.height, self.width)

    def texcoord(self) -> np.ndarray:
        """(N, 2) float32 TEXCOORD_1: each item's texel centre at frame index 0, v from the top."""
        i = np.arange(self.items)
        return np.stack([(i % self.width + 0.5) / self.width,
                         (i // self.width + 0.5) / self.height], 1).astype(np.float32)

    def to_json(self) -> dict:
        return {"width": self.width, "rows_per_frame": self.rows_per_frame, "height": self.height}


def bounds(values: np.ndarray, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) (3,) float64 of (..., 3) ``values`` where ``mask`` (...,) holds; zeros when
    nothing does."""
    if mask is None:  # the quick path: min and max in the values' own type
        v = np.asarray(values)
        if not v.size:
            return np.zeros(3), np.zeros(3)
        # reduce over the leading axis first: long contiguous rows, not a (M, 3) column walk
        rows = v.reshape(-1, v.shape[-2] * 3) if v.ndim > 2 else v.reshape(1, -1)
        lo = rows.min(0).reshape(-1, 3).min(0).astype(np.float64)
        hi = rows.max(0).reshape(-1, 3).max(0).astype(np.float64)
        if np.isfinite(lo).all() and np.isfinite(hi).all():
            return lo, hi
    v = np.asarray(values, np.float64).reshape(-1, 3)
    if mask is not None:
        v = v[np.asarray(mask).reshape(-1)]
    v = v[np.isfinite(v).all(axis=1)]
    if not len(v):
        return np.zeros(3), np.zeros(3)
    return v.min(0), v.max(0)


def extent(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """max - min per axis, 1 where they are equal (so a flat axis normalises to 0, not nan)."""
    e = np.asarray(hi, np.float64) - np.asarray(lo, np.float64)
    return np.where(e > 0, e, 1.0)


def normalise(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(..., 3) values → (values - lo) / extent in [0, 1], float64."""
    return (np.asarray(values, np.float64) - lo) / extent(lo, hi)


def oct_encode(normals: np.ndarray) -> np.ndarray:
    """(..., 3) directions → (..., 2) float32 octahedral coordinates in [-1, 1] (zero → +z)."""
    n = np.asarray(normals, np.float32)
    s = np.abs(n).sum(-1, keepdims=True)
    zero = s[..., 0] == 0
    s[zero] = 1.0
    xy = n[..., :2] / s
    z = n[..., 2] / s[..., 0]
    z[zero] = 1.0
    lower = z < 0  # the lower hemisphere folds over the diagonals
    if lower.any():
        folded = (1.0 - np.abs(xy[lower][:, ::-1])) * np.where(xy[lower] >= 0, 1.0, -1.0)
        xy[lower] = folded
    return xy


def oct_decode(e: np.ndarray) -> np.ndarray:
    """(..., 2) octahedral coordinates in [-1, 1] → (..., 3) unit vectors (the shaders' formula)."""
    e = np.asarray(e, np.float64)
    x, y = e[..., 0], e[..., 1]
    z = 1.0 - np.abs(x) - np.abs(y)
    fx = np.where(z < 0, (1.0 - np.abs(y)) * np.where(x >= 0, 1.0, -1.0), x)
    fy = np.where(z < 0, (1.0 - np.abs(x)) * np.where(y >= 0, 1.0, -1.0), y)
    v = np.stack([fx, fy, z], -1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)
