"""What the Alembic exporter takes from a cache, frame by frame, in Alembic's conventions.

Everything comes through the cache reader (never the simulation's state). Two conventions
differ from USD's and are converted here, nowhere else:

- Winding. USD's ``rightHanded`` faces run counter-clockwise seen from outside; Alembic's
  PolyMesh runs clockwise (Maya's convention; Blender, Houdini and Unreal reverse every face on
  import), so each face's corners, and the face-varying values with them, are reversed.
- Live particles. A PointInstancer pool keeps a slot per particle and hides the dead ones
  (invisibleIds); an Alembic Points holds only the live particles, as the cache's Points prims do.
"""

from __future__ import annotations

import numpy as np

from burnbake.base.errors import InputError

# cache primvar → Alembic arbitrary geometry parameter (Houdini's names where it has one: Cd)
PARAM_NAMES = {
    "displayColor": "Cd",
    "burn:emission": "emission",
    "burn:temperature": "temperature",
    "burn:char": "char",
    "burn:opacity": "opacity",
}
# the pools as the reader names them → the Alembic object beside /Burn/Mesh
POOL_OBJECTS = {"fire": "Fire", "smoke": "Smoke"}


def reversed_corners(counts: np.ndarray) -> np.ndarray:
    """(sum counts,) int64: for each face-vertex slot, the slot its value comes from once every
    face's corners are reversed (face [a, b, c] becomes [c, b, a])."""
    counts = np.asarray(counts, np.int64)
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    within = np.arange(int(counts.sum())) - starts
    return starts + np.repeat(counts, counts) - 1 - within


class MeshSource:
    """/Burn/Mesh frame by frame for a PolyMesh. A constant topology (and its uvs) is read and
    reversed once and handed over with the first frame only, as the PolyMesh writes it once."""

    def __init__(self, reader):
        self.reader = reader
        self._constant = None  # (counts, clockwise indices, the reversal) once read

    def sample(self, frame: int) -> dict:
        """The mesh at ``frame``: points, normals (V, 3) float32 (None when the cache has none),
        velocities (V, 3) float32 or None; counts (F,) int32, indices (sum counts,) int32 and
        uv (sum counts, 2) float32, clockwise (None on a constant topology's later frames; uv
        None without st); params {Alembic name: (values (V,) or (V, 3) float32,
        interpolation)}."""
        first = self._constant is None
        wanted = set(PARAM_NAMES) | ({"st"} if first or self.reader.varying else set())
        m = self.reader.mesh_frame(frame, primvars=wanted)
        if self.reader.varying or first:
            order = reversed_corners(m["counts"])
            topology = (m["counts"], m["indices"][order], order)
            if not self.reader.varying:
                self._constant = topology
        else:
            topology = (None, None, self._constant[2])
        counts, indices, order = topology
        params, uv = {}, None
        for name, (values, interpolation) in m["primvars"].items():
            values = np.asarray(values, np.float32)
            if name == "st":
                uv = values.reshape(-1, 2)[order] if interpolation == "faceVarying" else None
            elif name in PARAM_NAMES:
                params[PARAM_NAMES[name]] = (
                    values[order] if interpolation == "faceVarying" else values, interpolation)
        normals = m.get("normals")
        if normals is not None and m.get("normals_interpolation") == "faceVarying":
            normals = normals[order]
        return {"points": m["points"], "normals": normals,
                "normals_interpolation": m.get("normals_interpolation", "vertex"),
                "velocities": m.get("velocities"), "counts": counts, "indices": indices,
                "uv": uv, "params": params}


def pool_sample(reader, layer: str, frame: int) -> dict:
    """Pool ``layer`` ("fire" or "smoke") at ``frame``, its live particles only (M of them):
    positions, velocities (M, 3) float32; ids (M,) int64; widths (M,) float32 (the mean of an
    instance's three scales, as the cache's Points prims take it); params {Alembic name:
    ((M,) or (M, 3) float32, "vertex")}."""
    d = reader.pool_frame(POOL_OBJECTS[layer], frame)
    positions = np.asarray(d["positions"], np.float32).reshape(-1, 3)
    n = len(positions)
    ids = np.asarray(d.get("ids", np.arange(n)), np.int64)
    live = ~np.isin(ids, d["invisible_ids"])
    scales = np.asarray(d.get("scales", np.ones((n, 3))), np.float32).reshape(n, -1)
    velocities = d.get("velocities")
    velocities = np.zeros((n, 3), np.float32) if velocities is None else velocities
    params = {}
    for name, alembic_name in PARAM_NAMES.items():
        if name in d:
            values, _ = d[name]
            values = np.asarray(values, np.float32)
            if len(values) != n:
                raise InputError(reader.path, f"{layer}.{name}: expected {n} values (one per "
                                              f"particle) at frame {frame}, got {len(values)}")
            params[alembic_name] = (values[live], "vertex")
    return {
        "positions": positions[live],
        "velocities": np.asarray(velocities, np.float32).reshape(n, 3)[live],
        "ids": ids[live],
        "widths": scales.mean(axis=1)[live],
        "params": params,
    }
