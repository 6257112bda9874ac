"""Import a burnbake cache or Alembic export into Blender (`bpy`) and print what arrived, as JSON.

    python examples/blender_import.py bunny.usdc --frame 40
    python examples/blender_import.py bunny.abc --frame 40 --arrays bunny.npz --array-frames 1,20,40

Run it with a Python that has `bpy` (Blender 5.0's module is for Python 3.11:
`python3.11 -m venv bpyvenv && bpyvenv/bin/pip install bpy==5.0.1`). It uses Blender's own USD
importer with its default options, sets the frame, and reports per object what the evaluated
data holds: the point count, the attribute names, and for the attributes the cache writes
(velocity, displayColor, burn:temperature, radius) their range, so one can see the per-particle
colour and temperature on the fire points and the velocities on the mesh. A .abc file goes
through Blender's Alembic importer instead (`burnbake export --to abc`).

--arrays writes, per object and per --array-frames frame, what Blender evaluated as numpy arrays
(this needs numpy beside bpy): OBJECT/FRAME/co (N, 3) world-space points and, for meshes,
OBJECT/FRAME/corners (the face corners' vertex indices, in Blender's order) and
OBJECT/FRAME/loop_totals (corners per face), so a test can compare them with the cache.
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

    load(path)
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


def load(path: str) -> None:
    """A fresh scene with ``path`` imported by Blender's own importer, default options."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    if path.lower().endswith(".abc"):
        bpy.ops.wm.alembic_import(filepath=path, as_background_job=False)
    else:
        bpy.ops.wm.usd_import(filepath=path)


def arrays(path: str, frames: list[int]) -> dict:
    """{OBJECT/FRAME/name: array} of what Blender evaluates at each frame (see the module)."""
    import bpy
    import numpy as np

    load(path)
    scene = bpy.context.scene
    out = {}
    for frame in frames:
        scene.frame_set(frame)
        depsgraph = bpy.context.evaluated_depsgraph_get()
        for ob in scene.objects:
            data = ob.evaluated_get(depsgraph).data
            if ob.type == "MESH":
                points = data.vertices
            elif ob.type == "POINTCLOUD":
                points = data.points
            else:
                continue
            co = np.zeros(3 * len(points), np.float32)
            points.foreach_get("co", co)
            world = np.array(ob.matrix_world, np.float64)
            co = co.reshape(-1, 3) @ world[:3, :3].T + world[:3, 3]
            key = f"{ob.name}/{frame}"
            out[f"{key}/co"] = co
            if ob.type == "MESH":
                corners = np.zeros(len(data.loops), np.int32)
                data.loops.foreach_get("vertex_index", corners)
                totals = np.zeros(len(data.polygons), np.int32)
                data.polygons.foreach_get("loop_total", totals)
                out[f"{key}/corners"], out[f"{key}/loop_totals"] = corners, totals
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cache")
    parser.add_argument("--frame", type=int, default=1)
    parser.add_argument("--arrays", help="an .npz to write the evaluated points to")
    parser.add_argument("--array-frames", default="1", help="frames for --arrays, e.g. 1,20,40")
    args = parser.parse_args(argv)
    if args.arrays:
        import numpy as np

        frames = [int(f) for f in args.array_frames.split(",")]
        np.savez(args.arrays, **arrays(args.cache, frames))
    print(json.dumps(inspect(args.cache, args.frame), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
