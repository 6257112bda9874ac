"""Row-wise vector arithmetic on (N, 3) arrays, for the host-side preparation.

np.cross of two (N, 3) arrays makes its work a dozen temporaries and strided passes; with a
hundred thousand triangles it is several times slower than the three products written out.
The formula is np.cross's own (a1·b2 − a2·b1, …, each product rounded, then subtracted), so
the numbers are the same to the bit.
"""

from __future__ import annotations

import numpy as np


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 3): a[i] × b[i] for (N, 3) arrays a and b (np.cross(a, b), the same numbers)."""
    a = np.asarray(a)
    b = np.asarray(b)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), np.result_type(a, b))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def face_cross(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3): (p1 − p0) × (p2 − p0) of each triangle (twice its area along its normal)."""
    p = np.asarray(points)
    f = np.asarray(faces)
    p0 = p[f[:, 0]]
    return cross_rows(p[f[:, 1]] - p0, p[f[:, 2]] - p0)
