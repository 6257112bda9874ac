"""numpy → Vt array conversion (a shape check, then one copy into a new VtArray) and the
extents USD wants beside the arrays."""

from __future__ import annotations

import ctypes
import math

import numpy as np
from pxr import Vt

from burnbake.outputs.usd.names import _EMPTY_EXTENT


def _checked(a, dtype, shape: tuple, name: str) -> np.ndarray:
    """``a`` as a C-contiguous array of ``dtype``; ``shape`` entries of None match any length."""
    a = np.ascontiguousarray(a, dtype=dtype)
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {a.shape}")
    return a


def _checked_ints(a, dtype, shape: tuple, name: str) -> np.ndarray:
    """_checked for index and id arrays: a float array is refused rather than truncated (an
    empty one of any dtype is fine, so a plain ``[]`` will do)."""
    raw = np.asarray(a)
    if raw.size and raw.dtype.kind not in "iub":
        raise ValueError(f"{name}: expected integers, got {raw.dtype}")
    return _checked(raw, dtype, shape, name)


def _sorted_unique(a: np.ndarray) -> np.ndarray | None:
    """``a`` sorted, or None where a value repeats (one sort: an id check every frame, for
    each pool, where np.unique and two np.isin sorted three times)."""
    s = np.sort(a)
    return None if _repeats(s) else s


def _repeats(s: np.ndarray) -> bool:
    """Whether the sorted ``s`` holds a value twice."""
    return s.size > 1 and not (s[1:] != s[:-1]).all()


def _id_order(a: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(order, a[order]): ``a`` sorted by its argsort, or None where a value repeats. The
    order lets _hidden_mask find each hidden id's instance with one binary search."""
    order = np.argsort(a, kind="stable")
    s = a[order]
    return None if _repeats(s) else (order, s)


def _hidden_mask(order: np.ndarray, sorted_names: np.ndarray,
                 hidden: np.ndarray) -> np.ndarray | None:
    """visible (N,) bool for instances named ``sorted_names`` = names[order] (unique, as
    _id_order gives them): False where the name is in ``hidden``; None where a hidden value
    names no instance. One search of the hidden among the names does both (the membership
    check and ~np.isin(names, hidden)), where two searches and a sort of the hidden did."""
    visible = np.ones(len(order), bool)
    if hidden.size == 0:
        return visible
    if sorted_names.size == 0:
        return None
    at = np.searchsorted(sorted_names, hidden)
    np.minimum(at, sorted_names.size - 1, out=at)
    if not (sorted_names[at] == hidden).all():
        return None
    visible[order[at]] = False
    return visible


def _members(sorted_names: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Which of ``values`` are in ``sorted_names`` (ascending): np.isin(values, sorted_names)
    by binary search, (len(values),) bool."""
    if sorted_names.size == 0:
        return np.zeros(len(values), bool)
    at = np.searchsorted(sorted_names, values)
    np.minimum(at, sorted_names.size - 1, out=at)
    return sorted_names[at] == values


def _copy_into_new(vt_type, a: np.ndarray):
    """A new ``vt_type`` holding ``a`` (C-contiguous, matching dtype), by one memcpy.

    FromNumpy converts element by element (~1 GB/s: 1.2 ms for 100k points); a freshly
    allocated VtArray is owned by us alone, so filling its buffer directly is safe and ~10x
    faster. Its numpy view is read-only only because Python cannot see that it is unshared.
    """
    out = vt_type(len(a))
    view = np.asarray(out)
    if view.nbytes != a.nbytes:
        raise AssertionError("VtArray buffer does not match the array")  # caught by the probe
    ctypes.memmove(view.ctypes.data, a.ctypes.data, a.nbytes)
    return out


# Every VtArray type this module fills, with the numpy layout it copies from. Vt.QuathArray
# holds (i, j, k, real) halves, the same order the callers give (and FromNumpy takes).
_VT_LAYOUTS = (
    (Vt.Vec3fArray, np.float32, (3,)),
    (Vt.Vec2fArray, np.float32, (2,)),
    (Vt.FloatArray, np.float32, ()),
    (Vt.IntArray, np.int32, ()),
    (Vt.UCharArray, np.uint8, ()),
    (Vt.Int64Array, np.int64, ()),
    (Vt.QuathArray, np.float16, (4,)),
)


def _direct_copy_works() -> bool:
    """Whether _copy_into_new round-trips every type above on this USD build (else FromNumpy)."""
    try:
        for vt_type, dtype, tail in _VT_LAYOUTS:
            probe = np.arange(4 * math.prod(tail), dtype=dtype).reshape((4, *tail))
            if not np.array_equal(np.asarray(_copy_into_new(vt_type, probe)), probe):
                return False
        return True
    except Exception:
        return False


_DIRECT_COPY = _direct_copy_works()


def _to_vt(vt_type, a: np.ndarray):
    return _copy_into_new(vt_type, a) if _DIRECT_COPY else vt_type.FromNumpy(a)


def _vec3f(a, n: int | None, name: str) -> Vt.Vec3fArray:
    return _to_vt(Vt.Vec3fArray, _checked(a, np.float32, (n, 3), name))


def _floats(a, n: int | None, name: str) -> Vt.FloatArray:
    return _to_vt(Vt.FloatArray, _checked(a, np.float32, (n,), name))


def _ints(a, n: int | None, name: str) -> Vt.IntArray:
    return _to_vt(Vt.IntArray, _checked(a, np.int32, (n,), name))


def _uchars(a, n: int | None, name: str) -> Vt.UCharArray:
    """Small non-negative integers (< 256) as a UCharArray; others refused."""
    raw = _checked_ints(a, np.int64, (n,), name)
    if raw.size and (raw.min() < 0 or raw.max() > 255):
        raise ValueError(f"{name}: expected integers in [0, 255]")
    return _to_vt(Vt.UCharArray, raw.astype(np.uint8))


def _extent(points: np.ndarray) -> Vt.Vec3fArray:
    """The (2, 3) float32 axis-aligned bounds of ``points`` (V, 3); a NaN point gives NaN bounds."""
    # Reducing the contiguous (3, V) transpose is ~20x faster than min(axis=0) on (V, 3).
    cols = np.ascontiguousarray(points.T)
    return Vt.Vec3fArray.FromNumpy(np.stack([cols.min(axis=1), cols.max(axis=1)]))


def _rotation_rows(q: np.ndarray):
    """The rotations (column vectors) of quaternions ``q`` (N, 4) as (i, j, k, real): three
    rows of three (N,) float64 columns, row i giving output axis i.

    Not normalised: PointInstancer's instance transforms use this formula on the stored quath
    as is, so a half quaternion a little off unit length gives the matrix USD draws."""
    x, y, z, w = np.ascontiguousarray(q.astype(np.float64).T)
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
            (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
            (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))


def _instancer_extent(positions, proto_bounds, proto_indices, scales, orientations, visible):
    """The (2, 3) float32 bounds of a PointInstancer's visible instances, as USD computes them:
    each prototype's extent box, scaled, rotated and moved, then boxed again. (Computed here, not
    by ComputeExtentAtTime: it needs the arrays on the stage first, and it bounds only
    default-purpose prototypes, so it gives the guide blocks an empty box.)

    positions (N, 3) float32; proto_bounds (P, 2, 3) float64 prototype extents; proto_indices
    (N,) int32; scales (N, 3) float32 or None; orientations (N, 4) (i, j, k, real) or None;
    visible (N,) bool or None (all). No visible instance gives the empty box.
    """
    if visible is not None:
        positions, proto_indices = positions[visible], proto_indices[visible]
        scales = None if scales is None else scales[visible]
        orientations = None if orientations is None else orientations[visible]
    if len(positions) == 0:
        return _EMPTY_EXTENT
    if len(proto_bounds) == 1:  # one prototype (all of ours): broadcast, no gather
        lo, hi = proto_bounds[0]
    else:
        lo, hi = proto_bounds[proto_indices, 0], proto_bounds[proto_indices, 1]
    center, half = (lo + hi) / 2, (hi - lo) / 2
    if scales is not None:
        center, half = center * scales, half * np.abs(scales)
    if orientations is None:
        center = center + positions
        # reduced along contiguous rows of the transposes, as in _extent
        lo = np.ascontiguousarray((center - half).T)
        hi = np.ascontiguousarray((center + half).T)
        return np.stack([lo.min(axis=1), hi.max(axis=1)]).astype(np.float32)
    # rotated boxes, one axis at a time over (N,) columns: each rotation row applied to the
    # centre and (in absolute value) to the half sizes, without (N, 3, 3) matrices and their
    # einsums (4x the time for a flame pool's frame)
    rows = _rotation_rows(orientations)
    c = [center[..., j] for j in range(3)]
    h = [half[..., j] for j in range(3)]
    p = np.ascontiguousarray(positions.T)
    lo, hi = np.empty(3), np.empty(3)
    for i, (a, b, d) in enumerate(rows):
        mid = a * c[0] + b * c[1] + d * c[2] + p[i]
        reach = np.abs(a) * h[0] + np.abs(b) * h[1] + np.abs(d) * h[2]
        lo[i], hi[i] = (mid - reach).min(), (mid + reach).max()
    return np.stack([lo, hi]).astype(np.float32)
