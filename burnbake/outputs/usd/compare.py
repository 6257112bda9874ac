"""Two caches compared sample by sample: what `burnbake compare` prints (CPU against CUDA).

Every prim and attribute of either stage, at its default and every time sample: integer,
boolean and text values must be equal; floats may differ by ``tolerance`` times the cache's
diagonal D for lengths (points, positions, velocities, scales, extents) and by ``tolerance``
for the rest (normals, colours, temperatures, orientations, opacity).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pxr import Usd

from burnbake.outputs.usd.reader import _open_stage
from burnbake.outputs.usd.names import ROOT_PATH

# attributes whose values are lengths (or lengths per second) in scene units
_LENGTHS = ("points", "positions", "velocities", "scales", "extent")


@dataclass
class CacheComparison:
    """differences: one line per attribute that differs (at its first differing sample);
    worst: attribute path → the largest float difference seen (in its tolerance's units:
    lengths ÷ D); samples: values compared."""

    differences: list[str] = field(default_factory=list)
    worst: dict[str, float] = field(default_factory=dict)
    samples: int = 0

    @property
    def same(self) -> bool:
        return not self.differences


def _attributes(stage) -> dict[str, Usd.Attribute]:
    return {str(a.GetPath()): a for prim in stage.Traverse() for a in prim.GetAttributes()
            if a.HasAuthoredValue()}


def _gap(x, y) -> tuple[bool, float]:
    """(floating, gap): the largest difference of two float values, or for anything else 0
    when equal and inf when not (a shape mismatch, a missing value)."""
    if x is None or y is None:
        return False, 0.0 if x is None and y is None else float("inf")
    a, b = np.asarray(x), np.asarray(y)
    if a.shape != b.shape:
        return False, float("inf")
    if a.dtype.kind == "f" and b.dtype.kind == "f":
        # at least 1-D: a scalar attribute's difference is a numpy scalar, not an array
        diff = np.atleast_1d(np.abs(a.astype(np.float64) - b.astype(np.float64)))
        # a NaN differs from everything, itself included (NaN > tolerance would be False)
        diff[np.isnan(diff)] = np.inf
        return True, float(diff.max()) if diff.size else 0.0
    return False, 0.0 if np.array_equal(a, b) else float("inf")


def compare_caches(path_a, path_b, tolerance: float = 1e-5) -> CacheComparison:
    """Compare two caches (InputError for a missing or non-burnbake file, or a tolerance that
    is not a finite number >= 0)."""
    import math

    from burnbake.base.errors import InputError

    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance >= 0):
        raise InputError("--tolerance", f"expected a finite number >= 0, got {tolerance}")
    a, b = _open_stage(path_a), _open_stage(path_b)
    out = CacheComparison()
    meta = a.GetRootLayer().GetPrimAtPath(ROOT_PATH).customData.get("burnbake", {})
    diagonal = float(meta.get("diagonal", 1.0))
    attrs_a, attrs_b = _attributes(a), _attributes(b)
    for path in sorted(set(attrs_a) ^ set(attrs_b)):
        out.differences.append(f"{path}: only in {path_a if path in attrs_a else path_b}")
    for path in sorted(set(attrs_a) & set(attrs_b)):
        x, y = attrs_a[path], attrs_b[path]
        times = x.GetTimeSamples()
        if times != y.GetTimeSamples():
            out.differences.append(f"{path}: time samples differ")
            continue
        length = path.rsplit(".", 1)[-1] in _LENGTHS
        scale = diagonal if length else 1.0
        for t in [Usd.TimeCode.Default()] + [Usd.TimeCode(t) for t in times]:
            out.samples += 1
            floating, gap = _gap(x.Get(t), y.Get(t))
            if floating:
                out.worst[path] = max(out.worst.get(path, 0.0), gap / scale)
            if gap > tolerance * scale:
                when = "default" if t.IsDefault() else f"frame {t.GetValue():g}"
                what = (f"differs by {gap / scale:.3g}{' D' if length else ''} > {tolerance:g}"
                        if floating else "values differ")
                out.differences.append(f"{path} at {when}: {what}")
                break
    return out
