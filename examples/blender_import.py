"""Import a burnbake cache into Blender (the `bpy` module) and print what arrived, as JSON.

    python examples/blender_import.py bunny.usdc --frame 40

Run it with a Python that has `bpy` (Blender 5.0's module is for Python 3.11:
`python3.11 -m venv bpyvenv && bpyvenv/bin/pip install bpy==5.0.1`). It uses Blender's own USD
importer with its default options, sets the frame, and reports per object what the evaluated
data holds: the point count, the attribute names, and for the attributes the cache writes
(velocity, displayColor, burn:temperature, radius) their range, so one can see the per-particle
colour and temperature on the fire points and the velocities on the mesh.
"""

from __future__ import annotations

import argparse
import json
import sys


def summary(values) -> dict:
    """min, max and the share of non-zero entries of a flat list of numbers."""
    if not values:
        return {"n": 0}
    nonzero = sum(1 for v in values if v != 0.0)
    return {"n": len(values), "min": min(values), "max": max(values),
            "nonzero": round(nonzero / len(values), 4)}


def attribute_values(attr) -> list[float]:
    """Every component of a Blender attribute, flattened (vectors and colours included)."""
    data = attr.data
    n = len(data)
    if attr.data_type in ("FLOAT_VECTOR",):
        flat = [0.0] * (3 * n)
        data.foreach_get("vector", flat)
    elif attr.data_type in ("FLOAT_COLOR", "BYTE_COLOR"):
        flat = [0.0] * (4 * n)
        data.foreach_get("color", flat)
    elif attr.data_type in ("FLOAT", "INT", "INT8", "BOOLEAN"):
        flat = [0.0] * n
        data.foreach_get("value", flat)
    else:
        return []
    return [float(v) for v in flat]


def inspect(path: str, frame: int) -> dict:
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.usd_import(filepath=path)
    scene = bpy.context.scene
    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    out = {"blender": bpy.app.version_string, "frame": frame, "objects": {}}
    for ob in scene.objects:
        data = ob.evaluated_get(depsgraph).data
        attributes = getattr(data, "attributes", None)
        if attributes is None:
            continue
        count = len(data.vertices) if ob.type == "MESH" else len(getattr(data, "points", []))
        entry = {"type": ob.type, "points": count,
                 "attributes": sorted(a.name for a in attributes)}
        for name in ("velocity", "displayColor", "burn:temperature", "burn:opacity", "radius",
                     "burn:state"):
            if name in attributes:
                entry[name] = summary(attribute_values(attributes[name]))
        out["objects"][ob.name] = entry
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cache")
    parser.add_argument("--frame", type=int, default=1)
    args = parser.parse_args(argv)
    print(json.dumps(inspect(args.cache, args.frame), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
