"""Particles as UsdGeom.Points: /Burn/FirePoints and /Burn/SmokePoints (MODEL §10).

A Points prim holds the live particles only, so its length changes from frame to frame; per
point it has widths (diameters), velocities (units per second), ids and the pool's primvars
(displayColor, burn:temperature or burn:opacity and displayOpacity), one value per point. It is
how Houdini writes particles to USD, and what Blender's importer reads whole (its PointInstancer
reader keeps only positions, scales, orientations, proto indices and the mask).

With ``particles.schema: both`` the pool is written twice, so the two are paired the way USD
pairs a cheap and a final representation: the PointInstancer gets purpose ``proxy`` (what
viewports draw), the Points purpose ``render`` (what final renders and Blender's importer, which
imports render purpose and skips proxy, take), with ``proxyPrim`` pointing from the Points to the
instancer. No consumer that honours purposes draws a pool twice.
"""

from __future__ import annotations

import numpy as np
from pxr import Sdf, Usd, UsdGeom, Vt

from burnbake.outputs.usd.names import _EMPTY_EXTENT
from burnbake.outputs.usd.parts import Commit
from burnbake.outputs.usd.vt import _checked, _checked_ints, _members, _sorted_unique, _to_vt

# per-point primvar types → (VtArray type, per-point shape); types Blender's reader converts
# (it stops reading a prim's primvars at the first type it does not know)
_LAYOUTS = {
    Sdf.ValueTypeNames.FloatArray: (Vt.FloatArray, ()),
    Sdf.ValueTypeNames.Color3fArray: (Vt.Vec3fArray, (3,)),
}


class PointsPart:
    """A UsdGeom.Points of M points, M free to change every frame.

    primvars : {name: (type name, doc)} per-point primvars (FloatArray → (M,) float32,
               Color3fArray → (M, 3) float32), interpolation vertex: one value per point
    purpose  : a UsdGeom purpose token, or None (default, not authored)
    """

    def __init__(self, stage: Usd.Stage, path: Sdf.Path, *, primvars: dict,
                 purpose: str | None = None):
        self.label = path.name.lower()  # prefixes its error messages: "firepoints.ids: ..."
        points = UsdGeom.Points.Define(stage, path)
        self.prim = points.GetPrim()
        if purpose is not None:
            points.CreatePurposeAttr(purpose)
        self._points = points.CreatePointsAttr()
        self._widths = points.CreateWidthsAttr()
        points.SetWidthsInterpolation(UsdGeom.Tokens.vertex)
        self._velocities = points.CreateVelocitiesAttr()
        self._ids = points.CreateIdsAttr()
        self._extent = points.CreateExtentAttr()
        api = UsdGeom.PrimvarsAPI(points)
        self._primvars = {}
        for name, (type_name, doc) in primvars.items():
            if type_name not in _LAYOUTS:
                raise ValueError(f"primvar {name}: unsupported type {type_name}")
            pv = api.CreatePrimvar(name, type_name, UsdGeom.Tokens.vertex)
            if doc:
                pv.GetAttr().SetDocumentation(doc)
            self._primvars[name] = (pv.GetAttr(), *_LAYOUTS[type_name])

    def prepare(self, *, positions, velocities, widths, ids, primvars) -> Commit:
        """Check and convert one frame (as in write()); returns the commit that writes it."""
        try:
            return self._prepare(positions, velocities, widths, ids, primvars)
        except ValueError as e:
            raise ValueError(f"{self.label}.{e}") from None

    def _prepare(self, positions, velocities, widths, ids, primvars) -> Commit:
        pts = _checked(positions, np.float32, (None, 3), "positions")
        m = len(pts)
        w = _checked(widths, np.float32, (m,), "widths")
        a = _checked_ints(ids, np.int64, (m,), "ids")
        if _sorted_unique(a) is None:
            raise ValueError("ids: not unique (an id names one point)")
        values = [
            (self._points, _to_vt(Vt.Vec3fArray, pts)),
            (self._widths, _to_vt(Vt.FloatArray, w)),
            (self._velocities,
             _to_vt(Vt.Vec3fArray, _checked(velocities, np.float32, (m, 3), "velocities"))),
            (self._ids, _to_vt(Vt.Int64Array, a)),
            (self._extent, Vt.Vec3fArray.FromNumpy(points_extent(pts, w))),
        ]
        if set(primvars) != set(self._primvars):
            raise ValueError(f"primvars: expected {sorted(self._primvars)}, got {sorted(primvars)}")
        for name, value in primvars.items():
            attr, vt_type, tail = self._primvars[name]
            values.append((attr, _to_vt(vt_type, _checked(value, np.float32, (m, *tail), name))))

        def commit(time: Usd.TimeCode) -> None:
            for attr, value in values:
                attr.Set(value, time)

        return commit

    def write(self, time: Usd.TimeCode, **arrays) -> None:
        """Sample one frame at ``time``: positions (M, 3) float32; velocities (M, 3) float32
        units per second; widths (M,) float32 diameters; ids (M,) int64, unique; primvars
        {name: (M,) or (M, 3) float32}, every declared one. M may differ between frames."""
        self.prepare(**arrays)(time)


def points_extent(points: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """(2, 3) float32 bounds of spheres at ``points`` (M, 3) of diameters ``widths`` (M,), as
    UsdGeom.Points.ComputeExtent gives them; USD's empty box for M = 0."""
    if len(points) == 0:
        return _EMPTY_EXTENT
    r = widths[:, None] * np.float32(0.5)
    return np.stack([(points - r).min(axis=0), (points + r).max(axis=0)]).astype(np.float32)


def pool_points(d: dict, primvars: dict, live: np.ndarray | None = None) -> dict:
    """The live particles of one pool frame ``d`` (a writer's fire/smoke dict: positions,
    velocities, scales (N,) or (N, 3), ids, invisible_ids, ...) as PointsPart.prepare's
    arguments. ``primvars`` {name: (N,) or (N, 3) array} are the pool's per-particle values.

    Live = not in invisible_ids; ``live`` (N,) bool, when given, is that mask already found
    (the pool's instancer found it checking the same ids). widths = the scales (diameters of
    the sphere prototype); for non-uniform (N, 3) scales their mean, the diameter of a sphere
    about as large.
    """
    ids = _checked_ints(d["ids"], np.int64, (None,), "ids")
    if live is None or len(live) != len(ids):
        hidden = _checked_ints(d["invisible_ids"], np.int64, (None,), "invisible_ids")
        live = ~_members(np.sort(hidden), ids)
    n = len(ids)

    def rows(a, name):  # one row per slot, checked before the live ones are picked
        a = np.asarray(a, np.float32)
        if a.ndim == 0 or len(a) != n:
            raise ValueError(f"{name}: expected {n} rows (one per id), got shape {a.shape}")
        return a

    scales = rows(d["scales"], "scales")
    widths = scales.mean(axis=1) if scales.ndim == 2 else scales
    return dict(
        positions=rows(d["positions"], "positions")[live],
        velocities=rows(d["velocities"], "velocities")[live],
        widths=widths[live], ids=ids[live],
        primvars={name: rows(v, name)[live] for name, v in primvars.items()},
    )


def pair_proxy(instancer: Usd.Prim, points: Usd.Prim) -> None:
    """Mark ``instancer`` the proxy and ``points`` the render representation of one pool."""
    UsdGeom.Imageable(instancer).CreatePurposeAttr(UsdGeom.Tokens.proxy)
    render = UsdGeom.Imageable(points)
    render.CreatePurposeAttr(UsdGeom.Tokens.render)
    render.CreateProxyPrimRel().SetTargets([instancer.GetPath()])
