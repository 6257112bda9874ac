"""The scene's instancers: the guide blocks and the fire and smoke pools, built on InstancerPart."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdShade, Vt

from burnbake.outputs.usd.looks import bind_material
from burnbake.outputs.usd.names import (BLOCKS_PATH, EMISSION_PRIMVAR, MESH_PRIMVARS, OPACITY_PRIMVAR,
                    TEMPERATURE_PRIMVAR)
from burnbake.outputs.usd.parts import InstancerPart, _unit_cube
from burnbake.outputs.usd.prototypes import flame_mesh, puff_mesh
from burnbake.outputs.usd.vt import _checked


@dataclass
class BlocksSpec:
    """The structural blocks (MODEL §5), drawn as guide cubes by /Burn/Blocks.

    midpoints (B, 3) float32 rest midpoints (the positions a time-less read sees); scales (B, 3)
    float32 the cell size along each OBB axis; ids (B,) int64 stable block indices, unique;
    color (3,) float guide colour (displayColor of the cube prototype).
    """

    midpoints: np.ndarray
    scales: np.ndarray
    ids: np.ndarray
    color: tuple = (0.2, 0.6, 1.0)


@dataclass
class ParticleSpec:
    """A fixed particle pool (MODEL §8), drawn by /Burn/Fire or /Burn/Smoke.

    count : the pool length N, the same every frame; 0 writes no instancer at all (write_frame
            then takes None, or a dict of empty arrays)
    size  : the nominal particle diameter in scene units, recorded on the instancer as
            customData burnbake:particleSize. The prototypes are 1 across (a flame 1 tall
            standing along +Y, a puff of diameter 1: io.usd.prototypes), so a particle's scales
            are its sizes in scene units (not multiples of ``size``).
    """

    count: int
    size: float = 1.0


def cache_bytes(*, frames: int, vertices: int, faces: int, uv: bool = False,
                topology: str = "constant", blocks: int = 0, fire: int = 0,
                smoke: int = 0, primvars=None, velocities: bool = True,
                particle_schema: str = "both") -> tuple[int, int]:
    """(bytes one frame adds, bytes of the whole cache) for ``frames`` frames of a mesh of
    ``vertices`` output vertices and ``faces`` triangles, with ``blocks`` guide blocks and pools
    of ``fire`` and ``smoke`` particles: the arrays as written, before the crate compresses
    its integer arrays, so a little over what lands on disk. ``primvars``: the mesh primvars
    written (None: all); ``velocities``: mesh velocities; ``particle_schema``: instancer,
    points or both. The writer's save cap and the bake's size check both use it."""
    sizes = {"displayColor": 12, "burn:temperature": 4, "burn:char": 4, "burn:state": 1,
             "burn:emission": 12}
    chosen = MESH_PRIMVARS if primvars is None else primvars
    # per vertex: points, normals (3 float32 each), velocities, and the chosen primvars
    frame = vertices * (24 + 12 * bool(velocities) + sum(sizes.get(p, 12) for p in chosen))
    # per face: a count and 3 indices, and 3 st indices; once, or every frame when varying
    topo = faces * 4 * (4 + (3 if uv else 0))
    frame += topo if topology == "varying" else 0
    frame += blocks * (12 + 8 + 8)  # positions, quath orientations, an invisible id
    if particle_schema != "points":
        # per instance: positions, velocities, scales, orientations, colours (12 each, quath
        # 8), id and invisible id (8 each), protoIndex (4), one float per float primvar and
        # fire's emission (12)
        frame += fire * (4 * 12 + 3 * 8 + 4 + 4 + 12) + smoke * (4 * 12 + 3 * 8 + 4 + 8)
    if particle_schema != "instancer":
        # per live point at most: positions, velocities (12 each), a width (4), an id (8), a
        # colour (12), the float primvars, fire's emission (12)
        frame += fire * (48 + 4 + 12) + smoke * (48 + 8)
    static = topo + (faces * 3 * 8 if uv else 0) + blocks * 40 + (64 << 10)  # + prims, looks
    return frame, static + frames * frame


def _blocks_part(stage: Usd.Stage, spec: BlocksSpec) -> InstancerPart:
    mid = _checked(spec.midpoints, np.float32, (None, 3), "blocks.midpoints")
    b = len(mid)
    if b == 0:
        raise ValueError("blocks.midpoints: no blocks (pass blocks=None for none)")
    color = _checked(spec.color, np.float32, (3,), "blocks.color")
    part = InstancerPart(stage, BLOCKS_PATH, prototypes={"Cube": _unit_cube}, count=b,
                         purpose=UsdGeom.Tokens.guide)
    guide = UsdGeom.Cube(part.prototypes[0].GetPrim()).CreateDisplayColorPrimvar(
        UsdGeom.Tokens.constant)
    guide.Set(Vt.Vec3fArray.FromNumpy(color[None]))
    # Static: which blocks exist and their size never change; where they are and which are
    # removed does, per frame.
    part.write(Usd.TimeCode.Default(), positions=mid, proto_indices=np.zeros(b, np.int32),
               ids=spec.ids, scales=spec.scales)
    return part


def _pool_count(spec: ParticleSpec, name: str) -> int:
    """The pool length of ``spec``, refused (ValueError) if it or the size is not usable."""
    count = int(spec.count)
    if count != spec.count or count < 0:
        raise ValueError(f"{name}.count: expected an integer >= 0, got {spec.count!r}")
    if not (math.isfinite(spec.size) and spec.size > 0):
        raise ValueError(f"{name}.size: expected > 0, got {spec.size!r}")
    return count


_PROTOTYPES = {"Flame": flame_mesh, "Puff": puff_mesh}


def _particles_part(stage: Usd.Stage, path: Sdf.Path, spec: ParticleSpec, *, proto: str,
                    material: UsdShade.Material, primvars: dict) -> InstancerPart:
    count = _pool_count(spec, path.name.lower())
    primvars = {"displayColor": (Sdf.ValueTypeNames.Color3fArray,
                                 "Linear RGB per particle."), **primvars}
    part = InstancerPart(stage, path, prototypes={proto: _PROTOTYPES[proto]}, count=count,
                         primvars=primvars)
    part.prim.SetCustomDataByKey("burnbake:particleSize", float(spec.size))
    bind_material(part.prototypes[0].GetPrim(), material)
    return part


_BLOCK_KEYS = ("positions", "orientations", "invisible_ids")
_PARTICLE_KEYS = ("positions", "velocities", "scales", "ids", "invisible_ids", "colors")
# pool → (its frame dict's keys, the key of its own value, the float primvars that value goes
# to, {colour primvar: the key of its value}); fire's orientations go to the instancer's own
# attribute
_POOLS = {
    "fire": (_PARTICLE_KEYS + ("temperature", "orientations", "emission"), "temperature",
             (TEMPERATURE_PRIMVAR,), {EMISSION_PRIMVAR: "emission"}),
    "smoke": (_PARTICLE_KEYS + ("opacity",), "opacity", (OPACITY_PRIMVAR, "displayOpacity"), {}),
}


def _frame_dict(d, keys: tuple, name: str) -> dict:
    """``d`` checked to hold exactly ``keys``."""
    if not hasattr(d, "keys"):
        raise ValueError(f"{name}: expected a dict of arrays, got {type(d).__name__}")
    missing, extra = set(keys) - set(d.keys()), set(d.keys()) - set(keys)
    if missing or extra:
        raise ValueError(f"{name}: missing keys {sorted(missing)}, unexpected {sorted(extra)}"
                         f" (expected {', '.join(keys)})")
    return d


def _particle_scales(scales, n: int, name: str) -> np.ndarray:
    """(N, 3) float32 scales from (N, 3), or (N,) uniform ones."""
    s = np.asarray(scales)
    if s.ndim == 1:
        s = np.repeat(_checked(s, np.float32, (n,), name)[:, None], 3, axis=1)
    return s

