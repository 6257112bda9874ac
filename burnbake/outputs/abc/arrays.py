"""numpy arrays as the PyImath arrays the Alembic bindings take, and the one rule they need.

The bindings' samples (OPolyMeshSchemaSample, O*GeomParamSample, ...) keep a raw pointer into
the imath arrays they are given, not a reference: an array dropped before ``set()`` returns is
freed and its memory written as garbage (widths read back as 1e-45). So every array of a frame
is made through a `Held` and lives until that frame is written.
"""

from __future__ import annotations

import numpy as np

_INT32_MAX = np.iinfo(np.int32).max


class Held:
    """The imath arrays of one frame, kept alive until the frame is set (see the module).

    ``imath`` is the PyImath module the alembic3d wheel ships.
    """

    def __init__(self, imath):
        self.imath = imath
        self.arrays: list = []

    def _keep(self, array):
        self.arrays.append(array)
        return array

    def v3f(self, a) -> object:
        """(N, 3) → V3fArray (points, normals, velocities)."""
        return self._keep(self.imath.V3fArrayFromBuffer(_contiguous(a, np.float32, 3)))

    def c3f(self, a) -> object:
        """(N, 3) → C3fArray (colours); PyImath has no C3f buffer reader, so through a V3fArray."""
        return self._keep(self.imath.C3fArray(self.v3f(a)))

    def v2f(self, a) -> object:
        """(N, 2) → V2fArray (uvs)."""
        return self._keep(self.imath.V2fArrayFromBuffer(_contiguous(a, np.float32, 2)))

    def floats(self, a) -> object:
        """(N,) → FloatArray (widths, scalar attributes)."""
        return self._keep(self.imath.FloatArrayFromBuffer(_contiguous(a, np.float32, None)))

    def ints(self, a, what: str) -> object:
        """(N,) non-negative integers → IntArray; the bindings widen it to the property's type
        (uint64 for Points ids, int32 for face indices). ValueError naming ``what`` for values
        outside [0, 2**31)."""
        a = np.asarray(a).reshape(-1)
        if len(a) and (a.min() < 0 or a.max() > _INT32_MAX):
            raise ValueError(f"{what}: expected integers in [0, {_INT32_MAX}], "
                             f"got [{a.min()}, {a.max()}]")
        return self._keep(self.imath.IntArrayFromBuffer(_contiguous(a, np.int32, None)))


def _contiguous(a, dtype, width: int | None) -> np.ndarray:
    a = np.asarray(a, dtype)
    a = a.reshape(-1) if width is None else a.reshape(-1, width)
    return np.ascontiguousarray(a)
