"""Presets: the schema, loading and validation, and regions resolved to per-vertex constants.

A preset is a YAML file (built-in ones live in ``presets/``, installed as ``burnbake.presets``).
Every value has a default, so a file needs only the keys it changes (but one that says nothing,
empty or comments only, is refused: it is more likely a mistake than a wish for the defaults). Lengths and speeds are relative to
D, the rest mesh's bounding-box diagonal, unless ``units: absolute`` (MODEL §0); the symbols follow
the paper's Table 1 (MODEL §7).

The package, by what its modules hold: schema (the pydantic models), yaml_reader (the safe
YAML loader with limits), messages (validation errors as one line), loading (names and paths,
extends, --set; load, dump, list, warn), regions (per-vertex constants on a mesh).

Public API::

    load_preset(spec, overrides=()) -> Preset        # built-in name or .yaml path, plus --set items
    preset_yaml(preset) -> str                       # full resolved YAML (loads back equal)
    preset_warnings(preset, mesh=None) -> list[str]  # one-line warnings, nothing refused
    list_presets() -> list[tuple[str, str]]          # (name, description) of the built-ins
    resolve_vertex_params(preset, mesh, dt) -> VertexParams
    resolve_point(preset, mesh, p) -> (3,) float64
    resolve_length(preset, mesh, value) -> float

Every failure is an :class:`~burnbake.base.errors.InputError` with one line
``<file>: <dotted.key>: <what was expected>, got <value>``.
"""

from burnbake.inputs.preset.loading import (builtin_presets, list_presets, load_preset, preset_warnings,
                      preset_yaml)
from burnbake.inputs.preset.regions import (VertexParams, burn_steps, resolve_length, resolve_point,
                      resolve_vertex_params)
from burnbake.inputs.preset.schema import (Box, Burn, Cache, Deform, Fire, Heat, Irregularity, Look, ParticlePool, Particles,
                     Preset, Refine, Region, RegionSet, Smoke, Spawn, Sphere, Structure,
                     VertexColorSelector)

__all__ = [
    "Box", "Burn", "Cache", "Deform", "Fire", "Heat", "Irregularity", "Look", "ParticlePool", "Particles",
    "Preset", "Refine", "Region", "RegionSet", "Smoke", "Spawn", "Sphere", "Structure",
    "VertexColorSelector", "VertexParams", "builtin_presets", "burn_steps", "list_presets",
    "load_preset", "preset_warnings", "preset_yaml", "resolve_length", "resolve_point",
    "resolve_vertex_params",
]
