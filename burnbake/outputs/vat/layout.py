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

    def texture(self, per_frame: np.ndarray, fill=0.0) -> np.ndarray:
        """(F, N, C) values → the (height, width, C) image, padding texels ``fill``."""
        f, n, c = per_frame.shape
        out = np.full((f, self.rows_per_frame * self.width, c), fill, per_frame.dtype)
        out[:, :n] = per_frame
        return out.reshape(self.height, self.width, c)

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
    """(..., 3) directions → (..., 2) octahedral coordinates in [-1, 1] (zero vectors → +z)."""
    n = np.asarray(normals, np.float64)
    s = np.abs(n).sum(-1, keepdims=True)
    n = np.where(s > 0, n / np.where(s > 0, s, 1.0), np.array([0.0, 0.0, 1.0]))
    xy = n[..., :2]
    sign = np.where(xy >= 0, 1.0, -1.0)
    folded = (1.0 - np.abs(xy[..., ::-1])) * sign  # the lower hemisphere folds over the diagonals
    return np.where(n[..., 2:3] >= 0, xy, folded)


def oct_decode(e: np.ndarray) -> np.ndarray:
    """(..., 2) octahedral coordinates in [-1, 1] → (..., 3) unit vectors (the shaders' formula)."""
    e = np.asarray(e, np.float64)
    x, y = e[..., 0], e[..., 1]
    z = 1.0 - np.abs(x) - np.abs(y)
    fx = np.where(z < 0, (1.0 - np.abs(y)) * np.where(x >= 0, 1.0, -1.0), x)
    fy = np.where(z < 0, (1.0 - np.abs(x)) * np.where(y >= 0, 1.0, -1.0), y)
    v = np.stack([fx, fy, z], -1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)
