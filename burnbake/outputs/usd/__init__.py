"""The USD cache: a streaming writer for a bake and a reader for `burnbake info` (MODEL §10).

    /Burn          Xform, the default prim; customData = the bake's metadata
      Mesh         Mesh: per frame points, normals, extent, displayColor (albedo), primvars
                   burn:emission (glow), burn:temperature, burn:char, burn:state; topology and
                   st once (`constant`), or faceVertexCounts/Indices and the st indices per
                   frame (`varying`)
      Blocks       PointInstancer, purpose guide, prototype Prototypes/Cube (size 1): ids, scales,
                   protoIndices once; positions, orientations, invisibleIds, extent per frame
      Fire         PointInstancer, prototype Prototypes/Flame (a low-poly Mesh 1 tall along +Y):
                   positions, velocities, orientations, scales, ids, protoIndices,
                   invisibleIds, extent and primvars displayColor, burn:temperature,
                   burn:emission (one value per instance) per frame
      Smoke        the same with Prototypes/Puff (a Mesh sphere), no orientations, and
                   primvars displayColor, burn:opacity, displayOpacity
      FirePoints   Points (particles.schema points or both): the live flames only, per frame
                   points, widths, velocities, ids, extent and Fire's primvars per point;
                   purpose render beside a proxy Fire instancer (both), else default
      SmokePoints  the same for the smoke pool
      Looks        Scope of UsdPreviewSurface materials: Burnt (the mesh), Flame, Smoke

`CacheWriter` owns the stage, its metadata, the periodic saves and the temp-file/rename lifecycle.
Each part of the scene (MeshPart, and an InstancerPart for blocks, fire and smoke) is a small class
that defines its prims once and writes its own arrays at a time code. A part checks and converts a
frame's arrays in prepare() and only then writes them, so the writer can refuse a bad frame before
any part has touched the stage.

The package, by what its modules hold: names (prim paths, primvar names), vt (numpy → Vt
arrays, extents), looks (materials), parts (MeshPart, InstancerPart), scene (blocks and particle
pools), points (the pools as UsdGeom.Points), writer (CacheWriter), reader (info and frames),
checks (what makes a stage usable by info and preview: composed cleanly, points finite,
burn:state), target (the temporary, the lock, stale files, check_target).
It takes numpy arrays and plain values; it knows nothing of numba, presets or click.
"""

from burnbake.outputs.usd.looks import bind_material, define_flame_material, define_looks, define_smoke_material
from burnbake.outputs.usd.names import (BLOCKS_PATH, CHAR_PRIMVAR, EMISSION_PRIMVAR, FIRE_PATH, FIRE_POINTS_PATH,
                    INSTANCERS,
                    LOOKS_PATH, MESH_PATH, MESH_PRIMVARS, OPACITY_PRIMVAR, PARTICLE_SCHEMAS,
                    POINTS, ROOT_PATH,
                    SMOKE_PATH, SMOKE_POINTS_PATH, STATE_NAMES, STATE_PRIMVAR,
                    TEMPERATURE_PRIMVAR, TOPOLOGIES)
from burnbake.outputs.usd.parts import InstancerPart, MeshPart
from burnbake.outputs.usd.points import PointsPart
from burnbake.outputs.usd.reader import (CacheInfo, CacheReader, read_cache_info, read_instancer_frame,
                     read_mesh_frame, read_points_frame)
from burnbake.outputs.usd.scene import BlocksSpec, ParticleSpec
from burnbake.outputs.usd.writer import CacheWriter, check_target

__all__ = [
    "BLOCKS_PATH", "CHAR_PRIMVAR", "EMISSION_PRIMVAR", "FIRE_PATH", "FIRE_POINTS_PATH", "INSTANCERS", "LOOKS_PATH",
    "MESH_PATH", "MESH_PRIMVARS", "OPACITY_PRIMVAR", "PARTICLE_SCHEMAS", "POINTS", "ROOT_PATH",
    "SMOKE_PATH", "SMOKE_POINTS_PATH", "STATE_NAMES", "STATE_PRIMVAR", "TEMPERATURE_PRIMVAR",
    "TOPOLOGIES", "BlocksSpec", "CacheInfo", "CacheReader", "CacheWriter", "InstancerPart", "MeshPart",
    "ParticleSpec", "PointsPart", "bind_material", "check_target", "define_flame_material",
    "define_looks", "define_smoke_material", "read_cache_info", "read_instancer_frame",
    "read_mesh_frame", "read_points_frame",
]
