"""Resolving a preset on a mesh: regions to per-vertex constants, points and lengths to
scene units (MODEL §7)."""



import fnmatch
import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from burnbake.base.errors import InputError

from burnbake.inputs.preset.schema import Preset, Region, _fmt

_INT32_MAX = 2**31 - 1


# --------------------------------------------------------------------------------------------
# Resolving to per-vertex constants


@dataclass(frozen=True)
class VertexParams:
    """Per-vertex constants after regions (MODEL §7). V = number of rest-mesh vertices.

    flammability:       (V,) int32   L0, steps; 0 = INERT
    meltability:        (V,) float32 ε (edge values are made from these by the model)
    displacement_scale: (V,) float32 β
    density:            (V,) float32 ρ
    bond_strength:      (V,) float32 φ
    rotation_scale:     (V,) float32 γ (the model averages it per block, like β, ρ, φ)
    region_of_vertex:   (V,) int16   index of the last region that set the vertex, -1 none
    """

    flammability: np.ndarray
    meltability: np.ndarray
    displacement_scale: np.ndarray
    density: np.ndarray
    bond_strength: np.ndarray
    rotation_scale: np.ndarray
    region_of_vertex: np.ndarray


def burn_steps(burn_time: float, dt: float) -> int:
    """L = round(burn_time / dt), half up; a burn_time > 0 never rounds to 0 (that would be INERT)."""
    if burn_time <= 0:
        return 0
    steps = math.floor(burn_time / dt + 0.5)
    return max(1, steps)


def _flammability(flammability: int | None, burn_time: float | None, dt: float, where: str) -> int:
    if flammability is not None:
        return int(flammability)
    steps = burn_steps(float(burn_time), dt)
    if steps > _INT32_MAX:
        raise InputError(where, f"expected a burn_time under {_INT32_MAX * dt:.6g} s at dt {dt:.6g} s, "
                                f"got {burn_time:g} ({steps} steps)")
    return steps


def _aabb(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(mesh.vertices, dtype=np.float64)
    return v.min(axis=0), v.max(axis=0)


def resolve_point(preset: Preset, mesh: Any, p: Sequence[float]) -> np.ndarray:
    """(3,) float64 absolute position of a preset position: an AABB fraction (relative) or as is."""
    q = np.asarray(p, dtype=np.float64).reshape(3)
    if preset.units == "absolute":
        return q.copy()
    lo, hi = _aabb(mesh)
    return lo + q * (hi - lo)


def resolve_length(preset: Preset, mesh: Any, value: float) -> float:
    """Absolute length of a preset length: value · D (relative) or as is."""
    return float(value) * float(mesh.diagonal) if preset.units == "relative" else float(value)


def _select(preset: Preset, mesh: Any, region: Region, i: int) -> np.ndarray:
    """(V,) bool: the vertices region ``i`` selects."""
    v = np.asarray(mesh.vertices, dtype=np.float64)
    tol = 1e-9 * float(mesh.diagonal)  # a box at fractions 0..1 must hold the extreme vertices
    where = f"{preset.source}: regions[{i}]"
    if region.box is not None:
        lo = resolve_point(preset, mesh, region.box.min) - tol
        hi = resolve_point(preset, mesh, region.box.max) + tol
        return np.all((v >= lo) & (v <= hi), axis=1)
    if region.sphere is not None:
        c = resolve_point(preset, mesh, region.sphere.center)
        r = resolve_length(preset, mesh, region.sphere.radius) + tol
        return np.einsum("ij,ij->i", v - c, v - c) <= r * r
    if region.material is not None:
        # A group answers to every name in its aliases (RestMesh.group_aliases: group, geometry,
        # material and node names) when the mesh has them, else to its group name.
        aliases = tuple(getattr(mesh, "group_aliases", ()) or ((n,) for n in mesh.group_names))
        hit = [g for g, names in enumerate(aliases)
               if any(fnmatch.fnmatchcase(n, region.material) for n in names)]
        if not hit:
            # every name once, in order; bare node indices ("0", "2") say nothing to a reader
            names = [n for n in dict.fromkeys(n for group in aliases for n in group) if not n.isdigit()]
            shown = ", ".join(repr(n) for n in names[:20])
            shown += f" … and {len(names) - 20} more" if len(names) > 20 else ""
            raise InputError(
                f"{where}.material",
                f"expected a pattern matching a material or group of {mesh.source}, got {_fmt(region.material)} "
                f"(available: {shown or 'none'})",
            )
        faces = np.asarray(mesh.faces)[np.isin(np.asarray(mesh.face_group), hit)]
        mask = np.zeros(len(v), dtype=bool)
        mask[faces.ravel()] = True
        return mask
    sel = region.vertex_color
    if mesh.vertex_color is None:
        raise InputError(
            f"{where}.vertex_color", f"expected a mesh with vertex colours, got {mesh.source} without any"
        )
    ch = np.asarray(mesh.vertex_color)[:, "rgba".index(sel.channel)]
    return (ch >= np.float32(sel.min)) & (ch <= np.float32(sel.max))


def resolve_vertex_params(preset: Preset, mesh: Any, dt: float) -> VertexParams:
    """Per-vertex L0, ε, β, ρ, φ, γ: the preset's values, then each region in order (later wins).

    ``mesh`` is a RestMesh (vertices, faces, face_group, group_names, vertex_color, source,
    diagonal); ``dt`` is the step in seconds (burn_time → L = round(burn_time / dt)).
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a positive finite number of seconds, got {dt!r}")
    n = len(mesh.vertices)
    src = preset.source
    d = preset.deform
    L0 = _flammability(preset.burn.flammability, preset.burn.burn_time, dt, f"{src}: burn.burn_time")
    flammability = np.full(n, L0, dtype=np.int32)
    floats = {
        name: np.full(n, getattr(d, name), dtype=np.float32)
        for name in ("meltability", "displacement_scale", "density", "bond_strength")
    }
    floats["rotation_scale"] = np.full(n, preset.structure.rotation_scale, dtype=np.float32)
    region_of_vertex = np.full(n, -1, dtype=np.int16)
    for i, region in enumerate(preset.regions):
        mask = _select(preset, mesh, region, i)
        s = region.set
        if s.flammability is not None or s.burn_time is not None:
            where = f"{src}: regions[{i}].set.burn_time"
            flammability[mask] = _flammability(s.flammability, s.burn_time, dt, where)
        for name, arr in floats.items():
            value = getattr(s, name)
            if value is not None:
                arr[mask] = value
        region_of_vertex[mask] = i
    return VertexParams(flammability=flammability, region_of_vertex=region_of_vertex, **floats)

