"""A cache's faces as triangles (what the preview draws and the VAT's carrier holds)."""

from __future__ import annotations

import numpy as np


def triangulate(counts: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangles of faces with ``counts`` corners: (T, 3) int64 positions in ``indices``
    (face-vertex order) and (T,) int64 the face each came from. Faces under 3 corners draw
    nothing."""
    counts = np.asarray(counts, np.int64)
    if len(counts) and (counts == 3).all():
        return np.arange(3 * len(counts)).reshape(-1, 3), np.arange(len(counts))
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    fans = np.maximum(counts - 2, 0)
    face = np.repeat(np.arange(len(counts)), fans)
    k = np.arange(fans.sum()) - np.repeat(np.cumsum(fans) - fans, fans)  # fan index in its face
    first = start[face]
    return np.stack([first, first + k + 1, first + k + 2], 1), face
